"""Count how many unseen randomized episodes a saved controller walks through, per push impulse.

python bench/experiments/walk_robustness.py docs/walk_results/cma_seed2_final.json --impulses 20,30,40 --episodes 10
"""

from __future__ import annotations

import argparse
import json

from npc_ga.sim.controller import conditions
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.runner import ControllerSimulator


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("genes", help="JSON with 'genes' and 'config' (walk_evolve's *_final.json)")
    ap.add_argument("--impulses", default="20,30,40", help="N s per push, comma separated")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--friction", default=None, help="low,high friction range instead of the config's")
    ap.add_argument("--seed", type=int, default=1000, help="seed of the test episodes (purpose TEST)")
    args = ap.parse_args(argv)
    with open(args.genes) as fh:
        saved = json.load(fh)
    base = ControllerConfig.from_dict(saved.get("config", {}))
    if args.friction:
        low, high = (float(x) for x in args.friction.split(","))
        base = base.replace(friction_low=low, friction_high=high)
    for impulse in (float(x) for x in args.impulses.split(",")):
        cfg = base.replace(push_impulse=impulse)
        sim = ControllerSimulator(cfg)
        steps = int(round(args.seconds / cfg.control_dt))
        walked, survived = 0, []
        for e in range(args.episodes):
            c = conditions.draw(cfg, args.seed, 0, e, sim.dofs, conditions.TEST)
            f = sim.run(sim.policy(saved["genes"]), c, steps)
            survived.append(round(f.steps * cfg.control_dt, 2))
            walked += f.steps == steps
        print(
            json.dumps(
                {
                    "friction": [cfg.friction_low, cfg.friction_high],
                    "impulse_ns": impulse,
                    "force_n": impulse / cfg.push_duration,
                    "walked": walked,
                    "of": args.episodes,
                    "survived_s": survived,
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
