"""CMA-ES over the mapped-biped walking policy (npc_ga/sim/controller/biped.py) on the G1 or the human model.

One process per run, one nominal 20 s episode per candidate (deterministic: a run's
episodes depend only on its seed and the genes). It stops at the first valid walk
(biped_episode.Facts.valid: 20 s, no fall, >= 10 m, |lateral drift| <= 1 m along the
path, tilt < 20 deg, >= 24 alternating touchdowns, never in flight) or at the wall
budget, then tests the best on pushed 10 s episodes.

    python bench/experiments/biped_cmaes.py --model g1 --seed 1 --start random \\
        --out /tmp/biped_runs/g1_random_s1

Restarts: a fresh random mean (the same population) when a restart's search has run
`--restart-episodes` episodes without a 20 s survival, or when pycma stops (sigma
collapsed, flat fitness); the population doubles (IPOP) at a pycma stop.
It writes <out>.log (one line per generation), <out>.json (the best genes and facts)
and prints a final JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import cma
import numpy as np

# the models as the runs load them: the configs' model sections, prepared and mapped by npc_ga
CONFIGS = {"g1": "config/walk_g1.yaml", "human": "config/walk_human.yaml"}


def load(name: str, physics_dt: float = 0.002):
    """Return biped_episode's model of config CONFIGS[name]'s robot."""
    from npc_ga.config import load_yaml
    from npc_ga.sim.controller.mapped import biped_model
    from npc_ga.sim.robot.model import RobotModel

    config = load_yaml(CONFIGS[name])
    return biped_model(RobotModel(config.model), physics_dt, config.sim.friction)


from npc_ga.sim.controller import biped, biped_episode  # noqa: E402
from npc_ga.sim.controller.params import decode, encode  # noqa: E402

# The first hand-set values of the scale-free table, before biped.DEFAULTS were searched
# on both models (--start hand): the G1 fell within 1 s with them, the human walked 5 s.
HAND_SET = {
    "step_time": 1.2,
    "min_phase": 0.45,
    "swing_hip_base": 0.15,
    "swing_hip_cd": 0.5,
    "swing_hip_cv": 0.8,
    "lateral_base": -0.05,
    "lateral_cd": 0.6,
    "lateral_cv": 0.6,
    "swing_knee_early": 1.5,
    "swing_knee_late": 0.15,
    "knee_switch": 0.45,
    "stance_knee": 0.5,
    "stance_ankle": -0.4,
    "toe_up": 0.0,
    "lean": 0.0,
    "torso_kp": 2.0,
    "torso_kd": 0.8,
    "swing_hip_kp": 1.4,
    "swing_hip_cap": 0.7,
    "knee_kp": 1.0,
    "joint_kd": 0.25,
    "stance_ankle_kp": 0.2,
    "start_vx": 0.12,
    "start_vy": -0.045,
}


def _log(fh, text: str) -> None:
    fh.write(text + "\n")
    fh.flush()


def push_test(model, genes, scale: float, count: int = 10, seed: int = 12345, duration: float = 10.0) -> dict:
    """Return how many of `count` unseen pushed episodes of `duration` s end without a fall."""
    ok = 0
    rows = []
    for cond in biped_episode.pushes(count, seed, scale):
        f = biped_episode.evaluate(model, genes, cond, duration)
        ok += int(not f.fell)
        rows.append(
            {"dir": round(cond.push_dir_deg), "start": round(cond.push_start, 2), "fell": f.fell, "time": f.time}
        )
    return {"scale": scale, "survived": ok, "of": count, "episodes": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=sorted(CONFIGS), default="g1")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--start", choices=("random", "default", "hand"), default="random")
    ap.add_argument("--popsize", type=int, default=14)
    ap.add_argument("--sigma0", type=float, default=None, help="0.25 from random starts, 0.2 from default")
    ap.add_argument("--budget", type=float, default=600.0, help="wall seconds of search at most")
    ap.add_argument("--restart-episodes", type=int, default=700, help="restart if no 20 s survival after this many")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--physics-dt", type=float, default=None)
    ap.add_argument(
        "--continue-after-valid", type=float, default=0.0, help="wall s to keep improving after a valid walk"
    )
    ap.add_argument("--out", required=True, help="path prefix of the .log and .json files")
    args = ap.parse_args(argv)

    kwargs = {} if args.physics_dt is None else {"physics_dt": args.physics_dt}
    model = load(args.model, **kwargs)
    rng = np.random.default_rng(args.seed)
    n = len(biped.PARAMETERS)
    sigma0 = args.sigma0 if args.sigma0 is not None else (0.25 if args.start == "random" else 0.2)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    log = open(args.out + ".log", "w")  # noqa: SIM115 (kept open for the run)
    _log(
        log,
        json.dumps(
            {
                "model": args.model,
                "seed": args.seed,
                "start": args.start,
                "mass": model.biped_map.mass,
                "leg_length": model.biped_map.leg_length,
                "physics_dt": model.physics_dt,
                "sigma0": sigma0,
            }
        ),
    )

    t0 = time.perf_counter()
    episodes = 0
    sim_steps = 0
    restarts = 0
    popsize = args.popsize
    best = {"fitness": -np.inf}
    first_valid = None
    gen = 0
    stop_at = None

    def new_es(x0, pop, seed):
        opts = {"bounds": [0.0, 1.0], "popsize": pop, "seed": seed, "verbose": -9}
        return cma.CMAEvolutionStrategy(list(x0), sigma0, opts)

    if args.start == "default":
        x0 = biped.default_genes(model.biped_map)
    elif args.start == "hand":
        x0 = encode(biped.PARAMETERS, HAND_SET)
    else:
        x0 = rng.uniform(0.0, 1.0, n)
    es = new_es(x0, popsize, args.seed * 1000 + 1)
    since_restart = 0
    survived20 = False

    def score(g):
        """One episode of genes g, with the run's bookkeeping; returns its facts."""
        nonlocal episodes, since_restart, sim_steps, survived20, best, first_valid, stop_at
        f = biped_episode.evaluate(model, g, biped_episode.NOMINAL, args.duration)
        episodes += 1
        since_restart += 1
        sim_steps += int(round(f.time / model.physics_dt))
        if f.time >= args.duration - 1e-9 and not f.fell:
            survived20 = True
        if f.fitness > best["fitness"]:
            best = {"fitness": f.fitness, "genes": g.tolist(), "facts": f.summary(), "episode": episodes}
        if first_valid is None and f.valid(args.duration):
            first_valid = {
                "wall_s": time.perf_counter() - t0,
                "episodes": episodes,
                "generation": gen,
                "restarts": restarts,
                "genes": g.tolist(),
                "facts": f.summary(),
            }
            _log(log, "VALID " + json.dumps(first_valid))
            stop_at = time.perf_counter() - t0 + args.continue_after_valid
        return f

    if args.start != "random":
        f = score(np.asarray(x0))  # the start itself is episode 1
        _log(log, f"start {json.dumps(f.summary())}")
    while True:
        now = time.perf_counter() - t0
        if now > args.budget or (stop_at is not None and now > stop_at):
            break
        xs = es.ask()
        fits = []
        gen_best = None
        for x in xs:
            g = np.clip(np.asarray(x), 0.0, 1.0)
            f = score(g)
            fits.append(-f.fitness)
            if gen_best is None or f.fitness > gen_best[0].fitness:
                gen_best = (f, g)
        es.tell(xs, fits)
        gf = gen_best[0]
        wall = time.perf_counter() - t0
        _log(
            log,
            f"gen {gen} ep {episodes} wall {wall:.1f} pop {popsize} restarts {restarts} sigma {es.sigma:.3f} "
            f"best {gf.fitness:.3f} (t {gf.time:.1f} x {gf.distance:.2f} drift {gf.drift:.2f} "
            f"tilt {gf.max_tilt_deg:.1f} "
            f"alt {gf.alternating} to {gf.timeouts} fl {gf.flight_time:.2f}) overall {best['fitness']:.3f} "
            f"steps/s {sim_steps / max(wall, 1e-9):.0f}",
        )
        gen += 1
        if first_valid is not None and stop_at is not None and wall > stop_at:
            break
        stagnated = es.stop()
        if stagnated or (not survived20 and since_restart >= args.restart_episodes):
            restarts += 1
            if stagnated:
                popsize = min(popsize * 2, 4 * args.popsize)
            why = "pycma stop " + ",".join(es.stop()) if stagnated else f"no 20 s survival in {since_restart} episodes"
            _log(log, f"RESTART {restarts}: {why}; popsize {popsize}")
            es = new_es(rng.uniform(0.0, 1.0, n), popsize, args.seed * 1000 + 1 + restarts)
            since_restart = 0
            survived20 = False

    search_wall = time.perf_counter() - t0
    # the walker reported: the first valid one if any, else the best found
    chosen = first_valid["genes"] if first_valid is not None else best["genes"]
    if best.get("facts", {}).get("valid") and first_valid is not None:
        chosen = best["genes"]  # the best is valid too: report it
    genes = np.asarray(chosen)
    facts = biped_episode.evaluate(model, genes, biped_episode.NOMINAL, args.duration, detail=True).summary()
    pushes = [push_test(model, genes, 1.0), push_test(model, genes, 2.0)]
    result = {
        "model": args.model,
        "seed": args.seed,
        "start": args.start,
        "physics_dt": model.physics_dt,
        "first_valid_wall_s": None if first_valid is None else round(first_valid["wall_s"], 1),
        "first_valid_episodes": None if first_valid is None else first_valid["episodes"],
        "search_wall_s": round(search_wall, 1),
        "episodes": episodes,
        "restarts": restarts,
        "steps_per_s": round(sim_steps / search_wall),
        "best_fitness": best["fitness"],
        "reported": facts,
        "push_1x": {k: pushes[0][k] for k in ("survived", "of")},
        "push_2x": {k: pushes[1][k] for k in ("survived", "of")},
        "genes_file": args.out + ".json",
        "log_file": args.out + ".log",
    }
    with open(args.out + ".json", "w") as f:
        json.dump(
            {
                "result": result,
                "genes": genes.tolist(),
                "params": biped.Scale.of(model.biped_map).physical(decode(biped.PARAMETERS, genes)),
                "best": best,
                "first_valid": first_valid,
                "pushes": pushes,
            },
            f,
            indent=1,
        )
    line = json.dumps(result)
    _log(log, "RESULT " + line)
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
