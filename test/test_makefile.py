"""The two README commands: what `make venv` tells a user while it builds, and that `make test` lints first."""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _plan(target: str) -> str:
    """Return the commands `make` would run for `target`, as if everything were out of date."""
    out = subprocess.run(["make", "-n", "-B", target], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_make_venv_says_what_it_does_and_how_long_the_first_build_takes():
    plan = _plan("venv")
    assert "the first time takes about 3 minutes" in plan
    steps = [line for line in plan.splitlines() if "npc_ga: [" in line]
    assert len(steps) == 4 and steps[0].count("[1/4]") == 1


def test_make_test_lints_and_checks_the_format_before_the_tests():
    plan = _plan("test")
    assert plan.index("ruff check") < plan.index("ruff format --check") < plan.index("pytest")
