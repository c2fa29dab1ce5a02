"""Remake every run of docs/WALKING.md: about 4 hours on 2 cores, one run after the other.

    python docs/walking/run_all.py                  # all runs; bags under runs/walking/
    python docs/walking/run_all.py ep10_cma_seed2   # one run
    python docs/walking/make_tables.py --write      # then the tables of WALKING.md

Each run is `npc-ga evolve --workers 2` of its config and seed (RUNS below).
Afterwards this writes, beside this script: NAME.csv (`npc-ga report --csv`, one
row per generation), NAME.png (its fitness plot), NAME_gait.json (the JSON line
of `npc-ga gait --best --seconds 20 --trials 10`; a force tape runs its own
episode and has no trials), NAME_gait.txt (its text) and
a row of runs.csv (the
command, the wall time measured around evolve, the load average at its start).
For a CMA-ES run also, per rule of SELECT_RULES, NAME_select{suffix}.txt
(`npc-ga select --top 10 --episodes 10`: the 10 best distinct controllers on 10
held-out pushed episodes; suffix 30: `--top 20 --episodes 30`),
NAME_selected{suffix}.json (its pick, a genome file) and
NAME_selected{suffix}_gait.json/.txt (`npc-ga gait` of the pick, with the same 10
trials as the best's).
Run it on a quiet machine: the budget is wall time.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

# name: (config, seed)
RUNS = {
    "ep10_cma_seed1": ("config/walk.yaml", 1),
    "ep10_cma_seed2": ("config/walk.yaml", 2),
    "ep10_cma_seed3": ("config/walk.yaml", 3),
    "ga_seed1": ("config/walk_ga.yaml", 1),
    "paper_mode_seed1": ("config/walk_paper_mode.yaml", 1),
    "mlp_seed1": ("config/walk_mlp.yaml", 1),
}
# the training settings that config/walk.yaml is compared with (WALKING.md, "Training settings"):
# run name prefix -> config
SETTINGS = {
    "": "config/walk_ep6.yaml",
    "push15_": "config/walk_push15.yaml",
    "push15_n3_": "config/walk_push15_n3.yaml",
}
RUNS.update({f"{prefix}cma_seed{s}": (config, s) for prefix, config in SETTINGS.items() for s in (1, 2, 3)})
FIELDS = ("name", "config", "seed", "command", "wall_s", "load_at_start")
# `npc-ga select` rules by file suffix: (--top, --episodes)
SELECT_RULES = {"": (10, 10), "30": (20, 30)}


def npc_ga() -> str:
    """Return the npc-ga command beside this Python (the venv's)."""
    return str(Path(sys.executable).with_name("npc-ga"))


def write_gait(name: str, output: str, bag: Path) -> None:
    """Write gait's output as NAME_gait.txt (its text) and NAME_gait.json (its JSON line),
    with the run's name in place of the bag's path, which is this machine's."""
    lines = output.strip().splitlines()
    (HERE / f"{name}_gait.txt").write_text(
        "\n".join(line.replace(str(bag), name) for line in lines[:-1]) + "\n", encoding="utf8"
    )
    facts = json.loads(lines[-1])
    facts["source"] = facts["source"].replace(str(bag), name)
    (HERE / f"{name}_gait.json").write_text(json.dumps(facts, sort_keys=True) + "\n", encoding="utf8")


def gait(name: str, bag: Path) -> None:
    """Re-simulate the best of a run's bag (a controller: 20 s nominal and 10 pushed trials; a
    force tape: its own episode); write its files."""
    trials = [] if "paper_mode" in name else ["--seconds", "20", "--trials", "10"]
    out = subprocess.run(
        [npc_ga(), "gait", str(bag), "--best", *trials],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    write_gait(name, out.stdout, bag)


def select(name: str, bag: Path, rule: str = "") -> None:
    """Pick the most robust of a controller run's best by a rule of SELECT_RULES; gait the pick."""
    top, episodes = SELECT_RULES[rule]
    pick = HERE / f"{name}_selected{rule}.json"
    pick.unlink(missing_ok=True)
    out = subprocess.run(
        [npc_ga(), "select", str(bag), "--top", str(top), "--episodes", str(episodes), "-o", str(pick)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    lines = [line for line in out.stdout.strip().splitlines() if not line.startswith(("wrote ", "{"))]
    (HERE / f"{name}_select{rule}.txt").write_text("\n".join(lines) + "\n", encoding="utf8")
    # the genome file names the bag it came from, a path of this machine: the run's name instead
    doc = json.loads(pick.read_text(encoding="utf8"))
    config = json.loads(doc["config_json"])
    config["coordinator"]["bag_path"] = f"runs/walking/{name}"
    doc["config_json"] = json.dumps(config, sort_keys=True)
    pick.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf8")
    out = subprocess.run(
        [npc_ga(), "gait", str(pick), "--seconds", "20", "--trials", "10"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    write_gait(f"{name}_selected{rule}", out.stdout.replace(str(pick), pick.name), bag)


def run(name: str, bags: Path) -> dict:
    """Evolve, report and gait one run; return its runs.csv row."""
    config, seed = RUNS[name]
    bag = bags / name
    if bag.exists():
        raise SystemExit(f"{bag} exists: remove it or pass --bags elsewhere")
    cmd = [npc_ga(), "evolve", "--config", config, "--seed", str(seed), "--workers", "2", "--bag", str(bag)]
    load = os.getloadavg()[0]
    start = time.monotonic()
    subprocess.run(cmd + ["--quiet"], cwd=ROOT, check=True)
    wall = time.monotonic() - start
    subprocess.run(
        [npc_ga(), "report", str(bag), "--csv", str(HERE / f"{name}.csv"), "--png", str(HERE / f"{name}.png")],
        cwd=ROOT,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    gait(name, bag)
    if "cma_" in name:
        for rule in SELECT_RULES:
            select(name, bag, rule)
    command = f"npc-ga evolve --config {config} --seed {seed} --workers 2"
    return {
        "name": name,
        "config": config,
        "seed": seed,
        "command": command,
        "wall_s": f"{wall:.1f}",
        "load_at_start": f"{load:.2f}",
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help=f"runs to make (default all: {', '.join(RUNS)})")
    ap.add_argument("--bags", default=str(ROOT / "runs" / "walking"), help="where the bags go")
    ap.add_argument(
        "--gait-only", action="store_true", help="only re-simulate (gait, and select for CMA-ES) existing bags"
    )
    args = ap.parse_args(argv)
    names = args.names or list(RUNS)
    unknown = [n for n in names if n not in RUNS]
    if unknown:
        raise SystemExit(f"unknown runs {unknown}: one of {list(RUNS)}")
    bags = Path(args.bags)
    bags.mkdir(parents=True, exist_ok=True)
    table = HERE / "runs.csv"
    rows = {}
    if table.exists():
        with open(table, newline="", encoding="utf8") as fh:
            rows = {r["name"]: r for r in csv.DictReader(fh)}
    if args.gait_only:
        for name in names:
            gait(name, bags / name)
            if "cma_" in name:
                for rule in SELECT_RULES:
                    select(name, bags / name, rule)
        return
    for name in names:
        print(f"{name}: {' '.join(map(str, RUNS[name]))}", flush=True)
        rows[name] = run(name, bags)
        with open(table, "w", newline="", encoding="utf8") as fh:
            w = csv.DictWriter(fh, fieldnames=FIELDS, lineterminator="\n")
            w.writeheader()
            for n in RUNS:
                if n in rows:
                    w.writerow(rows[n])
        print(f"{name}: {rows[name]['wall_s']} s", flush=True)


if __name__ == "__main__":
    main()
