"""A run on the null backend over ROS (coordinator and 4 workers over DDS) is the in-process one, bit for bit."""

from __future__ import annotations

import numpy as np

from .runs import local_outcome, outcome, run_evolution

NULL_RUN = {
    "seed": 5,
    "sim": {"backend": "null"},
    "ga": {"population_size": 200, "initial_genes": 30, "max_generations": 8, "target_fitness": None},
    "coordinator": {"heartbeat_period": 0.2, "worker_timeout": 2.0},
}


def test_a_null_backend_run_over_ros_equals_the_in_process_run(tmp_path):
    bag = run_evolution(tmp_path, workers=4, config=NULL_RUN)
    over_ros = outcome(bag)
    local = local_outcome(NULL_RUN)
    assert len(local["fitness"]) == 8
    assert over_ros["fitness"] == local["fitness"]
    for g, genomes in local["genomes"].items():
        assert all(np.array_equal(a, b) for a, b in zip(genomes, over_ros["genomes"][g], strict=True))
    # selection climbs the null score: the mean gene rises above its random start
    first, last = (np.mean([f for f, *_ in local["fitness"][g]]) for g in (0, 7))
    assert last > first
