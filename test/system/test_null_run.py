"""A run on the null backend over ROS (coordinator and 4 workers over DDS) is the in-process one, bit for bit."""

from __future__ import annotations

import numpy as np

from npc_ga.config import RunConfig
from npc_ga.local import evolve_local

from .runs import outcome, run_evolution

NULL_RUN = {
    "seed": 5,
    "sim": {"backend": "null"},
    "ga": {"population_size": 200, "initial_genes": 30, "max_generations": 8, "target_fitness": None},
    "coordinator": {"heartbeat_period": 0.2, "worker_timeout": 2.0},
}


def test_a_null_backend_run_over_ros_equals_the_in_process_run(tmp_path):
    bag = run_evolution(tmp_path, workers=4, config=NULL_RUN)
    over_ros = outcome(bag)
    local = {"fitness": {}, "genomes": {}}

    def keep(gen):
        g = gen.stats.generation
        local["genomes"][g] = [np.asarray(c.genome, dtype=np.float32) for c in gen.candidates]
        local["fitness"][g] = [(r.fitness, r.steps, r.genes_appended, r.end_reason.value) for r in gen.results]

    evolve_local(RunConfig.from_dict(NULL_RUN), on_generation=keep)
    assert len(local["fitness"]) == 8
    assert over_ros["fitness"] == local["fitness"]
    for g, genomes in local["genomes"].items():
        assert all(np.array_equal(a, b) for a, b in zip(genomes, over_ros["genomes"][g], strict=True))
    # selection climbs the null score: the mean gene rises above its random start
    first, last = (np.mean([f for f, *_ in local["fitness"][g]]) for g in (0, 7))
    assert last > first
