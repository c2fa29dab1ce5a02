"""The gene encoding and the growth stream shared by the GA and the simulator."""

import itertools

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.genes import GROWTH_BLOCK, GeneSpec


@pytest.mark.parametrize("encoding", ["int", "float"])
@pytest.mark.parametrize("count", [0, 1, GROWTH_BLOCK - 1, GROWTH_BLOCK, GROWTH_BLOCK + 1, 3 * GROWTH_BLOCK + 5])
def test_growth_genes_are_the_first_genes_of_the_stream(encoding, count):
    spec = GeneSpec(encoding=encoding)
    streamed = list(itertools.islice(spec.growth_stream(99), count))
    genes = spec.growth_genes(99, count)
    assert genes.shape == (count, spec.size) and genes.dtype == np.float32
    if count:
        assert np.array_equal(np.stack(streamed), genes)


def test_growth_depends_on_the_seed_and_stays_in_range():
    spec = GeneSpec()
    a, b = spec.growth_genes(1, 100), spec.growth_genes(2, 100)
    assert not np.array_equal(a, b)
    assert a.min() >= -100 and a.max() <= 100 and np.all(a == np.round(a))


def test_validate_names_the_bad_value():
    spec = GeneSpec()
    genome = np.zeros((3, 36))
    genome[1, 5] = 101
    with pytest.raises(ConfigError, match=r"genome\[1,5\]=101.0 .*within \[-100.0, 100.0\]"):
        spec.validate(genome)
    with pytest.raises(ConfigError, match="shape"):
        spec.validate(np.zeros((3, 35)))
    genome[1, 5] = np.nan
    with pytest.raises(ConfigError, match="finite"):
        spec.validate(genome)
    # a NaN or inf anywhere, among values in range, at either end of the range
    for bad in (np.nan, np.inf, -np.inf):
        for at in ((0, 0), (2, 35)):
            genome = np.full((3, 36), 100.0)
            genome[0, 1] = -100.0
            genome[at] = bad
            with pytest.raises(ConfigError, match=rf"genome\[{at[0]},{at[1]}\].*finite"):
                spec.validate(genome)
    edges = np.array([[-100.0] * 18 + [100.0] * 18])
    assert spec.validate(edges).dtype == np.float32 and np.array_equal(spec.validate(edges), edges)


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"bodies": 0}, "genome.bodies"),
        ({"low": 5, "high": 1}, "genome.low/high"),
        ({"encoding": "bits"}, "genome.encoding"),
        ({"low": -0.5}, "genome.low/high"),
    ],
)
def test_bad_spec_is_refused_by_name(kwargs, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        GeneSpec(**kwargs)
