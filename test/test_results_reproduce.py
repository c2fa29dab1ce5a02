"""The committed results are what this code computes: series 2, seed 1, re-run in-process.

An episode is a pure function of (config, genome, growth seed) and the engine of
(config, seed, fitness), so the evolution the distributed system recorded in
docs/results/series2_seed1.csv can be recomputed with a plain loop. A change to
the GA's or the simulator's arithmetic or random draws fails here, and then
docs/RESULTS.md must be re-run (its commands are in the doc).
"""

import csv
from pathlib import Path

import numpy as np

from npc_ga.config import load_yaml
from npc_ga.ga import Engine
from npc_ga.sim import Simulator

ROOT = Path(__file__).resolve().parents[1]
EXACT = ("generation", "best_individual", "best_steps", "genes_min", "genes_max", "evaluations_total", "stop_reason")
CLOSE = ("best_fitness", "mean_fitness", "median_fitness", "worst_fitness", "best_distance", "diversity", "genes_mean")


def test_series2_seed1_is_reproduced_generation_by_generation():
    with open(ROOT / "docs" / "results" / "series2_seed1.csv") as f:
        recorded = list(csv.DictReader(f))
    config = load_yaml(ROOT / "config" / "paper_series2.yaml")
    assert config.seed == 1
    engine = Engine(config.ga, config.genome, seed=config.seed)
    sim = Simulator(config.sim, config.genome)
    rows = []
    while engine.stop_reason is None:
        results = [sim.evaluate(c.genome, growth_seed=c.growth_seed) for c in engine.ask()]
        stats = engine.tell(np.array([r.fitness for r in results]), genes_appended=[r.genes_appended for r in results])
        best = results[stats.best_index]
        rows.append(
            {
                "generation": stats.generation,
                "best_individual": stats.best_index,
                "best_steps": best.steps,
                "genes_min": stats.genes_min,
                "genes_max": stats.genes_max,
                "evaluations_total": stats.evaluations,
                "stop_reason": engine.stop_reason or "",
                "best_fitness": stats.best,
                "mean_fitness": stats.mean,
                "median_fitness": stats.median,
                "worst_fitness": stats.worst,
                "best_distance": best.distance,
                "diversity": stats.diversity,
                "genes_mean": stats.genes_mean,
            }
        )
    assert len(rows) == len(recorded)
    for ours, theirs in zip(rows, recorded):
        for key in EXACT:
            assert str(ours[key]) == theirs[key], (ours["generation"], key)
        for key in CLOSE:
            # The CSV holds Python's repr of each float: equal to the last bit.
            assert float(theirs[key]) == ours[key], (ours["generation"], key)
