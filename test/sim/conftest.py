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


@pytest.fixture(scope="module")
def csim():
    """Return a controller simulator of 1 s episodes, kept for the module."""
    from npc_ga.sim.controller.config import ControllerConfig
    from npc_ga.sim.controller.runner import ControllerSimulator

    return ControllerSimulator(ControllerConfig(episode_time=1.0))
