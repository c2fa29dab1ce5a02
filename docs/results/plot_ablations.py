"""Plot the ablations of series 2 beside its full run's first generations: docs/results/ablations.png.

    python docs/results/plot_ablations.py

Three panels over the first 1,000 generations (numbered from 1), one line per run,
each a running mean of 25 generations: the L x T of each generation's best
individual (what every fitness records, so a run scored by L alone compares),
the time that best survived, and the diversity. The runs are make_tables.py's
ABLATION_BASE and ABLATIONS, from NAME.csv (`npc-ga report BAG --csv`).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
WINDOW = 25  # generations of the running mean


def running_mean(values: list[float], window: int) -> list[float]:
    """Mean of each value and the window - 1 before it (fewer at the start)."""
    out, total = [], 0.0
    for i, v in enumerate(values):
        total += v
        if i >= window:
            total -= values[i - window]
        out.append(total / min(i + 1, window))
    return out


def plot() -> Path:
    """Write docs/results/ablations.png; return its path."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    sys.path.insert(0, str(HERE))
    import make_tables as mt

    names = {mt.ABLATION_BASE: "series 2 (paper's operators)", **mt.ablation_runs()}
    fig = Figure(figsize=(11, 9), dpi=90)
    axes = fig.subplots(3, 1, sharex=True)
    for name, label in names.items():
        rows = mt.read_csv(name)[: mt.ABLATION_LENGTH]
        gens = [int(r["generation"]) + 1 for r in rows]
        lt = [float(r["best_distance"]) * int(r["best_steps"]) for r in rows]
        steps = [int(r["best_steps"]) * mt.CONTROL_DT for r in rows]
        diversity = [float(r["diversity"]) for r in rows]
        for ax, values in zip(axes, (lt, steps, diversity)):
            ax.plot(gens, running_mean(values, WINDOW), label=label, linewidth=1.0)
    titles = (
        "L x T of each generation's best individual",
        "time that best individual survived (s)",
        "diversity (mean per-value std, as a fraction of the range)",
    )
    for ax, title in zip(axes, titles):
        ax.set_title(f"{title}, running mean of {WINDOW} generations")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("generation (from 1, as the paper)")
    fig.suptitle(f"Series 2 ablations: the first {mt.ABLATION_LENGTH} generations, seed 1")
    fig.tight_layout()
    out = HERE / "ablations.png"
    fig.savefig(out)
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv:
        print(__doc__)
        return 2
    print(plot())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
