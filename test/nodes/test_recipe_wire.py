"""The ParentPool message: what it carries of an engine's parents, and that bags read it."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from npc_ga.errors import ConfigError
from npc_ga.ga import Engine, GAConfig
from npc_ga.ga.recipes import Rebuilder, parents_from_message, parents_of
from npc_ga.genes import GeneSpec
from npc_ga.nodes.logs import NodeLog
from npc_ga.nodes.recipe_wire import pool_message, recorded_pool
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
    for field in ("indices", "appended", "fitness", "pool", "elite"):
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


class ReceiverHost:
    """What a RecipeReceiver reads of its worker node: a real rclpy node, its log, a name and the counters."""

    def __init__(self):
        import rclpy

        self.context = rclpy.context.Context()
        from npc_ga.launcher import pick_domain_id

        rclpy.init(context=self.context, domain_id=pick_domain_id())
        self.node = rclpy.create_node("recipe_receiver_test", context=self.context)
        self.log = NodeLog(self.node.get_logger())
        self.worker_name, self.rejected, self.refused_rebuilds = "w1", 0, 0
        self.requests = []

    def close(self):
        import rclpy

        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def recipes_of(engine, individuals):
    from npc_ga.nodes.recipe_wire import recipe_message

    return serialize_message(
        recipe_message("r1", engine.generation, [(i, 0) for i in individuals], [], engine.hashes())
    )


def test_forged_latched_parents_are_rebuilt_again_from_the_parents_asked_for(monkeypatch):
    from npc_ga.config import RunConfig
    from npc_ga.nodes.qos import REQUEST_QOS, TOPIC_POOL_REQUESTS
    from npc_ga.nodes.recipe_wire import RecipeReceiver
    from npc_ga_msgs.msg import PoolRequest

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    config = RunConfig.from_dict(
        {"seed": 4, "genome": {"encoding": "int"}, "ga": {"population_size": 20, "initial_genes": 5}}
    )
    real = Engine(config.ga, config.genome, seed=4)
    forged = Engine(config.ga, config.genome, seed=5)
    host = ReceiverHost()
    try:
        receiver = RecipeReceiver(host, config, 4, "r1", None)
        assert receiver.on_pool(serialize_message(pool_message("r1", None, False))) == []  # generation 0: random
        _, tasks = receiver.on_recipes(recipes_of(real, range(20)))
        assert len(tasks) == 20
        for eng in (real, forged):
            eng.tell(list(np.linspace(0, 9, 20)))
        # generation 1's latched parents are forged: the rebuild differs from every recipe's hash
        receiver.on_pool(serialize_message(pool_message("r1", parents_of(forged), inline=True)))
        _, tasks = receiver.on_recipes(recipes_of(real, range(10)))
        assert tasks == [] and host.refused_rebuilds == 0  # not refused yet: in doubt
        requests = host.node.create_publisher(PoolRequest, TOPIC_POOL_REQUESTS, REQUEST_QOS)
        receiver.ask(requests, "w1")
        assert receiver.asked == 1
        receiver.ask(requests, "w1")
        assert receiver.asked == 1  # not again so soon
        # latched parents of a generation in doubt change nothing; the parents asked for do
        assert receiver.on_pool(serialize_message(pool_message("r1", parents_of(forged), inline=True))) == []
        tasks = receiver.on_pool(serialize_message(pool_message("r1", parents_of(real), inline=True)), asked=True)
        assert sorted(t[0].individual for t in tasks) == list(range(10))
        for (msg, _), i in zip(sorted(tasks, key=lambda t: t[0].individual), range(10)):
            assert msg.genes.dtype == np.float32
            np.testing.assert_array_equal(msg.genes, real.ask()[i].genome)
        # a recipe of another hash after that is refused and counted
        bad = recipe_message_with_hash(real, 3, 12345)
        _, tasks = receiver.on_recipes(bad)
        assert tasks == [] and host.refused_rebuilds == 1 and host.rejected >= 1
    finally:
        host.close()


def recipe_message_with_hash(engine, individual, value):
    from npc_ga.nodes.recipe_wire import recipe_message

    hashes = engine.hashes().copy()
    hashes[individual] = value
    return serialize_message(recipe_message("r1", engine.generation, [(individual, 1)], [], hashes))
