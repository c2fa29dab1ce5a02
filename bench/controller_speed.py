"""Controller episodes per second on one core, against a bare DART loop with the same torques.

The controller side is ControllerSimulator.run (observations, policy, servo,
reward, end checks). The bare side replays the torques that those episodes
applied at every physics step, recorded in a first pass, with nothing but
setForces and world.step (the push too, where an episode has one): the cost of
the physics alone. Both
end in the same state bit for bit, which is checked. A third side, `ratio_reads`,
replays the same torques with the controller's dartpy reads and nothing else:
the ratio a policy, servo and reward of no cost would reach. Rounds rotate
between the sides; each side's time is the sum over episodes of its fastest round.

    python bench/controller_speed.py                       # the walker of docs/walk_results/cma_seed2
    python bench/controller_speed.py --episodes 4 --rounds 5  # --long: more episodes and rounds

Prints `RESULT controller_episodes_per_s=... ratio=... ratio_reads=... applied_torque_max_ratio=...` last.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from npc_ga.sim.controller import conditions
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.runner import ControllerSimulator
from npc_ga.sim.model import FOOT_BODIES

# a walker evolved by bench/experiments/walk_evolve.py (docs/controller.md, Results)
WALKER = Path(__file__).resolve().parents[1] / "docs" / "walk_results" / "cma_seed2_final.json"


def push_window(sim: ControllerSimulator, cond) -> tuple:
    """Return (torso, first, last): the physics steps [first, last) of `cond`'s push (-1, -1: none)."""
    substeps = sim.cfg.substeps
    first = last = -1
    if cond.pushed:
        first = int(round(cond.push_start / sim.cfg.control_dt)) * substeps
        last = first + max(1, int(round(cond.push_duration / sim.cfg.control_dt))) * substeps
    return sim.skeleton.getBodyNode("torso"), first, last


def bare_episode(sim: ControllerSimulator, cond, torques: np.ndarray) -> float:
    """Replay recorded torques (one row per physics step) under `cond`; return the wall seconds."""
    world, skel = sim.world, sim.skeleton
    step, set_forces = world.step, skel.setForces
    torso, first, last = push_window(sim, cond)
    set_push, push = torso.setExtForce, cond.push_force
    start = time.perf_counter()
    sim.reset(cond)
    for n, tau in enumerate(torques):
        set_forces(tau)
        if first <= n < last:
            set_push(push)
        step(False)
        if n == last - 1:
            torso.clearExternalForces()
    return time.perf_counter() - start


def reads_episode(sim: ControllerSimulator, cond, torques: np.ndarray) -> float:
    """Replay recorded torques with the controller's own dartpy reads and no policy; return the wall seconds.

    The reads are those ControllerSimulator.run makes: per control step the positions,
    velocities, centre of mass and its velocity, both feet and the colliding bodies,
    and the velocities before every other physics step. Their time is what the
    controller costs with a policy, servo, reward and end checks of no cost.
    """
    world, skel = sim.world, sim.skeleton
    step, set_forces, get_v = world.step, skel.setForces, skel.getVelocities
    get_q, get_com, get_com_v = skel.getPositions, skel.getCOM, skel.getCOMLinearVelocity
    foot_l, foot_r = (skel.getBodyNode(n).getCOM for n in FOOT_BODIES)
    last_collisions = world.getLastCollisionResult
    substeps = sim.cfg.substeps
    torso, first, last = push_window(sim, cond)
    set_push, push = torso.setExtForce, cond.push_force
    start = time.perf_counter()
    sim.reset(cond)
    for n, tau in enumerate(torques):
        if n % substeps == 0:
            get_q(), get_v(), get_com(), get_com_v(), foot_l(), foot_r()
            if n:
                last_collisions().getCollidingBodyNodes()
        else:
            get_v()
        set_forces(tau)
        if first <= n < last:
            set_push(push)
        step(False)
        if n == last - 1:
            torso.clearExternalForces()
    return time.perf_counter() - start


def measure(genes_path: str | Path = WALKER, episodes: int = 1, seconds: float = 10.0, rounds: int = 3) -> dict:
    """Time the controller's episodes against the bare replay of their torques; return the figures.

    Episodes: the nominal one and `episodes` pushed TEST episodes of `seconds`.
    """
    with open(genes_path) as fh:
        saved = json.load(fh)
    cfg = ControllerConfig.from_dict(saved.get("config", {}))
    sim = ControllerSimulator(cfg)
    genes = saved["genes"]
    steps = int(round(seconds / cfg.control_dt))
    conds = [sim.nominal()] + [conditions.draw(cfg, 99, 0, e, sim.dofs, conditions.TEST) for e in range(episodes)]
    records = []
    for c in conds:
        f = sim.run(sim.policy(genes), c, steps, record_torques=True)
        q_end = sim.skeleton.getPositions().copy()
        bare_episode(sim, c, f.torques)
        same = bool(np.array_equal(q_end, sim.skeleton.getPositions()))
        records.append((c, f, same))
    # the torque DART applied is the one set: no actuator term of the policy is implicit
    ratios = np.concatenate(
        [np.abs(f.torques[:, sim.torque_limits > 0]) / sim.torque_limits[sim.torque_limits > 0] for _, f, _ in records]
    )
    ctrl = np.full((rounds, len(conds)), np.inf)
    bare = np.full((rounds, len(conds)), np.inf)
    reads = np.full((rounds, len(conds)), np.inf)
    for r in range(rounds):
        for k, (c, f, _) in enumerate(records):
            # rotate which side goes first, so that none always meets a warm cache
            for side in np.roll((0, 1, 2), r + k):
                if side == 0:
                    policy = sim.policy(genes)
                    t0 = time.perf_counter()
                    sim.run(policy, c, steps)
                    ctrl[r, k] = time.perf_counter() - t0
                elif side == 1:
                    bare[r, k] = bare_episode(sim, c, f.torques)
                else:
                    reads[r, k] = reads_episode(sim, c, f.torques)
    ctrl_s, bare_s, reads_s = ctrl.min(axis=0).sum(), bare.min(axis=0).sum(), reads.min(axis=0).sum()
    sim_s = sum(f.sim_time for _, f, _ in records)
    return {
        "physics_dt": cfg.physics_dt,
        "control_dt": cfg.control_dt,
        "episodes": len(conds),
        "sim_s": round(sim_s, 2),
        "ends": [f.end_reason.value for _, f, _ in records],
        "bit_identical_replay": all(s for _, _, s in records),
        "controller_episodes_per_s": round(len(conds) / ctrl_s, 3),
        "controller_sim_s_per_wall_s": round(sim_s / ctrl_s, 2),
        "bare_sim_s_per_wall_s": round(sim_s / bare_s, 2),
        "ratio": round(bare_s / ctrl_s, 4),
        "ratio_reads": round(bare_s / reads_s, 4),
        "applied_torque_max_ratio": round(float(ratios.max()), 4),
        "physics_steps_over_limit": int(np.sum(ratios.max(axis=1) > 1.0 + 1e-9)),
        "physics_steps": int(len(ratios)),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--genes", default=str(WALKER), help="JSON with 'genes' and 'config' (walk_evolve's *_final.json)")
    ap.add_argument("--episodes", type=int, default=1, help="randomized pushed episodes besides the nominal one")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    res = measure(args.genes, args.episodes, args.seconds, args.rounds)
    print(json.dumps(res))
    if not res["bit_identical_replay"]:
        raise SystemExit("the bare replay did not end where the controller's episodes did")
    print(
        f"RESULT controller_episodes_per_s={res['controller_episodes_per_s']:.3f} ratio={res['ratio']:.4f} "
        f"ratio_reads={res['ratio_reads']:.4f} "
        f"applied_torque_max_ratio={res['applied_torque_max_ratio']:.3f} "
        f"physics_steps_over_limit={res['physics_steps_over_limit']}/{res['physics_steps']}"
    )


if __name__ == "__main__":
    main()
