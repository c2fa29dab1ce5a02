"""Evolve a closed-loop walking controller from random parameters, then test the best.

Runs in-process over a multiprocessing Pool (one ControllerSimulator per worker);
the results do not depend on the number of workers: every candidate's episodes are
a pure function of (run seed, generation, episode) and its genes.

    python bench/experiments/walk_evolve.py --optimizer cma --seed 1 --csv walk_results/cma_seed1.csv

Per generation it prints: generation, best and mean fitness, the generation
best's mean distance and survival, wall seconds. At the end the best is run on
the 20 s nominal episode (gait facts) and on 10 unseen randomized pushed episodes.

Optimizers:
- cma: CMA-ES (the `cma` package, ask/tell) over genes in [0, 1], with IPOP
  restarts (popsize doubled, a fresh random mean) when it stagnates.
- ga: the project's GA scheme written out for a fixed-length float genome
  (npc_ga.ga.Engine aligns genomes by time step and grows them, which a
  fixed-length parameter vector does not need): parent pool of the 40 % best
  + 10 % random (npc_ga.ga.operators.selection.sel_pool), roulette on fitness
  shifted to the pool's minimum, uniform crossover, Gaussian mutation clipped
  to [0, 1], elitism.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import multiprocessing as mp
import sys
import time

import numpy as np

from npc_ga.sim.controller import conditions as cond_mod
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.gait import gait_facts
from npc_ga.sim.controller.policies import family

_SIM = None


def _init_worker(cfg_dict: dict) -> None:
    global _SIM
    from npc_ga.sim.controller.runner import ControllerSimulator

    _SIM = ControllerSimulator(ControllerConfig.from_dict(cfg_dict))


def _evaluate(job):
    """Evaluate one candidate: job = (genes, conditions keys, cfg overrides)."""
    genes, keys, overrides = job
    sim = _SIM
    cfg = sim.cfg.replace(**overrides) if overrides else sim.cfg
    conds = [
        cond_mod.nominal(sim.dofs) if k is None else cond_mod.draw(cfg, k[0], k[1], k[2], sim.dofs, k[3]) for k in keys
    ]
    steps = int(round(cfg.episode_time / cfg.control_dt))
    ev = sim.evaluate(genes, conds, steps)
    return (
        ev.fitness,
        float(np.mean([f.distance for f in ev.episodes])),
        float(np.mean([f.steps for f in ev.episodes])) * cfg.control_dt,
        sum(f.steps for f in ev.episodes) * cfg.control_dt,
    )


def _final(job):
    """Run the nominal episode of `seconds` with a trajectory; return its facts and gait facts."""
    genes, seconds = job
    sim = _SIM
    f = sim.run(sim.policy(genes), sim.nominal(), int(round(seconds / sim.cfg.control_dt)), record=True)
    return {"facts": f, "gait": gait_facts(f.trajectory)}


class CMA:
    """CMA-ES over [0, 1]^n, started from the best of a random batch, with restarts.

    Generation 0 (and the first generation after each restart) is a batch of
    `batch` random genomes, uniform in [0, 1]; CMA-ES then starts at the best of
    them with sigma0. A run restarts (a fresh random batch, popsize times
    `grow`) when its best has not improved by 0.05 for `stall` generations or
    sigma fell below 0.02: random starts often settle in lunge-and-fall optima.
    """

    def __init__(self, n, seed, popsize, sigma0=0.25, batch=48, stall=25, grow=1.0):
        import cma

        self.cma = cma
        self.n, self.seed, self.sigma0 = n, seed, sigma0
        self.popsize, self.batch, self.stall, self.grow = popsize, batch, stall, grow
        self.restarts = 0
        self.es = None
        self.random_batch = True
        self.generation = 0

    def _rng(self):
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(7, self.generation)))

    def ask(self):
        if self.random_batch:
            self.x = list(self._rng().uniform(0.0, 1.0, (self.batch, self.n)))
        else:
            self.x = self.es.ask()
        return [np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0) for x in self.x]

    def tell(self, fitness):
        self.generation += 1
        if self.random_batch:
            x0 = self.x[int(np.argmax(fitness))]
            self.es = self.cma.CMAEvolutionStrategy(
                list(x0),
                self.sigma0,
                {
                    "bounds": [0.0, 1.0],
                    "popsize": int(round(self.popsize)),
                    "seed": int(self.seed * 1000 + self.restarts + 1),
                    "verbose": -9,
                },
            )
            self.random_batch = False
            self.best_here, self.since = max(fitness), 0
            return
        self.es.tell(self.x, [-f for f in fitness])
        best = max(fitness)
        if best > self.best_here + 0.05:
            self.best_here, self.since = best, 0
        else:
            self.since += 1
        if self.since >= self.stall or self.es.sigma < 0.02:
            self.restarts += 1
            self.popsize *= self.grow
            self.random_batch = True

    @property
    def sigma(self):
        return float("nan") if self.es is None else float(self.es.sigma)


class GA:
    """The project's GA scheme for fixed-length float genomes in [0, 1]."""

    def __init__(
        self,
        n,
        seed,
        popsize,
        keep_best=0.4,
        keep_random=0.1,
        crossover_rate=0.7,
        mutation_rate=0.2,
        sigma=0.1,
        elitism=2,
    ):
        from npc_ga.ga.operators.selection import sel_pool, sel_roulette

        self.sel_pool, self.sel_roulette = sel_pool, sel_roulette
        self.n, self.seed, self.popsize = n, seed, popsize
        self.keep_best, self.keep_random = keep_best, keep_random
        self.crossover_rate, self.mutation_rate, self.sig, self.elitism = crossover_rate, mutation_rate, sigma, elitism
        self.generation = 0
        self.pop = self._rng("init").uniform(0.0, 1.0, (popsize, n))

    def _rng(self, purpose):
        code = {"init": 0, "pool": 1, "parents": 2, "cross": 3, "mutate": 4}[purpose]
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(self.generation, code)))

    def ask(self):
        return [x.copy() for x in self.pop]

    def tell(self, fitness):
        f = np.asarray(fitness, dtype=np.float64)
        order = np.argsort(-f, kind="stable")
        pool = self.sel_pool(
            f, max(1, round(self.keep_best * self.popsize)), round(self.keep_random * self.popsize), self._rng("pool")
        )
        pf = f[pool]
        weights = pf - pf.min() + 1e-9  # roulette needs positive weights; the reward may be negative
        k = self.popsize - self.elitism
        pa = pool[self.sel_roulette(weights, k, self._rng("parents"))]
        pb = pool[self.sel_roulette(weights, k, self._rng("parents").spawn(1)[0])]
        rc = self._rng("cross")
        cross = rc.random(k) < self.crossover_rate
        mask = rc.random((k, self.n)) < 0.5
        children = np.where(cross[:, None] & mask, self.pop[pb], self.pop[pa])
        rm = self._rng("mutate")
        hit = rm.random((k, self.n)) < self.mutation_rate
        children = np.clip(children + hit * rm.normal(0.0, self.sig, (k, self.n)), 0.0, 1.0)
        self.pop = np.concatenate((self.pop[order[: self.elitism]], children))
        self.generation += 1

    sigma = float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--optimizer", choices=("cma", "ga"), default="cma")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--popsize", type=int, default=24)
    ap.add_argument("--generations", type=int, default=150)
    ap.add_argument("--wall", type=float, default=900.0, help="s of wall time in all, final tests included")
    ap.add_argument("--final-reserve", type=float, default=90.0, help="s kept for the final tests")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sigma0", type=float, default=0.25)
    ap.add_argument("--batch", type=int, default=64, help="CMA-ES: random genomes before each (re)start")
    ap.add_argument("--stall", type=int, default=25, help="CMA-ES: generations without progress before a restart")
    ap.add_argument("--config", default="{}", help="JSON overrides of ControllerConfig")
    ap.add_argument(
        "--push-after",
        type=int,
        default=-1,
        help="generation from which the training episodes carry pushes; -1: from the "
        "generation after a candidate first walked whole episodes",
    )
    ap.add_argument(
        "--push-ramp",
        type=int,
        default=15,
        help="generations over which the push grows from 0 to its impulse (0: at once)",
    )
    ap.add_argument(
        "--nominal-episode", action="store_true", help="add the nominal (no noise, no push) episode to every evaluation"
    )
    ap.add_argument("--finalists", type=int, default=5, help="generation bests considered at the end")
    ap.add_argument("--validate", type=int, default=3, help="pushed selection episodes per finalist")
    ap.add_argument("--csv", default=None)
    ap.add_argument("--genes-out", default=None)
    ap.add_argument("--x0", default=None, help="start genes (JSON list) instead of random; for validation only")
    args = ap.parse_args(argv)

    cfg = ControllerConfig.from_dict(json.loads(args.config))
    table, _ = family(cfg.family)
    n = len(table)
    t_start = time.perf_counter()
    if args.optimizer == "cma":
        opt = CMA(n, args.seed, args.popsize, sigma0=args.sigma0, batch=args.batch, stall=args.stall)
    else:
        opt = GA(n, args.seed, args.popsize)
    if args.x0:  # validation of a family from hand-set parameters, not a random start
        opt.es = opt.cma.CMAEvolutionStrategy(
            json.loads(args.x0), 0.1, {"bounds": [0, 1], "popsize": args.popsize, "seed": args.seed, "verbose": -9}
        )
        opt.random_batch, opt.best_here, opt.since = False, -math.inf, 0
    rows = []
    best_ever = (-math.inf, None, -1)
    hall = []  # (fitness, generation, genes) of every generation's best
    push_from = args.push_after if args.push_after >= 0 else None
    ctx = mp.get_context("fork")
    with ctx.Pool(args.workers, initializer=_init_worker, initargs=(cfg.to_dict(),)) as pool:
        for gen in range(args.generations):
            if time.perf_counter() - t_start > args.wall - args.final_reserve:
                break
            cands = opt.ask()
            pushed = push_from is not None and gen >= push_from
            # curriculum: the push grows linearly to its full impulse over push_ramp generations
            ramp = 1.0 if args.push_ramp <= 0 else min(1.0, (gen - (push_from or 0) + 1) / args.push_ramp)
            overrides = {"push_impulse": cfg.push_impulse * ramp} if pushed else {"push_impulse": 0.0}
            if pushed and ramp == 1.0:
                overrides = {}
            keys = [(args.seed, gen, e, cond_mod.TRAIN) for e in range(cfg.episodes)]
            if args.nominal_episode:
                keys = [None] + keys
            res = pool.map(_evaluate, [(c, keys, overrides) for c in cands])
            fit = [r[0] for r in res]
            walking = [
                r for r in res if r[2] >= cfg.episode_time - 1e-9 and r[1] >= 0.5 * cfg.target_speed * cfg.episode_time
            ]
            if walking:
                # a candidate walked whole episodes at half the target speed or more:
                # refine it, restart no more, and push from now on
                opt.stall = 10**9
                if push_from is None:
                    push_from = gen + 1
            opt.tell(fit)
            b = int(np.argmax(fit))
            hall.append((fit[b], gen, cands[b]))
            if fit[b] > best_ever[0]:
                best_ever = (fit[b], cands[b], gen)
            wall = time.perf_counter() - t_start
            row = {
                "generation": gen,
                "best": round(fit[b], 4),
                "mean": round(float(np.mean(fit)), 4),
                "best_distance": round(res[b][1], 3),
                "best_survival_s": round(res[b][2], 2),
                "sim_s": round(sum(r[3] for r in res), 1),
                "wall_s": round(wall, 1),
                "sigma": round(opt.sigma, 4),
                "push_ns": round(overrides.get("push_impulse", cfg.push_impulse), 2),
                "restarts": getattr(opt, "restarts", 0),
            }
            rows.append(row)
            print(" ".join(f"{k}={v}" for k, v in row.items()), flush=True)

        # Pick the final controller among the best of each generation by its nominal 20 s
        # reward plus its mean reward over pushed VALIDATE episodes (not the TEST ones).
        hall.sort(key=lambda h: -h[0])
        picks = [h[2] for h in hall[: args.finalists]]
        nominal = pool.map(_final, [(g, 20.0) for g in picks])
        valid = pool.map(_validate, [(g, args.seed, e) for g in picks for e in range(args.validate)])
        scores = [
            nm["facts"].reward + float(np.mean(valid[i * args.validate : (i + 1) * args.validate]))
            for i, nm in enumerate(nominal)
        ]
        k = int(np.argmax(scores))
        best, nom = picks[k], nominal[k]
        # the 10 test episodes, keyed by their episode index
        tests = pool.map(_final_one, [(best, args.seed + 1000, e) for e in range(10)])
    wall = time.perf_counter() - t_start
    g = nom["gait"]
    print("final nominal 20 s:", json.dumps({"end": nom["facts"].end_reason.value, **g.to_dict()}))
    walked = sum(1 for t in tests if t["survived_s"] >= 10.0 - 1e-9)
    print("final robust:", walked, "/ 10 walked >= 10 s:", json.dumps(tests))
    print(f"total wall {wall:.1f} s, generations {len(rows)}")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        with open(args.csv.replace(".csv", "_final.json"), "w") as fh:
            json.dump(
                {
                    "args": vars(args),
                    "config": cfg.to_dict(),
                    "genes": list(map(float, best)),
                    "nominal_end": nom["facts"].end_reason.value,
                    "gait": g.to_dict(),
                    "robust_walked_10s": walked,
                    "tests": tests,
                    "wall_s": wall,
                    "generations": len(rows),
                },
                fh,
                indent=1,
            )


def _validate(job):
    """Return the reward of one pushed model-selection episode (purpose VALIDATE), 10 s."""
    genes, seed, e = job
    sim = _SIM
    c = cond_mod.draw(sim.cfg, seed, 0, e, sim.dofs, cond_mod.VALIDATE)
    return sim.run(sim.policy(genes), c, int(round(10.0 / sim.cfg.control_dt))).reward


def _final_one(job):
    genes, seed, e = job
    sim = _SIM
    policy = sim.policy(genes)
    c = cond_mod.draw(sim.cfg, seed, 0, e, sim.dofs, cond_mod.TEST)
    f = sim.run(policy, c, int(round(10.0 / sim.cfg.control_dt)))
    return {
        "episode": e,
        "survived_s": round(f.steps * sim.cfg.control_dt, 2),
        "end": f.end_reason.value,
        "distance": round(f.distance, 2),
        **{k: (round(v, 2) if isinstance(v, float) else v) for k, v in c.describe().items()},
    }


if __name__ == "__main__":
    sys.exit(main())
