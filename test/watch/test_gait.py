"""npc-ga gait: the gait of a re-simulated individual, a controller's trials, and its refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from npc_ga.cli import main
from npc_ga.config import RunConfig
from npc_ga.sim.behaviour import BehaviourSimulator
from npc_ga.sim.controller import simbicon
from npc_ga.sim.controller.params import encode
from watch.helpers import write_genome_file

CONTROLLER = RunConfig.from_dict(
    {
        "seed": 4,
        "genome": {"kind": "controller"},
        "ga": {"initial_genes": len(simbicon.PARAMETERS)},
        "controller": {"episodes": 2, "episode_time": 0.5, "physics_dt": 0.005, "control_dt": 0.02},
    }
)


@pytest.fixture(scope="module")
def controller_file(tmp_path_factory):
    genes = encode(simbicon.PARAMETERS, {}).astype(np.float32).reshape(-1, 1)  # every parameter mid-range
    result = BehaviourSimulator(CONTROLLER).evaluate(genes, generation=2)
    return write_genome_file(tmp_path_factory.mktemp("ctl") / "c.json", genes, result, CONTROLLER, 0, generation=2)


def test_gait_of_a_controller_file_reproduces_it_and_counts_its_trials(controller_file, capsys):
    assert main(["gait", str(controller_file), "--seconds", "1.5", "--trials", "2"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    facts = json.loads(lines[-1])
    assert facts["kind"] == "controller" and facts["seconds"] == 1.5
    assert 0 < facts["survival_time"] <= 1.5 + 1e-9
    assert facts["trials"] == 2 and len(facts["trial_episodes"]) == 2
    assert facts["trials_walked"] == sum(t["walked"] for t in facts["trial_episodes"])
    # held-out trials are not the training episodes: their pushes and frictions differ from generation 0's
    train = BehaviourSimulator(CONTROLLER).conditions(0)[0].describe()
    assert facts["trial_episodes"][0]["friction"] != train["friction"]
    assert any(line.startswith("trials: ") for line in lines)


def test_the_recorded_evaluation_of_a_controller_is_reproduced(controller_file, capsys):
    assert main(["render", str(controller_file), "--strip", str(controller_file.with_suffix(".png"))]) == 0
    assert "reproduces the recorded evaluation exactly" in capsys.readouterr().out


def test_trials_are_refused_for_a_force_tape(genome_file, capsys):
    assert main(["gait", str(genome_file), "--trials", "3"]) == 2
    assert "--trials=3 is invalid" in capsys.readouterr().err
    assert main(["gait", str(genome_file)]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["kind"] == "forces"
