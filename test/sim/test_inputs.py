"""Bad input: a clear ConfigError naming the field, the value and the range; never a crash in DART."""

import math

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.genes import GeneSpec
from npc_ga.sim import SimConfig, Simulator


@pytest.mark.parametrize(
    "genome, field",
    [
        (np.zeros((10, 35)), "genome.shape"),
        (np.zeros((10, 11, 3)), "genome.shape"),
        (np.zeros((0, 36)), "genome.shape"),
        (np.zeros(36), "genome.shape"),
        (np.array([["a"] * 36]), "genome.dtype"),
    ],
)
def test_wrong_shape_or_type(sim, genome, field):
    with pytest.raises(ConfigError) as err:
        sim.evaluate(genome)
    assert err.value.field == field


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 100.5, -101.0])
def test_non_finite_or_out_of_range_values_name_the_element(sim, bad):
    genome = np.zeros((4, 36))
    genome[2, 7] = bad
    with pytest.raises(ConfigError) as err:
        sim.evaluate(genome)
    assert err.value.field == "genome[2,7]"
    assert "finite" in err.value.allowed or "[-100.0, 100.0]" in err.value.allowed


def test_genome_longer_than_max_genes(sim):
    with pytest.raises(ConfigError) as err:
        sim.evaluate(np.zeros((sim.max_genes + 1, 36)))
    assert err.value.field == "genome.shape" and str(sim.max_genes) in err.value.allowed


@pytest.mark.parametrize("seed", [-1, 1.5, "7", None, True])
def test_bad_growth_seed(sim, seed):
    with pytest.raises(ConfigError) as err:
        sim.evaluate(np.zeros((2, 36)), growth_seed=seed)
    assert err.value.field == "growth_seed"


def test_gene_spec_must_match_the_body_count():
    with pytest.raises(ConfigError) as err:
        Simulator(SimConfig(), GeneSpec(bodies=10))
    assert err.value.field == "genome.bodies" and err.value.value == 10


def test_config_must_be_a_simconfig():
    with pytest.raises(ConfigError) as err:
        Simulator({"physics_dt": 0.01})
    assert err.value.field == "sim"


def test_input_is_not_modified(sim):
    genome = np.full((3, 12, 3), 50.0)
    copy = genome.copy()
    sim.evaluate(genome)
    assert np.array_equal(genome, copy)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("shape", [(7, 36), (7, 12, 3)])
def test_fast_genome_check_matches_gene_spec_validate(sim, rng, dtype, shape):
    """The simulator's shortcut accepts exactly what GeneSpec.validate accepts, with the same values."""
    genome = rng.uniform(-100.0, 100.0, size=shape).astype(dtype)
    genome.flat[0], genome.flat[1] = -100.0, 100.0  # the range is closed
    fast = sim._prepare(genome)
    assert fast.dtype == np.float64
    np.testing.assert_array_equal(fast.reshape(7, 36), sim.gene_spec.validate(genome).astype(np.float64))
    for bad in (math.nan, math.inf, -math.inf, 100.0001, -100.0001, 1e6):
        broken = genome.copy()
        broken.flat[40] = bad
        with pytest.raises(ConfigError) as err:
            sim._prepare(broken)
        with pytest.raises(ConfigError) as ref:
            sim.gene_spec.validate(broken)
        assert (err.value.field, str(err.value)) == (ref.value.field, str(ref.value))
