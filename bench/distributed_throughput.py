"""Evaluations/s of the whole system (coordinator + 2 workers over ROS 2) vs. bare DART.

Workload: a fixed, seeded evolution (population, generations and seed below). The
system runs it as real processes over DDS and records it; the bound is the same
episodes (the genomes read back from the bag, with their growth seeds) simulated
by bare Simulator loops in 2 processes on the same 2 cores, in the same run.

    .venv/bin/python bench/distributed_throughput.py [--long]

Prints `RESULT ratio=... system_evals_per_s=... bound_evals_per_s=...` last.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import random
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from npc_ga.config import RunConfig  # noqa: E402
from npc_ga.launcher import RunProcesses, ros_env  # noqa: E402


def workload(long: bool) -> dict:
    """Return the benchmark's run config: a real evolution, fixed seed."""
    return {
        "seed": 12345,
        "genome": {"encoding": "int"},
        "sim": {"max_genes": 400},
        "ga": {"population_size": 100, "initial_genes": 100, "max_generations": 40 if long else 12,
               "target_fitness": 1.0e9},
        "coordinator": {"in_flight_per_worker": 2},
    }


def run_system(tmp: Path, config: dict, workers: int) -> tuple[float, int, Path]:
    """Run the evolution over ROS; return (seconds of evolution, evaluations, bag)."""
    from npc_ga.record import BagReader

    tmp.mkdir(parents=True, exist_ok=True)
    cfg = tmp / "bench.yaml"
    cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": config}}))
    bag = tmp / "bag"
    env = ros_env(random.SystemRandom().randint(150, 230))
    with RunProcesses(env=env, log_dir=tmp / "logs") as procs:
        procs.start_coordinator(cfg, {"coordinator.bag_path": str(bag)})
        for i in range(workers):
            procs.start_worker(f"w{i + 1}")
        code = procs.coordinator.wait(timeout=600)
    if code != 0:
        raise SystemExit((tmp / "logs" / "coordinator.log").read_text()[-2000:])
    summaries = BagReader(bag).summaries()
    # The generations' own wall times: dispatch of the first genome to the last
    # evaluation, i.e. the evolution itself, not process start-up and discovery.
    seconds = sum(s["wall_time"] for s in summaries)
    return seconds, len(summaries) * config["ga"]["population_size"], bag


def _simulate(args):
    config_json, jobs = args
    from npc_ga.sim import Simulator

    config = RunConfig.from_json(config_json)
    sim = Simulator(config.sim, config.genome)
    sim.evaluate(jobs[0][0], growth_seed=jobs[0][1])  # warm-up outside the timing
    start = time.perf_counter()
    for genome, seed in jobs:
        sim.evaluate(genome, growth_seed=seed)
    return time.perf_counter() - start


def run_bound(bag: Path, processes: int) -> tuple[float, int]:
    """Simulate the bag's episodes with bare Simulators in `processes` processes."""
    from npc_ga.record import BagReader

    reader = BagReader(bag)
    config_json = reader.run_description()["config_json"]
    jobs = []
    for g in reader.complete_generations():
        for genome in reader.generation(g).genomes:
            jobs.append((np.asarray(genome["forces"]), int(genome["growth_seed"])))
    shards = [jobs[i::processes] for i in range(processes)]
    with mp.get_context("spawn").Pool(processes) as pool:
        times = pool.map(_simulate, [(config_json, shard) for shard in shards])
    # Both cores work at once; the slower shard bounds the wall time.
    return max(times), len(jobs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--long", action="store_true", help="40 generations instead of 12")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    config = workload(args.long)
    with tempfile.TemporaryDirectory(prefix="npc_ga_bench_") as tmp:
        seconds, evals, bag = run_system(Path(tmp), config, args.workers)
        # The bound twice, around a second system run: on a shared machine the load
        # drifts, so each side keeps its best of two (the strictest bound).
        bound_seconds, bound_evals = run_bound(bag, args.workers)
        seconds = min(seconds, run_system(Path(tmp) / "again", config, args.workers)[0])
        bound_seconds = min(bound_seconds, run_bound(bag, args.workers)[0])
    system_rate = evals / seconds
    bound_rate = bound_evals / bound_seconds
    print(f"workload: population {config['ga']['population_size']}, "
          f"{evals // config['ga']['population_size']} generations, seed {config['seed']}")
    print(f"system: {evals} evaluations in {seconds:.2f} s over {args.workers} workers = {system_rate:.1f}/s")
    print(f"bound:  {bound_evals} episodes in {bound_seconds:.2f} s on {args.workers} bare processes "
          f"= {bound_rate:.1f}/s")
    print(f"RESULT ratio={system_rate / bound_rate:.3f} system_evals_per_s={system_rate:.1f} "
          f"bound_evals_per_s={bound_rate:.1f}")


if __name__ == "__main__":
    main()
