"""Fixtures of the recording tests."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # bagdata, crash_writer

from bagdata import write_run  # noqa: E402

from npc_ga.record import BagWriter  # noqa: E402


@pytest.fixture(params=["mcap", "sqlite3"])
def storage(request):
    return request.param


@pytest.fixture
def small_bag(tmp_path, storage):
    """Return (path, written messages) of a closed bag with 5 generations."""
    path = tmp_path / "bag"
    with BagWriter(path, storage=storage) as w:
        written = write_run(w, 5)
    return path, written
