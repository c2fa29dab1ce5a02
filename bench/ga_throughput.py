"""Measure individuals per second through Engine.ask/tell (selection, crossover, mutation).

Populations of 100, 1,000 and 10,000 genomes of 200 genes, the paper's operators
and rates; fitness values are precomputed so only the GA is timed. The baseline
is the cost of just drawing random genomes of the same size (GeneSpec.draw).
Prints `RESULT ...` as its last line.

    PYTHONPATH=. python bench/ga_throughput.py [--genes 200] [--budget 45]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from npc_ga.ga import Engine, GAConfig
from npc_ga.genes import GeneSpec

SIZES = (100, 1000, 10000)


def measure(size: int, genes: int, seconds: float, spec: GeneSpec) -> tuple[float, int]:
    """Return (individuals per second, generations) of ask/tell at one population size."""
    cfg = GAConfig(population_size=size, initial_genes=genes, target_fitness=None)
    eng = Engine(cfg, spec, seed=1)
    rng = np.random.default_rng(2)
    fitness = rng.uniform(0.0, 60.0, size=(64, size))
    eng.tell(fitness[0])  # warm-up generation (first-touch of buffers, imports)
    done = 0
    start = time.perf_counter()
    while True:
        cands = eng.ask()
        eng.tell(fitness[done % 64])
        done += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds or done >= 2000:
            break
    assert len(cands) == size
    return size * done / elapsed, done


def baseline(size: int, genes: int, spec: GeneSpec, repeats: int = 3) -> float:
    """Return individuals per second of just drawing random genomes."""
    rng = np.random.default_rng(3)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        spec.draw(rng, size * genes)
        best = min(best, time.perf_counter() - start)
    return size / best


def main(argv=None) -> None:
    """Run the benchmark and print one line per size, then the RESULT line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genes", type=int, default=200)
    parser.add_argument("--budget", type=float, default=40.0, help="total seconds of timed ask/tell")
    args = parser.parse_args(argv)
    spec = GeneSpec()
    share = {100: 0.2, 1000: 0.3, 10000: 0.5}
    rates = {}
    for size in SIZES:
        rate, gens = measure(size, args.genes, args.budget * share[size], spec)
        rates[size] = rate
        print(
            f"population {size:>6}  genes {args.genes}: {rate:12,.0f} individuals/s over {gens} generations", flush=True
        )
    base = baseline(10000, args.genes, spec)
    print(f"baseline: drawing 10000 random genomes: {base:,.0f} individuals/s")
    print(
        "RESULT " + " ".join(f"ind_per_s_{s}={rates[s]:.0f}" for s in SIZES) + f" baseline_ind_per_s_10000={base:.0f}"
    )


if __name__ == "__main__":
    main()
