"""Shared fixtures of the whole test suite."""

from pathlib import Path

import numpy as np
import pytest


@pytest.fixture
def rng():
    """Return a seeded generator, so that every test's randomness is repeatable."""
    return np.random.default_rng(20211214)


REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session", autouse=True)
def nothing_written_into_the_repository():
    """Fail the session if a test left a bag or a file in the repository's own runs/ folder."""
    runs = REPO / "runs"
    before = set(runs.iterdir()) if runs.is_dir() else set()
    yield
    after = set(runs.iterdir()) if runs.is_dir() else set()
    assert after <= before, f"tests wrote into {runs}: {sorted(str(p) for p in after - before)}"
