"""A controller evolution over ROS (coordinator and 2 workers over DDS) is the in-process one, bit for bit:
with whole genomes as tasks, and with each genome's episodes as tasks of their own."""

from __future__ import annotations

import re

import numpy as np
import pytest

from npc_ga.record import BagReader

from .runs import local_outcome, outcome, run_evolution

CONTROLLER = {
    "seed": 11,
    "genome": {"kind": "controller"},
    "ga": {
        "population_size": 6,
        "initial_genes": 23,
        "max_generations": 3,
        "target_fitness": None,
        "elitism": 1,
        "selection": {"name": "tournament"},
        "crossover": {"name": "uniform", "rate": 0.5},
        "mutation": {"name": "gaussian", "rate": 0.2, "sigma": 0.1},
    },
    "controller": {"episodes": 2, "episode_time": 0.6, "physics_dt": 0.005, "control_dt": 0.02},
    "coordinator": {"heartbeat_period": 0.2, "worker_timeout": 1.0, "in_flight_per_worker": 2, "batch_size": 1},
}


def logs(tmp_path):
    return sorted((tmp_path / "run_logs").glob("w*.log"))


@pytest.mark.parametrize(
    ("optimizer", "episode_tasks", "genomes"),
    # genomes as recipes, on the wire and in the bag: a GA's bred generations (CMA-ES's go in full)
    [
        ("ga", False, "full"),
        ("cmaes", False, "full"),
        ("ga", True, "full"),
        ("ga", True, "recipes"),
        ("cmaes", False, "recipes"),
    ],
)
def test_a_controller_run_over_ros_equals_the_in_process_run(tmp_path, optimizer, episode_tasks, genomes):
    config = {
        **CONTROLLER,
        "ga": {**CONTROLLER["ga"], "optimizer": optimizer},
        "coordinator": {
            **CONTROLLER["coordinator"],
            "episode_tasks": episode_tasks,
            "genomes_on_wire": genomes,
            "record_genomes": genomes,
        },
    }
    bag = run_evolution(tmp_path, workers=2, config=config)
    over_ros = outcome(bag)
    local = local_outcome(config)
    assert over_ros["fitness"] == local["fitness"]
    for g, genomes in local["genomes"].items():
        assert all(a.shape == (23, 1) for a in over_ros["genomes"][g])
        assert all(np.array_equal(a, b) for a, b in zip(genomes, over_ros["genomes"][g], strict=True))
    if episode_tasks:
        # one Evaluation per individual in the bag, but one task per episode on the wire
        assert len(list(BagReader(bag).evaluations())) == 3 * 6
        done = [re.search(r"evaluated (\d+) tasks, rejected (\d+)", p.read_text()) for p in logs(tmp_path)]
        assert all(done) and sum(int(m[1]) for m in done) >= 3 * 6 * 2
        assert all(int(m[1]) > 0 and int(m[2]) == 0 for m in done)
    if genomes == "recipes":
        pools = BagReader(bag).counts["/npc_ga/parent_pools"]
        assert pools == (3 if optimizer == "ga" else 0)
    # the episodes of a generation differ from the next one's, so the same genome scores differently
    assert len({f for gen in local["fitness"].values() for f, *_ in gen}) > len(local["fitness"][0])
