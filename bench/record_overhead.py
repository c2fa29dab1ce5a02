"""Wall time of a fixed run with and without recording to a bag; bag bytes per generation.

The same seeded evolution (coordinator + 2 workers over ROS 2) runs in turns with
`coordinator.record` off, on with every genome (`record_genomes: full`), and on
with recipes (`record_genomes: recipes`: each generation's parents and the
genomes' hashes); the figure is the evolution's own wall time as the coordinator
reports it (first dispatch to last generation, so process start-up and discovery
are left out). Targets: an overhead of <= 2 % either way, and recipes' bag bytes
per generation <= 10 % of full genomes'.

Every run of the seeded evolution does the same work generation by generation,
so each side's time is the sum over generations of that generation's fastest
time among the side's runs: a busy second on this shared machine then spoils
one generation of one run, not the whole figure (medians of 3 whole runs gave
-0.1 to +15 % within one afternoon). The whole-run medians are printed too.

    .venv/bin/python bench/record_overhead.py [--long]

Prints `RESULT overhead_pct=... overhead_pct_recipes=... bag_bytes_per_generation=...
bag_bytes_per_generation_recipes=... bytes_ratio=...` last.
"""

from __future__ import annotations

import argparse
import random
import re
import statistics
import sys
import tempfile
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from npc_ga.launcher import RunProcesses, ros_env  # noqa: E402

WORKLOAD = {
    "seed": 4242,
    "genome": {"encoding": "int"},
    "sim": {"max_genes": 300},
    "ga": {"population_size": 100, "initial_genes": 100, "max_generations": 10, "target_fitness": 1.0e9},
}
DONE = re.compile(r"\((\d+) generations in ([0-9.]+) s of evolution, ([0-9.]+) s of it recording\)")
GENERATION = re.compile(r"generation (\d+): best .* \(([0-9.]+) evals/s\)")


def run_once(tmp: Path, record: str, index: int) -> tuple[float, int, int, float, list[float]]:
    """Run the workload once recording `record` ('' for nothing, 'full' or 'recipes'); return
    (evolution s, generations, bag bytes, recording s, s per generation)."""
    cfg = tmp / "bench.yaml"
    cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": WORKLOAD}}))
    bag = tmp / f"bag{index}"
    logs = tmp / f"logs{index}"
    with RunProcesses(env=ros_env(random.SystemRandom().randint(150, 230)), log_dir=logs) as procs:
        overrides = {"coordinator.record": bool(record), "coordinator.bag_path": str(bag)}
        if record:
            overrides["coordinator.record_genomes"] = record
        procs.start_coordinator(cfg, overrides)
        for i in range(2):
            procs.start_worker(f"w{i + 1}")
        code = procs.coordinator.wait(timeout=300)
    text = (logs / "coordinator.log").read_text(errors="replace")
    match = DONE.search(text)
    if code != 0 or match is None:
        raise SystemExit(f"run failed:\n{text[-2000:]}")
    size = sum(f.stat().st_size for f in bag.rglob("*") if f.is_file()) if record else 0
    population = WORKLOAD["ga"]["population_size"]
    per_generation = [population / float(rate) for _, rate in GENERATION.findall(text)]
    if len(per_generation) != int(match.group(1)):
        raise SystemExit(f"expected {match.group(1)} generation lines, found {len(per_generation)}:\n{text[-2000:]}")
    return float(match.group(2)), int(match.group(1)), size, float(match.group(3)), per_generation


SIDES = ("", "full", "recipes")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--long", action="store_true", help="4 runs of each instead of 1")
    args = parser.parse_args()
    repeats = 4 if args.long else 1  # a run takes 12-15 s here: 1 of each stays within a minute
    seconds = {side: [] for side in SIDES}
    gens = {side: [] for side in SIDES}
    sizes = {side: [] for side in SIDES}
    shares = {side: [] for side in SIDES}
    index = 0
    with tempfile.TemporaryDirectory(prefix="npc_ga_bench_") as tmp:
        for i in range(repeats):
            # In turns, each first in one repeat, so that a change in the machine's load hits every side alike.
            for side in SIDES[i % 3 :] + SIDES[: i % 3]:
                wall, generations, size, recording, per_gen = run_once(Path(tmp), side, index)
                index += 1
                seconds[side].append(wall)
                gens[side].append(per_gen)
                sizes[side].append(size / generations)
                shares[side].append(100 * recording / wall)
    fastest = {side: sum(min(runs) for runs in zip(*gens[side])) for side in SIDES}
    off = fastest[""]
    for side, name in (("", "without recording"), ("full", "recording genomes"), ("recipes", "recording recipes")):
        med = statistics.median(seconds[side])
        print(
            f"{name + ':':20s} {', '.join(f'{s:.3f}' for s in seconds[side])} s (median {med:.3f}); "
            f"fastest per generation, summed: {fastest[side]:.3f} s"
        )
    for side in ("full", "recipes"):
        med_on, med_off = statistics.median(seconds[side]), statistics.median(seconds[""])
        # The difference of two noisy wall times on a shared machine can even come out
        # negative; the time the coordinator itself spent writing is the steadier figure.
        print(
            f"{side}: overhead of the whole-run medians {100 * (med_on - med_off) / med_off:+.2f} %; time spent "
            f"writing the bag {', '.join(f'{s:.2f}' for s in shares[side])} % of the evolution; "
            f"{statistics.median(sizes[side]):,.0f} bag bytes per generation"
        )
    full_bytes, recipe_bytes = statistics.median(sizes["full"]), statistics.median(sizes["recipes"])
    print(
        f"RESULT overhead_pct={100 * (fastest['full'] - off) / off:.2f} "
        f"overhead_pct_recipes={100 * (fastest['recipes'] - off) / off:.2f} "
        f"recording_share_pct={statistics.median(shares['full']):.2f} "
        f"recording_share_pct_recipes={statistics.median(shares['recipes']):.2f} "
        f"bag_bytes_per_generation={full_bytes:.0f} bag_bytes_per_generation_recipes={recipe_bytes:.0f} "
        f"bytes_ratio={recipe_bytes / full_bytes:.4f} without_s={off:.3f} with_s={fastest['full']:.3f} "
        f"with_recipes_s={fastest['recipes']:.3f}"
    )


if __name__ == "__main__":
    main()
