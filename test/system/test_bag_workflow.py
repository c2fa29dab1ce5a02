"""The bag as the run's record, from real runs: resume after SIGKILL, report, export, re-run."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from .runs import (
    SMALL,
    assert_same_outcome,
    generations_logged,
    outcome,
    private_domain,
    run_evolution,
    start_run,
    write_config,
)

LONGER = {**SMALL, "ga": {**SMALL["ga"], "max_generations": 25}}


def npc_ga(*args, domain=None, timeout=180) -> subprocess.CompletedProcess:
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    if domain is not None:
        args = (*args, "--domain-id", str(domain))
    return subprocess.run(
        [sys.executable, "-m", "npc_ga.cli", *args], capture_output=True, text=True, timeout=timeout, env=env
    )


@pytest.fixture(scope="module")
def finished_bag(tmp_path_factory):
    return run_evolution(tmp_path_factory.mktemp("finished"), workers=2, config=LONGER)


def kill_after(procs, generations: int) -> None:
    """SIGKILL the coordinator once its log reports `generations` generations."""
    log = procs.log_dir / "coordinator.log"
    deadline = time.monotonic() + 60
    while generations_logged(log) < generations and time.monotonic() < deadline:
        time.sleep(0.005)
    os.killpg(procs.coordinator.pid, signal.SIGKILL)
    procs.coordinator.wait(timeout=10)


def test_a_resume_chain_after_sigkills_gives_the_uninterrupted_run(finished_bag, tmp_path):
    from npc_ga.record import BagReader

    procs, first_bag, _ = start_run(tmp_path, workers=2, config=LONGER, name="killed")
    with procs:
        kill_after(procs, 4)
    done = BagReader(first_bag).complete_generations()
    assert 4 <= len(done) < LONGER["ga"]["max_generations"], "the kill came too late to test resume"

    # the resumed run is killed too: its bag holds the whole run so far, and is resumed in turn
    resume = {**LONGER, "coordinator": {**LONGER["coordinator"], "resume_bag": str(first_bag)}}
    procs, second_bag, _ = start_run(tmp_path, workers=2, config=resume, name="killed_again")
    with procs:
        kill_after(procs, 4)
    again = BagReader(second_bag).complete_generations()
    assert again == list(range(len(again))) and len(done) + 2 <= len(again) < LONGER["ga"]["max_generations"]

    final_bag = tmp_path / "resumed_bag"
    proc = npc_ga(
        "evolve",
        "--resume",
        str(second_bag),
        "--bag",
        str(final_bag),
        "--workers",
        "2",
        "--quiet",
        domain=private_domain(),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = BagReader(final_bag).runs()
    assert len(runs) == 3
    assert [r["parent_run_id"] for r in runs] == ["", runs[0]["run_id"], runs[1]["run_id"]]
    assert [r["start_generation"] for r in runs] == [0, len(done), len(again)]
    # the last bag alone is the whole run, equal to the run never killed
    assert_same_outcome(outcome(finished_bag), outcome(final_bag))
    # the done line reports the run's best, recorded before the resume or after it
    best = max(BagReader(finished_bag).summaries(), key=lambda s: s["best_fitness"])
    assert f"best fitness {best['best_fitness']:.3f} (generation {best['generation']})" in proc.stdout


def test_report_agrees_with_the_runs_own_summaries(finished_bag, tmp_path):
    from npc_ga.record import BagReader

    summaries = BagReader(finished_bag).summaries()
    table, png = tmp_path / "gens.csv", tmp_path / "fitness.png"
    proc = npc_ga("report", str(finished_bag), "--csv", str(table), "--png", str(png))
    assert proc.returncode == 0, proc.stderr
    with open(table) as f:
        rows = list(csv.DictReader(f))
    assert [int(r["generation"]) for r in rows] == [s["generation"] for s in summaries]
    assert [float(r["best_fitness"]) for r in rows] == pytest.approx([s["best_fitness"] for s in summaries])
    best = max(s["best_fitness"] for s in summaries)
    assert f"best fitness: {best:.4f}" in proc.stdout
    changed = [s for i, s in enumerate(summaries) if i == 0 or s["best_fitness"] != summaries[i - 1]["best_fitness"]]
    table_lines = proc.stdout.split("key generations")[1].strip().splitlines()[2:]
    listed = [int(line.split()[0]) for line in table_lines if line.strip() and line.split()[0].isdigit()]
    assert listed == [s["generation"] for s in changed]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_exported_best_genome_resimulates_and_seeds_a_new_run(finished_bag, tmp_path):
    from npc_ga.config import RunConfig
    from npc_ga.record import BagReader
    from npc_ga.record.genome_file import load_genome
    from npc_ga.sim import Simulator

    out = tmp_path / "best.json"
    proc = npc_ga("export", str(finished_bag), "--best", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    genes, meta = load_genome(out)
    summaries = BagReader(finished_bag).summaries()
    assert meta["fitness"] == max(s["best_fitness"] for s in summaries)

    # The exported walk holds its appended genes too: it re-simulates to the same fitness.
    config = RunConfig.from_json(meta["config_json"])
    result = Simulator(config.sim, config.genome).evaluate(genes, growth_seed=meta["growth_seed"])
    assert (result.fitness, result.steps) == (meta["fitness"], meta["steps"])

    new_bag = tmp_path / "seeded_bag"
    config_file = tmp_path / "seeded.yaml"
    write_config(config_file, SMALL)
    proc = npc_ga(
        "evolve",
        "--config",
        str(config_file),
        "--initial-genome",
        str(out),
        "--bag",
        str(new_bag),
        "--workers",
        "1",
        "--quiet",
        domain=private_domain(),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    first = BagReader(new_bag).generation(0).genomes[0]
    assert np.array_equal(first["forces"], genes[: SMALL["sim"]["max_genes"]])


def test_bad_bags_give_a_clear_error_not_a_traceback(tmp_path):
    missing = npc_ga("report", str(tmp_path / "nope"))
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    junk = npc_ga("report", str(foreign))
    for proc in (missing, junk):
        assert proc.returncode == 2
        assert "Traceback" not in proc.stderr and str(tmp_path) in proc.stderr


def test_repair_and_replay_commands_on_a_real_bag(finished_bag, tmp_path):
    import shutil

    bag = tmp_path / "copy"
    shutil.copytree(finished_bag, bag)
    repaired = npc_ga("repair", str(bag))
    assert repaired.returncode == 0 and "generation summaries" in repaired.stdout
    replayed = npc_ga("replay", str(bag), "--fast", domain=private_domain())
    assert replayed.returncode == 0, replayed.stderr[-2000:]


def test_resuming_a_finished_run_is_refused(finished_bag, tmp_path):
    proc = npc_ga(
        "evolve",
        "--resume",
        str(finished_bag),
        "--bag",
        str(tmp_path / "again"),
        "--workers",
        "1",
        "--quiet",
        "--log-dir",
        str(tmp_path / "logs"),
        domain=private_domain(),
    )
    assert proc.returncode == 2
    assert "already stopped (max_generations)" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "again").exists()
    assert not (tmp_path / "logs").exists()  # refused before any node was started
