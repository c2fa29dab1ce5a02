"""Shared fixtures of the whole test suite."""

import numpy as np
import pytest


@pytest.fixture
def rng():
    """Return a seeded generator, so that every test's randomness is repeatable."""
    return np.random.default_rng(20211214)
