"""Genomes as recipes on the wire (coordinator.genomes_on_wire: recipes): the messages and both ends.

Once per generation the coordinator latches what the generation was bred from, a
ParentPool: the parents' indices in the generation before, their fitness and
growth (or, for generation 0, only that it is drawn from the run seed). Each
genome then goes to its worker as a recipe: its index, attempt and the 64-bit hash
of its genes. A worker rebuilds the whole generation with the engine's own
operators (npc_ga/ga/recipes.py), refuses a genome whose rebuild has another hash,
and simulates the others as if their genes had come in a Genome.

A worker that does not hold the generation before (it joined late, or missed one)
asks for the parents in full (PoolRequest), and the coordinator answers on that
worker's own topic: a generation's genes go to the workers that need them, not to
all. A generation the GA did not breed (the first of a run seeded from a genome
file, CMA-ES) travels in full, and the pool after it carries its parents' genes.
"""

from __future__ import annotations

import array
import time
from collections import OrderedDict

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from npc_ga.config import MAX_RECIPES_PER_MESSAGE
from npc_ga.errors import ConfigError
from npc_ga.ga import rng as keys
from npc_ga.ga.breed import BRED_KIND, RANDOM_KIND
from npc_ga.ga.breed import ParentPool as ParentPoolOf
from npc_ga.ga.recipes import Rebuilder, parents_from_message, parents_of
from npc_ga.nodes import cdr
from npc_ga.nodes.auth import NonceWindow, RunAuth, publish, publish_cdr
from npc_ga.nodes.logs import WARN_EVERY
from npc_ga.nodes.messages import RebuiltGenome
from npc_ga.nodes.qos import (
    GENOME_QOS,
    HOT_PUBLISHER,
    POOL_QOS,
    REQUEST_QOS,
    TOPIC_PARENT_POOLS,
    TOPIC_POOL_REQUESTS,
    valid_worker_name,
    worker_pool_topic,
    worker_recipe_topic,
)
from npc_ga_msgs.msg import ParentPool, PoolRequest, RecipeBatch

ASK_AFTER = 0.3  # s a worker waits for a generation's latched parents before it asks for them in full
ASK_AGAIN = 2.0  # s before it asks again
MAX_AHEAD = 4  # generations of recipes or parents a worker keeps while it cannot rebuild them yet
MAX_WAITING_BATCHES = 1024  # recipe batches of one such generation it keeps


def _u32(values) -> array.array:
    return array.array("I", np.asarray(values, dtype=np.uint32).tobytes())


def send(pub, msg, auth: RunAuth | None, fan_out: bool = False) -> int:
    """Publish `msg` (signed in an authenticated run); return the bytes sent: times the
    subscribers if `fan_out` (DDS sends a sample to each reader of a topic)."""
    data = serialize_message(msg) if auth is None else auth.signed(msg)
    pub.publish(data)
    return len(data) * (max(1, pub.get_subscription_count()) if fan_out else 1)


def pool_message(run_id: str, parents: ParentPoolOf | None, inline: bool) -> ParentPool:
    """Return the ParentPool message of `parents` (None: generation 0, random), with the parents'
    genes if `inline`. Its generation is the children's."""
    msg = ParentPool(run_id=run_id)
    if parents is None:
        msg.generation, msg.kind = 0, RANDOM_KIND
        return msg
    msg.generation, msg.kind, msg.count = int(parents.generation) + 1, BRED_KIND, int(parents.count)
    msg.uniform_length = int(parents.uniform_length)
    msg.indices = _u32(parents.indices)
    msg.genes_appended = _u32(parents.appended)
    msg.fitness = array.array("d", np.asarray(parents.fitness, dtype="<f8").tobytes())
    msg.pool = _u32(parents.pool)
    msg.elite = _u32(parents.elite)
    if inline:
        pop = parents.population
        msg.lengths = _u32(pop.lengths)
        genes = np.ascontiguousarray(pop.genes)
        msg.genes = genes.astype(genes.dtype.newbyteorder("<"), copy=False).tobytes()
    return msg


def recorded_pool(run_id: str, engine) -> bytes | None:
    """Return the serialized ParentPool that a bag of coordinator.record_genomes: recipes holds for
    the engine's current generation, with every genome's hash; None if the GA did not breed it."""
    kind = getattr(engine, "rebuildable", "")
    if kind not in (RANDOM_KIND, BRED_KIND):
        return None
    msg = pool_message(run_id, parents_of(engine) if kind == BRED_KIND else None, inline=False)
    msg.hashes = array.array("Q", engine.hashes().tobytes())
    return serialize_message(msg)


def recipe_message(run_id: str, generation: int, tasks, episodes, hashes: np.ndarray) -> RecipeBatch:
    """Return the RecipeBatch of `tasks` ((individual, attempt) per genome) of `generation`.

    Args:
        episodes: the episode task of each genome, or none.
        hashes: the hash of every genome of the generation (Engine.hashes).
    """
    individuals = [i for i, _ in tasks]
    msg = RecipeBatch(run_id=run_id, generation=int(generation))
    msg.individuals = array.array("I", individuals)
    msg.attempts = array.array("I", [a for _, a in tasks])
    msg.episodes = array.array("I", episodes)
    msg.hashes = array.array("Q", hashes[individuals].tobytes())
    return msg


class RecipeSender:
    """The coordinator's end: latches each generation's parents, sends recipes, answers requests.

    Args:
        node: the coordinator node (its publishers and subscriptions).
        run_id: the run.
        auth: the run's RunAuth, or None in an open run.
    """

    def __init__(self, node, run_id: str, auth: RunAuth | None):
        self.node, self.run_id, self.auth = node, run_id, auth
        self.pool_pub = node.create_publisher(ParentPool, TOPIC_PARENT_POOLS, POOL_QOS)
        self.recipe_pubs: dict = {}
        self.pool_pubs: dict = {}
        node.create_subscription(PoolRequest, TOPIC_POOL_REQUESTS, self.on_request, REQUEST_QOS, raw=True)
        self._nonces = NonceWindow()
        self.generation = -1
        self.active = False  # the current generation travels as recipes
        self._parents: ParentPoolOf | None = None
        self._hashes = None
        self._held_by_workers = False  # workers rebuilt the generation before this one
        self._answered: dict = {}  # worker -> (generation, monotonic s) of its last answer
        self.requests = 0  # requests answered
        self.generations = 0  # generations sent as recipes
        self.bytes = 0  # bytes of parents and recipes sent, each reader's copy counted
        self.refused_requests = 0

    def add_worker(self, name: str) -> None:
        """Create worker `name`'s recipe and parents topics (a valid worker name)."""
        if name not in self.recipe_pubs:
            self.recipe_pubs[name] = self.node.create_publisher(
                RecipeBatch, worker_recipe_topic(name), GENOME_QOS, event_callbacks=HOT_PUBLISHER
            )
            self.pool_pubs[name] = self.node.create_publisher(ParentPool, worker_pool_topic(name), POOL_QOS)

    def matched(self, name: str) -> bool:
        """Return whether worker `name`'s recipe topic has its subscriber (recipes sent before are lost)."""
        pub = self.recipe_pubs.get(name)
        return pub is not None and pub.get_subscription_count() > 0

    def begin(self, engine) -> bool:
        """Start a generation of `engine`; latch its parents; return whether it travels as recipes."""
        self.generation = engine.generation
        kind = getattr(engine, "rebuildable", "")
        if kind == RANDOM_KIND:
            self._parents, inline = None, False
        elif kind == BRED_KIND:
            self._parents, inline = parents_of(engine), not self._held_by_workers
        else:
            self.active = self._held_by_workers = False
            return False
        self._hashes = engine.hashes()
        self.bytes += send(self.pool_pub, pool_message(self.run_id, self._parents, inline), self.auth, fan_out=True)
        self.active = self._held_by_workers = True
        self.generations += 1
        return True

    def send(self, worker: str, individuals: list, attempts: list, episodes: list) -> None:
        """Send worker `worker` the recipes of these individuals of this generation: an attempt
        each, and an episode each (episode tasks) or none."""
        # CDR written directly (cdr.py): a message object for rclpy to convert costs more
        run_id, generation = self.run_id, self.generation
        hashes = self._hashes[individuals]
        self.bytes += publish_cdr(
            self.recipe_pubs[worker],
            lambda nonce: cdr.recipe_batch(run_id, generation, individuals, attempts, episodes, hashes, nonce),
            self.auth,
        )

    def on_request(self, data: bytes) -> None:
        """Answer a worker that asks for this generation's parents in full, on its own topic."""
        if self.auth is not None and not self.auth.verify(data):
            return  # another run's key, or a forgery: the coordinator's authentication counts those
        try:
            msg = deserialize_message(data, PoolRequest)
        except Exception:  # noqa: BLE001 - a bad message must not kill the node
            self.refused_requests += 1
            return
        if msg.run_id != self.run_id:
            return
        if (self.auth is not None and not self._nonces.fresh(msg.worker, msg.nonce)) or not valid_worker_name(
            msg.worker
        ):
            self.refused_requests += 1
            return
        if not self.active or msg.generation != self.generation or msg.worker not in self.pool_pubs:
            return  # a generation already over, not one of recipes, or a worker not heard from yet
        now = time.monotonic()
        last = self._answered.get(msg.worker)
        if last is not None and last[0] == self.generation and now - last[1] < ASK_AGAIN / 2:
            return  # asked again before its answer could arrive
        self._answered[msg.worker] = (self.generation, now)
        self.requests += 1
        self.bytes += send(self.pool_pubs[msg.worker], pool_message(self.run_id, self._parents, inline=True), self.auth)


class RecipeReceiver:
    """A worker's end for one run: rebuilds generations, turns recipes into Genome messages.

    It keeps the last few generations it rebuilt, and rebuilds a generation only once
    recipes of it come: parents latched for a generation far ahead (forged, in an
    open run) make it hold nothing it is not asked for. A recipe whose rebuild has
    another hash makes it rebuild that generation once more from the parents in full,
    asked of its coordinator, before it refuses the recipe.

    Args:
        node: the worker node (publishers, subscriptions, its NodeLog `log`, and the counters
            `rejected` and `refused_rebuilds`).
        config: the run's RunConfig.
        seed: the run seed.
        run_id: the run.
        auth: the run's RunAuth, or None.
    """

    KEEP = 3  # rebuilt generations kept

    def __init__(self, node, config, seed: int, run_id: str, auth: RunAuth | None):
        self.node, self.config, self.run_id, self.auth = node, config, run_id, auth
        self.seed = int(seed)
        self.spec = config.genome
        self.rebuilder = Rebuilder(config.ga, self.spec, seed)
        self.max_genes = config.sim.max_genes
        self._held: OrderedDict = OrderedDict()  # generation -> (Population, hashes, growth seeds)
        self._latched: OrderedDict = OrderedDict()  # children's generation -> ParentPool (None: random), latched
        self._asked_for: OrderedDict = OrderedDict()  # the same, asked for
        self._pending: OrderedDict = OrderedDict()  # generation -> [RecipeBatch] waiting for its rebuild
        self._waiting_since: dict = {}  # generation -> monotonic s its first recipe came
        self._asked: dict = {}  # generation -> monotonic s it was last asked for
        self._doubted: set = set()  # generations rebuilt again from their parents in full after a hash differed
        self._recipe_nonce = 0
        self.asked = 0

    # -- messages in --------------------------------------------------------------------------
    def on_pool(self, data: bytes, asked: bool = False) -> list:
        """Take a ParentPool (latched, or `asked` for on this worker's own topic); return the tasks it makes ready."""
        # no replay check: an old generation's parents are ignored, the current one's change nothing
        msg = self._read(data, ParentPool, None)
        if msg is None or msg.run_id != self.run_id:
            return []
        try:
            parents = parents_from_message(msg, self.spec, self.max_genes)
        except ConfigError as exc:
            self._reject(f"parents of generation {msg.generation}", exc)
            return []
        generation = 0 if parents is None else parents.generation + 1
        if generation in self._held:
            return []
        if generation in self._doubted and not asked:
            return []  # in doubt: only the parents in full that this worker asked for rebuild it
        self._keep(self._asked_for if asked else self._latched, generation, parents)
        return self._release(generation)

    def on_recipes(self, data: bytes) -> tuple[int, list]:
        """Take a RecipeBatch; return (its generation, or -1 if refused; the tasks ready now)."""
        msg = self._read(data, RecipeBatch, "_recipe_nonce")
        if msg is None:
            return -1, []
        n = len(msg.individuals)
        if not 1 <= n <= MAX_RECIPES_PER_MESSAGE or len(msg.attempts) != n or len(msg.hashes) != n:
            fault = ConfigError(
                "RecipeBatch",
                f"{n} individuals, {len(msg.attempts)} attempts, {len(msg.hashes)} hashes",
                f"1 to {MAX_RECIPES_PER_MESSAGE} individuals, one attempt and one hash each",
            )
            self._reject("a recipe batch", fault, count=max(1, n))
            return -1, []
        if len(msg.episodes) not in (0, n):
            fault = ConfigError("RecipeBatch.episodes", f"{len(msg.episodes)} values", f"none, or {n}: one per recipe")
            self._reject("a recipe batch", fault, count=n)
            return -1, []
        if msg.run_id != self.run_id:
            fault = ConfigError("RecipeBatch.run_id", msg.run_id[:40], f"the current run {self.run_id!r}")
            self._reject(f"{n} recipes", fault, count=n)
            return -1, []
        if msg.generation in self._held:
            return msg.generation, self._tasks(msg)
        self._waiting_since.setdefault(msg.generation, time.monotonic())
        self._keep(self._pending, msg.generation, msg, append=True)
        return msg.generation, self._release(msg.generation)

    def ask(self, request_pub, worker: str) -> None:
        """Ask for the parents in full of each generation whose recipes wait too long (a timer's call)."""
        now = time.monotonic()
        for generation, since in list(self._waiting_since.items()):
            if generation in self._held or generation not in self._pending:
                self._waiting_since.pop(generation)
                continue
            if generation not in self._latched and now - since < ASK_AFTER:
                continue  # its latched parents may still be on their way
            if now - self._asked.get(generation, -ASK_AGAIN) < ASK_AGAIN:
                continue
            self._asked[generation] = now
            self.asked += 1
            publish(request_pub, PoolRequest(run_id=self.run_id, worker=worker, generation=generation), self.auth)

    # -- internals ----------------------------------------------------------------------------
    def _release(self, generation: int) -> list:
        """Rebuild `generation` if recipes of it wait and its parents allow; return the tasks then ready."""
        if generation not in self._pending or not self._rebuild(generation):
            return []
        tasks = []
        batches = self._pending.pop(generation)
        for k, msg in enumerate(batches):
            if generation not in self._held:  # in doubt now: the rest wait for its rebuild
                self._pending[generation] = self._pending.get(generation, []) + batches[k:]
                break
            tasks += self._tasks(msg)
        return tasks

    def _rebuild(self, generation: int) -> bool:
        """Rebuild `generation` from the parents known (those asked for first); return whether it is held."""
        if generation in self._held:
            return True
        for store in (self._asked_for, self._latched):
            if generation not in store:
                continue
            parents = store[generation]
            try:
                if parents is None:
                    self.rebuilder.random()
                elif parents.population is not None:
                    self.rebuilder.breed(parents)
                elif generation - 1 in self._held:
                    pop, hashes, _ = self._held[generation - 1]
                    self.rebuilder.hold(generation - 1, pop, hashes)
                    self.rebuilder.breed(parents)
                else:
                    continue
            except ConfigError as exc:
                store.pop(generation)
                self._reject(f"parents of generation {generation}", exc)
                continue
            seeds = keys.growth_seeds(self.seed, generation, self.rebuilder.population.count).tolist()
            self._keep(self._held, generation, (self.rebuilder.population, self.rebuilder.hashes, seeds))
            self._waiting_since.pop(generation, None)
            return True
        return False

    def _tasks(self, msg: RecipeBatch) -> list:
        """Return the (Genome, episode or None) of each recipe whose rebuild has its hash."""
        node = self.node
        pop, hashes, seeds = self._held[msg.generation]
        episodes = list(msg.episodes) or [None] * len(msg.individuals)
        out, differ = [], []
        genomes = pop.genomes()  # views, made at once
        run_id, generation, name = self.run_id, msg.generation, node.worker_name
        for individual, attempt, expected, episode in zip(msg.individuals, msg.attempts, msg.hashes, episodes):
            if individual >= pop.count or int(hashes[individual]) != expected:
                differ.append((individual, attempt, expected, episode))
                continue
            genes = np.ascontiguousarray(genomes[individual], dtype=np.float32)
            seed = int(seeds[individual]) & cdr.UINT64_MAX
            out.append((RebuiltGenome(run_id, generation, individual, name, attempt, seed, genes), episode))
        if differ and msg.generation not in self._doubted:
            # The generation held may be the wrong one (its latched parents forged, say): rebuild it
            # once from the parents in full, asked of the coordinator, and check these recipes again.
            self._doubted.add(msg.generation)
            again = RecipeBatch(run_id=msg.run_id, generation=msg.generation)
            again.individuals = [d[0] for d in differ]
            again.attempts = [d[1] for d in differ]
            again.hashes = [d[2] for d in differ]
            again.episodes = [d[3] for d in differ] if len(msg.episodes) else []
            for store in (self._held, self._latched, self._asked_for):
                store.pop(msg.generation, None)
            self._keep(self._pending, msg.generation, again, append=True)
            self._waiting_since[msg.generation] = time.monotonic() - ASK_AFTER
            self._asked.pop(msg.generation, None)
            return out
        if differ:
            node.refused_rebuilds += len(differ)
            self._reject(
                f"recipe of gen {msg.generation} ind {differ[0][0]}",
                ConfigError("RecipeBatch.hashes", "the hash sent", "the hash of the genome rebuilt here"),
                count=len(differ),
            )
        return out

    def _keep(self, store: OrderedDict, generation: int, item, append: bool = False) -> None:
        """Put `item` under `generation` in `store` (appended to its list if `append`), keeping the newest few."""
        if append:
            batches = store.setdefault(generation, [])
            if len(batches) >= MAX_WAITING_BATCHES:
                self._reject(
                    f"{len(item.individuals)} recipes of gen {generation}",
                    f"{MAX_WAITING_BATCHES} batches of it wait for its parents already",
                    count=len(item.individuals),
                )
                return
            batches.append(item)
        else:
            store[generation] = item
        store.move_to_end(generation)
        limit = self.KEEP if store is self._held else MAX_AHEAD
        while len(store) > limit:
            store.popitem(last=False)

    def _read(self, data: bytes, msgtype, nonce_attr: str | None):
        """Return `data` deserialized, or None if refused (counted): a bad HMAC, replayed, or malformed."""
        if self.auth is not None and not self.auth.verify(data):
            self._reject(f"a {msgtype.__name__}", "without the current run's HMAC")
            return None
        try:
            msg = deserialize_message(data, msgtype)
        except Exception as exc:  # noqa: BLE001 - a bad message must not kill the node
            self._reject(f"a {msgtype.__name__}", f"it does not deserialize: {exc}")
            return None
        if self.auth is not None and nonce_attr is not None:
            if msg.nonce <= getattr(self, nonce_attr):
                self._reject(f"a {msgtype.__name__}", "replayed")
                return None
            setattr(self, nonce_attr, msg.nonce)
        return msg

    def _reject(self, what: str, why, count: int = 1) -> None:
        self.node.rejected += count
        self.node.log.warning(f"rejected {what}: {why}", every=WARN_EVERY)
