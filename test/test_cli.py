"""The npc-ga command line: help for every command and option, and the refusals that start nothing."""

from __future__ import annotations

import argparse
import subprocess
import sys
from types import SimpleNamespace

import pytest

from npc_ga.cli import build_parser, main


def _subcommands():
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_every_subcommand_has_a_description_and_every_option_a_help():
    commands = _subcommands()
    assert {
        "evolve",
        "report",
        "export",
        "repair",
        "render",
        "export-motion",
        "replay",
        "play",
        "echo",
        "nodes",
        "topics",
    } <= set(commands)
    for name, parser in commands.items():
        assert parser.description, f"npc-ga {name} has no description"
        for action in parser._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help, f"npc-ga {name}: {action.option_strings or action.dest} has no help"


def test_a_bad_config_names_every_bad_value_and_starts_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    sim: {friction: -1.0}\n    ga: {population_size: 1}\n")
    logs = tmp_path / "logs"
    assert main(["evolve", "--config", str(bad), "--log-dir", str(logs), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "sim.friction=-1.0" in err and "ga.population_size=1" in err
    assert not logs.exists()


def test_a_bag_that_cannot_be_written_is_refused_before_anything_starts(tmp_path, capsys):
    logs = tmp_path / "logs"
    # /proc takes no folders: the same refusal as a read-only disk, for any user
    code = main(["evolve", "--config", "config/demo.yaml", "--bag", "/proc/npc_ga_no/bag", "--log-dir", str(logs)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err == "npc-ga evolve: cannot write the bag /proc/npc_ga_no/bag: /proc/npc_ga_no: No such file or directory"
    assert not logs.exists()


@pytest.mark.parametrize("params", ["", " {}"])
def test_an_empty_parameter_file_means_the_defaults_and_is_not_given_to_rcl(tmp_path, params):
    from npc_ga.cli import _evolve_config
    from npc_ga.config import RunConfig

    path = tmp_path / "empty.yaml"
    path.write_text(f"/**:\n  ros__parameters:{params}\n")
    args = SimpleNamespace(config=str(path), resume=None, seed=None, no_record=False, initial_genome=None)
    config, params_file, _, _ = _evolve_config(args)
    assert config == RunConfig() and params_file is None  # rcl fails on an empty ros__parameters
    path.write_text("/**:\n  ros__parameters:\n    seed: 0\n")
    assert _evolve_config(args)[1] == str(path)


def test_evolve_without_a_config_says_what_to_give(capsys):
    assert main(["evolve", "--quiet"]) == 2
    assert "--config" in capsys.readouterr().err


def test_progress_line_counts_generations_from_zero_and_shows_both_bests():
    from npc_ga.nodes.monitor import progress_line

    summary = SimpleNamespace(generation=0, best_fitness=3.5, mean_fitness=1.0, evaluations_per_s=10.0)
    line = progress_line(summary, 30, 2, run_best=7.25)
    assert line.startswith("gen 0 ") and "1/30 done" in line
    assert "best 3.500" in line and "(run 7.250)" in line


def test_cli_module_runs_as_a_script():
    out = subprocess.run([sys.executable, "-m", "npc_ga.cli", "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "evolve" in out.stdout


@pytest.mark.parametrize("command", ["report", "export", "repair", "render"])
def test_bag_commands_refuse_a_missing_bag_in_one_line(command, tmp_path, capsys):
    argv = [command, str(tmp_path / "missing")]
    if command == "render":
        argv += ["-o", str(tmp_path / "x.gif")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"npc-ga {command}: ") and "does not exist" in err and "\n" not in err


def test_play_speaks_as_npc_ga_and_names_what_it_publishes(tmp_path, capsys, monkeypatch):
    # the commands set the domain in this process's environment: restored after the test
    monkeypatch.setenv("ROS_DOMAIN_ID", "0")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    assert main(["play", str(tmp_path / "missing"), "--domain-id", "7"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("npc-ga play: publishing ") and "ROS_DOMAIN_ID=7 (this machine only)" in err[0]
    assert err[-1].startswith("npc-ga play: ") and "does not exist" in err[-1]


def test_replay_names_what_it_publishes_only_once_the_bag_is_readable(tmp_path, capfd, monkeypatch):
    from record.bagdata import write_run

    from npc_ga.record import BagWriter

    monkeypatch.setenv("ROS_DOMAIN_ID", "0")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    assert main(["replay", str(tmp_path / "missing"), "--fast", "--domain-id", "7"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("npc-ga replay: ") and "does not exist" in err[0]
    with BagWriter(tmp_path / "bag") as w:
        write_run(w, 2)
    assert main(["replay", str(tmp_path / "bag"), "--fast", "--domain-id", "7"]) == 0
    err = capfd.readouterr().err.strip().splitlines()
    assert err[0].startswith("npc-ga replay: publishing /npc_ga/run")
    assert "ROS_DOMAIN_ID=7 (this machine only)" in err[0]
