"""Plot a full-length series run beside the paper: docs/results/NAME.png from NAME.csv and NAME_ends.csv.

    python docs/results/plot_full.py series2_full_seed1 series2
    python docs/results/plot_full.py series1_full_seed1 series1

Five panels on the paper's generation axis (numbered from 1, as its Tables 1-2):
the best and mean fitness with the paper's key generations (its Tables 1-2, which
its Figs. 3-4 plot); the best individual's time survived against the paper's
best individual (197 genes, 3.94 s); genome lengths (min, mean, max); the
diversity; and the share of each generation's evaluations by end reason.
NAME.csv is `npc-ga report BAG --csv`, NAME_ends.csv `npc-ga report BAG --ends-csv`.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
CONTROL_DT = 0.02  # s per gene
PAPER_BEST_GENES = 197  # the paper's best individual ([Results])


def read(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf8") as f:
        return list(csv.DictReader(f))


def blocks(values: list[float], size: int) -> tuple[list[float], list[float]]:
    """Return (block centres, block means) of consecutive blocks of `size` (the last may be shorter)."""
    xs, ys = [], []
    for start in range(0, len(values), size):
        chunk = values[start : start + size]
        xs.append(start + (len(chunk) + 1) / 2)  # 1-based generation of the block's centre
        ys.append(sum(chunk) / len(chunk))
    return xs, ys


def plot(name: str, series: str) -> Path:
    """Write docs/results/NAME.png; return its path."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    sys.path.insert(0, str(HERE))
    from make_tables import END_REASONS, SERIES

    rows = read(HERE / f"{name}.csv")
    ends = read(HERE / f"{name}_ends.csv")
    paper = SERIES[series]["paper"]
    gens = [int(r["generation"]) + 1 for r in rows]
    fig = Figure(figsize=(11, 11), dpi=90)
    axes = fig.subplots(3, 2).flatten()

    ax = axes[0]
    ax.plot(gens, [float(r["best_fitness"]) for r in rows], label="ours: best", linewidth=0.8)
    ax.plot(gens, [float(r["mean_fitness"]) for r in rows], label="ours: mean", linewidth=0.6)
    px = [g for g, _ in paper] + [gens[-1]]
    py = [v for _, v in paper] + [paper[-1][1]]
    ax.step(px, py, where="post", label=f"paper: best ({SERIES[series]['caption']})", color="k", linewidth=1.2)
    ax.set_title("fitness R = L x T")
    ax.legend(fontsize=8)

    ax = axes[1]
    ax.plot(gens, [int(r["best_steps"]) * CONTROL_DT for r in rows], label="ours: best individual", linewidth=0.6)
    ax.axhline(PAPER_BEST_GENES * CONTROL_DT, color="k", label=f"paper: best, {PAPER_BEST_GENES} genes")
    ax.set_title("time the best individual survived (s)")
    ax.legend(fontsize=8)

    ax = axes[2]
    for key in ("genes_max", "genes_mean", "genes_min"):
        ax.plot(gens, [float(r[key]) for r in rows], label=key.replace("genes_", ""), linewidth=0.7)
    ax.axhline(PAPER_BEST_GENES, color="k", linewidth=0.8, label=f"paper's best ({PAPER_BEST_GENES})")
    ax.set_title("genome length (genes)")
    ax.legend(fontsize=8)

    ax = axes[3]
    ax.plot(gens, [float(r["diversity"]) for r in rows], linewidth=0.6)
    ax.set_title("diversity (mean per-value std, as a fraction of the range)")

    ax = axes[4]
    size = max(1, len(ends) // 100)
    bottom = None
    for reason in END_REASONS:
        share = [int(e[reason]) / max(1, sum(int(e[k]) for k in END_REASONS)) for e in ends]
        xs, ys = blocks(share, size)
        base = [0.0] * len(ys) if bottom is None else bottom
        ax.fill_between(xs, base, [b + y for b, y in zip(base, ys)], label=reason, step="mid")
        bottom = [b + y for b, y in zip(base, ys)]
    ax.set_ylim(0, 1)
    ax.set_title(f"evaluations by end reason (share, blocks of {size} generations)")
    ax.legend(fontsize=8)

    axes[5].axis("off")
    for ax in axes[:5]:
        ax.set_xlabel("generation (from 1, as the paper)")
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{name}: {len(rows)} generations")
    fig.tight_layout()
    out = HERE / f"{name}.png"
    fig.savefig(out)
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__)
        return 2
    print(plot(argv[0], argv[1]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
