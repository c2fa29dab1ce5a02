"""Evaluations/s of the whole system (coordinator + 2 workers over ROS 2) vs. bare DART.

Workload: a fixed, seeded evolution (the paper's series 2 GA, seed 1, 30 generations). The
system runs it as real processes over DDS and records it. The bound is the bare-DART
bound of bench/sim_throughput.py for the same episodes (the genomes read back from
the bag, with their growth genes and lengths): per episode a state reset and a fresh
FCL detector, per physics step the forces and World.step, in 2 processes on the same
2 cores, in the same run. Each bound process also simulates its episodes with the
Simulator itself, which checks that the bare loop ends every episode in the
Simulator's state, bit for bit, and gives `ratio_simulator`: the system against
Simulator loops, i.e. what the distribution alone costs. On both sides each
simulating process is pinned to a core of its own.

    .venv/bin/python bench/distributed_throughput.py [--long] [--parameter-services on|off|compare]
                                                     [--auth on|off|compare] [--audit on|off|compare]
                                                     [--per-worker]

`--per-worker` (and `--long`) also measures what one worker gets when the
coordinator has a core of its own: the coordinator pinned to one core and a
single worker to the other, against the bare loop in one process on the
worker's core, for the first PER_WORKER_GENERATIONS generations. That is the
efficiency per worker of a user with many machines (target >= 0.95). Against
the Simulator's own loop on that core (`ratio_per_worker_simulator`) it is what
the distribution alone costs one worker.

The nodes run with rclpy's parameter services (their default); `off` runs them
without. `--auth` runs the system as an open run (default) or an authenticated one
(a shared secret: every genome batch, answer and heartbeat signed and checked).
`--audit` runs it with the coordinator's live audit at its defaults (on: every new
best of the run and 1 % of the answers simulated again, by a second worker) or
without it (off). `compare`, for any of the three, measures what the setting
costs: both sides at the same time, with worker i of both on core i, in
2 x --rounds rounds that swap which side starts first (measure_cost says why), as
the medians of two costs per round: of the throughput (evaluations/s over the
generations' wall time) and of the CPU time of all the side's processes per
evaluation (from /proc, over the generations after the first). A compare also
reports each cost by its parts, from the runs themselves: `auth_hmac_share`, the
CPU time the coordinator and the workers spent computing HMACs (each counts its
own and logs it at its end) over the run's CPU time; and `audit_episodes`, the
episodes the audit simulated again (the coordinator's count) over the run's
evaluations; `audit_simulated`, the simulated time of those episodes over the
run's (the audit checks leaders, whose episodes are the longest); and
`audit_wait`, the time the generations waited for the audit's checks once every
other answer was in (the coordinator's count) over their wall time.

Prints `RESULT ratio=... ratio_simulator=... system_evals_per_s=... bound_evals_per_s=...` last
(with --per-worker also `ratio_per_worker=... ratio_per_worker_simulator=...`)
(with a compare also `services_cost=... services_cpu_cost=...`,
`auth_cost=... auth_cpu_cost=... auth_hmac_share=...` or
`audit_cost=... audit_cpu_cost=... audit_episodes=... audit_simulated=... audit_wait=...`).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import random
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from coordinator_capacity import GENERATION_LINE, at, sample_cpu  # noqa: E402

from npc_ga.affinity import cpu_for, pin_process  # noqa: E402
from npc_ga.config import RunConfig, load_yaml  # noqa: E402
from npc_ga.launcher import RunProcesses, ros_env  # noqa: E402
from npc_ga.nodes.lifecycle import PARAMETER_SERVICES_ENV  # noqa: E402
from npc_ga.sim import SimConfig  # noqa: E402

PAPER_RUN = REPO / "config" / "paper_series2.yaml"
SIDES = {"auth": "authenticated", "no_audit": "the live audit off"}
GENERATIONS = 30
PER_WORKER_GENERATIONS = 10  # one worker simulates them all: a third keeps the bench within its time


def workload(paper_dt: bool = False) -> dict:
    """Return the benchmark's run config: the paper's series 2 to its stop, seed fixed.

    The paper's GA from a random start for GENERATIONS generations: early
    generations fall within ~0.5 s, later ones stand longer. The simulator
    runs at its default physics step (0.01 s, two DART steps per gene, chosen for
    stability: docs/sim.md) unless `paper_dt`, the paper's single 0.02 s step,
    whose episodes cost half as much, so that every fixed cost weighs double.
    """
    config = load_yaml(PAPER_RUN).to_dict()
    config["seed"] = 1
    # A fixed length, whatever the fitness: the stop at 60 comes within 13 to 60
    # generations, too few to measure a steady state.
    config["ga"].update(target_fitness=None, max_generations=GENERATIONS)
    if not paper_dt:
        config["sim"]["physics_dt"] = SimConfig().physics_dt
    return config


class SystemRun(NamedTuple):
    seconds: float  # the generations' own wall times
    evaluations: int
    bag: Path
    cpu_per_evaluation: float  # s of CPU of all the run's processes (cpu_per_evaluation)
    coordinator_cpu: float  # the coordinator's part of it
    checked: int  # episodes the live audit simulated again, by a second worker or the coordinator
    hmac_seconds: float  # CPU s the coordinator and workers spent computing HMACs (their own count)
    audit_wait: float  # s the generations waited for audit checks after their last other answer
    audit_simulated: float  # simulated s of the checked answers / simulated s of all answers taken


# the coordinator's last line of its audit
AUDIT_LINE = re.compile(r"audit: (\d+) answers checked by a second worker, (\d+) simulated again here")
AUDIT_WAIT = re.compile(r"generations waited (\d+\.\d+) s for checks")
AUDIT_SIMULATED = re.compile(r"checks simulated (\d+\.\d+) s again of the (\d+\.\d+) s taken")
# what the coordinator and each worker of an authenticated run say at their end
HMAC_LINE = re.compile(r"; (\d+\.\d+) s of CPU computing HMACs")


def run_system(
    tmp: Path,
    config: dict,
    workers: int,
    side: str = "on",
    coordinator_cpu: int | None = None,
    domain_id: int | None = None,
) -> SystemRun:
    """Run the evolution over ROS (see SystemRun).

    `side`: the parameter services 'on' or 'off' (an open run), 'auth' (services on,
    an authenticated run), or 'no_audit' (services on, an open run, the live audit off).
    `coordinator_cpu`: the core the coordinator is pinned to (taskset), if any.
    `domain_id`: the run's ROS domain (a random private one if None).
    """
    from npc_ga.nodes.auth import SECRET_ENV
    from npc_ga.record import BagReader

    tmp.mkdir(parents=True, exist_ok=True)
    cfg = tmp / "bench.yaml"
    cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": config}}))
    bag = tmp / "bag"
    if side == "no_audit":
        config = {**config, "coordinator": {**config["coordinator"], "audit_best": False, "audit_rate": 0.0}}
        cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": config}}))
    services = "on" if side in ("auth", "no_audit") else side
    domain = random.SystemRandom().randint(150, 230) if domain_id is None else domain_id
    env = {**ros_env(domain), PARAMETER_SERVICES_ENV: services}
    env.pop(SECRET_ENV, None)
    if side == "auth":
        env[SECRET_ENV] = "the secret of an authenticated benchmark run"
    with RunProcesses(env=env, log_dir=tmp / "logs") as procs:
        wrap = None if coordinator_cpu is None else ("taskset", "-c", str(coordinator_cpu))
        procs.start_coordinator(cfg, {"coordinator.bag_path": str(bag)}, wrap=wrap)
        for i in range(workers):
            procs.start_worker(f"w{i + 1}", cpu=cpu_for(i))  # as `npc-ga evolve --pin-workers`
        pids = [procs.coordinator.pid] + [w.pid for w in procs.workers.values()]
        samples = sample_cpu(procs.coordinator, pids, period=0.05)  # pid -> [(wall s, CPU s)]
        code = procs.coordinator.wait(timeout=5)
    log = (tmp / "logs" / "coordinator.log").read_text(errors="replace")
    if code != 0:
        raise SystemExit(log[-2000:])
    summaries = BagReader(bag).summaries()
    # The generations' own wall times: dispatch of the first genome to the last
    # evaluation, i.e. the evolution itself, not process start-up and discovery.
    seconds = sum(s["wall_time"] for s in summaries)
    evaluations = len(summaries) * config["ga"]["population_size"]
    audited = AUDIT_LINE.findall(log)
    checked = sum(int(x) for x in audited[-1]) if audited else 0
    waits = AUDIT_WAIT.findall(log)
    simulated = AUDIT_SIMULATED.findall(log)
    again, taken = (float(x) for x in simulated[-1]) if simulated else (0.0, 0.0)
    hmac_seconds = sum(float(x) for f in (tmp / "logs").glob("*.log") for x in HMAC_LINE.findall(f.read_text()))
    cpu = cpu_per_evaluation(log, samples, config)
    wait = float(waits[-1]) if waits else 0.0
    return SystemRun(
        seconds,
        evaluations,
        bag,
        sum(cpu.values()),
        cpu[procs.coordinator.pid],
        checked,
        hmac_seconds,
        wait,
        again / taken if taken else 0.0,
    )


def cpu_per_evaluation(log: str, samples: dict, config: dict) -> dict:
    """Return each of the run's processes' CPU seconds per evaluation (pid -> s), from its second
    generation's end to its last one's (the coordinator's log lines): the steady state, without start-up."""
    told = [float(t) for t, _ in GENERATION_LINE.findall(log)]
    if len(told) < 2:
        raise SystemExit(f"the coordinator logged {len(told)} generations:\n{log[-2000:]}")
    evaluations = (len(told) - 1) * config["ga"]["population_size"]
    return {pid: (at(s, told[-1]) - at(s, told[0])) / evaluations for pid, s in samples.items()}


def _simulate(args):
    """In one pinned process: time the bare-DART loop and the Simulator over one shard of episodes.

    Returns (bare seconds, Simulator seconds, episodes whose final states differ).
    """
    config_json, jobs, index = args
    from sim_throughput import run_bare

    from npc_ga.sim import Simulator

    pin_process(cpu_for(index))  # pinned like the system's workers

    config = RunConfig.from_json(config_json)
    sim = Simulator(config.sim, config.genome)
    genomes, seeds, force_rows, lengths = zip(*jobs)
    sim.evaluate(genomes[0], growth_seed=seeds[0])  # warm-up outside the timing
    bare_finals: list = []
    bare = run_bare(sim, force_rows, lengths, finals=bare_finals)
    start = time.perf_counter()
    sim_finals = []
    for genome, seed in zip(genomes, seeds):
        sim.evaluate(genome, growth_seed=seed)
        sim_finals.append(sim.skeleton.getPositions().copy())
    simulated = time.perf_counter() - start
    differ = sum(not np.array_equal(a, b) for a, b in zip(bare_finals, sim_finals))
    return bare, simulated, differ


def run_bound(bag: Path, processes: int) -> tuple[float, float, int]:
    """Simulate the bag's episodes in `processes` pinned processes.

    Returns (bare-DART seconds, Simulator seconds, episodes): each the slower shard,
    since both cores work at once.
    """
    from npc_ga.record import BagReader

    reader = BagReader(bag)
    config_json = reader.run_description()["config_json"]
    config = RunConfig.from_json(config_json)
    spec, control_dt = config.genome, config.sim.control_dt
    bodies = spec.bodies
    jobs = []
    for g in reader.complete_generations():
        gen = reader.generation(g)
        answers = {e["individual"]: e for e in gen.evaluations}
        for genome in gen.genomes:
            forces = np.asarray(genome["forces"])
            seed = int(genome["growth_seed"])
            answer = answers[genome["individual"]]
            appended = int(answer["genes_appended"])
            rows = np.concatenate([forces, spec.growth_genes(seed, appended)]) if appended else forces
            jobs.append(
                (
                    forces,
                    seed,
                    rows.astype(np.float64).reshape(len(rows), bodies, 3),
                    round(answer["sim_time"] / control_dt),
                )
            )
    shards = [jobs[i::processes] for i in range(processes)]
    with mp.get_context("spawn").Pool(processes) as pool:
        out = pool.map(_simulate, [(config_json, shard, i) for i, shard in enumerate(shards)], chunksize=1)
    differ = sum(d for _, _, d in out)
    if differ:
        raise SystemExit(f"the bare loop does not reproduce {differ} of {len(jobs)} episodes")
    return max(b for b, _, _ in out), max(s for _, s, _ in out), len(jobs)


class Figures(NamedTuple):
    rate: float  # system evaluations/s (best round)
    bare_rate: float  # bare-DART episodes/s (best round)
    sim_rate: float  # Simulator episodes/s (best round)
    generations: int


def measure(config: dict, workers: int, tmp: Path, rounds: int = 3, side: str = "on") -> Figures:
    """Return the Figures of one workload, the system run as `side` (see run_system).

    System and bound alternate, `rounds` times each: on a shared machine the load
    drifts (the same run varies by 5-10 % from minute to minute here), so each keeps
    its best round (for the bound, the strictest).
    """
    system, cpu, coordinator, checked, waited, again, hmac_share = [], [], [], [], [], [], []
    bare, simulated = [], []
    for i in range(rounds):
        run = run_system(tmp / f"round{i}_{side}", config, workers, side)
        evals, bag = run.evaluations, run.bag
        system.append(run.seconds)
        cpu.append(run.cpu_per_evaluation)
        coordinator.append(run.coordinator_cpu)
        checked.append(run.checked)
        hmac_share.append(run.hmac_seconds / (run.cpu_per_evaluation * run.evaluations))
        waited.append(run.audit_wait / run.seconds)
        again.append(run.audit_simulated)
        bare_seconds, sim_seconds, bound_evals = run_bound(bag, workers)
        bare.append(bare_seconds)
        simulated.append(sim_seconds)
    print(
        f"  rounds: system ({side}) {', '.join(f'{t:.2f}' for t in system)} s; "
        f"bare DART {', '.join(f'{b:.2f}' for b in bare)} s; "
        f"Simulator {', '.join(f'{b:.2f}' for b in simulated)} s"
    )
    print(
        f"  CPU of all processes per evaluation ({side}): "
        + ", ".join(f"{1e3 * v:.3f}" for v in cpu)
        + f" ms, median {1e3 * statistics.median(cpu):.3f} (the coordinator's: "
        + ", ".join(f"{1e3 * c:.3f}" for c in coordinator)
        + " ms); episodes simulated again by the audit: "
        + ", ".join(str(c) for c in checked)
        + f" of {evals}, "
        + ", ".join(f"{100 * a:.2f}" for a in again)
        + " % of the simulated time"
        + (f"; waits for its checks {', '.join(f'{100 * w:.2f}' for w in waited)} % of the wall time")
        + (f"; HMACs {', '.join(f'{100 * h:.2f}' for h in hmac_share)} % of it" if side == "auth" else "")
    )
    return Figures(
        evals / min(system),
        bound_evals / min(bare),
        bound_evals / min(simulated),
        evals // config["ga"]["population_size"],
    )


def _percents(fractions) -> str:
    return ", ".join(f"{100 * f:+.2f}" for f in fractions)


def at_once(jobs: list) -> list:
    """Return the SystemRuns of run_system(tmp, config, workers, side, domain_id=domain) for each
    (tmp, config, workers, side, domain) of `jobs`, all running at the same time."""
    import threading

    out: dict = {}

    def run(k: int, tmp: Path, config: dict, workers: int, side: str, domain: int) -> None:
        out[k] = run_system(tmp, config, workers, side, domain_id=domain)

    threads = [threading.Thread(target=run, args=(k, *job)) for k, job in enumerate(jobs)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    if len(out) != len(jobs):
        raise SystemExit(f"{len(jobs) - len(out)} of {len(jobs)} runs at the same time failed (see above)")
    return [out[k] for k in range(len(jobs))]


class Cost(NamedTuple):
    throughput: list  # per round, 1 - the side's evaluations/s / the reference's
    cpu: list  # per round, the side's CPU per evaluation / the reference's - 1
    runs: list  # the side's SystemRuns


def measure_cost(config: dict, workers: int, tmp: Path, rounds: int, side: str, reference: str) -> Cost:
    """Return what running as `side` costs against `reference`: both at the same time, `rounds` times.

    Run one after the other, two runs of the same side differ here by up to 17 %:
    the machine is shared, and its load moves from minute to minute. Run at the same
    time, with worker i of both on core i (as --pin-workers), both meet the same
    machine, and two runs of one side differ by less than 1 % (0.992-1.002 in
    throughput, 0.996-1.002 in CPU per evaluation, 3 rounds). The sides swap the
    order in which they start every round. A side that needs more CPU can use the
    other's idle moments (a generation's tail, its start), so its throughput cost
    may read lower than on a machine of its own; the CPU per evaluation is the work.
    """
    throughput, cpu, runs = [], [], []
    domains = random.SystemRandom().sample(range(150, 231), 2 * rounds)
    for i in range(rounds):
        order = (side, reference) if i % 2 == 0 else (reference, side)
        jobs = [(tmp / f"cost{i}_{name}", config, workers, name, domains[2 * i + k]) for k, name in enumerate(order)]
        out = dict(zip(order, at_once(jobs)))
        ours, theirs = out[side], out[reference]
        throughput.append(1 - (ours.evaluations / ours.seconds) / (theirs.evaluations / theirs.seconds))
        cpu.append(ours.cpu_per_evaluation / theirs.cpu_per_evaluation - 1)
        runs.append(ours)
    print(
        f"  {side} against {reference}, at the same time: throughput cost {_percents(throughput)} %, "
        f"CPU per evaluation {_percents(cpu)} %"
    )
    return Cost(throughput, cpu, runs)


def measure_per_worker(tmp: Path, rounds: int) -> tuple[float, float, float]:
    """Return (system, bare-DART, Simulator) evals/s of one worker on one core, the coordinator on the other.

    The Simulator side (the same episodes in the Simulator's own loop, in one process on
    that core) splits the system's shortfall against bare DART into what the simulator
    costs and what the distribution does.
    """
    config = workload()
    config["ga"]["max_generations"] = PER_WORKER_GENERATIONS
    system, bare, simulated = [], [], []
    for i in range(rounds):
        run = run_system(tmp / f"per_worker{i}", config, 1, coordinator_cpu=cpu_for(1))
        system.append(run.seconds)
        evals = run.evaluations
        bare_seconds, simulator_seconds, bound_evals = run_bound(run.bag, 1)
        bare.append(bare_seconds)
        simulated.append(simulator_seconds)
    print(
        f"  one worker, the coordinator on a core of its own: system {', '.join(f'{t:.2f}' for t in system)} s; "
        f"bare DART in one process {', '.join(f'{b:.2f}' for b in bare)} s; "
        f"the Simulator in one process {', '.join(f'{b:.2f}' for b in simulated)} s"
    )
    return evals / min(system), bound_evals / min(bare), bound_evals / min(simulated)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--long", action="store_true", help="also measure at the paper's 0.02 s physics step (cheaper episodes)"
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--per-worker", action="store_true", help="also one worker with the coordinator on a core of its own"
    )
    parser.add_argument("--rounds", type=int, default=2, help="system and bound runs each, alternating (best kept)")
    parser.add_argument(
        "--parameter-services",
        choices=("on", "off", "compare"),
        default="on",
        help="the nodes' parameter services (default on, as the nodes start); compare: both",
    )
    parser.add_argument(
        "--auth",
        choices=("on", "off", "compare"),
        default="off",
        help="an authenticated run (on), an open one (off, the default), or both (compare)",
    )
    parser.add_argument(
        "--audit",
        choices=("on", "off", "compare"),
        default="on",
        help="the coordinator's live audit at its defaults (on, the default), off, or both (compare)",
    )
    args = parser.parse_args()
    side = "on"
    if args.parameter_services == "off":
        side = "off"
    if args.auth == "on":
        side = "auth"
    if args.audit == "off":
        side = "no_audit"
    # (name, side, reference) of each cost asked for: the side's against the reference's
    compares = [
        (name, pair[0], pair[1])
        for name, wanted, pair in (
            ("services", args.parameter_services, ("on", "off")),
            ("auth", args.auth, ("auth", "on")),
            ("audit", args.audit, ("on", "no_audit")),
        )
        if wanted == "compare"
    ]
    variants = [("default physics_dt 0.01", False)] + ([("paper physics_dt 0.02", True)] if args.long else [])
    figures = {}
    for name, paper_dt in variants:
        config = workload(paper_dt)
        with tempfile.TemporaryDirectory(prefix="npc_ga_bench_") as tmp:
            figures_of = measure(config, args.workers, Path(tmp), args.rounds, side)
        system_rate, bare_rate, sim_rate = figures_of.rate, figures_of.bare_rate, figures_of.sim_rate
        generations = figures_of.generations
        print(
            f"{name}: paper series 2, seed {config['seed']}, population "
            f"{config['ga']['population_size']}, {generations} generations"
        )
        print(
            f"  system:    {system_rate:.1f} evaluations/s over {args.workers} workers (coordinator + workers "
            f"over ROS 2, {SIDES.get(side, 'parameter services ' + side)})"
        )
        print(
            f"  bound:     {bare_rate:.1f} episodes/s of bare DART in {args.workers} processes "
            f"(checked bit for bit against the Simulator)"
        )
        print(f"  Simulator: {sim_rate:.1f} episodes/s in {args.workers} processes")
        figures[paper_dt] = (system_rate, bare_rate, sim_rate)
    system_rate, bare_rate, sim_rate = figures[False]
    extra = ""
    for name, compared, reference in compares:
        with tempfile.TemporaryDirectory(prefix="npc_ga_bench_") as tmp:
            cost = measure_cost(workload(), args.workers, Path(tmp), 2 * args.rounds, compared, reference)
        extra += f" {name}_cost={statistics.median(cost.throughput):+.4f}"
        extra += f" {name}_cpu_cost={statistics.median(cost.cpu):+.4f}"
        if name == "auth":
            share = max(r.hmac_seconds / (r.cpu_per_evaluation * r.evaluations) for r in cost.runs)
            extra += f" auth_hmac_share={share:.4f}"
        if name == "audit":
            extra += (
                f" audit_episodes={max(r.checked / r.evaluations for r in cost.runs):.4f}"
                f" audit_simulated={max(r.audit_simulated for r in cost.runs):.4f}"
                f" audit_wait={max(r.audit_wait / r.seconds for r in cost.runs):.4f}"
            )
    if True in figures:
        extra += f" ratio_paper_dt={figures[True][0] / figures[True][1]:.3f}"
    if args.per_worker or args.long:
        with tempfile.TemporaryDirectory(prefix="npc_ga_bench_") as tmp:
            one, one_bare, one_sim = measure_per_worker(Path(tmp), args.rounds)
        print(
            f"  per worker: {one:.1f} evaluations/s against {one_bare:.1f} of bare DART and {one_sim:.1f} of the "
            "Simulator on its core"
        )
        extra += (
            f" ratio_per_worker={one / one_bare:.3f} ratio_per_worker_simulator={one / one_sim:.3f}"
            f" per_worker_evals_per_s={one:.1f}"
        )
    print(
        f"RESULT ratio={system_rate / bare_rate:.3f} ratio_simulator={system_rate / sim_rate:.3f} "
        f"system_evals_per_s={system_rate:.1f} bound_evals_per_s={bare_rate:.1f}{extra}"
    )


if __name__ == "__main__":
    main()
