"""The docs say what the code does: examples, command lines, links, parameter tables.

The examples between `<!-- BEGIN example NAME -->` markers are made by
docs/examples/make_examples.py; `python docs/examples/make_examples.py --write`
rewrites them after a change of the code.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import shlex
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
STALE = "stale: run `python docs/examples/make_examples.py --write`"


def _module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def examples():
    return _module(ROOT / "docs" / "examples" / "make_examples.py", "make_examples")


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def code_lines(text: str):
    """Yield (line number, line) of every line inside a code block (fenced or indented by 4)."""
    fenced = False
    previous_blank = True
    in_indented = False
    for number, line in enumerate(text.split("\n"), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            yield number, line.strip()
            continue
        if line.startswith("    ") and line.strip() and (previous_blank or in_indented):
            in_indented = True
            yield number, line.strip()
        elif line.strip():
            in_indented = False
        previous_blank = not line.strip()


def npc_ga_commands():
    """Yield (doc, line number, argv) of every `npc-ga ...` command line in a code block."""
    for doc in DOCS:
        for number, line in code_lines(doc.read_text(encoding="utf8")):
            line = line.removeprefix("$ ")
            if not line.startswith("npc-ga "):
                continue
            line = re.sub(r"\s+#.*$", "", line)  # a trailing comment
            line = line.replace("<run id>", "RUN_ID")
            line = re.sub(r"\$\{?\w+\}?", "1", line)  # shell variables of loops
            argv = shlex.split(line)[1:]
            if argv and argv[0].endswith(":"):
                continue  # the output of a command (`npc-ga evolve: bad config: ...`)
            yield _rel(doc), number, argv


def test_every_npc_ga_command_line_in_the_docs_parses():
    from npc_ga.cli import build_parser

    commands = list(npc_ga_commands())
    assert len(commands) > 30, "the docs' command lines were not found"
    bad = []
    for doc, number, argv in commands:
        try:
            build_parser().parse_args(argv)
        except SystemExit:
            bad.append(f"{doc}:{number}: npc-ga {shlex.join(argv)}")
    assert not bad, "command lines that npc-ga refuses:\n" + "\n".join(bad)


def test_the_docs_spell_the_command_npc_ga():
    """One spelling: README says once how to put .venv/bin on PATH."""
    for doc in DOCS:
        for number, line in enumerate(doc.read_text(encoding="utf8").split("\n"), 1):
            assert ".venv/bin/npc-ga" not in line, f"{_rel(doc)}:{number}: write `npc-ga`"


def anchors(text: str) -> set[str]:
    """Return the GitHub anchors of a Markdown file's headings."""
    out = set()
    for line in text.split("\n"):
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            out.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return out


def test_every_relative_link_in_the_docs_points_at_what_exists():
    bad = []
    for doc in DOCS:
        text = doc.read_text(encoding="utf8")
        for target in LINK.findall(text):
            if re.match(r"[a-z]+:", target):
                continue  # https:, mailto:
            path, _, anchor = target.partition("#")
            dest = (doc.parent / path).resolve() if path else doc
            if not dest.exists():
                bad.append(f"{_rel(doc)}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest.read_text(encoding="utf8")):
                bad.append(f"{_rel(doc)}: {target} (no such heading)")
            elif ROOT not in dest.parents and dest != ROOT:
                bad.append(f"{_rel(doc)}: {target} (outside the repository)")
    assert not bad, "\n".join(bad)


def test_nothing_outside_test_names_a_development_machine_or_its_history():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    pattern = re.compile(r"/work/|/tmp/npcres|\.\./shared/|\b(this|last|next|previous) session\b", re.I)
    bad = []
    for name in files:
        path = ROOT / name
        if name.startswith("test/") or not path.is_file() or path.suffix in (".png", ".gif", ".csv"):
            continue
        try:
            text = path.read_text(encoding="utf8")
        except UnicodeDecodeError:
            continue
        for number, line in enumerate(text.split("\n"), 1):
            if pattern.search(line):
                bad.append(f"{name}:{number}: {line.strip()[:100]}")
    assert not bad, "\n".join(bad)


def test_the_paper_report_example_is_what_the_code_prints(examples):
    text = (ROOT / examples.DOCS["paper_report"]).read_text(encoding="utf8")
    assert examples.doc_examples(text).get("paper_report") == examples.paper_report(), STALE


def test_paper_md_holds_the_papers_tables_as_the_results_use_them():
    tables = _module(ROOT / "docs" / "results" / "make_tables.py", "make_tables")
    rows = [
        line
        for line in (ROOT / "docs" / "paper.md").read_text(encoding="utf8").split("\n")
        if re.match(r"\| \d+ \|", line)
    ]
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows]
    table_1 = [(int(c[0]), float(c[1])) for c in cells]
    table_2 = [(int(c[2]), float(c[3])) for c in cells if c[2]]
    assert table_1 == tables.PAPER_TABLE_1
    assert table_2 == tables.PAPER_TABLE_2


def documented_keys(section: str) -> set[str]:
    """Return the keys named in the first column of the table under `## section` of docs/parameters.md."""
    text = (ROOT / "docs" / "parameters.md").read_text(encoding="utf8")
    body = re.search(rf"^## {section}\n(.*?)(?=^## |\Z)", text, re.S | re.M).group(1)
    keys = set()
    for line in body.split("\n"):
        if line.startswith("| `"):
            keys.update(re.findall(r"`(\w+)`", line.split("|")[1]))
    return keys


@pytest.mark.parametrize("section", ["genome", "sim", "ga", "coordinator", "controller", "model"])
def test_parameters_md_lists_every_key_of_the_config(section):
    from npc_ga.config import RunConfig

    config = RunConfig()
    assert documented_keys(section) == {f.name for f in dataclasses.fields(getattr(config, section))}


def test_the_demo_examples_are_what_make_demo_prints(examples):
    """The one slow test (10-40 s): `make demo`'s run over ROS 2, its export and re-simulation."""
    for name in examples.SLOW:
        text = (ROOT / examples.DOCS[name]).read_text(encoding="utf8")
        assert examples.doc_examples(text).get(name) == examples.MAKERS[name](), f"{name}: {STALE}"
