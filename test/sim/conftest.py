"""Shared fixtures of the simulator tests: one kept simulator per configuration."""

import numpy as np
import pytest

from npc_ga.genes import GeneSpec
from npc_ga.sim import SimConfig, Simulator


@pytest.fixture(scope="session")
def sim():
    """Return the default simulator, kept for the whole session like a worker keeps it."""
    return Simulator(SimConfig(), GeneSpec())


@pytest.fixture
def rng():
    """Return a seeded generator."""
    return np.random.default_rng(20210205)
