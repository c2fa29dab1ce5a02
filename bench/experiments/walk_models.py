"""The walking targets of a robot from its description, measured on real runs of `npc-ga evolve`.

For each seed: a run of `npc-ga evolve --config CONFIG --workers 2 --seed S` (a
coordinator and 2 workers over ROS, recorded), from random parameters, or from
the map's default parameters (--start default: ga.cma_mean 'default'). Then,
from the bag alone:

- the first valid walk: the first generation whose leader, on the 20 s nominal
  episode, walks at least 10 m with at most 1 m of lateral drift along the whole
  path, under 20 deg of torso tilt, with at least 24 alternating touchdowns and
  never in flight; its time is the run's wall time at the end of that generation;
- the run's best (its best validated leader, what `--best` takes): the same facts,
  the largest |torque| / effort limit and the share of physics steps at the
  torque clip and at a position limit, per joint role, and the joint speeds
  against the URDF's velocity limits;
- 10 unseen pushed episodes of 10 s (the TEST stream of `npc-ga gait --trials`),
  at the config's impulse (per 60 kg, scaled by mass) and at twice it.

    python bench/experiments/walk_models.py --config config/walk_g1.yaml --seeds 1 2 3 --out docs/walking/g1

Writes <out>/<start>_seed<S>.json per run, and prints a Markdown table and, last,
a RESULT line.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

VALID = {"seconds": 20.0, "distance": 10.0, "drift": 1.0, "tilt_deg": 20.0, "alternating": 24}


def walk_facts(sim, genes, seconds: float = 20.0) -> dict:
    """The nominal episode of `genes` as the targets read it."""
    from npc_ga.sim.controller.gait import gait_facts

    ep = sim.nominal(genes, seconds)
    traj = ep.trajectory
    g = gait_facts(traj)
    pelvis = traj.positions[:, traj.body_names.index(traj.pelvis)]
    drift = float(np.abs(pelvis[:, 1] - pelvis[0, 1]).max())
    facts = {
        "end_reason": ep.end_reason.value,
        "survival_time": round(g.survival_time, 3),
        "distance": round(g.distance, 3),
        "max_drift": round(drift, 3),
        "max_tilt_deg": round(g.max_tilt_deg, 2),
        "alternating_touchdowns": g.alternating_touchdowns,
        "flight_time": round(g.flight_time, 3),
        "mean_speed": round(g.mean_speed, 3),
    }
    facts["valid"] = bool(
        ep.end_reason.value == "max_length"
        and g.survival_time >= seconds - 0.05
        and g.distance >= VALID["distance"]
        and drift <= VALID["drift"]
        and g.max_tilt_deg <= VALID["tilt_deg"]
        and g.alternating_touchdowns >= VALID["alternating"]
        and g.flight_time == 0.0
    )
    return facts


def limits(sim, genes, seconds: float = 20.0) -> dict:
    """Per joint role: max |tau| / effort, shares of physics steps at the clip and at a position limit,
    max |qdot| / velocity limit and the share of steps above it (DART's limit enforcement on)."""
    roles = sim.simulator.role_limits(np.asarray(genes, dtype=np.float64).ravel(), seconds)
    return {k: {n: round(v, 4) for n, v in row.items()} for k, row in roles.items()}


def trials(sim, genes, factor: float) -> dict:
    from npc_ga.sim.behaviour import BehaviourSimulator
    from npc_ga.sim.controller import conditions
    from npc_ga.watch.gait import trial_episodes

    if factor != 1.0:
        cfg = sim.config
        pushed = dataclasses.replace(cfg.controller, push_impulse=cfg.controller.push_impulse * factor)
        sim = BehaviourSimulator(dataclasses.replace(cfg, controller=pushed))
    out = trial_episodes(sim, genes, 10, conditions.TEST)
    return {"walked": sum(t["walked"] for t in out), "of": len(out), "episodes": out}


def evolve(config: Path, seed: int, start: str, runs: Path, log: Path, wall_time=None) -> tuple[Path, float]:
    data = yaml.safe_load(config.read_text())
    params = data["/**"]["ros__parameters"]
    params["coordinator"]["bag_dir"] = str(runs)
    if wall_time is not None:
        params["ga"]["wall_time"] = wall_time
    if start == "default":
        params["ga"]["cma_mean"] = "default"
        params["ga"]["cma_sigma"] = 0.2
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        yaml.safe_dump(data, f)
    before = set(runs.glob("*")) if runs.exists() else set()
    started = time.monotonic()
    with open(log, "w") as out:
        code = subprocess.call(
            [sys.executable, "-m", "npc_ga.cli", "evolve", "--config", f.name, "--workers", "2", "--seed", str(seed)],
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    wall = time.monotonic() - started
    if code != 0:
        raise SystemExit(f"npc-ga evolve exited {code}: see {log}")
    (bag,) = set(runs.glob("*")) - before
    return bag, wall


def analyse(bag: Path, wall: float, seconds: float = 20.0) -> dict:
    from npc_ga.config import RunConfig
    from npc_ga.record import BagReader
    from npc_ga.sim.behaviour import BehaviourSimulator

    reader = BagReader(bag)
    config = RunConfig.from_json(reader.run_description()["config_json"])
    sim = BehaviourSimulator(config)
    summaries = reader.summaries()
    elapsed, first = 0.0, None
    seen = set()
    for s in summaries:
        elapsed += s["wall_time"]
        genes = reader.individual(s["generation"], s["best_individual"]).genome["forces"]
        key = np.asarray(genes).tobytes()
        if key in seen:
            continue
        seen.add(key)
        facts = walk_facts(sim, genes, seconds)
        if facts["valid"]:
            first = {"generation": s["generation"], "wall_s": round(elapsed, 1), "episodes": s["evaluations_total"]}
            break
    best = reader.individual(best=True)
    genes = best.genome["forces"]
    validated = reader.validated_best()
    return {
        "bag": str(bag),
        "seed": config.seed,
        "generations": len(summaries),
        "run_wall_s": round(wall, 1),
        "evolution_wall_s": round(sum(s["wall_time"] for s in summaries), 1),
        "first_valid": first,
        "best": {"generation": best.generation, "individual": best.individual},
        "validated": validated is not None,
        "nominal": walk_facts(sim, genes, seconds),
        "limits": limits(sim, genes, seconds),
        "trials": trials(sim, genes, 1.0),
        "trials_2x": trials(sim, genes, 2.0),
    }


def artefacts(bag: Path, out: Path, name: str) -> None:
    """Write beside a run's JSON its fitness curve and table (`npc-ga report`) and the gait of its best
    (`npc-ga gait --best --seconds 20 --trials 10`), with no machine paths in them."""
    import contextlib
    import io

    from npc_ga.cli import main as npc_ga

    with contextlib.redirect_stdout(io.StringIO()):
        npc_ga(["report", str(bag), "--png", str(out / f"{name}.png"), "--csv", str(out / f"{name}.csv")])
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        npc_ga(["gait", str(bag), "--best", "--seconds", "20", "--trials", "10"])
    lines = text.getvalue().replace(str(bag), f"runs/{bag.name}").splitlines()
    (out / f"{name}_gait.txt").write_text("\n".join(lines[:-1]) + "\n")


def row(r: dict) -> str:
    n, f = r["nominal"], r["first_valid"]
    worst = max(v["max_tau_ratio"] for v in r["limits"].values())
    at_limit = max(v["pos_limit_share"] for v in r["limits"].values())
    vel = max(v["max_vel_ratio"] for v in r["limits"].values())
    first = f"{f['wall_s']:.0f} s (gen {f['generation']}, {f['episodes']} episodes)" if f else "none"
    return (
        f"| {r['seed']} | {r['start']} | {first} | {n['distance']:.1f} m, drift {n['max_drift']:.2f} m, "
        f"tilt {n['max_tilt_deg']:.1f} deg, {n['alternating_touchdowns']} alt., flight {n['flight_time']:.2f} s "
        f"| {'yes' if n['valid'] else 'no'} | {worst:.2f} | {at_limit:.1%} | {vel:.2f} "
        f"| {r['trials']['walked']}/10 | {r['trials_2x']['walked']}/10 |"
    )


HEADER = (
    "| seed | start | first valid walk | best, nominal 20 s | valid | max tau/limit | frames at a position limit "
    "| max qdot/limit | pushed 10 s | 2x push |\n|---|---|---|---|---|---|---|---|---|---|"
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, required=True)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--start", choices=("random", "default"), default="random")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--runs", type=Path, default=Path("runs"))
    ap.add_argument("--wall-time", type=float, help="the runs' ga.wall_time in s (default: the config's)")
    ap.add_argument("--artefacts", nargs="+", type=Path, metavar="BAG", help="only write the curves and gaits of BAGs")
    ap.add_argument("--analyse", nargs="+", type=Path, metavar="BAG", help="only measure the recorded runs BAGs again")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.artefacts:
        for bag, seed in zip(args.artefacts, args.seeds):
            artefacts(bag, args.out, f"{args.start}_seed{seed}")
        return 0
    if args.analyse:
        # measure recorded runs again (their JSON's run wall time is kept)
        results = []
        for bag, seed in zip(args.analyse, args.seeds):
            name = f"{args.start}_seed{seed}"
            old = json.loads((args.out / f"{name}.json").read_text())
            result = {"config": str(args.config), "start": args.start, **analyse(bag, old["run_wall_s"])}
            artefacts(bag, args.out, name)
            result["bag"] = f"runs/{bag.name}"
            (args.out / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")
            results.append(result)
        report(results)
        return 0
    args.runs.mkdir(parents=True, exist_ok=True)
    results = []
    for seed in args.seeds:
        name = f"{args.start}_seed{seed}"
        bag, wall = evolve(args.config, seed, args.start, args.runs, args.out / f"{name}.log", args.wall_time)
        result = {"config": str(args.config), "start": args.start, **analyse(bag, wall)}
        artefacts(bag, args.out, name)
        result["bag"] = f"runs/{bag.name}"  # where the run was recorded (not kept in the repository)
        (args.out / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")
        results.append(result)
        print(row(result), flush=True)
    report(results)
    return 0


def report(results: list) -> None:
    """Print the table of the runs and, last, the RESULT line."""
    print(HEADER)
    for r in results:
        print(row(r))
    firsts = [r["first_valid"]["wall_s"] if r["first_valid"] else float("nan") for r in results]
    print(
        "RESULT "
        + " ".join(
            [
                f"seeds={len(results)}",
                f"valid_best={sum(r['nominal']['valid'] for r in results)}",
                "first_valid_s=" + ",".join(f"{x:.0f}" for x in firsts),
                "pushed=" + ",".join(str(r["trials"]["walked"]) for r in results),
                "pushed_2x=" + ",".join(str(r["trials_2x"]["walked"]) for r in results),
            ]
        )
    )


if __name__ == "__main__":
    raise SystemExit(main())
