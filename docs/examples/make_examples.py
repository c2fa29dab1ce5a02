"""Make the example outputs shown in README.md and docs/*.md from the code as it is.

    python docs/examples/make_examples.py            # say which example blocks are stale
    python docs/examples/make_examples.py --write    # rewrite them

Every example sits between `<!-- BEGIN example NAME -->` and
`<!-- END example NAME -->`. `render()` returns {NAME: text}; test/test_docs.py
checks that the docs hold exactly that.

- `paper_report` (docs/record.md): `npc-ga report` of a run of config/paper.yaml,
  seed 1. `format_report` is given the summaries of docs/results/series2_seed1.csv,
  the recorded run of the same config. test/test_results_reproduce.py re-runs that
  config in-process at every test run and checks the CSV to the last bit, so the
  block is what the code computes. Takes milliseconds.
- `demo_output` (README.md), `demo_export` (docs/genome.md) and `demo_best`
  (docs/watch.md): the command of `make demo` (coordinator and 2 workers over
  ROS 2, into a temporary bag), then `npc-ga export` of its best and the re-simulation that `npc-ga render` and `play`
  report first. Takes 10 to 40 s, with the machine's load. What differs from one
  run to the next (run id, domain id, log folder, evaluations/s) is replaced by
  fixed placeholders.
"""

from __future__ import annotations

import csv
import re
import shutil
import subprocess
import sys
import tempfile
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MARKER = re.compile(r"<!-- BEGIN example (\w+) -->\n(.*?)<!-- END example \1 -->", re.S)
# Where each example is shown.
DOCS = {
    "paper_report": "docs/record.md",
    "demo_output": "README.md",
    "demo_export": "docs/genome.md",
    "demo_best": "docs/watch.md",
}
SLOW = ("demo_output", "demo_export", "demo_best")

# Placeholders for what differs from one run to the next.
DEMO_DOMAIN, DEMO_RUN_ID, DEMO_EVALS_PER_S = 183, "147d0209a6aa", 354.8
DEMO_LOGS = "/tmp/npc_ga_logs_x1y2"  # noqa: S108 - the text of an example, never opened
DEMO_WORKERS = 2


def indent(lines) -> str:
    """Return lines as a Markdown code block (four spaces), ending with a newline."""
    return "".join(("    " + line).rstrip() + "\n" for line in lines)


# -- paper_report -------------------------------------------------------------
SUMMARY_INTS = (
    "generation",
    "best_individual",
    "best_steps",
    "genes_min",
    "genes_max",
    "evaluations_total",
    "resent",
    "dropped",
    "workers_alive",
)


def _summaries(name: str) -> list[dict]:
    with open(ROOT / "docs" / "results" / f"{name}.csv", newline="", encoding="utf8") as f:
        rows = list(csv.DictReader(f))
    out = []
    for row in rows:
        s = {}
        for key, value in row.items():
            if key in ("run_id", "stop_reason"):
                s[key] = value
            elif key in SUMMARY_INTS:
                s[key] = int(value)
            else:
                s[key] = float(value)
        out.append(s)
    return out


class _CsvReader:
    """What format_report reads of a BagReader, from a run's CSV."""

    def __init__(self, summaries: list[dict], config):
        import npc_ga

        run_id = summaries[0]["run_id"]
        self.path = Path("runs") / run_id
        self.storage = "mcap"
        self.needs_repair = False
        self.counts = {"/npc_ga/evaluations": summaries[-1]["evaluations_total"]}
        self._summaries = summaries
        self._runs = [
            {
                "run_id": run_id,
                "seed": config.seed,
                "config_json": config.to_json(),
                "start_generation": 0,
                "body_count": 12,
                "npc_ga_version": npc_ga.__version__,
                "parent_run_id": "",
            }
        ]

    def summaries(self):
        return self._summaries

    def validations(self):
        return []  # the paper's runs evolve forces: no controller leaders to validate

    def runs(self):
        return self._runs

    def audit_findings(self):
        return []  # a CSV holds no findings; an honest run has none


def paper_report() -> str:
    """Return the report example of config/paper.yaml, seed 1."""
    from npc_ga.config import load_yaml
    from npc_ga.record.report import format_report

    paper = load_yaml(ROOT / "config" / "paper.yaml")
    if paper != load_yaml(ROOT / "config" / "paper_series2.yaml"):
        raise RuntimeError(
            "config/paper.yaml is no longer config/paper_series2.yaml, whose run "
            "docs/results/series2_seed1.csv is: the paper_report example needs a new source"
        )
    reader = _CsvReader(_summaries("series2_seed1"), paper)
    bag = reader.path
    lines = [f"$ npc-ga report {bag}"]
    lines += format_report(reader).rstrip("\n").split("\n")
    lines.append(f"fitness plot: {bag}_fitness.png")
    return indent(lines)


# -- demo -----------------------------------------------------------------------
def _run(*args: str, cwd: Path) -> tuple[int, str, str]:
    """Run `npc-ga ARGS`; return its code, stdout and stderr (with the progress bar's carriage returns kept)."""
    proc = subprocess.run([sys.executable, "-m", "npc_ga.cli", *args], cwd=cwd, capture_output=True, timeout=600)
    return proc.returncode, proc.stdout.decode("utf8", "replace"), proc.stderr.decode("utf8", "replace")


@lru_cache(maxsize=1)
def demo_run() -> dict:
    """Run `make demo-paper`'s command into a temporary bag; return its output and its best's verdict."""
    from npc_ga.record import BagReader
    from npc_ga.watch.resimulate import load_individual, resimulate

    tmp = Path(tempfile.mkdtemp(prefix="npc_ga_examples_"))
    try:
        bag = tmp / "bag"
        code, stdout, stderr = _run(
            "evolve",
            "--config",
            str(ROOT / "config" / "demo.yaml"),
            "--workers",
            str(DEMO_WORKERS),
            "--bag",
            str(bag),
            cwd=tmp,
        )
        if code != 0:
            raise RuntimeError(f"npc-ga evolve failed ({code}):\n{stderr[-2000:]}")
        with BagReader(bag) as reader:
            run_id = reader.runs()[0]["run_id"]
        code, exported, export_errors = _run("export", str(bag), "-o", str(tmp / "best.json"), cwd=tmp)
        if code != 0:
            raise RuntimeError(f"npc-ga export failed ({code}):\n{export_errors[-2000:]}")
        replay = resimulate(load_individual(tmp / "best.json"))
        verdict = f"{replay.individual.source}: {replay.check.describe()}"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    def placeholders(text: str) -> str:
        text = text.replace(str(bag), f"runs/{DEMO_RUN_ID}").replace(str(tmp / "best.json"), "best.json")
        text = text.replace(run_id, DEMO_RUN_ID)
        text = re.sub(r"ROS_DOMAIN_ID=\d+", f"ROS_DOMAIN_ID={DEMO_DOMAIN}", text)
        text = re.sub(r"logs in \S+", f"logs in {DEMO_LOGS}", text)
        text = re.sub(r"evals/s [0-9.]+", f"evals/s {DEMO_EVALS_PER_S}", text)
        return re.sub(r"workers \d+$", f"workers {DEMO_WORKERS}", text)

    # The progress bar redraws one line with \r: keep what is left on the screen.
    screen = [line.split("\r")[-1] for line in stderr.split("\n")]
    return {
        "output": [placeholders(line) for line in screen + stdout.split("\n") if line.strip()],
        "export": [placeholders(line) for line in exported.split("\n") if line.strip()],
        "verdict": placeholders(verdict),
    }


def demo_output() -> str:
    """Return what `make demo-paper` prints (stderr, then stdout, as a terminal shows them)."""
    return indent(["$ make demo-paper", *demo_run()["output"]])


def demo_export() -> str:
    """Return what `npc-ga export runs/<run id> -o best.json` prints for the demo's run."""
    return indent([f"$ npc-ga export runs/{DEMO_RUN_ID} -o best.json", *demo_run()["export"]])


def demo_best() -> str:
    """Return what `npc-ga render best.json ...` prints first for the demo's best."""
    return indent([demo_run()["verdict"]])


MAKERS = {"paper_report": paper_report, "demo_output": demo_output, "demo_export": demo_export, "demo_best": demo_best}


# -- the docs -------------------------------------------------------------------
def doc_examples(text: str) -> dict[str, str]:
    """Return {NAME: text} of every example block in a doc's text."""
    return {m.group(1): m.group(2) for m in MARKER.finditer(text)}


def render(names=None) -> dict[str, str]:
    """Return {NAME: text} of the examples named (default: all)."""
    return {name: MAKERS[name]() for name in (names or MAKERS)}


def write(examples: dict[str, str]) -> list[str]:
    """Put the examples into their docs; return the names that changed."""
    changed = []
    for name, text in examples.items():
        path = ROOT / DOCS[name]
        doc = path.read_text(encoding="utf8")
        old = doc_examples(doc).get(name)
        if old is None:
            raise SystemExit(f"{DOCS[name]} has no block <!-- BEGIN example {name} -->")
        if old != text:
            begin, end = f"<!-- BEGIN example {name} -->\n", f"<!-- END example {name} -->"
            doc = doc.replace(begin + old + end, begin + text + end)
            path.write_text(doc, encoding="utf8")
            changed.append(name)
    return changed


def main(argv) -> int:
    examples = render()
    if "--write" in argv:
        changed = write(examples)
        print("rewritten: " + (", ".join(changed) if changed else "none"))
        return 0
    stale = [n for n, t in examples.items() if doc_examples((ROOT / DOCS[n]).read_text(encoding="utf8")).get(n) != t]
    print("stale: " + ", ".join(stale) if stale else "every example is up to date")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
