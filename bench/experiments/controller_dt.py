"""Measure which physics dt the controller episodes are stable at, and their speed.

For each dt: random controllers of the family (genes uniform in [0, 1]) run a
randomized episode each; counted are blow-ups ('unstable' ends: a huge or
non-finite state) and the largest joint speed seen, with the simulated seconds
per wall second. A hand-set controller of the family also runs the nominal
episode at each dt.

    python bench/experiments/controller_dt.py --dts 0.001,0.002,0.0025,0.005,0.01 --genomes 30 --control-dt 0.01
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from npc_ga.sim.controller import conditions
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.runner import ControllerSimulator


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dts", default="0.001,0.002,0.0025,0.005,0.01")
    ap.add_argument("--genomes", type=int, default=30)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--control-dt", type=float, default=0.02)
    ap.add_argument("--genes", default=None, help="a JSON file with 'genes' to run on the nominal episode too")
    args = ap.parse_args(argv)
    for dt in (float(x) for x in args.dts.split(",")):
        cfg = ControllerConfig(physics_dt=dt, control_dt=args.control_dt, episode_time=args.seconds)
        sim = ControllerSimulator(cfg)
        rng = np.random.default_rng(12345)
        ends, sim_s, wall = {}, 0.0, 0.0
        for g in range(args.genomes):
            genes = rng.uniform(0.0, 1.0, len(sim.table))
            c = conditions.draw(cfg, 0, 0, g, sim.dofs)
            f = sim.run(sim.policy(genes), c)
            ends[f.end_reason.value] = ends.get(f.end_reason.value, 0) + 1
            sim_s += f.sim_time
            wall += f.wall_time
        out = {
            "dt": dt,
            "substeps": cfg.substeps,
            "ends": ends,
            "sim_s": round(sim_s, 2),
            "sim_s_per_wall_s": round(sim_s / wall, 2),
        }
        if args.genes:
            with open(args.genes) as fh:
                genes = json.load(fh)["genes"]
            f = sim.run(sim.policy(genes), sim.nominal(), int(round(20.0 / cfg.control_dt)))
            out["nominal"] = {
                "end": f.end_reason.value,
                "survived_s": f.steps * cfg.control_dt,
                "distance": round(f.distance, 2),
                "sim_s_per_wall_s": round(f.sim_time / f.wall_time, 2),
            }
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"wall {time.perf_counter() - t0:.1f} s")
