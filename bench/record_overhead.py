"""Wall time of a fixed run with and without recording to a bag; bag bytes per generation.

The same seeded evolution (coordinator + 2 workers over ROS 2) runs alternately
with `coordinator.record` on and off; the figure is the evolution's own wall
time as the coordinator reports it (first dispatch to last generation, so process
start-up and discovery are left out).

Every run of the seeded evolution does the same work generation by generation,
so each side's time is the sum over generations of that generation's fastest
time among the side's runs: a busy second on this shared machine then spoils
one generation of one run, not the whole figure (medians of 3 whole runs gave
-0.1 to +15 % within one afternoon). The whole-run medians are printed too.

    .venv/bin/python bench/record_overhead.py [--long]

Prints `RESULT overhead_pct=... bag_bytes_per_generation=...` last.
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


def run_once(tmp: Path, record: bool, index: int) -> tuple[float, int, int, float, list[float]]:
    """Run the workload once; return (evolution s, generations, bag bytes, recording s, s per generation)."""
    cfg = tmp / "bench.yaml"
    cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": WORKLOAD}}))
    bag = tmp / f"bag{index}"
    logs = tmp / f"logs{index}"
    with RunProcesses(env=ros_env(random.SystemRandom().randint(150, 230)), log_dir=logs) as procs:
        procs.start_coordinator(cfg, {"coordinator.record": record, "coordinator.bag_path": str(bag)})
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--long", action="store_true", help="8 runs of each instead of 4")
    args = parser.parse_args()
    repeats = 8 if args.long else 4
    with_bag, without, sizes, shares = [], [], [], []
    with_gens, without_gens = [], []
    with tempfile.TemporaryDirectory(prefix="npc_ga_bench_") as tmp:
        for i in range(repeats):
            # Alternate, so that a change in the machine's load hits both sides alike.
            seconds, generations, size, recording, gens = run_once(Path(tmp), True, 2 * i)
            with_bag.append(seconds)
            with_gens.append(gens)
            sizes.append(size / generations)
            shares.append(100 * recording / seconds)
            seconds, _, _, _, gens = run_once(Path(tmp), False, 2 * i + 1)
            without.append(seconds)
            without_gens.append(gens)
    on = sum(min(runs) for runs in zip(*with_gens))
    off = sum(min(runs) for runs in zip(*without_gens))
    med_on, med_off = statistics.median(with_bag), statistics.median(without)
    print(
        f"with recording:    {', '.join(f'{s:.3f}' for s in with_bag)} s (median {med_on:.3f}); "
        f"fastest per generation, summed: {on:.3f} s"
    )
    print(
        f"without recording: {', '.join(f'{s:.3f}' for s in without)} s (median {med_off:.3f}); "
        f"fastest per generation, summed: {off:.3f} s"
    )
    print(f"overhead of the whole-run medians: {100 * (med_on - med_off) / med_off:+.2f} %")
    # The difference of two noisy wall times on a shared machine can even come out
    # negative; the time the coordinator itself spent writing is the steadier figure.
    print(f"time spent writing the bag: {', '.join(f'{s:.2f}' for s in shares)} % of the evolution")
    print(
        f"RESULT overhead_pct={100 * (on - off) / off:.2f} recording_share_pct={statistics.median(shares):.2f} "
        f"bag_bytes_per_generation={statistics.median(sizes):.0f} "
        f"with_s={on:.3f} without_s={off:.3f}"
    )


if __name__ == "__main__":
    main()
