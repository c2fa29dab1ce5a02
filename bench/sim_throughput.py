"""Measure npc_ga.sim throughput against a bare DART loop stepping the same model with the same forces.

Prints episodes/s, control steps/s, simulated NPC-seconds per wall second, mean
episode length, and the ratio of simulator to bare-loop speed (the bound), then,
as its last line:
    RESULT ratio=... episodes_per_s=... steps_per_s=... npc_seconds_per_s=... mean_steps=...
           ratio_kept_detector=... ratio_min=... ratio_max=...
           controller_episodes_per_s=... controller_ratio=... controller_ratio_min=...
           controller_ratio_max=... controller_ratio_reads=... controller_torque_max_ratio=...

The G1 part (bench/g1_speed.py, in a process of its own) measures the Unitree G1 per collision
setting and with its arms locked, and its controller against a bare loop of the same torques.

The controller part (bench/controller_speed.py, in the same processes) times
closed-loop controller episodes of the walker of docs/walk_results/ (nominal and
pushed, 10 s) against a bare DART loop replaying the torques those episodes
applied at every physics step; `--part paper` or `--part controller` measures one.

The bound computes the simulator's very episodes (checked bit for bit before the
timing): a state reset and a fresh FCL detector per episode, the same forces
before every World.step. ratio_kept_detector compares with the same loop keeping
one detector, which is cheaper but steps other episodes (FCL remembers).

Both sides run interleaved in rounds in one process; each side's figure is its
fastest round, so a busy neighbour on the machine slows both rather than one.
That is done in 3 fresh processes, one after the other, and the figures are their
medians: on this shared machine one process's ratio moves by +-3 % from the next.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import dartpy as dart
import numpy as np

from npc_ga.genes import GeneSpec
from npc_ga.sim import BODY_NAMES, SimConfig, Simulator


def run_simulator(sim: Simulator, genomes, seeds) -> tuple[float, list]:
    """Evaluate every genome; return (wall seconds, results)."""
    start = time.perf_counter()
    results = [sim.evaluate(g, growth_seed=s) for g, s in zip(genomes, seeds)]
    return time.perf_counter() - start, results


def final_states(sim: Simulator, genomes, seeds) -> list:
    """Evaluate every genome; return the skeleton's positions at the end of each episode."""
    finals = []
    for g, s in zip(genomes, seeds):
        sim.evaluate(g, growth_seed=s)
        finals.append(sim.skeleton.getPositions().copy())
    return finals


def run_bare(sim: Simulator, force_rows, lengths, fresh_detector: bool = True, finals=None) -> float:
    """Step the same model with the same forces for the same control steps; return wall seconds.

    The bound: per episode only a state reset (to the simulator's own standing
    state) and, with fresh_detector, a new FCL detector; per physics step only the
    forces and World.step -- no validation, no end checks, no bookkeeping.

    Without the new detector the loop is cheaper but steps other episodes than the
    simulator's: FCL's broadphase tree remembers earlier episodes and changes the
    order of the contacts (about 99 of 100 random episodes end elsewhere). If
    `finals` is a list, the end state of every episode is appended to it.
    """
    world, skel = sim.world, sim.skeleton
    nodes = [skel.getBodyNode(n) for n in BODY_NAMES]
    sim.reset()
    q0, v0 = skel.getPositions().copy(), skel.getVelocities().copy()
    substeps = range(sim.cfg.substeps)
    step = world.step
    new_detector = dart.collision.FCLCollisionDetector
    start = time.perf_counter()
    for rows, n in zip(force_rows, lengths):
        world.reset()
        skel.setPositions(q0)
        skel.setVelocities(v0)
        if fresh_detector:
            world.setCollisionDetector(new_detector())
        for t in range(n):
            gene = rows[t]
            for _ in substeps:
                for node, force in zip(nodes, gene):
                    node.setExtForce(force)
                step(False)
        if finals is not None:
            finals.append(skel.getPositions().copy())
    return time.perf_counter() - start


def measure_one(args) -> dict:
    """Measure the parts asked for in this process; return their figures."""
    out = {}
    if args.part in ("paper", "both"):
        out.update(measure_paper(args))
    if args.part in ("controller", "both"):
        import controller_speed  # beside this script

        res = controller_speed.measure(episodes=1, seconds=10.0, rounds=3)
        if not res["bit_identical_replay"]:
            raise SystemExit("the controller's bare replay did not end where its episodes did")
        out["controller"] = res
    return out


def measure_paper(args) -> dict:
    """Measure the paper-mode part: check the bound, then interleaved rounds; return the figures."""
    n_genomes = args.genomes or (1500 if args.long else 80)
    rounds = args.rounds or (7 if args.long else 3)

    cfg = SimConfig() if args.physics_dt is None else SimConfig(physics_dt=args.physics_dt)
    spec = GeneSpec()
    sim = Simulator(cfg, spec)
    rng = np.random.default_rng(args.seed)
    genomes = [spec.draw(rng, args.genes) for _ in range(n_genomes)]
    seeds = list(range(n_genomes))

    # One unmeasured pass gives the episode lengths and the full force rows
    # (genome plus the growth genes it used) for the bare loop.
    _, results = run_simulator(sim, genomes, seeds)
    lengths = [round(r.sim_time / cfg.control_dt) for r in results]
    force_rows = []
    for g, s, r in zip(genomes, seeds, results):
        rows = np.concatenate([g, spec.growth_genes(s, r.genes_appended)]) if r.genes_appended else g
        force_rows.append(rows.astype(np.float64).reshape(len(rows), len(BODY_NAMES), 3))

    # The bound must compute the simulator's very episodes: check it, bit for bit, unmeasured.
    expected = final_states(sim, genomes, seeds)
    same = {}
    for fresh in (True, False):
        got = []
        run_bare(sim, force_rows, lengths, fresh_detector=fresh, finals=got)
        same[fresh] = sum(np.array_equal(a, b) for a, b in zip(got, expected))
    if same[True] != n_genomes:
        raise SystemExit(f"the bare loop reproduces only {same[True]} of {n_genomes} of the simulator's episodes")

    sim_times, bare_times, kept_times = [], [], []
    for _ in range(rounds):
        bare_times.append(run_bare(sim, force_rows, lengths))
        kept_times.append(run_bare(sim, force_rows, lengths, fresh_detector=False))
        wall, again = run_simulator(sim, genomes, seeds)
        sim_times.append(wall)
        if [r.fitness for r in again] != [r.fitness for r in results]:
            raise SystemExit("non-deterministic: a round differs from the first pass")
    wall, bare, kept = min(sim_times), min(bare_times), min(kept_times)
    steps = sum(lengths)
    ends: dict = {}
    for r in results:
        ends[r.end_reason.value] = ends.get(r.end_reason.value, 0) + 1
    return {
        "ratio": bare / wall,
        "episodes_per_s": n_genomes / wall,
        "steps_per_s": steps / wall,
        "npc_seconds_per_s": sum(r.sim_time for r in results) / wall,
        "mean_steps": steps / n_genomes,
        "ratio_kept_detector": kept / wall,
        "bare_steps_per_s": steps / bare,
        "same_fresh": same[True],
        "same_kept": same[False],
        "genomes": n_genomes,
        "rounds": rounds,
        "sim_s": wall,
        "bare_s": bare,
        "ends": ends,
        "mean_survived": float(np.mean([r.steps for r in results])),
        "config": f"physics_dt={cfg.physics_dt} substeps={cfg.substeps} actuation={cfg.actuation} "
        f"max_genes={cfg.max_genes}",
    }


def main(argv=None) -> None:
    """Measure in `--processes` fresh processes, one after the other, and print the median figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--long", action="store_true", help="more genomes, rounds and processes (about 4 min)")
    parser.add_argument("--genomes", type=int, default=None, help="genomes per round")
    parser.add_argument("--genes", type=int, default=100, help="genes per genome (growth continues after)")
    parser.add_argument("--rounds", type=int, default=None, help="interleaved rounds per process (fastest kept)")
    parser.add_argument(
        "--processes",
        type=int,
        default=None,
        help="fresh processes to measure in (the median is reported; default 3, --long 5)",
    )
    parser.add_argument("--seed", type=int, default=2021)
    parser.add_argument("--physics-dt", type=float, default=None)
    parser.add_argument(
        "--part",
        choices=("paper", "controller", "both", "g1", "all"),
        default="all",
        help="which simulator to measure: the paper's, the NPC's controller, both, the G1 (bench/g1_speed.py), all",
    )
    parser.add_argument("--one", action="store_true", help=argparse.SUPPRESS)  # measure here, print JSON
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(measure_one(args)))
        return
    g1 = None
    if args.part in ("g1", "all"):
        # the G1 part measures in a process of its own (its rounds alternate within it)
        script = str(Path(__file__).with_name("g1_speed.py"))
        out = subprocess.run([sys.executable, script], capture_output=True, text=True)
        if out.returncode != 0:
            raise SystemExit(f"the G1 part failed:\n{out.stdout}{out.stderr}")
        lines = out.stdout.strip().splitlines()
        print("\n".join(lines[:-1]), flush=True)
        g1 = lines[-1].removeprefix("RESULT ")
        if args.part == "g1":
            print("RESULT " + g1)
            return
    if args.part == "all":
        args.part = "both"
        # the children measure the other two parts (argparse takes the last --part)
        argv = list(argv if argv is not None else sys.argv[1:]) + ["--part", "both"]
    processes = args.processes or (5 if args.long else 3)
    child = [sys.executable, __file__, "--one"] + (argv if argv is not None else sys.argv[1:])
    runs = []
    for i in range(processes):
        out = subprocess.run(child, capture_output=True, text=True)
        if out.returncode != 0:
            raise SystemExit(f"measuring process {i + 1} failed:\n{out.stdout}{out.stderr}")
        run = json.loads(out.stdout.strip().splitlines()[-1])
        runs.append(run)
        if "ratio" in run:
            print(
                f"process {i + 1}: ratio {run['ratio']:.3f} ({run['episodes_per_s']:.1f} episodes/s; "
                f"simulator {run['sim_s']:.3f} s, bare loop {run['bare_s']:.3f} s per round, fastest of "
                f"{run['rounds']}); bit for bit: {run['same_fresh']} of {run['genomes']} episodes with a fresh "
                f"detector, {run['same_kept']} keeping one",
                flush=True,
            )
        if "controller" in run:
            c = run["controller"]
            print(
                f"process {i + 1}: controller ratio {c['ratio']:.3f} ({c['controller_episodes_per_s']:.2f} "
                f"episodes/s, {c['controller_sim_s_per_wall_s']:.1f} simulated s/s against the bare loop's "
                f"{c['bare_sim_s_per_wall_s']:.1f}; ends {c['ends']}; largest |torque|/limit "
                f"{c['applied_torque_max_ratio']:.3f} over {c['physics_steps']} physics steps)",
                flush=True,
            )
    result = []
    if "ratio" in runs[0]:
        result.append(report_paper(runs, args))
    if "controller" in runs[0]:
        result.append(report_controller(runs))
    if g1 is not None:
        result.append(g1)
    print("RESULT " + " ".join(result))


def report_paper(runs, args) -> str:
    """Print the paper part's medians; return its RESULT fields."""
    processes = len(runs)
    first = runs[0]
    med = {
        k: statistics.median(r[k] for r in runs)
        for k in (
            "ratio",
            "episodes_per_s",
            "steps_per_s",
            "npc_seconds_per_s",
            "ratio_kept_detector",
            "bare_steps_per_s",
        )
    }
    print(f"config: {first['config']}")
    print(
        f"genomes: {first['genomes']} x {args.genes} genes, seed {args.seed}; endings {first['ends']}; "
        f"mean steps survived {first['mean_survived']:.1f}"
    )
    print(f"bare DART loop: {med['bare_steps_per_s']:.0f} control steps/s (median of {processes} processes)")
    print(
        f"ratio over {processes} processes: median {med['ratio']:.3f}, "
        f"{min(r['ratio'] for r in runs):.3f}-{max(r['ratio'] for r in runs):.3f}; keeping one detector "
        f"(other episodes, for comparison): median {med['ratio_kept_detector']:.3f}"
    )
    return (
        f"ratio={med['ratio']:.3f} episodes_per_s={med['episodes_per_s']:.1f} "
        f"steps_per_s={med['steps_per_s']:.0f} npc_seconds_per_s={med['npc_seconds_per_s']:.1f} "
        f"mean_steps={first['mean_steps']:.1f} ratio_kept_detector={med['ratio_kept_detector']:.3f} "
        f"ratio_min={min(r['ratio'] for r in runs):.3f} ratio_max={max(r['ratio'] for r in runs):.3f}"
    )


def report_controller(runs) -> str:
    """Print the controller part's medians; return its RESULT fields."""
    cs = [r["controller"] for r in runs]
    ratios = [c["ratio"] for c in cs]
    reads = statistics.median(c["ratio_reads"] for c in cs)
    eps = statistics.median(c["controller_episodes_per_s"] for c in cs)
    top = max(c["applied_torque_max_ratio"] for c in cs)
    print(
        f"controller over {len(cs)} processes: ratio median {statistics.median(ratios):.3f}, "
        f"{min(ratios):.3f}-{max(ratios):.3f}; {eps:.2f} episodes/s on one core; physics_dt "
        f"{cs[0]['physics_dt']}, control_dt {cs[0]['control_dt']}; with the controller's dartpy reads alone "
        f"(no policy, servo or reward) median {reads:.3f}"
    )
    return (
        f"controller_episodes_per_s={eps:.2f} controller_ratio={statistics.median(ratios):.3f} "
        f"controller_ratio_min={min(ratios):.3f} controller_ratio_max={max(ratios):.3f} "
        f"controller_ratio_reads={reads:.3f} "
        f"controller_torque_max_ratio={top:.3f}"
    )


if __name__ == "__main__":
    main()
