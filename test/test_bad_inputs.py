"""Bad inputs to the npc-ga command: each ends in one clear line, a nonzero exit, no traceback, no file changed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from record.bagdata import chatter_bag

ROS_FILE = "/**:\n  ros__parameters:\n{}\n"


def bag_with_metadata(path: Path, text: str) -> None:
    path.mkdir()
    (path / "run.mcap").write_bytes(b"")
    (path / "metadata.yaml").write_text(text)


# name: (files to make in the folder, command arguments, text the one line holds)
CASES = {
    "binary config": (
        {"c.yaml": b"\xff\xfe\x00binary"},
        ["evolve", "--config", "c.yaml"],
        "config file='c.yaml' is invalid: must be UTF-8 text",
    ),
    "YAML syntax error": (
        {"c.yaml": b"a: [unclosed\nb: 2\n"},
        ["evolve", "--config", "c.yaml"],
        "must be valid YAML (expected ',' or ']', but got ':' at line 2, column 2)",
    ),
    "YAML nested 5,000 deep": (
        {"c.yaml": b"a: " + b"[" * 5000 + b"]" * 5000 + b"\n"},
        ["evolve", "--config", "c.yaml"],
        "must be YAML nested at most 100 deep",
    ),
    "more initial genes than a genome may hold": (
        {"c.yaml": ROS_FILE.format("    ga: {initial_genes: 300}\n    sim: {max_genes: 250}").encode()},
        ["evolve", "--config", "c.yaml"],
        "ga.initial_genes=300 is invalid: must be at most sim.max_genes = 250",
    ),
    "11 bodies for the 12-body biped": (
        {"c.yaml": ROS_FILE.format("    genome: {bodies: 11}").encode()},
        ["evolve", "--config", "c.yaml"],
        "genome.bodies=11 is invalid: must be 12",
    ),
    "a population beyond the machine's memory": (
        {"c.yaml": ROS_FILE.format("    ga: {population_size: 1000000000}").encode()},
        ["evolve", "--config", "c.yaml"],
        "ga.population_size=1000000000 is invalid: must be a population whose genomes fit",
    ),
    "a bag folder that cannot be made": (
        {"c.yaml": ROS_FILE.format("    seed: 1").encode()},
        ["evolve", "--config", "c.yaml", "--bag", "/proc/npc_ga_no/bag"],
        "cannot write the bag /proc/npc_ga_no/bag",
    ),
    "an empty metadata.yaml": (
        {"bag": lambda p: bag_with_metadata(p, "")},
        ["report", "bag"],
        "holds no 'rosbag2_bagfile_information' mapping (it is empty)",
    ),
    "a truncated metadata.yaml": (
        {"bag": lambda p: bag_with_metadata(p, "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mc")},
        ["report", "bag"],
        "'rosbag2_bagfile_information' has no 'relative_file_paths'",
    ),
    "a metadata.yaml that is no YAML": (
        {"bag": lambda p: bag_with_metadata(p, "rosbag2_bagfile_information: {version: [\n")},
        ["export", "bag", "-o", "g.json"],
        "not valid YAML",
    ),
    "repair of another program's bag": (
        {"bag": chatter_bag},
        ["repair", "bag"],
        "not an npc_ga bag (its topics are ['/chatter']",
    ),
}


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_input_ends_in_one_clear_line(tmp_path, case):
    files, args, text = CASES[case]
    for name, content in files.items():
        if callable(content):
            content(tmp_path / name)
        else:
            (tmp_path / name).write_bytes(content)
    before = snapshot(tmp_path)
    proc = subprocess.run(
        [sys.executable, "-m", "npc_ga.cli", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode != 0, f"{case}: exit 0"
    assert "Traceback" not in proc.stderr and proc.stdout.strip() == "", proc.stderr + proc.stdout
    assert len(lines) == 1 and lines[0].startswith("npc-ga "), f"{case}: {proc.stderr!r}"
    assert text in lines[0], lines[0]
    assert snapshot(tmp_path) == before, f"{case}: a file changed"
