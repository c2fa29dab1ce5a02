"""Controller episodes per second on one core, against a bare DART loop with the same torques.

The controller side is ControllerSimulator.run (observations, policy, reward, end
checks). The bare side replays the torques and joint damping that those episodes
applied, recorded in a first pass, with nothing but setForces and world.step
(the push too, where an episode has one): the cost of the physics alone. Both
end in the same state bit for bit, which is checked. Rounds alternate between
the sides; each side's time is the sum over episodes of its fastest round.

    python bench/controller_speed.py                       # the walker of docs/walk_results/cma_seed2
    python bench/controller_speed.py --episodes 4 --rounds 5  # --long: more episodes and rounds

Prints `RESULT controller_episodes_per_s=... ratio=... applied_torque_max_ratio=...` last.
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

# a walker evolved by bench/experiments/walk_evolve.py (docs/controller.md, Results)
WALKER = Path(__file__).resolve().parents[1] / "docs" / "walk_results" / "cma_seed2_final.json"


def bare_episode(sim: ControllerSimulator, cond, torques: np.ndarray, schedule) -> float:
    """Replay recorded torques and damping under `cond`; return the wall seconds."""
    world, skel = sim.world, sim.skeleton
    step, set_forces = world.step, skel.setForces
    substeps = range(sim.cfg.substeps)
    torso = skel.getBodyNode("torso")
    set_push, push = torso.setExtForce, cond.push_force
    first = last = -1
    if cond.pushed:
        first = int(round(cond.push_start / sim.cfg.control_dt))
        last = first + max(1, int(round(cond.push_duration / sim.cfg.control_dt)))
    changes = dict(schedule)
    start = time.perf_counter()
    sim.reset(cond)
    for t, tau in enumerate(torques):
        kd = changes.get(t)
        if kd is not None:
            sim.apply_damping(kd)
        set_forces(tau)
        if first <= t < last:
            for _ in substeps:
                set_push(push)
                step(False)
            if t == last - 1:
                torso.clearExternalForces()
        else:
            for _ in substeps:
                step(False)
    return time.perf_counter() - start


def applied_torque_ratios(sim: ControllerSimulator, cond, torques: np.ndarray, schedule) -> np.ndarray:
    """Replay an episode and return |applied torque| / limit after every physics step, (steps, actuated).

    The applied torque is the explicit one held for the control step minus the
    policy's implicit damping at the velocity DART reached (its damping is implicit:
    it acts with the velocity at the end of the step).
    """
    world, skel = sim.world, sim.skeleton
    torso = skel.getBodyNode("torso")
    act = sim.torque_limits > 0
    inv = 1.0 / sim.torque_limits[act]
    first = last = -1
    if cond.pushed:
        first = int(round(cond.push_start / sim.cfg.control_dt))
        last = first + max(1, int(round(cond.push_duration / sim.cfg.control_dt)))
    changes = dict(schedule)
    kd = changes[0]
    out = []
    sim.reset(cond)
    for t, tau in enumerate(torques):
        if t in changes:
            kd = changes[t]
            sim.apply_damping(kd)
        skel.setForces(tau)
        for _ in range(sim.cfg.substeps):
            if first <= t < last:
                torso.setExtForce(cond.push_force)
            world.step(False)
            out.append(np.abs((tau - kd * skel.getVelocities())[act]) * inv)
        if t == last - 1:
            torso.clearExternalForces()
    return np.array(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--genes", default=str(WALKER), help="JSON with 'genes' and 'config' (walk_evolve's *_final.json)")
    ap.add_argument("--episodes", type=int, default=1, help="randomized pushed episodes besides the nominal one")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    with open(args.genes) as fh:
        saved = json.load(fh)
    cfg = ControllerConfig.from_dict(saved.get("config", {}))
    sim = ControllerSimulator(cfg)
    genes = saved["genes"]
    steps = int(round(args.seconds / cfg.control_dt))
    conds = [sim.nominal()] + [conditions.draw(cfg, 99, 0, e, sim.dofs, conditions.TEST) for e in range(args.episodes)]
    records = []
    for c in conds:
        f = sim.run(sim.policy(genes), c, steps, record_torques=True)
        q_end = sim.skeleton.getPositions().copy()
        bare_episode(sim, c, f.torques, f.damping_schedule)
        same = bool(np.array_equal(q_end, sim.skeleton.getPositions()))
        records.append((c, f, same))
    ratios = np.concatenate([applied_torque_ratios(sim, c, f.torques, f.damping_schedule) for c, f, _ in records])
    ctrl = np.full((args.rounds, len(conds)), np.inf)
    bare = np.full((args.rounds, len(conds)), np.inf)
    for r in range(args.rounds):
        for k, (c, f, _) in enumerate(records):
            policy = sim.policy(genes)
            t0 = time.perf_counter()
            sim.run(policy, c, steps)
            ctrl[r, k] = time.perf_counter() - t0
            bare[r, k] = bare_episode(sim, c, f.torques, f.damping_schedule)
    ctrl_s, bare_s = ctrl.min(axis=0).sum(), bare.min(axis=0).sum()
    sim_s = sum(f.sim_time for _, f, _ in records)
    print(
        json.dumps(
            {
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
                "applied_torque_max_ratio": round(float(ratios.max()), 4),
                "applied_torque_p999_ratio": round(float(np.quantile(ratios.max(axis=1), 0.999)), 4),
                "physics_steps_over_limit": int(np.sum(ratios.max(axis=1) > 1.0 + 1e-9)),
                "physics_steps": int(len(ratios)),
            }
        )
    )
    print(
        f"RESULT controller_episodes_per_s={len(conds) / ctrl_s:.3f} ratio={bare_s / ctrl_s:.4f} "
        f"applied_torque_max_ratio={float(ratios.max()):.3f} "
        f"physics_steps_over_limit={int(np.sum(ratios.max(axis=1) > 1.0 + 1e-9))}/{len(ratios)}"
    )


if __name__ == "__main__":
    main()
