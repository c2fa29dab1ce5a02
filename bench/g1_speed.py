"""The Unitree G1's simulation speed: per collision setting, with and without its arms locked, and
the biped controller against a bare DART loop replaying the same torques.

Part 1, physics steps per second of the biped family's episodes (the map's default
genes, the nominal episode of `--seconds`) on the G1 of example-robot-data, for
`collision: feet`, `primitives` and `all`, each with the config's lock (waist and
arms welded: 18 DoFs) and without (35 DoFs).

Part 2, the controller's ratio, as bench/controller_speed.py measures the NPC's:
an episode of config/walk_g1.yaml's settings (the policy acts at every physics
step) records the torque of every physics step; a bare loop then steps the same
world from the same reset with those torques and nothing else (checked to end in
the same state, bit for bit). The ratio is the bare loop's time over the
episode's: the share of the bound that the controller keeps.

Rounds alternate the sides; each figure is the median of its rounds. The last
line is
    RESULT g1_feet_locked_steps_per_s=... g1_feet_steps_per_s=... g1_primitives_locked_steps_per_s=...
           ... g1_controller_ratio=... g1_controller_ratio_min=... g1_controller_ratio_max=...
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

from npc_ga.config import load_yaml
from npc_ga.local import default_genes
from npc_ga.sim.behaviour import BehaviourSimulator
from npc_ga.sim.controller.biped_episode import Conditions


def simulator(config, collision: str, locked: bool):
    model = dataclasses.replace(config.model, collision=collision, lock=config.model.lock if locked else ())
    return BehaviourSimulator(dataclasses.replace(config, model=model)).simulator


def steps_per_s(mapped, genes, seconds: float) -> tuple[float, int]:
    """Run the nominal episode; return (physics steps per wall second, physics steps)."""
    inner = mapped._sim  # the BipedSimulator: its episode, without recording
    start = time.perf_counter()
    facts = inner.run(genes, Conditions(), seconds)
    wall = time.perf_counter() - start
    steps = int(round(facts.time / inner.physics_dt))
    return steps / wall, steps


def controller_and_bare(mapped, genes, seconds: float) -> tuple[float, float, bool]:
    """Return (controller wall s, bare loop wall s, whether both ended in the same state)."""
    inner = mapped._sim
    if inner.substeps != 1:
        raise SystemExit("the bare replay records one torque per control step: run with control_dt = physics_dt")
    skel, world = inner.skel, inner.world
    torques = []
    start = time.perf_counter()
    inner.run(genes, Conditions(), seconds, on_step=lambda t: torques.append(skel.getForces()))
    controller = time.perf_counter() - start
    final = skel.getPositions().copy()
    # the bare loop: the same reset, the same torques, DART only
    inner.reset(inner.policy(genes), Conditions())
    set_forces, step = skel.setForces, world.step
    start = time.perf_counter()
    for tau in torques:
        set_forces(tau)
        step(False)
    bare = time.perf_counter() - start
    return controller, bare, bool(np.array_equal(skel.getPositions(), final))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="config/walk_g1.yaml")
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per episode")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    config = load_yaml(args.config)
    genes = default_genes("biped")[:, 0]
    fields = []
    for collision in ("feet", "primitives", "all"):
        for locked in (True, False):
            mapped = simulator(config, collision, locked)
            rates = []
            for _ in range(args.rounds):
                rate, steps = steps_per_s(mapped, genes, args.seconds)
                rates.append(rate)
            name = f"g1_{collision}{'_locked' if locked else ''}_steps_per_s"
            rate = statistics.median(rates)
            print(
                f"collision {collision:10s} {'arms locked' if locked else 'all joints':11s} "
                f"{mapped.dofs:2d} DoFs: {rate:8.0f} physics steps/s (rounds {min(rates):.0f}-{max(rates):.0f}, "
                f"{steps} steps each)",
                flush=True,
            )
            fields.append(f"{name}={rate:.0f}")
    mapped = simulator(config, "feet", True)
    ratios, same = [], True
    for _ in range(args.rounds):
        controller, bare, identical = controller_and_bare(mapped, genes, args.seconds)
        ratios.append(bare / controller)
        same = same and identical
    if not same:
        raise SystemExit("the bare replay did not end where the controller's episode did")
    ratio = statistics.median(ratios)
    print(
        f"controller ratio (bare loop time / controller time, the same torques, bit for bit): {ratio:.3f} "
        f"(rounds {min(ratios):.3f}-{max(ratios):.3f})"
    )
    fields += [f"g1_controller_ratio={ratio:.3f}", f"g1_controller_ratio_min={min(ratios):.3f}"]
    fields.append(f"g1_controller_ratio_max={max(ratios):.3f}")
    print("RESULT " + " ".join(fields))


if __name__ == "__main__":
    main()
