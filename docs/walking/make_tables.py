"""Regenerate the tables of docs/WALKING.md from the files in docs/walking/.

    python docs/walking/make_tables.py            # say whether docs/WALKING.md is up to date
    python docs/walking/make_tables.py --write    # rewrite its tables from the files

Every table of WALKING.md sits between `<!-- BEGIN table NAME -->` and
`<!-- END table NAME -->`; `render()` returns {NAME: markdown} from the files alone
(standard library only). test/test_walking.py checks that the two agree.

The files, written by docs/walking/run_all.py: runs.csv (one row per run), and per
run NAME.csv (`npc-ga report --csv`: one row per generation) and NAME_gait.json
(the JSON line of `npc-ga gait --best --seconds 20 --trials 10`) and NAME_gait.txt
(its text).
"""

from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DOC = HERE.parent / "WALKING.md"
CONTROL_DT = 0.02  # s per control step, as in every config of the runs

# The targets of a walk: (label, test of the gait facts and the run row, figure shown)
WALK_SECONDS = 20.0
MIN_DISTANCE = 15.0
MAX_TILT = 25.0
MIN_ALTERNATING = 24
MIN_ROBUST = 8
MAX_WALL = 900.0
MAX_GENERATIONS = 150
# `npc-ga select`'s rules, by the suffix of their files: NAME_select{suffix}.txt (its
# table), NAME_selected{suffix}_gait.json/.txt (the pick's `npc-ga gait --trials 10`)
SELECT_RULES = {"": "--top 10 --episodes 10", "30": "--top 20 --episodes 30"}


def runs() -> dict:
    """Return {name: runs.csv row} in the file's order."""
    with open(HERE / "runs.csv", newline="", encoding="utf8") as fh:
        return {r["name"]: r for r in csv.DictReader(fh)}


def generations(name: str) -> list:
    """Return the per-generation rows of a run's CSV."""
    with open(HERE / f"{name}.csv", newline="", encoding="utf8") as fh:
        return list(csv.DictReader(fh))


def gait(name: str) -> dict:
    """Return a run's gait facts (its best individual)."""
    return json.loads((HERE / f"{name}_gait.json").read_text(encoding="utf8"))


def best_generation(facts: dict) -> int:
    """Return the generation of the individual gait re-simulated (from its source text)."""
    m = re.search(r"generation (\d+)", facts["source"])
    return int(m.group(1)) if m else -1


def search_of(row: dict) -> str:
    """Return the genome and search of a run, from its config's name."""
    config = row["config"]
    if "paper_mode" in config:
        return "open-loop forces (the paper's mode), the paper's GA"
    if "walk_ga" in config:
        return "controller, the paper's GA operators"
    if "walk_mlp" in config:
        return "neural-network controller (mlp), CMA-ES"
    if config in SETTINGS:
        return f"controller, CMA-ES, {SETTINGS[config]}"
    return "controller, CMA-ES"


# The training settings compared with config/walk.yaml's: config -> what it sets.
SETTINGS = {
    "config/walk_ep6.yaml": "training episodes of 6 s; pushes 20 N s; 2 episodes, lambda 24",
    "config/walk_push15.yaml": "training episodes of 6 s; pushes 30 N s; 2 episodes, lambda 24",
    "config/walk_push15_n3.yaml": "training episodes of 6 s; pushes 30 N s; 3 episodes, lambda 16",
}
MAIN_SETTING = "training episodes of 10 s; pushes 20 N s, as the trials'; 2 episodes, lambda 24"


def _num(x, digits=2) -> str:
    return f"{float(x):.{digits}f}"


def table_runs() -> str:
    lines = [
        "| run | genome, search | generations | wall (s) | best from gen | nominal end | survived (s) "
        "| distance (m) | speed (m/s) | alternating touchdowns | max tilt (deg) | both feet up (s) "
        "| pushed trials walking 10 s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in runs().items():
        facts = gait(name)
        gens = generations(name)
        trials = f"{facts['trials_walked']} of {facts['trials']}" if facts.get("trials") else "-"
        lines.append(
            f"| {name} | {search_of(row)} | {len(gens)} | {_num(row['wall_s'], 0)} | {best_generation(facts)} "
            f"| {facts['end_reason']} | {_num(facts['survival_time'])} | {_num(facts['distance'])} "
            f"| {_num(facts['mean_speed'])} | {facts['alternating_touchdowns']} | {_num(facts['max_tilt_deg'], 1)} "
            f"| {_num(facts['flight_time'])} | {trials} |"
        )
    return "\n".join(lines)


def target_checks(name: str) -> list:
    """Return [(target, met, figure)] of a run against the walking targets."""
    facts, row, gens = gait(name), runs()[name], generations(name)
    best = best_generation(facts)
    found = sum(float(g["wall_time"]) for g in gens[: best + 1])
    return [
        (
            f"found within {MAX_WALL / 60:.0f} min and {MAX_GENERATIONS} generations",
            found <= MAX_WALL and 0 <= best < MAX_GENERATIONS and len(gens) <= MAX_GENERATIONS,
            f"generation {best} at {found:.0f} s (run: {len(gens)} generations, {float(row['wall_s']):.0f} s)",
        ),
        (
            f"walks the whole {WALK_SECONDS:.0f} s nominal episode",
            facts["end_reason"] == "max_length" and facts["survival_time"] >= WALK_SECONDS - 1e-9,
            f"{facts['end_reason']} at {facts['survival_time']:.2f} s",
        ),
        (f">= {MIN_DISTANCE:.0f} m forward", facts["distance"] >= MIN_DISTANCE, f"{facts['distance']:.2f} m"),
        (
            f"torso tilt <= {MAX_TILT:.0f} deg",
            facts["max_tilt_deg"] <= MAX_TILT,
            f"{facts['max_tilt_deg']:.1f} deg",
        ),
        (
            f">= {MIN_ALTERNATING} alternating touchdowns",
            facts["alternating_touchdowns"] >= MIN_ALTERNATING,
            str(facts["alternating_touchdowns"]),
        ),
        ("never flies (both feet up)", facts["flight_time"] == 0.0, f"{facts['flight_time']:.2f} s"),
        (
            f"walks 10 s in >= {MIN_ROBUST} of 10 pushed trials",
            facts.get("trials_walked", 0) >= MIN_ROBUST,
            f"{facts.get('trials_walked', 0)} of {facts.get('trials', 0)}",
        ),
    ]


def selected(name: str, rule: str = "") -> dict | None:
    """Return the gait facts of `npc-ga select`'s pick of a run by a rule of SELECT_RULES, if it was made."""
    path = HERE / f"{name}_selected{rule}_gait.json"
    return json.loads(path.read_text(encoding="utf8")) if path.exists() else None


def validation_walked(name: str, rule: str = "") -> tuple[int, int]:
    """Return (validation episodes the pick walked, episodes) from NAME_select{rule}.txt's marked row."""
    text = (HERE / f"{name}_select{rule}.txt").read_text(encoding="utf8")
    of = int(re.search(r"walked of (\d+)", text).group(1))
    row = next(line for line in text.splitlines() if line.endswith("<- picked"))
    return int(row.split()[4]), of


def selection_check(name: str, rule: str = "") -> tuple:
    """The robustness target, met or not by the pick of `npc-ga select` by a rule of SELECT_RULES."""
    facts = selected(name, rule)
    return (
        f"... by `npc-ga select {SELECT_RULES[rule]}`'s pick: walks 10 s in >= {MIN_ROBUST} of the same 10 trials",
        facts is not None and facts.get("trials_walked", 0) >= MIN_ROBUST,
        "not made"
        if facts is None
        else f"{facts.get('trials_walked', 0)} of {facts.get('trials', 0)} (generation {best_generation(facts)})",
    )


def table_selection() -> str:
    """Per CMA-ES run: the best by fitness against the pick of `npc-ga select`."""
    lines = [
        "| run | best by fitness | its trials walked | select's pick | validation walked | its nominal 20 s | "
        "its trials walked |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in cma_runs():
        best, pick = gait(name), selected(name)
        if pick is None:
            continue
        walked, of = validation_walked(name)
        m = re.search(r"generation (\d+) individual (\d+)", best["source"])
        p = re.search(r"generation (\d+) individual (\d+)", pick["source"])
        lines.append(
            f"| {name} | generation {m.group(1)} individual {m.group(2)} | {best.get('trials_walked', 0)} of 10 "
            f"| generation {p.group(1)} individual {p.group(2)} | {walked} of {of} "
            f"| {pick['end_reason']}, {pick['distance']:.2f} m, {pick['alternating_touchdowns']} touchdowns, "
            f"tilt {pick['max_tilt_deg']:.1f} deg | {pick.get('trials_walked', 0)} of {pick.get('trials', 0)} |"
        )
    return "\n".join(lines)


def cma_runs() -> list:
    """The CMA-ES runs of config/walk.yaml: the ones the targets are checked on."""
    return [n for n, r in runs().items() if search_of(r) == "controller, CMA-ES"]


def setting_runs() -> list:
    """The CMA-ES runs of the training settings that config/walk.yaml is compared with."""
    return [n for n, r in runs().items() if r["config"] in SETTINGS]


def compared_runs() -> list:
    """The CMA-ES runs of config/walk.yaml, then those of the settings it is compared with."""
    return cma_runs() + setting_runs()


def table_setting_totals() -> str:
    """Per training setting, over its seeds: validation episodes and trials walked."""
    lines = [
        "| training setting | select's picks: validation walked | best's trials walked "
        "| select's picks' trials walked |",
        "|---|---|---|---|",
    ]
    rows = runs()
    groups: dict[str, list] = {}
    for name in compared_runs():
        groups.setdefault(rows[name]["config"], []).append(name)
    for config, names in groups.items():
        validation = [validation_walked(n) for n in names]
        bests, picks = [gait(n) for n in names], [selected(n) for n in names]
        lines.append(
            f"| `{config}` | {sum(w for w, _ in validation)} of {sum(of for _, of in validation)} "
            f"| {sum(b.get('trials_walked', 0) for b in bests)} of {sum(b.get('trials', 0) for b in bests)} "
            f"| {sum(p.get('trials_walked', 0) for p in picks)} of {sum(p.get('trials', 0) for p in picks)} |"
        )
    return "\n".join(lines)


def table_settings() -> str:
    """Per training setting and seed: the best's trials and `npc-ga select`'s pick."""
    lines = [
        "| training setting | seed | best from gen | its nominal 20 s | its trials walked "
        "| select's pick: validation walked | its trials walked |",
        "|---|---|---|---|---|---|---|",
    ]
    rows = runs()
    for name in compared_runs():
        best, pick = gait(name), selected(name)
        walked, of = validation_walked(name)
        setting = SETTINGS.get(rows[name]["config"], MAIN_SETTING)
        lines.append(
            f"| {setting} | {rows[name]['seed']} | {best_generation(best)} "
            f"| {best['end_reason']}, {best['distance']:.2f} m | {best.get('trials_walked', 0)} of 10 "
            f"| {walked} of {of} | {pick.get('trials_walked', 0)} of {pick.get('trials', 0)} |"
        )
    return "\n".join(lines)


def table_select_rules() -> str:
    """Per compared run with picks by both rules: each pick's validation and trials walked."""
    wide = next(r for r in SELECT_RULES if r)
    lines = [
        f"| run | `{SELECT_RULES['']}`: pick | validation walked | trials walked "
        f"| `{SELECT_RULES[wide]}`: pick | validation walked | trials walked |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in compared_runs():
        cells = []
        for rule in ("", wide):
            pick = selected(name, rule)
            if pick is None:
                break
            walked, of = validation_walked(name, rule)
            g = re.search(r"generation (\d+) individual (\d+)", pick["source"])
            cells += [f"{g.group(1)}/{g.group(2)}", f"{walked} of {of}", f"{pick['trials_walked']} of {pick['trials']}"]
        if len(cells) == 6:
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_targets() -> str:
    names = cma_runs()
    checks = {n: target_checks(n) + [selection_check(n, rule) for rule in SELECT_RULES] for n in names}
    lines = ["| target | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for i, (label, _, _) in enumerate(checks[names[0]]):
        cells = []
        for n in names:
            _, met, figure = checks[n][i]
            cells.append(f"{'met' if met else '**not met**'}: {figure}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_generations(name: str) -> str:
    """Every 10th generation, the best individual's and the last, of one run."""
    gens = generations(name)
    best = best_generation(gait(name))
    keep = sorted({0, len(gens) - 1, best} | set(range(0, len(gens), 10)))
    lines = [
        "| generation | best fitness | mean fitness | best's distance (m) | best survived (s) | wall so far (s) |",
        "|---|---|---|---|---|---|",
    ]
    wall = 0.0
    walls = []
    for g in gens:
        wall += float(g["wall_time"])
        walls.append(wall)
    for i in keep:
        if not 0 <= i < len(gens):
            continue
        g = gens[i]
        mark = " (gait's)" if i == best else ""
        lines.append(
            f"| {g['generation']}{mark} | {_num(g['best_fitness'], 3)} | {_num(g['mean_fitness'], 3)} "
            f"| {_num(g['best_distance'])} | {float(g['best_steps']) * CONTROL_DT:.2f} | {walls[i]:.0f} |"
        )
    return "\n".join(lines)


def text_block(filename: str) -> str:
    """A text file of docs/walking (what `npc-ga gait` or `select` printed), as an indented block."""
    lines = (HERE / filename).read_text(encoding="utf8").strip().splitlines()
    return "\n".join("    " + line for line in lines)


def render() -> dict:
    """Return {table name: markdown} from the files alone."""
    out = {
        "runs": table_runs(),
        "targets": table_targets(),
        "selection": table_selection(),
        "settings": table_settings(),
        "setting_totals": table_setting_totals(),
        "select_rules": table_select_rules(),
    }
    for name in runs():
        if name not in setting_runs():
            out[f"generations_{name}"] = table_generations(name)
        out[f"gait_{name}"] = text_block(f"{name}_gait.txt")
    for name in compared_runs():
        for rule in SELECT_RULES:
            if selected(name, rule) is not None:
                out[f"select{rule}_{name}"] = text_block(f"{name}_select{rule}.txt")
    return out


BLOCK = re.compile(r"<!-- BEGIN table (\S+) -->\n(.*?)\n<!-- END table \1 -->", re.S)


def doc_tables(text: str) -> dict:
    """Return {name: markdown} of the table blocks in a document's text."""
    return {m.group(1): m.group(2) for m in BLOCK.finditer(text)}


def rewrite(text: str, tables: dict) -> str:
    """Return `text` with every table block replaced by its regeneration."""

    def swap(m):
        name = m.group(1)
        if name not in tables:
            raise SystemExit(f"WALKING.md has a table block {name!r} that render() does not make")
        return f"<!-- BEGIN table {name} -->\n{tables[name]}\n<!-- END table {name} -->"

    return BLOCK.sub(swap, text)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    text = DOC.read_text(encoding="utf8")
    new = rewrite(text, render())
    if "--write" in argv:
        DOC.write_text(new, encoding="utf8")
        print(f"wrote {DOC.name}")
        return 0
    if new != text:
        print(f"{DOC.name} is stale: run python docs/walking/make_tables.py --write")
        return 1
    print(f"{DOC.name} is up to date")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
