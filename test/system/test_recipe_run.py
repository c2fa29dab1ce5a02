"""Genomes as recipes over DDS (coordinator.genomes_on_wire: recipes): the same run as full genomes."""

from __future__ import annotations

import contextlib
import re
import threading

import numpy as np
import pytest

from .runs import (
    SMALL,
    TIMING_FIELDS,
    Peer,
    assert_same_outcome,
    generations_logged,
    local_outcome,
    outcome,
    private_domain,
    run_evolution,
    run_flooded,
    start_run,
    wait_coordinator,
)

# recipes on the wire and in the bag
RECIPES = {**SMALL, "coordinator": {**SMALL["coordinator"], "genomes_on_wire": "recipes", "record_genomes": "recipes"}}
WORKER_END = re.compile(r"evaluated (\d+) tasks, rejected (\d+) messages \((\d+) recipes of another hash\)")
RECIPES_END = re.compile(r"recipes: (\d+) generations sent as recipes, (\d+) requests for parents in full answered")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """SMALL with full genomes on one worker."""
    return outcome(run_evolution(tmp_path_factory.mktemp("full"), workers=1))


def worker_end(log_dir, name: str) -> tuple:
    """Return (evaluated, rejected, recipes refused) from a worker's last log line."""
    found = WORKER_END.findall((log_dir / f"{name}.log").read_text())
    assert found, f"{name} did not log its end"
    return tuple(int(x) for x in found[-1])


def recipes_end(log_dir) -> tuple:
    found = RECIPES_END.findall((log_dir / "coordinator.log").read_text())
    assert found, "the coordinator did not log its recipes"
    return tuple(int(x) for x in found[-1])


def assert_is_the_local_run(config: dict, bag) -> None:
    """Assert the bag's run is the in-process run of `config`: every genome and answer."""
    local = local_outcome(config)
    got = outcome(bag)
    assert local["fitness"] == got["fitness"]
    for g, genomes in local["genomes"].items():
        assert all(np.array_equal(a, b) for a, b in zip(genomes, got["genomes"][g], strict=True))


@pytest.mark.parametrize("record", ["full", "recipes"])
def test_a_recipe_run_equals_the_full_run(reference, tmp_path, record):
    config = {**RECIPES, "coordinator": {**RECIPES["coordinator"], "record_genomes": record}}
    procs, bag, _ = start_run(tmp_path, workers=2, config=config)
    with procs:
        assert wait_coordinator(procs) == 0
    assert_same_outcome(reference, outcome(bag))
    # every generation went as recipes, and both workers rebuilt them all faithfully
    assert recipes_end(procs.log_dir)[0] == SMALL["ga"]["max_generations"]
    ends = [worker_end(procs.log_dir, w) for w in ("w1", "w2")]
    assert all(refused == 0 and rejected == 0 for _, rejected, refused in ends)
    assert sum(evaluated for evaluated, _, _ in ends) >= SMALL["ga"]["population_size"] * 4


def test_a_worker_that_joins_mid_run_asks_for_the_parents_and_changes_nothing(tmp_path):
    # paced (time_scale changes nothing else), so that the run is still going when w2 joins
    config = {
        **RECIPES,
        "ga": {**RECIPES["ga"], "max_generations": 8},
        "coordinator": {**RECIPES["coordinator"], "time_scale": 5.0},
    }
    procs, bag, _ = start_run(tmp_path, workers=1, config=config)
    with procs:
        log = procs.log_dir / "coordinator.log"
        deadline = threading.Event()
        for _ in range(600):
            if generations_logged(log) >= 2 or procs.coordinator.poll() is not None:
                break
            deadline.wait(0.1)
        assert 2 <= generations_logged(log) < 7, "the run was not mid-way when w2 came"
        procs.start_worker("w2")
        assert wait_coordinator(procs, timeout=240) == 0
    evaluated, rejected, refused = worker_end(procs.log_dir, "w2")
    assert evaluated > 0 and refused == 0 and rejected == 0
    assert recipes_end(procs.log_dir)[1] >= 1  # w2 held no generation before: it asked
    assert_is_the_local_run(config, bag)


class RecipeForger(Peer):
    """Sends w1 recipes of the live run whose hashes are wrong: genomes it must never simulate."""

    def __init__(self, domain: int, run_id: str):
        from npc_ga.nodes.qos import GENOME_QOS, worker_recipe_topic
        from npc_ga_msgs.msg import RecipeBatch

        super().__init__(domain, "recipe_forger")
        self.RecipeBatch, self.run_id, self.sent = RecipeBatch, run_id, 0
        self.pub = self.node.create_publisher(RecipeBatch, worker_recipe_topic("w1"), GENOME_QOS)

    def forge(self, generation: int) -> None:
        n = SMALL["ga"]["population_size"]
        self.pub.publish(
            self.RecipeBatch(
                run_id=self.run_id,
                generation=generation,
                individuals=list(range(n)),
                attempts=[0] * n,
                hashes=[12345 + i for i in range(n)],
            )
        )
        self.sent += n


def test_recipes_whose_hash_differs_are_refused_and_change_nothing(tmp_path):
    domain, run_id = private_domain(), "recipeforge"
    # paced (time_scale changes nothing else): the flood meets the run for several seconds
    config = {**RECIPES, "coordinator": {**RECIPES["coordinator"], "time_scale": 5.0}}
    forger = RecipeForger(domain, run_id)

    def send():
        for g in range(SMALL["ga"]["max_generations"]):
            forger.forge(g)

    try:
        procs, bag = run_flooded(
            tmp_path, config, domain, run_id, 1, send, 0.05, lambda: forger.pub.get_subscription_count() >= 1
        )
    finally:
        forger.close()
    _, rejected, refused = worker_end(procs.log_dir, "w1")
    assert refused > 0 and rejected >= refused
    assert "rejected recipe of gen" in (procs.log_dir / "w1.log").read_text()
    assert_is_the_local_run(config, bag)


def test_a_resumed_recipe_run_latches_its_first_parents_in_full_and_changes_nothing(tmp_path):
    import os
    import signal

    from npc_ga.record import BagReader

    config = {**RECIPES, "ga": {**RECIPES["ga"], "max_generations": 10}}
    procs, first_bag, _ = start_run(tmp_path, workers=2, config=config, name="killed")
    with procs:
        log = procs.log_dir / "coordinator.log"
        for _ in range(6000):
            if generations_logged(log) >= 3:
                break
            threading.Event().wait(0.005)
        os.killpg(procs.coordinator.pid, signal.SIGKILL)
        procs.coordinator.wait(timeout=10)
    done = len(BagReader(first_bag).complete_generations())
    assert 3 <= done < 10, "the kill came too late to test resume"
    resume = {**config, "coordinator": {**config["coordinator"], "resume_bag": str(first_bag)}}
    procs, bag, _ = start_run(tmp_path, workers=2, config=resume, name="resumed")
    with procs:
        assert wait_coordinator(procs) == 0
    # resume replays the engine, so every generation left goes as recipes; the workers hold
    # none of the first run's, so the first latched pool carries its parents' genes
    assert recipes_end(procs.log_dir)[0] == 10 - done
    assert all(worker_end(procs.log_dir, w)[1:] == (0, 0) for w in ("w1", "w2"))
    assert_is_the_local_run(config, bag)


def test_a_run_seeded_from_a_genome_file_sends_generation_0_in_full_and_changes_nothing(tmp_path):
    import subprocess
    import sys

    (tmp_path / "first").mkdir()
    first = run_evolution(tmp_path / "first", workers=1, config=RECIPES)
    genome = tmp_path / "best.json"
    subprocess.run(
        [sys.executable, "-m", "npc_ga.cli", "export", str(first), "--best", "-o", str(genome)], check=True, timeout=120
    )
    config = {**RECIPES, "coordinator": {**RECIPES["coordinator"], "initial_genome": str(genome)}}
    (tmp_path / "seeded").mkdir()
    procs, bag, _ = start_run(tmp_path / "seeded", workers=2, config=config)
    with procs:
        assert wait_coordinator(procs) == 0
    # generation 0 is the file's genome and mutated copies: it goes in full, the rest as recipes
    assert recipes_end(procs.log_dir)[0] == SMALL["ga"]["max_generations"] - 1
    assert all(worker_end(procs.log_dir, w)[1:] == (0, 0) for w in ("w1", "w2"))
    assert_is_the_local_run(config, bag)


def test_a_bag_of_recipes_reads_as_the_bag_of_full_genomes(tmp_path):
    import csv
    import json
    import subprocess
    import sys

    from npc_ga.record import BagReader

    full = run_evolution(tmp_path, workers=1, config=SMALL, name="full")
    recipes = run_evolution(tmp_path, workers=1, config=RECIPES, name="recipes")
    a, b = BagReader(full), BagReader(recipes)
    assert b.counts["/npc_ga/genomes"] == 0 and b.counts["/npc_ga/parent_pools"] == SMALL["ga"]["max_generations"]
    for g in reversed(a.complete_generations()):  # backwards: each read rebuilds its chain anew
        for x, y in zip(a.generation(g).genomes, b.generation(g).genomes, strict=True):
            assert x.keys() == y.keys()
            for key in x:
                if key != "run_id":
                    assert np.array_equal(x[key], y[key]), (g, x["individual"], key)
    best_a, best_b = a.individual(best=True), b.individual(best=True)
    assert (best_a.generation, best_a.individual) == (best_b.generation, best_b.individual)
    assert np.array_equal(best_a.genome["forces"], best_b.genome["forces"])
    size = {p.name: sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) for p in (full, recipes)}
    assert size[recipes.name] < size[full.name]
    # the report and the exported genome of the two bags are the same (but for the run id)
    out = {}
    for bag in (full, recipes):
        table, genome = tmp_path / f"{bag.name}.csv", tmp_path / f"{bag.name}.json"
        for args in (("report", str(bag), "--csv", str(table)), ("export", str(bag), "--best", "-o", str(genome))):
            subprocess.run([sys.executable, "-m", "npc_ga.cli", *args], check=True, timeout=120, capture_output=True)
        exported = json.loads(genome.read_text())
        exported.pop("run_id")
        exported.pop("config_json")  # the same config, with each run's bag path
        rows = [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in csv.DictReader(table.open())]
        out[bag.name] = (rows, exported)
    assert out[full.name] == out[recipes.name]


def test_a_recipe_bag_whose_hashes_differ_is_refused_naming_the_generation(tmp_path):
    from npc_ga.record import BagError, BagReader
    from npc_ga.record.msgtypes import decode, encode
    from npc_ga.record.topics import TOPIC_PARENT_POOLS, TYPE_PARENT_POOL
    from npc_ga.record.writer import BagWriter

    source = run_evolution(tmp_path, workers=1, config=RECIPES, name="recipes")
    forged = tmp_path / "forged"
    with BagReader(source) as reader, BagWriter(forged) as writer:
        for topic, _, t, data in reader.messages():
            if topic == TOPIC_PARENT_POOLS:
                pool = decode(data, TYPE_PARENT_POOL)
                if pool["generation"] == 2:
                    pool["hashes"] = pool["hashes"].copy()
                    pool["hashes"][5] ^= np.uint64(1)
                    data = encode(pool, TYPE_PARENT_POOL)
            writer.write(topic, data, t)
            if topic == "/npc_ga/generations":
                writer.end_generation()
    reader = BagReader(forged)
    assert len(reader.generation(1).genomes) == SMALL["ga"]["population_size"]
    with pytest.raises(BagError, match=r"generation 2 is corrupt: the genomes of generation 2 rebuilt .*\(genome 5\)"):
        reader.generation(2)


class PoolForger(Peer):
    """Latches parents of another run's engine under the live run's id: wrong generations to rebuild."""

    def __init__(self, domain: int, run_id: str):
        from npc_ga.config import RunConfig
        from npc_ga.ga import make_engine
        from npc_ga.ga.recipes import parents_of
        from npc_ga.nodes.qos import POOL_QOS, TOPIC_PARENT_POOLS
        from npc_ga.nodes.recipe_wire import pool_message
        from npc_ga_msgs.msg import ParentPool

        super().__init__(domain, "pool_forger")
        self.pub = self.node.create_publisher(ParentPool, TOPIC_PARENT_POOLS, POOL_QOS)
        config = RunConfig.from_dict(RECIPES)
        other = make_engine(config.ga, config.genome, seed=99)
        self.pools = []
        for _ in range(SMALL["ga"]["max_generations"] - 1):
            other.tell(list(range(SMALL["ga"]["population_size"])))
            self.pools.append(pool_message(run_id, parents_of(other), inline=True))
        self.sent = 0

    def forge(self) -> None:
        for msg in self.pools:
            self.pub.publish(msg)
            self.sent += 1


def test_forged_latched_parents_are_caught_by_the_hashes_and_change_nothing(tmp_path):
    domain, run_id = private_domain(), "poolforge"
    config = {**RECIPES, "coordinator": {**RECIPES["coordinator"], "time_scale": 5.0}}
    forger = PoolForger(domain, run_id)
    try:
        procs, bag = run_flooded(
            tmp_path, config, domain, run_id, 2, forger.forge, 0.02, lambda: forger.pub.get_subscription_count() >= 2
        )
    finally:
        forger.close()
    assert forger.sent > 100
    # Whether a worker ever rebuilt from forged parents depends on the order its executor takes
    # the latched pool and the first recipes in; test_recipe_wire.py drives that path itself.
    assert all(worker_end(procs.log_dir, w)[2] == 0 for w in ("w1", "w2"))
    assert_is_the_local_run(config, bag)


def test_recipes_go_in_batches_larger_than_genome_batches_and_change_nothing(tmp_path):
    # The null backend answers in microseconds: the window and batches that fast episodes need.
    config = {
        **RECIPES,
        "sim": {**RECIPES["sim"], "backend": "null"},
        "ga": {**RECIPES["ga"], "population_size": 400, "max_generations": 3},
        "coordinator": {**RECIPES["coordinator"], "in_flight_per_worker": 512, "batch_size": 256},
    }
    procs, bag, _ = start_run(tmp_path, workers=2, config=config)
    with procs:
        assert wait_coordinator(procs) == 0
    assert_is_the_local_run(config, bag)
    ends = [worker_end(procs.log_dir, w) for w in ("w1", "w2")]
    assert all(refused == 0 and rejected == 0 for _, rejected, refused in ends)


class RecipeStandIn(Peer):
    """A node in this test process that latches generation 0 of a recipe run as random, announces
    the run (`announce`), and sends worker w1 recipes and revocations of it."""

    def __init__(self, domain: int, run_id: str, config: dict):
        from npc_ga.config import RunConfig
        from npc_ga.local import new_engine
        from npc_ga.nodes.qos import (
            GENOME_QOS,
            POOL_QOS,
            REQUEST_QOS,
            RESULTS_QOS,
            RUN_QOS,
            STATUS_QOS,
            TOPIC_EVALUATION_BATCHES,
            TOPIC_PARENT_POOLS,
            TOPIC_POOL_REQUESTS,
            TOPIC_RUN,
            TOPIC_WORKERS,
            worker_genome_topic,
            worker_recipe_topic,
        )
        from npc_ga.nodes.recipe_wire import pool_message, recipe_message
        from npc_ga_msgs.msg import (
            EvaluationBatch,
            GenomeBatch,
            ParentPool,
            PoolRequest,
            RecipeBatch,
            RunDescription,
            WorkerStatus,
        )

        super().__init__(domain, "recipe_stand_in")
        self.config = RunConfig.from_dict(config)
        self.run_id, self.GenomeBatch, self.RunDescription = run_id, GenomeBatch, RunDescription
        engine = new_engine(self.config)
        engine.ask()
        hashes = engine.hashes()  # generation 0's, as the coordinator sends them
        self.recipes = lambda tasks: recipe_message(run_id, 0, tasks, [], hashes)
        self.answers: list[tuple[int, int, int]] = []  # (generation, individual, attempt)
        self.requests = 0  # the worker's requests for parents in full (never answered here)
        self.status = None
        node = self.node
        node.create_subscription(
            EvaluationBatch,
            TOPIC_EVALUATION_BATCHES,
            lambda b: self.answers.extend((e.generation, e.individual, e.attempt) for e in b.evaluations),
            RESULTS_QOS,
        )
        node.create_subscription(WorkerStatus, TOPIC_WORKERS, self._on_status, STATUS_QOS)
        node.create_subscription(PoolRequest, TOPIC_POOL_REQUESTS, self._on_request, REQUEST_QOS)
        self.genome_pub = node.create_publisher(GenomeBatch, worker_genome_topic("w1"), GENOME_QOS)
        self.recipe_pub = node.create_publisher(RecipeBatch, worker_recipe_topic("w1"), GENOME_QOS)
        self.pool_pub = node.create_publisher(ParentPool, TOPIC_PARENT_POOLS, POOL_QOS)
        self.pool_pub.publish(pool_message(run_id, None, False))
        self.run_pub = node.create_publisher(RunDescription, TOPIC_RUN, RUN_QOS)

    def announce(self) -> None:
        cfg = self.config
        run = self.RunDescription(
            run_id=self.run_id,
            seed=cfg.seed,
            config_json=cfg.to_json(),
            body_count=cfg.genome.bodies,
            gene_size=cfg.genome.size,
        )
        self.run_pub.publish(run)

    def _on_status(self, msg):
        if msg.run_id == self.run_id:
            self.status = msg

    def _on_request(self, msg):
        if msg.run_id == self.run_id:
            self.requests += 1

    def start_worker(self, procs) -> None:
        """Start w1 for this run; announce the run once w1 has the latched parents, so they come first."""
        procs.start_worker("w1", run_id=self.run_id)
        assert self.spin_until(lambda: self.pool_pub.get_subscription_count() > 0, 60), "w1 never started"
        self.spin_until(lambda: False, 0.5)
        self.announce()
        assert self.spin_until(
            lambda: (
                self.status is not None
                and self.genome_pub.get_subscription_count() > 0
                and self.recipe_pub.get_subscription_count() > 0
            ),
            60,
        ), "the worker never took up the run"


@contextlib.contextmanager
def recipe_stand_in(tmp_path, monkeypatch, run_id: str):
    """Yield (a RecipeStandIn of RECIPES, worker w1's processes) once w1 has taken up its run."""
    from npc_ga.launcher import RunProcesses, ros_env

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = private_domain()
    coordinator = RecipeStandIn(domain, run_id, RECIPES)
    try:
        with RunProcesses(env=ros_env(domain), log_dir=tmp_path / "logs") as procs:
            coordinator.start_worker(procs)
            yield coordinator, procs
    finally:
        coordinator.close()


def test_a_worker_keeps_the_latched_parents_that_come_before_its_run(tmp_path, monkeypatch):
    """Parents and run description are both latched, on two topics: either may come first."""
    with recipe_stand_in(tmp_path, monkeypatch, "earlypool01") as (coordinator, _):
        coordinator.recipe_pub.publish(coordinator.recipes([(0, 0), (1, 0)]))
        assert coordinator.spin_until(lambda: len(coordinator.answers) == 2, 30), coordinator.answers
        # rebuilt from the parents it kept: it never had to ask for them in full
        assert sorted(coordinator.answers) == [(0, 0, 0), (0, 1, 0)] and coordinator.requests == 0


def test_a_revocation_that_overtakes_a_new_workers_first_recipes_is_kept_not_refused(tmp_path, monkeypatch):
    """Recipes and revocations travel on two topics: a worker that has just joined may get the
    revocation of a task before the task's recipe, with no generation held yet to judge it by."""
    from npc_ga_msgs.msg import GenomeRef

    run_id = "overtaken01"
    with recipe_stand_in(tmp_path, monkeypatch, run_id) as (coordinator, procs):
        revoked = [GenomeRef(run_id=run_id, generation=0, individual=0, attempt=0)]
        coordinator.genome_pub.publish(coordinator.GenomeBatch(revoked=revoked))
        coordinator.spin_until(lambda: False, 1.0)  # the worker takes it before any recipe
        coordinator.recipe_pub.publish(coordinator.recipes([(0, 0), (1, 0)]))
        assert coordinator.spin_until(lambda: (0, 1, 0) in coordinator.answers, 30), coordinator.answers
        heard = coordinator.status.evaluated
        coordinator.spin_until(lambda: coordinator.status.evaluated > heard, 5)  # a heartbeat after the answer
        assert coordinator.answers == [(0, 1, 0)]  # individual 0 was revoked: skipped
        assert coordinator.status.rejected == 0
        assert procs.workers["w1"].poll() is None
