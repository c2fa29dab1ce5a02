"""How many evaluations/s one coordinator serves: null workers, so that the coordinator is the cost.

A real coordinator and 4 real workers over DDS run the paper's mode (its config,
50-gene genomes of 12 x 3 int-valued forces, recorded to a bag) on the `null`
simulator backend (`sim.backend: null`, npc_ga/sim/null.py): a worker scores a
genome in microseconds, so what limits the run is the coordinator's Python (build
and send each genome, take each answer, record both) and DDS. At populations of
100, 1,000 and 10,000 it measures, over the generations after the first (the
steady state, without start-up and discovery):

- evaluations/s: individuals evaluated / the wall time between the coordinator's
  first and last generation;
- us per individual: the coordinator process's CPU time (/proc/<pid>/stat, sampled
  every 20 ms) over the same window / those individuals;
- workers' us per individual: the same for the worker processes together. The
  machine's cores are shared by all: a system at 50,000 evaluations/s on 2 cores
  has 40 us of CPU per individual for the coordinator and its workers together;
- bytes per individual: what the coordinator sent its workers of genomes (full
  GenomeBatches), or of parents and recipes (coordinator.genomes_on_wire: recipes,
  a latched ParentPool counted once per reader), over the whole run / its
  individuals, from the coordinator's own count at its stop.

Both ways of sending genomes are measured in the same run, turn about: `full`
(the default, at the default window of 12 genomes in batches of 6) and `recipes`
(on the wire and in the bag, a window of 256 in batches of 128: a recipe is a few
bytes, and episodes of microseconds need that many in flight). The targets: >= 50,000 evaluations/s at
population 1,000 (<= 20 us of coordinator CPU per individual), and recipes'
bytes per individual <= 1 % of full genomes'.

    .venv/bin/python bench/coordinator_capacity.py            # populations 100 and 1,000, about 45 s
    .venv/bin/python bench/coordinator_capacity.py --long     # and 10,000; 3 rounds, the median of each

Prints `RESULT evals_per_s_1000=... evals_per_s_1000_recipes=... us_per_individual_1000=...
us_per_individual_1000_recipes=... worker_us_per_individual_1000=... worker_us_per_individual_1000_recipes=...
bytes_per_individual_1000=... bytes_per_individual_1000_recipes=...
bytes_ratio_1000=... target_evals_per_s_1000=50000 target_met=... bytes_target_met=...` last,
with the same fields for the other populations measured.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from npc_ga.config import load_yaml  # noqa: E402
from npc_ga.launcher import RunProcesses, pick_domain_id, ros_env  # noqa: E402

PAPER_RUN = REPO / "config" / "paper.yaml"
# population: generations (enough for a steady state within the bench's minute)
SIZES = {100: 40, 1000: 12, 10000: 4}
DEFAULT_SIZES = (100, 1000)
WIRES = ("full", "recipes")
# (coordinator.in_flight_per_worker, batch_size) of each side: today's defaults for full
# genomes; for recipes, the window and batches that episodes of microseconds need
# (a recipe is a few bytes, so a batch of hundreds is one small message)
WINDOWS = {"full": (None, None), "recipes": (256, 128)}
WORKERS = 4
TARGET = 50_000
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
GENERATION_LINE = re.compile(r"\[INFO\] \[(\d+\.\d+)\] \[npc_ga_coordinator\]: generation (\d+):")
WIRE_LINE = re.compile(r"wire: (\d+) bytes of genomes, parents and recipes sent to workers")


def cpu_seconds(pid: int) -> float | None:
    """Return the user + system CPU seconds of process `pid`, or None once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime (fields 14, 15 of stat)


def workload(
    population: int, generations: int, in_flight: int | None = None, batch: int | None = None, wire: str = "full"
) -> dict:
    """Return the paper's run config on the null backend, `generations` long, without its stop at 60
    (with `in_flight` genomes per worker in batches of `batch`, where given), genomes sent `wire`."""
    config = load_yaml(PAPER_RUN).to_dict()
    config["sim"]["backend"] = "null"
    config["coordinator"]["genomes_on_wire"] = wire
    config["coordinator"]["record_genomes"] = wire  # the bag keeps what the wire carries
    config["ga"].update(population_size=population, target_fitness=None, max_generations=generations)
    if in_flight is not None:
        config["coordinator"]["in_flight_per_worker"] = in_flight
    if batch is not None:
        config["coordinator"]["batch_size"] = batch
    return config


def sample_cpu(until, pids, timeout: float = 600, period: float = 0.02) -> dict:
    """Sample the CPU seconds of processes `pids` every `period` s until process `until` exits (or
    `timeout` s pass); return pid -> [(wall s, CPU s)], for the pids that gave a sample."""
    samples: dict = {}
    deadline = time.monotonic() + timeout
    while until.poll() is None and time.monotonic() < deadline:
        now = time.time()
        for pid in pids:
            cpu = cpu_seconds(pid)
            if cpu is not None:
                samples.setdefault(pid, []).append((now, cpu))
        time.sleep(period)
    return samples


def at(samples: list, t: float) -> float:
    """Return the CPU seconds at wall time `t`, linearly between the samples around it."""
    for (t0, c0), (t1, c1) in zip(samples, samples[1:]):
        if t0 <= t <= t1:
            return c0 + (c1 - c0) * (t - t0) / (t1 - t0) if t1 > t0 else c1
    raise SystemExit(f"no CPU sample around t={t:.3f}: the coordinator's log and its samples do not overlap")


def run_once(tmp: Path, population: int, generations: int, in_flight=None, batch=None, wire="full") -> dict:
    """Run one evolution; return its steady-state evaluations/s, coordinator us and wire bytes per individual."""
    tmp.mkdir(parents=True)
    cfg = tmp / "run.yaml"
    config = workload(population, generations, in_flight, batch, wire)
    cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": config}}))
    with RunProcesses(env=ros_env(pick_domain_id()), log_dir=tmp / "logs") as procs:
        coordinator = procs.start_coordinator(cfg, {"coordinator.bag_path": str(tmp / "bag")})
        workers = [procs.start_worker(f"w{i + 1}") for i in range(WORKERS)]
        by_pid = sample_cpu(coordinator, [coordinator.pid] + [w.pid for w in workers])
    samples = by_pid.get(coordinator.pid, [])
    log = (tmp / "logs" / "coordinator.log").read_text(errors="replace")
    if coordinator.returncode != 0:
        raise SystemExit(f"the coordinator failed ({coordinator.returncode}):\n{log[-2000:]}")
    told = [(float(t), int(g)) for t, g in GENERATION_LINE.findall(log)]
    if len(told) != generations:
        raise SystemExit(f"the coordinator logged {len(told)} of {generations} generations:\n{log[-2000:]}")
    (t_first, _), (t_last, _) = told[0], told[-1]
    individuals = population * (len(told) - 1)
    cpu = at(samples, t_last) - at(samples, t_first)
    worker_cpu = sum(at(by_pid[w.pid], t_last) - at(by_pid[w.pid], t_first) for w in workers)
    sent = WIRE_LINE.findall(log)
    if not sent:
        raise SystemExit(f"the coordinator did not log its wire bytes:\n{log[-2000:]}")
    return {
        "evals_per_s": individuals / (t_last - t_first),
        "us_per_individual": 1e6 * cpu / individuals,
        "worker_us_per_individual": 1e6 * worker_cpu / individuals,
        "bytes_per_individual": int(sent[-1]) / (population * generations),
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--long", action="store_true", help="population 10,000 too; 3 rounds, the median of each")
    parser.add_argument("--rounds", type=int, default=None)
    parser.add_argument(
        "--in-flight", type=int, default=None, help="coordinator.in_flight_per_worker of both sides (default: WINDOWS)"
    )
    parser.add_argument(
        "--batch", type=int, default=None, help="coordinator.batch_size of both sides (default: WINDOWS)"
    )
    parser.add_argument("--wires", nargs="+", choices=WIRES, default=list(WIRES), help="the sides to measure")
    args = parser.parse_args(argv)
    rounds = args.rounds or (3 if args.long else 1)
    sizes = tuple(SIZES) if args.long else DEFAULT_SIZES
    cases = [(p, w) for p in sizes for w in args.wires]
    runs: dict = {c: [] for c in cases}
    with tempfile.TemporaryDirectory(prefix="npc_ga_capacity_") as tmp:
        for r in range(rounds):
            # the order turns every round, so that no case always meets a warm machine
            for population, wire in cases if r % 2 == 0 else cases[::-1]:
                res = run_once(
                    Path(tmp) / f"round{r}_{population}_{wire}",
                    population,
                    SIZES[population],
                    args.in_flight or WINDOWS[wire][0],
                    args.batch or WINDOWS[wire][1],
                    wire,
                )
                runs[(population, wire)].append(res)
                print(
                    f"round {r + 1}, population {population}, {wire}: {res['evals_per_s']:,.0f} evaluations/s, "
                    f"{res['us_per_individual']:.1f} us of coordinator CPU, {res['worker_us_per_individual']:.1f} us "
                    "of the workers' and "
                    f"{res['bytes_per_individual']:,.0f} bytes per individual",
                    flush=True,
                )
    keys = ("evals_per_s", "us_per_individual", "worker_us_per_individual", "bytes_per_individual")
    med = {c: {k: statistics.median(x[k] for x in rs) for k in keys} for c, rs in runs.items()}
    fields = []
    for (p, wire), m in med.items():
        spread = ", ".join(f"{x['evals_per_s']:,.0f}" for x in runs[(p, wire)])
        print(
            f"population {p}, {wire}: median {m['evals_per_s']:,.0f} evaluations/s ({spread}), "
            f"{m['us_per_individual']:.1f} us (workers: {m['worker_us_per_individual']:.1f} us) and "
            f"{m['bytes_per_individual']:,.0f} bytes per individual"
        )
        tag = "" if wire == "full" else "_recipes"
        fields += [
            f"evals_per_s_{p}{tag}={m['evals_per_s']:.0f}",
            f"us_per_individual_{p}{tag}={m['us_per_individual']:.1f}",
            f"worker_us_per_individual_{p}{tag}={m['worker_us_per_individual']:.1f}",
            f"bytes_per_individual_{p}{tag}={m['bytes_per_individual']:.0f}",
        ]
    both = set(args.wires) == set(WIRES)
    if both:
        ratios = {
            p: med[(p, "recipes")]["bytes_per_individual"] / med[(p, "full")]["bytes_per_individual"] for p in sizes
        }
        fields += [f"bytes_ratio_{p}={ratio:.4f}" for p, ratio in ratios.items()]
        fields.append(f"bytes_target_met={'yes' if ratios[1000] <= 0.01 else 'no'}")
    best = max(med[(1000, w)]["evals_per_s"] for w in args.wires)
    print(
        "RESULT "
        + " ".join(fields)
        + f" target_evals_per_s_1000={TARGET} target_met={'yes' if best >= TARGET else 'no'}"
        + ("" if both else " bytes_target_met=unmeasured")
    )


if __name__ == "__main__":
    main()
