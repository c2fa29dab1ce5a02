"""Shared fixtures of the whole test suite."""

import subprocess
import sys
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


def clean_shared_memory_zombies() -> None:
    """Remove Fast DDS's shared-memory files that no live process holds (Fast DDS's own
    `fastdds shm clean`, which checks each file's lock).

    Processes killed by tests, on purpose or at a timeout, leave them in /dev/shm, and a
    new participant that opens a port whose segment was left half made waits forever in
    its creation (eProsima/Fast-DDS#1144): seen with the 65 processes of the many-workers test.
    """
    tool = Path(sys.executable).with_name("fastdds")
    if tool.exists():
        subprocess.run([str(tool), "shm", "clean"], capture_output=True, timeout=120, check=False)


def pytest_sessionstart(session):
    clean_shared_memory_zombies()


@pytest.fixture
def no_shared_memory_zombies():
    """Clean Fast DDS's zombie shared-memory files again before a test that starts many processes."""
    clean_shared_memory_zombies()
