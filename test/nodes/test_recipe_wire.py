"""The ParentPool message: what it carries of an engine's parents, and that bags read it."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from npc_ga.errors import ConfigError
from npc_ga.ga import Engine, GAConfig
from npc_ga.ga.recipes import Rebuilder, parents_of
from npc_ga.genes import GeneSpec
from npc_ga.nodes.recipe_wire import parents_from_message, pool_message, recorded_pool
from npc_ga.record.msgtypes import decode
from npc_ga.record.topics import TYPE_PARENT_POOL
from npc_ga_msgs.msg import ParentPool

CFG = GAConfig(population_size=20, initial_genes=5, target_fitness=None)


@pytest.fixture(params=["int", "float"])
def engine(request):
    eng = Engine(CFG, GeneSpec(encoding=request.param), seed=4)
    eng.tell(list(np.linspace(0, 9, 20)), genes_appended=[i % 2 for i in range(20)])
    return eng


@pytest.mark.parametrize("inline", [False, True])
def test_a_pool_message_carries_the_parents(engine, inline):
    parents = parents_of(engine)
    msg = deserialize_message(serialize_message(pool_message("r1", parents, inline)), ParentPool)
    back = parents_from_message(msg, engine.spec, max_genes=100)
    for field in ("generation", "count", "uniform_length"):
        assert getattr(back, field) == getattr(parents, field)
    for field in ("indices", "genes_appended", "fitness", "pool", "elite"):
        np.testing.assert_array_equal(getattr(back, field), getattr(parents, field))
    if inline:
        np.testing.assert_array_equal(back.population.genes, parents.population.genes)
        rebuilt = Rebuilder(CFG, engine.spec, seed=4)
        rebuilt.breed(back)
        np.testing.assert_array_equal(rebuilt.hashes, engine.hashes())
    else:
        assert back.population is None


def test_recorded_pools_read_alike_in_rclpy_and_rosbags(engine):
    fresh = Engine(CFG, engine.spec, seed=4)  # generation 0: kind 'random', its arrays empty
    for eng in (fresh, engine):
        data = recorded_pool("a run id of some length", eng)
        ours = deserialize_message(data, ParentPool)
        theirs = decode(data, TYPE_PARENT_POOL)
        assert theirs["kind"] == ours.kind and theirs["generation"] == ours.generation == eng.generation
        np.testing.assert_array_equal(theirs["hashes"], eng.hashes())
        np.testing.assert_array_equal(theirs["fitness"], np.array(ours.fitness))
        np.testing.assert_array_equal(theirs["indices"], np.array(ours.indices))


@pytest.mark.parametrize(
    "change, field",
    [
        ({"kind": "other"}, "ParentPool.kind"),
        ({"generation": 3, "kind": "random"}, "ParentPool.generation"),
        ({"lengths": [0]}, "ParentPool.lengths"),
        ({"genes": b"\x00" * 7}, "ParentPool.genes"),
    ],
)
def test_a_bad_pool_names_its_field(engine, change, field):
    msg = pool_message("r1", parents_of(engine), inline=True)
    for key, value in change.items():
        setattr(msg, key, value)
    if "lengths" in change:
        msg.lengths = [0] * len(msg.indices)
    with pytest.raises(ConfigError, match=field):
        parents_from_message(msg, engine.spec, max_genes=100)


def test_genes_out_of_range_are_refused(engine):
    msg = pool_message("r1", parents_of(engine), inline=True)
    genes = bytearray(msg.genes)
    if engine.spec.encoding == "int":
        genes[3] = 127  # int8 code 127 > 100
    else:
        genes[0:4] = np.float32(1e6).tobytes()
    msg.genes = bytes(genes)
    with pytest.raises(ConfigError, match="ParentPool.genes"):
        parents_from_message(msg, engine.spec, max_genes=100)
