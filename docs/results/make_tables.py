"""Regenerate the tables of docs/RESULTS.md from the CSVs in docs/results/.

    python docs/results/make_tables.py            # say whether docs/RESULTS.md is up to date
    python docs/results/make_tables.py --write    # rewrite its tables from the CSVs

Every table of RESULTS.md sits between `<!-- BEGIN table NAME -->` and
`<!-- END table NAME -->`; `render()` returns {NAME: markdown} from the CSVs alone
(standard library only). test/test_results.py checks that the two agree.

The CSVs: one per run, written by `npc-ga report BAG --csv FILE` (one row per
generation, every GenerationSummary field), and runs.csv (one row per run: the
command, its wall time as measured around `npc-ga evolve`, the load average when
it started, and the simulated time of all its episodes, summed from the bag).
"""

from __future__ import annotations

import csv
import hashlib
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DOC = HERE.parent / "RESULTS.md"

# The paper's Tables 1 and 2 (key generation, best fitness), as printed.
PAPER_TABLE_1 = [
    (1, 3.05),
    (34, 11.21),
    (137, 13.78),
    (311, 14.58),
    (405, 14.97),
    (495, 19.01),
    (648, 19.43),
    (810, 21.78),
    (1045, 22.17),
    (1546, 20.48),
    (1640, 19.21),
    (1807, 19.24),
    (1821, 19.71),
    (2179, 20.54),
    (2236, 19.52),
    (2276, 20.79),
    (2311, 19.22),
    (2811, 22.15),
    (3180, 24.16),
    (3756, 25.05),
    (4139, 26.41),
    (6438, 25.91),
    (7144, 25.89),
    (7487, 28.19),
    (8700, 25.74),
    (8874, 25.78),
    (9589, 28.59),
    (9660, 29.49),
    (9944, 29.77),
    (11299, 29.62),
    (11458, 29.31),
]
PAPER_TABLE_2 = [
    (1, 6.72),
    (70, 9.72),
    (226, 12.72),
    (344, 13.87),
    (463, 16.43),
    (684, 17.45),
    (921, 18.01),
    (1125, 16.96),
    (1168, 16.64),
    (1235, 16.64),
    (1270, 16.76),
    (1353, 16.06),
    (1499, 16.26),
    (1992, 17.68),
    (2087, 19.46),
    (2169, 49.67),
    (2346, 49.53),
    (2773, 45.85),
    (3398, 49.12),
    (3599, 53.48),
    (3633, 45.65),
    (3999, 58.65),
    (4260, 48.07),
    (4268, 45.07),
    (4377, 50.45),
]
PAPER_BEST = 58.65  # series 2, generation 3999
TARGET = 60.0  # the paper's stop criterion
SERIES = {
    "series1": {"paper": PAPER_TABLE_1, "runs": ["series1_seed1"], "caption": "Table 1 (series 1)"},
    "series2": {
        "paper": PAPER_TABLE_2,
        "runs": ["series2_seed1", "series2_seed2", "series2_seed3"],
        "caption": "Table 2 (series 2)",
    },
}
# The series at the paper's full generation counts (config/paper_series*_full.yaml), one seed each.
FULL_RUNS = {"series1": "series1_full_seed1", "series2": "series2_full_seed1"}
FULL_BLOCK = 500  # generations per row of a full run's table
# Ablations of series 2 at its full-length settings (config/paper_series2_<change>.yaml),
# each beside the first ABLATION_LENGTH generations of the full run, which shares
# every other setting and the seed.
ABLATION_BASE = "series2_full_seed1"
ABLATION_LENGTH = 1000
ABLATIONS = {
    "series2_elitism1_seed1": "elitism 1: the best individual kept unchanged",
    "series2_mutation20_seed1": "mutation 20 % per value (the paper's top; series 2: 4 %)",
    "series2_distance_seed1": "fitness L alone (the paper: R = L x T)",
}
ABLATION_SETTLED = 30  # generations after which a run's generation bests are taken as its plateau
END_REASONS = ("fall", "flight", "unstable", "max_length")
CONTROL_DT = 0.02  # s per gene, as every run of the paper's mode here
TIMESCALE_RUNS = ["timescale0", "timescale1", "timescale2", "timescale3"]
# Columns that measure the machine, not the run: left out of the identity check.
WALL_COLUMNS = ("run_id", "wall_time", "evaluations_per_s")


def read_csv(name: str) -> list[dict]:
    """Return the rows of docs/results/NAME.csv as dicts of strings."""
    with open(HERE / f"{name}.csv", newline="", encoding="utf8") as f:
        return list(csv.DictReader(f))


def runs() -> dict[str, dict]:
    """Return runs.csv keyed by run name."""
    return {row["run"]: row for row in read_csv("runs")}


def first_reaching(rows: list[dict], level: float):
    """Return (generation, wall seconds up to and including it), or None if never reached."""
    wall = 0.0
    for row in rows:
        wall += float(row["wall_time"])
        if float(row["best_fitness"]) >= level:
            return int(row["generation"]), wall
    return None


def key_generations(rows: list[dict]) -> list[dict]:
    """Rows whose best fitness differs from the previous generation's, first included (npc-ga report)."""
    out, previous = [], None
    for row in rows:
        if previous is None or row["best_fitness"] != previous:
            out.append(row)
        previous = row["best_fitness"]
    return out


def record_generations(rows: list[dict]) -> list[dict]:
    """Rows whose best fitness beats every earlier generation's, first included: a full run's
    key generations (its best changes nearly every generation, so key_generations would list them all)."""
    out, record = [], None
    for row in rows:
        if record is None or float(row["best_fitness"]) > record:
            out.append(row)
            record = float(row["best_fitness"])
    return out


def table(header: list[str], body: list[list[str]], align: str | None = None) -> str:
    """Return a markdown table; `align` is one of l/r per column (default: right)."""
    align = align or "r" * len(header)
    rule = ["---:" if a == "r" else "---" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return "\n".join(lines)


def reach_text(hit) -> str:
    return "not reached" if hit is None else f"{hit[0] + 1} ({hit[1]:.1f} s)"


def render_runs() -> str:
    """One row per run: generations, stop, best, time to 58.65 and to 60, wall time per 1,000."""
    meta = runs()
    body = []
    for name, row in meta.items():
        rows = read_csv(name)
        n = len(rows)
        best = max(rows, key=lambda r: float(r["best_fitness"]))
        gen_wall = sum(float(r["wall_time"]) for r in rows)
        body.append(
            [
                name,
                f"`{row['config']}`",
                row["seed"],
                str(n),
                rows[-1]["stop_reason"] or "-",
                f"{float(best['best_fitness']):.2f} (gen {int(best['generation']) + 1}: "
                f"{float(best['best_distance']):.2f} m x {best['best_steps']})",
                reach_text(first_reaching(rows, PAPER_BEST)),
                reach_text(first_reaching(rows, TARGET)),
                f"{gen_wall:.1f}",
                row["command_wall_s"],
                f"{gen_wall / n * 1000 / 60:.1f}",
                f"{float(row['command_wall_s']) / n * 1000 / 60:.1f}",
            ]
        )
    return table(
        [
            "run",
            "config",
            "seed",
            "generations",
            "stop",
            "best R (generation: L x T)",
            "first gen >= 58.65 (s)",
            "first gen >= 60 (s)",
            "generation wall s",
            "command wall s",
            "min / 1,000 gens (generations)",
            "min / 1,000 gens (command)",
        ],
        body,
        "llrrlrrrrrrr",
    )


def with_full(series: str) -> list[str]:
    """The short runs of a series, then its full-length run if runs.csv holds it."""
    full = full_runs().get(series)
    return SERIES[series]["runs"] + ([full] if full else [])


def render_paper_vs_ours() -> str:
    """The headline figures beside the paper's."""
    meta = runs()

    def ours(names):
        out = []
        for name in names:
            rows = read_csv(name)
            best = max(float(r["best_fitness"]) for r in rows)
            gen_wall = sum(float(r["wall_time"]) for r in rows)
            out.append(
                (
                    name,
                    len(rows),
                    best,
                    gen_wall / len(rows) * 1000 / 60,
                    float(meta[name]["command_wall_s"]),
                    len(key_generations(rows)),
                    float(meta[name]["sim_time_s"]) / int(meta[name]["workers"]),
                )
            )
        return out

    def paced(sim_per_worker, scale):
        return f"{sim_per_worker / scale / 60:.0f} min at {scale:g}"

    body = [
        ["series 1 (paper, Unity, time scale 2.0)", "11458", "29.77", "30", "about 17", "about 3.2 h", "-"],
        *[
            [f"series 1, {n} (ours, unpaced)", str(g), f"{b:.2f}", str(k), f"{m:.1f}", f"{w:.1f} s", paced(p, 2.0)]
            for n, g, b, m, w, k, p in ours(with_full("series1"))
        ],
        [
            "series 2 (paper, Unity, time scale 1.0)",
            "4377",
            "58.65",
            "24",
            "60 to 120",
            "more than 1 h (stated); 4.4 to 8.8 h at 1 to 2 h per 1,000",
            "-",
        ],
        *[
            [f"series 2, {n} (ours, unpaced)", str(g), f"{b:.2f}", str(k), f"{m:.1f}", f"{w:.1f} s", paced(p, 1.0)]
            for n, g, b, m, w, k, p in ours(with_full("series2"))
        ],
    ]
    return table(
        [
            "run",
            "generations",
            "best fitness",
            "key generations",
            "min per 1,000 generations",
            "whole run",
            "if paced at the paper's time scale (est.)",
        ],
        body,
        "lrrrrrr",
    )


def render_key_generations(series: str, names: list[str] | None = None, keys=key_generations) -> str:
    """The paper's table beside ours: i-th key generation of each (generation numbered from 1)."""
    spec = SERIES[series]
    names = spec["runs"] if names is None else names
    ours = [keys(read_csv(name)) for name in names]
    length = max([len(spec["paper"])] + [len(k) for k in ours])
    header = ["#", "paper gen", "paper R"]
    for name in names:
        header += [f"{name} gen", "R", "L m", "T"]
    body = []
    for i in range(length):
        row = [str(i + 1)]
        row += [str(spec["paper"][i][0]), f"{spec['paper'][i][1]:.2f}"] if i < len(spec["paper"]) else ["", ""]
        for keys in ours:
            if i < len(keys):
                k = keys[i]
                row += [
                    str(int(k["generation"]) + 1),
                    f"{float(k['best_fitness']):.2f}",
                    f"{float(k['best_distance']):.3f}",
                    k["best_steps"],
                ]
            else:
                row += ["", "", "", ""]
        body.append(row)
    return table(header, body)


def full_runs() -> dict[str, str]:
    """Return {series: run name} of the full-length runs that runs.csv holds."""
    meta = runs()
    return {series: name for series, name in FULL_RUNS.items() if name in meta}


def end_shares(ends: list[dict]) -> dict[str, float]:
    """Return {end reason: % of the evaluations} over rows of an _ends.csv (0 for none)."""
    total = sum(int(e[k]) for e in ends for k in END_REASONS) or 1
    return {k: 100 * sum(int(e[k]) for e in ends) / total for k in END_REASONS}


def render_full_blocks(name: str) -> str:
    """A full-length run by blocks of FULL_BLOCK generations: fitness, survival, growth, diversity, endings."""
    rows = read_csv(name)
    ends = read_csv(f"{name}_ends")
    body = []
    for start in range(0, len(rows), FULL_BLOCK):
        chunk, ending = rows[start : start + FULL_BLOCK], ends[start : start + FULL_BLOCK]
        best = max(chunk, key=lambda r: float(r["best_fitness"]))
        body.append(
            [
                f"{start + 1}-{start + len(chunk)}",
                f"{float(best['best_fitness']):.2f} (gen {int(best['generation']) + 1})",
                f"{sum(float(r['best_fitness']) for r in chunk) / len(chunk):.2f}",
                f"{max(int(r['best_steps']) for r in chunk) * CONTROL_DT:.2f}",
                f"{sum(float(r['genes_mean']) for r in chunk) / len(chunk):.1f}",
                str(max(int(r["genes_max"]) for r in chunk)),
                f"{sum(float(r['diversity']) for r in chunk) / len(chunk):.3f}",
                *[f"{share:.1f}" for share in end_shares(ending).values()],
            ]
        )
    return table(
        [
            "generations",
            "best R (gen)",
            "mean of the best R",
            "longest best T (s)",
            "mean genes",
            "most genes",
            "diversity",
            *[f"{k} %" for k in END_REASONS],
        ],
        body,
        "lrrrrrrrrrr",
    )


def render_timescale() -> str:
    """Runs at time scale 0 (unpaced), 1, 2, 3: wall times, and columns equal to the unpaced run's."""
    meta = runs()
    reference = read_csv(TIMESCALE_RUNS[0])
    columns = [c for c in reference[0] if c not in WALL_COLUMNS]
    body = []
    for name in TIMESCALE_RUNS:
        rows = read_csv(name)
        scale = float(re.sub(r"\D", "", name))
        same = [c for c in columns if [r[c] for r in rows] == [r[c] for r in reference]]
        differ = [c for c in columns if c not in same]
        sim = float(meta[name]["sim_time_s"])
        paced = sim / int(meta[name]["workers"]) / scale if scale else 0.0
        body.append(
            [
                f"{scale:g}" + (" (unpaced)" if not scale else ""),
                str(len(rows)),
                f"{max(float(r['best_fitness']) for r in rows):.4f}",
                f"{len(same)} of {len(columns)}" + (f" (differ: {', '.join(differ)})" if differ else ""),
                f"{sum(float(r['wall_time']) for r in rows):.1f}",
                meta[name]["command_wall_s"],
                f"{sim:.1f}",
                f"{paced:.1f}",
            ]
        )
    return table(
        [
            "time scale",
            "generations",
            "best R",
            "columns equal to the unpaced run's",
            "generation wall s",
            "command wall s",
            "simulated s (all episodes)",
            "simulated s / (workers x scale)",
        ],
        body,
        "lrrlrrrr",
    )


def ablation_runs() -> dict[str, str]:
    """Return {run name: its change} of the ablations that runs.csv holds."""
    meta = runs()
    return {name: change for name, change in ABLATIONS.items() if name in meta}


def render_ablations() -> str:
    """The baseline's first ABLATION_LENGTH generations and each ablation: what a change does to the method.

    The best individual of a generation is compared by its L, its T and L x T, which
    every fitness records, so a run scored by L alone compares with the others.
    """
    from statistics import median

    body = []
    for name, change in {ABLATION_BASE: "none: series 2 as the paper", **ablation_runs()}.items():
        rows = read_csv(name)[:ABLATION_LENGTH]
        ends = read_csv(f"{name}_ends")[:ABLATION_LENGTH]
        settle = min(ABLATION_SETTLED, len(rows) - 1)  # a run shorter than the climb: its last row
        settled = rows[settle:]
        lt = [float(r["best_distance"]) * int(r["best_steps"]) for r in rows]
        top = max(range(len(rows)), key=lambda i: lt[i])
        body.append(
            [
                f"`{name}`" + (f" (generations 1-{len(rows)})" if name == ABLATION_BASE else ""),
                change,
                str(len(rows)),
                f"{lt[top]:.2f} (gen {top + 1})",
                f"{median(lt[settle:]):.2f}",
                f"{median(float(r['best_distance']) for r in settled):.2f}",
                f"{median(int(r['best_steps']) for r in settled) * CONTROL_DT:.2f}",
                f"{max(int(r['best_steps']) for r in rows) * CONTROL_DT:.2f}",
                f"{float(rows[-1]['genes_mean']):.0f}",
                f"{median(float(r['diversity']) for r in settled):.3f}",
                f"{end_shares(ends)['fall']:.1f}",
            ]
        )
    return table(
        [
            "run",
            "change",
            "generations",
            "best L x T (gen)",
            f"median best's L x T (gen {ABLATION_SETTLED + 1} on)",
            "median best L m",
            "median best T s",
            "longest best T s",
            "genes at the end",
            "diversity (median)",
            "fall %",
        ],
        body,
        "llrrrrrrrrr",
    )


def render_datafiles() -> str:
    """Every committed CSV with its row count and SHA-256 (of its text with LF line ends).

    So that a change to any CSV, even in a column no other table shows, changes this table.
    """
    body = []
    for path in sorted(HERE.glob("*.csv")):
        data = path.read_bytes().replace(b"\r\n", b"\n")  # the same hash whatever git does to line ends
        rows = max(0, data.count(b"\n") - 1)
        body.append([f"`{path.name}`", str(rows), hashlib.sha256(data).hexdigest()[:16]])
    return table(["file", "rows", "sha256 (first 16)"], body, "lrl")


def render() -> dict[str, str]:
    """Return every table of RESULTS.md by name."""
    return {
        "paper_vs_ours": render_paper_vs_ours(),
        "runs": render_runs(),
        "timescale": render_timescale(),
        "key_series1": render_key_generations("series1"),
        "key_series2": render_key_generations("series2"),
        "datafiles": render_datafiles(),
        **{
            f"key_{name}": render_key_generations(series, [name], record_generations)
            for series, name in full_runs().items()
        },
        **{f"blocks_{name}": render_full_blocks(name) for name in full_runs().values()},
        **({"ablations": render_ablations()} if ABLATION_BASE in runs() else {}),
    }


BLOCK = re.compile(r"<!-- BEGIN table (\w+) -->\n(.*?)\n?<!-- END table \1 -->", re.S)


def doc_tables(text: str) -> dict[str, str]:
    """Return the tables found in the text of RESULTS.md by name."""
    return {m.group(1): m.group(2) for m in BLOCK.finditer(text)}


def write(text: str, tables: dict[str, str]) -> str:
    """Return `text` with every table block replaced by its regenerated form."""
    return BLOCK.sub(
        lambda m: f"<!-- BEGIN table {m.group(1)} -->\n{tables[m.group(1)]}\n<!-- END table {m.group(1)} -->", text
    )


def main(argv: list[str]) -> int:
    tables = render()
    text = DOC.read_text(encoding="utf8")
    if "--write" in argv:
        missing = set(tables) - set(doc_tables(text))
        if missing:
            print(f"RESULTS.md has no block for {sorted(missing)}", file=sys.stderr)
            return 1
        DOC.write_text(write(text, tables), encoding="utf8")
        print(f"wrote {len(tables)} tables to {DOC}")
        return 0
    found = doc_tables(text)
    stale = sorted(name for name in tables if found.get(name) != tables[name])
    extra = sorted(set(found) - set(tables))
    if stale or extra:
        print(f"RESULTS.md differs from the CSVs: stale {stale}, unknown {extra}", file=sys.stderr)
        return 1
    print(f"RESULTS.md: all {len(tables)} tables equal their regeneration from the CSVs")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
