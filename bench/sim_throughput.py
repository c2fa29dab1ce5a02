"""Measure npc_ga.sim throughput against a bare DART loop stepping the same model with the same forces.

Prints episodes/s, control steps/s, simulated NPC-seconds per wall second, mean
episode length, and the ratio of simulator to bare-loop speed (the bound), then,
as its last line:
    RESULT ratio=... episodes_per_s=... steps_per_s=... npc_seconds_per_s=... mean_steps=... ratio_kept_detector=...

The bound computes the simulator's very episodes (checked bit for bit before the
timing): a state reset and a fresh FCL detector per episode, the same forces
before every World.step. ratio_kept_detector compares with the same loop keeping
one detector, which is cheaper but steps other episodes (FCL remembers).

Both sides run interleaved in rounds in this process; each side's figure is its
fastest round, so a busy neighbour on the machine slows both rather than one.
"""

from __future__ import annotations

import argparse
import time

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


def main(argv=None) -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--long", action="store_true", help="more genomes and rounds (about 3 min)")
    parser.add_argument("--genomes", type=int, default=None, help="genomes per round")
    parser.add_argument("--genes", type=int, default=100, help="genes per genome (growth continues after)")
    parser.add_argument("--rounds", type=int, default=None)
    parser.add_argument("--seed", type=int, default=2021)
    parser.add_argument("--physics-dt", type=float, default=None)
    args = parser.parse_args(argv)
    n_genomes = args.genomes or (1500 if args.long else 300)
    rounds = args.rounds or (7 if args.long else 5)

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
    for fresh in (True, False):
        got = []
        run_bare(sim, force_rows, lengths, fresh_detector=fresh, finals=got)
        same = sum(np.array_equal(a, b) for a, b in zip(got, expected))
        print(f"bare loop, {'fresh' if fresh else 'kept'} detector: {same} of {n_genomes} episodes end in "
              f"the simulator's state, bit for bit")
        if fresh and same != n_genomes:
            raise SystemExit("the bare loop does not reproduce the simulator's episodes")

    sim_times, bare_times, kept_times = [], [], []
    for _ in range(rounds):
        bare_times.append(run_bare(sim, force_rows, lengths))
        kept_times.append(run_bare(sim, force_rows, lengths, fresh_detector=False))
        wall, again = run_simulator(sim, genomes, seeds)
        sim_times.append(wall)
        if [r.fitness for r in again] != [r.fitness for r in results]:
            raise SystemExit("non-deterministic: a round differs from the first pass")
    wall, bare = min(sim_times), min(bare_times)

    steps = sum(lengths)
    npc_seconds = sum(r.sim_time for r in results)
    ratio = bare / wall
    print(f"config: physics_dt={cfg.physics_dt} substeps={cfg.substeps} actuation={cfg.actuation} "
          f"max_genes={cfg.max_genes}")
    print(f"genomes: {n_genomes} x {args.genes} genes, seed {args.seed}, {rounds} rounds (fastest kept)")
    ends = {}
    for r in results:
        ends[r.end_reason.value] = ends.get(r.end_reason.value, 0) + 1
    print(f"endings: {ends}; mean steps survived {np.mean([r.steps for r in results]):.1f}")
    print(f"simulator: {wall:.3f} s per round (rounds: {', '.join(f'{t:.3f}' for t in sim_times)})")
    print(f"bare DART loop: {bare:.3f} s per round (rounds: {', '.join(f'{t:.3f}' for t in bare_times)})")
    print(f"bare DART loop: {steps / bare:.0f} control steps/s")
    kept = min(kept_times)
    print(f"bare loop keeping one detector (other episodes, for comparison): {kept:.3f} s, "
          f"ratio {kept / wall:.3f}")
    print(f"RESULT ratio={ratio:.3f} episodes_per_s={n_genomes / wall:.1f} steps_per_s={steps / wall:.0f} "
          f"npc_seconds_per_s={npc_seconds / wall:.1f} mean_steps={steps / n_genomes:.1f} "
          f"ratio_kept_detector={kept / wall:.3f}")


if __name__ == "__main__":
    main()
