import numpy as np
import pytest

from npc_ga.genes import GeneSpec


@pytest.fixture
def rng():
    """A seeded generator: every test draws the same numbers on every run."""
    return np.random.default_rng(20210206)


@pytest.fixture
def spec():
    return GeneSpec()
