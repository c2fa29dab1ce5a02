"""docs/RESULTS.md: its tables are what docs/results/make_tables.py makes of the committed CSVs."""

import shutil
from pathlib import Path

import pytest
from doc_tables import assert_tables_current, load_script

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


@pytest.fixture()
def make_tables():
    return load_script(RESULTS / "make_tables.py", "make_tables")


def test_tables_in_results_md_equal_their_regeneration_from_the_csvs(make_tables):
    assert_tables_current(make_tables, ROOT / "docs" / "RESULTS.md")


def test_every_run_has_its_csv_and_every_figure_exists(make_tables):
    for name in make_tables.runs():
        assert (RESULTS / f"{name}.csv").is_file(), name
    text = (ROOT / "docs" / "RESULTS.md").read_text(encoding="utf8")
    for png in ("series1_seed1", "series2_seed1", "series2_seed2", "series2_seed3", "joint_torque_seed1"):
        assert f"(results/{png}.png)" in text and (RESULTS / f"{png}.png").is_file(), png


def test_a_changed_csv_makes_the_tables_differ(make_tables, tmp_path):
    """Even a column no table shows (diversity) changes a table: the data-file hashes."""
    copy = tmp_path / "results"
    shutil.copytree(RESULTS, copy)
    path = copy / "series2_seed1.csv"
    lines = path.read_text(encoding="utf8").splitlines(keepends=True)
    header = lines[0].rstrip("\r\n").split(",")
    row = lines[1].rstrip("\r\n").split(",")
    row[header.index("diversity")] = "0.5"
    lines[1] = ",".join(row) + "\r\n"
    path.write_text("".join(lines), encoding="utf8", newline="")
    before = make_tables.render()
    make_tables.HERE = copy
    after = make_tables.render()
    assert after["datafiles"] != before["datafiles"]
    assert after["key_series2"] == before["key_series2"]  # diversity is in no other table


def add_run(make_tables, tmp_path, name: str, source: str, ends: str, config: str) -> int:
    """Copy the results to tmp_path with run `name` made of `source`'s rows and `ends` per generation
    (fall, flight, unstable, max_length), point make_tables there, and return the run's generation count."""
    copy = tmp_path / "results"
    shutil.copytree(RESULTS, copy)
    rows = (copy / f"{source}.csv").read_text(encoding="utf8")
    (copy / f"{name}.csv").write_text(rows, encoding="utf8")
    n = len(rows.strip().splitlines()) - 1
    lines = ["generation,fall,flight,unstable,max_length"] + [f"{g},{ends}" for g in range(n)]
    (copy / f"{name}_ends.csv").write_text("\n".join(lines) + "\n", encoding="utf8")
    with open(copy / "runs.csv", "a", encoding="utf8") as f:
        f.write(f"{name},{config},1,2,10.0,1.0,100.0\n")
    make_tables.HERE = copy
    return n


def test_a_full_length_run_gets_its_key_and_block_tables(make_tables, tmp_path):
    """A full-length run in runs.csv gets the paper-format key table and the block table of endings."""
    name = make_tables.FULL_RUNS["series2"]
    n = add_run(make_tables, tmp_path, name, "series2_seed1", "90,9,0,1", "config/paper_series2_full.yaml")
    tables = make_tables.render()
    assert f"key_{name}" in tables and f"blocks_{name}" in tables
    assert tables[f"key_{name}"].splitlines()[2].startswith("| 1 | 1 | 6.72 |")  # the paper's first key generation
    block = tables[f"blocks_{name}"].splitlines()[2]
    assert block.startswith(f"| 1-{n} |") and block.endswith("| 90.0 | 9.0 | 0.0 | 1.0 |")


def test_an_ablation_run_is_compared_with_the_base_runs_first_generations(make_tables, tmp_path):
    """An ablation in runs.csv gets a row beside the full run's first ABLATION_LENGTH generations."""
    name = next(iter(make_tables.ABLATIONS))
    n = add_run(make_tables, tmp_path, name, "series2_seed3", "3,1,0,0", "config/paper_series2_elitism1.yaml")
    lines = make_tables.render()["ablations"].splitlines()
    base, ablation = lines[2], next(line for line in lines if line.startswith(f"| `{name}` |"))
    assert base.startswith(f"| `{make_tables.ABLATION_BASE}` (generations 1-{make_tables.ABLATION_LENGTH}) |")
    cells = [c.strip() for c in ablation.strip("|").split("|")]
    assert cells[0] == f"`{name}`" and cells[2] == str(n)
    # the best's L x T is recomputed from L and T, whatever the run's fitness was
    best = max(make_tables.read_csv(name), key=lambda r: float(r["best_distance"]) * int(r["best_steps"]))
    assert (
        cells[3] == f"{float(best['best_distance']) * int(best['best_steps']):.2f} (gen {int(best['generation']) + 1})"
    )
    assert cells[-1] == "75.0"  # fall share of the endings
