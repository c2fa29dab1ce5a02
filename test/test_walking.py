"""docs/WALKING.md: its tables are what docs/walking/make_tables.py makes of the committed run files."""

import json
import shutil
from pathlib import Path

import pytest
from doc_tables import assert_tables_current, load_script

ROOT = Path(__file__).resolve().parents[1]
WALKING = ROOT / "docs" / "walking"


@pytest.fixture()
def make_tables():
    return load_script(WALKING / "make_tables.py", "walking_tables")


def test_tables_in_walking_md_equal_their_regeneration(make_tables):
    assert_tables_current(make_tables, ROOT / "docs" / "WALKING.md")


def test_every_run_has_its_files_and_figure(make_tables):
    text = (ROOT / "docs" / "WALKING.md").read_text(encoding="utf8")
    for name, row in make_tables.runs().items():
        for suffix in (".csv", "_gait.json", "_gait.txt", ".png"):
            assert (WALKING / f"{name}{suffix}").is_file(), name + suffix
        assert f"(walking/{name}.png)" in text, name
        assert (ROOT / row["config"]).is_file(), row["config"]
        assert "/tmp" not in (WALKING / f"{name}_gait.json").read_text(encoding="utf8")


def test_every_cma_run_has_its_selection_without_machine_paths(make_tables):
    assert make_tables.cma_runs() and make_tables.setting_runs()
    for name in make_tables.cma_runs() + make_tables.setting_runs():
        for suffix in ("_select.txt", "_selected.json", "_selected_gait.json", "_selected_gait.txt"):
            path = WALKING / f"{name}{suffix}"
            assert path.is_file(), name + suffix
            text = path.read_text(encoding="utf8")
            assert "/tmp" not in text and "/work" not in text and "/home" not in text, path
        assert make_tables.selected(name)["trials"] == 10
        walked, of = make_tables.validation_walked(name)
        assert of == 10 and 0 <= walked <= 10
        # the wider rule's files, where it was run: the same checks
        if make_tables.selected(name, "30") is not None:
            for suffix in ("_select30.txt", "_selected30.json", "_selected30_gait.json", "_selected30_gait.txt"):
                text = (WALKING / f"{name}{suffix}").read_text(encoding="utf8")
                assert "/tmp" not in text and "/work" not in text and "/home" not in text, name + suffix
            assert make_tables.selected(name, "30")["trials"] == 10
            assert make_tables.validation_walked(name, "30")[1] == 30


def test_the_selection_row_reads_as_not_met_below_the_target(make_tables, tmp_path):
    copy = tmp_path / "walking"
    shutil.copytree(WALKING, copy)
    make_tables.HERE = copy
    name = make_tables.cma_runs()[0]
    facts = make_tables.selected(name)
    facts.update(trials_walked=make_tables.MIN_ROBUST - 1)
    (copy / f"{name}_selected_gait.json").write_text(json.dumps(facts), encoding="utf8")
    label, met, figure = make_tables.selection_check(name)
    assert met is False and figure.startswith(f"{make_tables.MIN_ROBUST - 1} of 10")
    assert f"**not met**: {figure}" in make_tables.table_targets()


def test_a_failed_target_reads_as_not_met(make_tables, tmp_path):
    """A gait that falls at 5 s turns the walk's row of the targets table to 'not met'."""
    copy = tmp_path / "walking"
    shutil.copytree(WALKING, copy)
    make_tables.HERE = copy
    name = next(n for n, r in make_tables.runs().items() if make_tables.search_of(r) == "controller, CMA-ES")
    facts = make_tables.gait(name)
    facts.update(end_reason="fall", survival_time=5.0)
    (copy / f"{name}_gait.json").write_text(json.dumps(facts), encoding="utf8")
    checks = dict((label, met) for label, met, _ in make_tables.target_checks(name))
    assert checks["walks the whole 20 s nominal episode"] is False
    assert "**not met**: fall at 5.00 s" in make_tables.table_targets()
