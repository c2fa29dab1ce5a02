"""Run reports from a bag: key generations, text report, CSV table, fitness plot."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from npc_ga.record.msgtypes import get_npc_typestore
from npc_ga.record.reader import validation_rank
from npc_ga.record.topics import TYPE_SUMMARY


def summary_fields() -> list[str]:
    """Return the GenerationSummary field names in message order."""
    return [name for name, _ in get_npc_typestore().fielddefs[TYPE_SUMMARY][1]]


def key_generations(summaries: list[dict]) -> list[dict]:
    """Return the summaries whose best fitness differs from the previous generation's (first included).

    These are the rows of the paper's Tables 1-2: the generations where the
    best individual's fitness changed, up or down.
    """
    out = []
    previous = None
    for s in summaries:
        if previous is None or s["best_fitness"] != previous:
            out.append(s)
        previous = s["best_fitness"]
    return out


def format_report(reader) -> str:
    """Return a text report of the run in `reader` (a BagReader)."""
    summaries = reader.summaries()
    repair = ", other rosbag2 tools need `npc-ga repair` first" if reader.needs_repair else ""
    lines = [f"bag: {reader.path} ({reader.storage}{repair})"]
    runs = reader.runs()
    for run in runs:
        parent = f", resumes {run['parent_run_id']}" if run["parent_run_id"] else ""
        lines.append(
            f"run {run['run_id']}: seed {run['seed']}, start generation {run['start_generation']}, "
            f"{run['body_count']} bodies, npc_ga {run['npc_ga_version'] or '?'}{parent}"
        )
    if not runs:
        lines.append("run: no run description in the bag")
    if not summaries:
        lines.append("generations: none complete")
        return "\n".join(lines) + "\n"
    gens = [s["generation"] for s in summaries]
    evaluations = reader.counts.get("/npc_ga/evaluations", 0)
    best = max(summaries, key=lambda s: s["best_fitness"])
    wall = sum(s["wall_time"] for s in summaries)
    lines += [
        f"generations: {len(summaries)} complete ({gens[0]}..{gens[-1]}); last stop reason: "
        f"{summaries[-1]['stop_reason'] or '(none: still running or killed)'}",
        f"evaluations: {evaluations} recorded, {summaries[-1]['evaluations_total']} counted by the engine",
        f"best fitness: {best['best_fitness']:.4f} in generation {best['generation']}, individual "
        f"{best['best_individual']} (distance {best['best_distance']:.3f} m, {best['best_steps']} steps)",
        *validation_lines(reader.validations()),
        f"wall time: {wall:.1f} s, {wall / len(summaries) * 1000 / 60:.1f} min per 1000 generations",
        *audit_lines(reader.audit_findings(), audited(runs)),
        "",
        "key generations (best fitness changed):",
        f"{'generation':>10}  {'best fitness':>12}  {'individual':>10}  {'distance':>9}  {'steps':>6}",
    ]
    for s in key_generations(summaries):
        lines.append(
            f"{s['generation']:>10}  {s['best_fitness']:>12.4f}  {s['best_individual']:>10}  "
            f"{s['best_distance']:>9.3f}  {s['best_steps']:>6}"
        )
    return "\n".join(lines) + "\n"


def validated_line(v: dict) -> str:
    """Return the line that names a controller run's best validated leader (a recorded Validation)."""
    nominal = "walks" if v["nominal_walked"] else f"falls at {v['nominal_time']:.1f} s of"
    return (
        f"validated best: generation {v['generation']} individual {v['individual']} "
        f"(training fitness {v['training_fitness']:.3f}): {nominal} the {v['nominal_seconds']:g} s nominal "
        f"episode ({v['nominal_distance']:.1f} m), walks {v['walked']} of {v['episodes']} pushed episodes"
        "; --best takes it"
    )


def validation_lines(validations: list[dict]) -> list[str]:
    """Return the report's lines on a controller run's validated leaders (none for other runs)."""
    if not validations:
        return []
    best = max(validations, key=validation_rank)
    walkers = sum(1 for v in validations if v["nominal_walked"])
    cost = sum(v["sim_time"] for v in validations)
    return [
        validated_line(best),
        f"validation: {len(validations)} leaders run on held-out episodes ({walkers} walk the nominal one), "
        f"{cost:.1f} s simulated",
    ]


def audited(runs: list[dict]) -> bool:
    """Whether any of the bag's runs checked its workers' answers (coordinator.audit_best or audit_rate)."""
    for run in runs:
        try:
            coord = json.loads(run["config_json"]).get("coordinator", {})
        except (ValueError, AttributeError):
            continue
        if coord.get("audit_best") or coord.get("audit_rate"):
            return True
    return False


def audit_lines(findings: list[dict], audited: bool) -> list[str]:
    """Return the report's lines on the answers the live audit found false: per worker, and the first few."""
    if not findings:
        return ["audit: every answer checked matched its genome"] if audited else []
    by_worker: dict = {}
    for f in findings:
        by_worker.setdefault(f["worker"], []).append(f)
    lines = [f"audit: {len(findings)} false answers found and replaced by the coordinator's simulation"]
    for worker, found in sorted(by_worker.items()):
        gens = sorted({f["generation"] for f in found})
        span = f"generation {gens[0]}" if len(gens) == 1 else f"generations {gens[0]}..{gens[-1]}"
        lines.append(f"  worker {worker!r}: {len(found)} false answers ({span})")
    for f in findings[:5]:
        claimed, got = f["claimed"], f["found"]
        lines.append(
            f"  generation {f['generation']} individual {f['individual']} ({f['reason']}): worker {f['worker']!r} "
            f"claimed fitness {claimed['fitness']:.4f}, simulated {got['fitness']:.4f}"
        )
    return lines


def write_csv(summaries: list[dict], path) -> None:
    """Write one row per generation with every GenerationSummary field (header = field names)."""
    fields = summary_fields()
    with open(Path(path), "w", newline="", encoding="utf8") as f:
        out = csv.writer(f)
        out.writerow(fields)
        for s in summaries:
            out.writerow([repr(s[k]) if isinstance(s[k], float) else s[k] for k in fields])


END_REASONS = ("fall", "flight", "unstable", "max_length")


def end_reason_counts(reader) -> list[dict]:
    """Return, per complete generation, how many of its recorded evaluations ended each way.

    Rows {'generation': g, 'fall': n, 'flight': n, 'unstable': n, 'max_length': n},
    ordered by generation; an evaluation re-sent and answered twice counts once.
    """
    complete = set(reader.complete_generations())
    runs = {s["generation"]: s["run_id"] for s in reader.summaries()}
    seen: dict[int, dict[int, str]] = {g: {} for g in complete}
    for msg in reader.evaluations():
        g = msg["generation"]
        if g in complete and msg["run_id"] == runs[g]:
            seen[g][msg["individual"]] = msg["end_reason"]  # the later answer wins, as in generation()
    rows = []
    for g in sorted(complete):
        row = {"generation": g, **dict.fromkeys(END_REASONS, 0)}
        for reason in seen[g].values():
            row[reason] = row.get(reason, 0) + 1
        rows.append(row)
    return rows


def write_ends_csv(rows: list[dict], path) -> None:
    """Write end_reason_counts' rows as a CSV (generation, then one column per end reason)."""
    fields = ["generation", *END_REASONS]
    with open(Path(path), "w", newline="", encoding="utf8") as f:
        out = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        out.writeheader()
        out.writerows(rows)


def fitness_label(reader) -> str:
    """Return the y label of a run's fitness: the fitness its config scores."""
    try:
        config = json.loads(reader.run_description()["config_json"])
    except Exception:  # noqa: BLE001 - a bag without a readable config still plots
        return "fitness"
    if config.get("genome", {}).get("kind") == "controller":
        if config.get("controller", {}).get("fitness", "reward") == "reward":
            return "fitness E(b): mean episode reward"
        return "fitness: mean R = L * T over episodes"
    return "fitness R = L * T"


def plot_fitness(summaries: list[dict], png_path, ylabel: str = "fitness R = L * T") -> None:
    """Plot best and mean fitness per generation to a PNG (the paper's Figs. 3-4)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    gens = [s["generation"] for s in summaries]
    fig = Figure(figsize=(8, 4.5), dpi=100)
    ax = fig.add_subplot()
    ax.plot(gens, [s["best_fitness"] for s in summaries], label="best", linewidth=1.2)
    ax.plot(gens, [s["mean_fitness"] for s in summaries], label="mean", linewidth=1.0)
    ax.set_xlabel("generation")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(Path(png_path))
