"""Worker node: simulates the genomes sent to it in DART and publishes their fitness.

It configures its simulator from the run description the coordinator latches, not
from a config of its own, so that every worker of a run simulates the same
physics. A bad message (wrong sizes, NaN, another run) is logged, counted and
dropped; the node never dies of one.

Runs may share a domain. A worker serves the run it joined (or the one its
`run_id` parameter names) until that run stops or its coordinator is gone; the
descriptions of other runs wait until then. Its coordinator is the one publisher
of this worker's genome topic: a coordinator creates it only for workers of its
own run.
"""

from __future__ import annotations

import os
import re
import socket
import threading
import time
from collections import deque

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.task import Future

from npc_ga.affinity import pin_process
from npc_ga.config import MAX_GENOMES_PER_MESSAGE, MAX_RECIPES_PER_MESSAGE, RunConfig
from npc_ga.errors import ConfigError
from npc_ga.nodes import cdr
from npc_ga.nodes.auth import RunAuth, load_secret, publish, publish_cdr
from npc_ga.nodes.lifecycle import make_read_only, parameter_services, refuse_parameter_changes, run_node
from npc_ga.nodes.logs import WARN_EVERY, NodeLog
from npc_ga.nodes.messages import evaluation_fields, genome_from_msg
from npc_ga.nodes.qos import (
    GENOME_QOS,
    HOT_PUBLISHER,
    HOT_SUBSCRIPTION,
    POOL_QOS,
    REQUEST_QOS,
    RESULTS_QOS,
    RUN_QOS,
    STATUS_QOS,
    TOPIC_EVALUATION_BATCHES,
    TOPIC_GENERATIONS,
    TOPIC_PARENT_POOLS,
    TOPIC_POOL_REQUESTS,
    TOPIC_RUN,
    TOPIC_WORKERS,
    valid_worker_name,
    worker_genome_topic,
    worker_pool_topic,
    worker_recipe_topic,
)
from npc_ga.nodes.recipe_wire import RecipeReceiver
from npc_ga_msgs.msg import (
    EvaluationBatch,
    GenerationSummary,
    Genome,
    GenomeBatch,
    ParentPool,
    PoolRequest,
    RecipeBatch,
    RunDescription,
    WorkerStatus,
)

MAX_TAKE = 64  # batches taken between two tasks, the rest on the next task or callback
MAX_REVOKED = 4096  # revocations kept per generation: the coordinator moves a few genomes at a tail
MAX_WAITING_RUNS = 16  # descriptions of other runs kept while one is served
JOIN_GRACE = 5.0  # s a new run's coordinator has to appear on this worker's genome topic
# Answers of less work than this (CPU time, or paced wall time) wait for the rest of
# their batch: one message per answer would then cost the coordinator more than the
# episodes cost the worker. CPU time, not wall time: a worker that shares its core
# with the coordinator is preempted by it, and would answer each genome alone.
ANSWER_AT_ONCE_AFTER = 0.002  # s
# Between two tasks, the batches that came meanwhile are taken once this much work
# (the same clock) has passed: after every episode of the simulators, a fraction of
# an early answer's wait, and rarely between tasks of microseconds (sim.backend null).
TAKE_EVERY = 0.0005  # s
# The genomes a worker asks to have in flight, by default: enough for this long of its
# recent tasks, so that the next ones are already here when it finishes (a few
# round trips), and no more, so that a generation's tail stays short.
ADAPTIVE_WINDOW = 0.05  # s
MIN_CAPACITY = 16


# what `ros2 param describe` says of each of the worker's parameters
WORKER_PARAMETERS = {
    "worker_name": "this worker's name on the run's topics (default: host and pid)",
    "capacity": "genomes this worker wants in flight (0: adaptive, from the times of its recent tasks)",
    "cpu": "the CPU this worker runs on (-1: the scheduler's choice)",
    "exit_when_run_ends": "exit with 0 when the run served ends, instead of waiting for the next run",
    "run_id": "serve only the run of this id ('': the first run announced)",
}


def adaptive_capacity(task_seconds: list) -> int:
    """Return how many genomes to ask for in flight: ADAPTIVE_WINDOW s of tasks that take
    `task_seconds` each (recent ones), from MIN_CAPACITY to MAX_RECIPES_PER_MESSAGE."""
    if not task_seconds:
        return MIN_CAPACITY
    per_task = sum(task_seconds) / len(task_seconds)
    wanted = ADAPTIVE_WINDOW / per_task if per_task > 0 else MAX_RECIPES_PER_MESSAGE
    return int(min(MAX_RECIPES_PER_MESSAGE, max(MIN_CAPACITY, round(wanted))))


def default_worker_name() -> str:
    """Return a name unique on the network: host and process id."""
    # ASCII letters and digits only, single underscores between: a valid topic token
    host = "_".join(part for part in re.split(r"[^A-Za-z0-9]+", socket.gethostname()) if part) or "host"
    return f"w_{host}_{os.getpid()}"


class WorkerNode(Node):
    """Evaluates genomes of the current run, one at a time, in arrival order."""

    def __init__(self, context=None):
        super().__init__(
            "npc_ga_worker_" + str(os.getpid()), context=context, start_parameter_services=parameter_services()
        )
        self.log = NodeLog(self.get_logger())
        name = self.declare_parameter("worker_name", "").value or default_worker_name()
        if not valid_worker_name(name):
            raise ConfigError(
                "worker_name",
                name,
                "ASCII letters, digits and single '_', starting with a letter, at most 64 characters",
            )
        self.worker_name = name
        # 0: as many as ADAPTIVE_WINDOW s of this worker's recent tasks (at least MIN_CAPACITY)
        self.capacity = int(self.declare_parameter("capacity", 0).value)
        if not 0 <= self.capacity <= MAX_RECIPES_PER_MESSAGE:
            raise ConfigError(
                "capacity", self.capacity, f"0 (adaptive) or an integer in [1, {MAX_RECIPES_PER_MESSAGE}]"
            )
        # -1: the scheduler's choice; else the CPU this worker (all its threads) runs on.
        self.cpu = self.declare_parameter("cpu", -1).value
        if self.cpu != -1:
            pin_process(self.cpu)
        # Serve one run only: under a launcher that ends when the coordinator does.
        self.exit_when_run_ends = bool(self.declare_parameter("exit_when_run_ends", False).value)
        # '' = join the first run announced; else only the run of this id.
        # (any type: a run id of hex digits alone arrives from a parameter file as an integer)
        self.only_run = str(self.declare_parameter("run_id", "", ParameterDescriptor(dynamic_typing=True)).value)
        self.finished = Future()  # done once the run served has ended (exit_when_run_ends only)
        self._coordinator_seen = False  # the current run's coordinator was seen on this worker's genome topic
        self._configured_at = 0.0  # monotonic time the current run was configured
        self._waiting_runs: dict = {}  # run id -> the latest description of a run not served yet
        self._stopped_runs: set = set()  # runs that reported their stop and whose coordinator went: never joined again
        refuse_parameter_changes(self)
        make_read_only(self, WORKER_PARAMETERS)
        self._secret = load_secret()
        self.auth = None  # the current run's RunAuth, in an authenticated run
        self.auth_seconds = 0.0  # CPU time computing HMACs for the runs before it
        self._genome_nonce = 0  # the newest genome batch nonce accepted in the current run
        self.run_id = ""
        self.config: RunConfig | None = None
        self.simulator = None
        self.evaluated = 0
        self.rejected = 0
        self.refused_rebuilds = 0  # of `rejected`: recipes whose rebuild here had another hash
        self.recipes: RecipeReceiver | None = None  # the current run's, if its genomes travel as recipes
        self._recent = deque(maxlen=50)  # wall-clock ends of recent episodes, for throughput
        self._task_seconds = deque(maxlen=50)  # how long recent tasks took here, for the adaptive capacity
        self._busy = False

        self.eval_pub = self.create_publisher(
            EvaluationBatch, TOPIC_EVALUATION_BATCHES, RESULTS_QOS, event_callbacks=HOT_PUBLISHER
        )
        self.status_pub = self.create_publisher(WorkerStatus, TOPIC_WORKERS, STATUS_QOS)
        # raw, as every subscription of the worker: bytes that are no message are refused through
        # the node's logger, never printed by the C layer beneath rclpy
        self.create_subscription(RunDescription, TOPIC_RUN, self.on_run_bytes, RUN_QOS, raw=True)
        # raw: bytes that are no GenomeBatch are counted as rejected, not lost inside rclpy
        self.genome_sub = self.create_subscription(
            GenomeBatch,
            worker_genome_topic(name),
            self.on_batch,
            GENOME_QOS,
            event_callbacks=HOT_SUBSCRIPTION,
            raw=True,
        )
        # coordinator.genomes_on_wire: recipes (nodes/recipe_wire.py)
        self.recipe_sub = self.create_subscription(
            RecipeBatch,
            worker_recipe_topic(name),
            self.on_recipes,
            GENOME_QOS,
            event_callbacks=HOT_SUBSCRIPTION,
            raw=True,
        )
        self._early_pool: bytes | None = None  # latched parents that came before the run description
        self.create_subscription(ParentPool, TOPIC_PARENT_POOLS, self.on_pool, POOL_QOS, raw=True)
        self.create_subscription(ParentPool, worker_pool_topic(name), self.on_asked_pool, POOL_QOS, raw=True)
        self.request_pub = self.create_publisher(PoolRequest, TOPIC_POOL_REQUESTS, REQUEST_QOS)
        self.create_timer(0.1, self._ask_for_parents)
        self._queue: deque = deque()  # genome batches received, in arrival order
        # what on_batch left queued goes on from this timer, started only then
        self._more = self.create_timer(0.001, self._drain_more)
        self._more.cancel()
        self._newest = -1  # newest generation of the current run seen in a genome
        self._finished = -1  # newest generation of the current run whose summary came
        self._stop_reported = ""  # the stop reason of the current run's last summary, once it came
        self._stop_reported_at = self._last_genome_at = 0.0  # monotonic s
        self._revoked: set = set()  # (generation, individual, attempt) taken back by the coordinator
        self._parked: list = []  # revocations that came before any genome of the run (recipe runs)
        self.skipped = 0
        # Heartbeats come from a thread of their own: an episode paced at real time
        # (coordinator.time_scale) takes seconds, and a worker busy that long must
        # not look dead to the coordinator.
        self.heartbeat_period = 0.5
        self._stopping = threading.Event()  # set when the node is to stop: ends episodes and heartbeats
        self._heartbeat = threading.Thread(target=self._heartbeat_loop, name="heartbeat", daemon=True)
        self._heartbeat.start()
        self.create_subscription(GenerationSummary, TOPIC_GENERATIONS, self.on_summary_bytes, RESULTS_QOS, raw=True)
        self.create_timer(1.0, self.check_coordinator)
        self.log.info(f"worker {name} waiting for a run on {TOPIC_RUN}")

    def _message(self, data: bytes, msgtype):
        """Return `data` deserialized as `msgtype`, or (counted as rejected) the error it raised."""
        try:
            return deserialize_message(data, msgtype)
        except Exception as exc:  # noqa: BLE001 - any bytes: rclpy raises its own errors for them
            self.rejected += 1
            return exc

    def on_run_bytes(self, data: bytes) -> None:
        """A RunDescription as bytes: taken by on_run, or refused through the logger."""
        msg = self._message(data, RunDescription)
        if isinstance(msg, Exception):
            self.log.warning(f"rejected a RunDescription that does not deserialize: {msg}", every=WARN_EVERY)
            return
        self.on_run(msg)

    def on_summary_bytes(self, data: bytes) -> None:
        """A GenerationSummary as bytes: taken by on_summary, or refused through the logger."""
        msg = self._message(data, GenerationSummary)
        if isinstance(msg, Exception):
            self.log.warning(f"rejected a GenerationSummary that does not deserialize: {msg}", every=WARN_EVERY)
            return
        self.on_summary(msg)

    def on_run(self, msg: RunDescription) -> None:
        """Configure the simulator for a newly announced run, once the run served now has ended."""
        if msg.run_id == self.run_id or msg.run_id in self._stopped_runs:
            return
        if self.only_run and msg.run_id != self.only_run:
            return  # another run shares the domain; this worker serves only its own
        # A resume of the run served replaces it: its coordinator stopped, whether or not the graph shows it yet.
        if self.run_id and msg.parent_run_id != self.run_id and self._serving():
            if msg.run_id not in self._waiting_runs:
                if len(self._waiting_runs) >= MAX_WAITING_RUNS:
                    self._waiting_runs.pop(next(iter(self._waiting_runs)))
                self.log.info(f"run {msg.run_id} waits: serving run {self.run_id} until it ends")
            self._waiting_runs.pop(msg.run_id, None)
            self._waiting_runs[msg.run_id] = msg  # the newest last
            return
        self._configure(msg)

    def _configure(self, msg: RunDescription) -> None:
        try:
            config = RunConfig.from_json(msg.config_json)
            from npc_ga.sim.behaviour import make_simulator  # DART loads only in processes that simulate

            simulator = make_simulator(config)
        except ConfigError as exc:
            self.rejected += 1
            self.log.warning(f"rejected run description {msg.run_id!r}: {exc}", every=WARN_EVERY)
            return
        # the key first: the heartbeat thread signs with it as soon as it sees the run id
        if self.auth is not None:
            self.auth_seconds += self.auth.cpu_seconds
        self.auth = None if self._secret is None else RunAuth(self._secret, msg.run_id)
        self._genome_nonce = 0
        self.run_id, self.config, self.simulator = msg.run_id, config, simulator
        recipes = config.coordinator.genomes_on_wire == "recipes"
        self.recipes = RecipeReceiver(self, config, msg.seed, msg.run_id, self.auth) if recipes else None
        if self.recipes is not None and self._early_pool is not None:
            self.recipes.on_pool(self._early_pool)  # another run's parents are ignored there
        self._early_pool = None
        self._coordinator_seen = False
        self._configured_at = time.monotonic()
        self._newest = -1
        self._finished = -1
        self._stop_reported = ""
        self._stop_reported_at = self._last_genome_at = 0.0
        self._revoked = set()
        self._parked = []
        # The coordinator's liveness timeout is set against the run's heartbeat period.
        self.heartbeat_period = config.coordinator.heartbeat_period
        self.log.info(f"configured for run {msg.run_id} (seed {msg.seed})")
        self.publish_status()

    def on_summary(self, msg: GenerationSummary) -> None:
        """Note a generation of the run served finished, or that it stopped; forget a waiting run that stopped.

        The run served ends when its coordinator has gone (check_coordinator), which a
        coordinator does right after its last summary: a stop summary alone, which
        anyone in the domain can publish, never takes this worker from its run.
        """
        if self.run_id and msg.run_id == self.run_id:
            self._finished = max(self._finished, msg.generation)
            if msg.stop_reason and not self._stop_reported:
                self._stop_reported = msg.stop_reason[:80]
                self._stop_reported_at = time.monotonic()
                self.log.info(
                    f"run {self.run_id} reports its stop ({self._stop_reported}): serving it until its coordinator goes"
                )
            return
        if msg.stop_reason and len(msg.run_id) <= 64:
            self._waiting_runs.pop(msg.run_id, None)

    def _serving(self) -> bool:
        """Return whether the current run still holds this worker: not stopped, and its coordinator
        on this worker's genome topic (or not yet there, within the grace of a new run)."""
        if self.run_id in self._stopped_runs:
            return False
        if self.count_publishers(self.genome_sub.topic_name) > 0:
            self._coordinator_seen = True
            return True
        if self._coordinator_seen:
            return False
        # A coordinator creates a worker's genome topic at the worker's first heartbeat.
        grace = max(JOIN_GRACE, 2 * self.config.coordinator.worker_timeout)
        return time.monotonic() - self._configured_at < grace

    def check_coordinator(self) -> None:
        """End the current run once its coordinator is gone (its last summary may be lost), or once
        it reported its stop and no genome of it came for longer than a genome may take."""
        if not self.run_id:
            return
        if self._stop_reported and not self._busy and not self._queue:
            coord = self.config.coordinator
            quiet = time.monotonic() - max(self._stop_reported_at, self._last_genome_at)
            if quiet > coord.eval_deadline + coord.worker_timeout:
                # a publisher still on the genome topic is not this run's coordinator, which sends nothing more
                self._stopped_runs.add(self.run_id)
                self._end_run(f"run {self.run_id} ended ({self._stop_reported}): no genome since {quiet:.0f} s")
                return
        if not self._serving():
            stopped = ""
            if self._stop_reported:
                stopped = f" after its stop ({self._stop_reported})"
                self._stopped_runs.add(self.run_id)
            self._end_run(f"run {self.run_id} ended: its coordinator is gone{stopped}")

    def _end_run(self, why: str) -> None:
        """The current run has ended: exit (exit_when_run_ends), or join a run that waits."""
        if self.exit_when_run_ends:
            if not self.finished.done():
                self.log.info(
                    f"{why}: exiting (exit_when_run_ends); {self.rejected} messages rejected since it started"
                )
                self.finished.set_result(why)
            return
        if self._waiting_runs:
            _, msg = self._waiting_runs.popitem()  # the newest
            self.log.info(f"{why}: joining run {msg.run_id}")
            self._configure(msg)

    def request_stop(self) -> None:
        """Stop between two episodes and stop the heartbeats (thread-safe: called on a signal)."""
        self._stopping.set()

    def on_batch(self, data: bytes) -> None:
        """Queue a batch of genomes, then simulate what is queued, batch by batch."""
        self._enqueue(data)
        self._drain()

    def _drain(self) -> None:
        # At most MAX_TAKE batches per callback: a flood that keeps the queue full must
        # not keep the executor from the run description, summaries and timers. What is
        # left goes on from a timer, after them.
        for _ in range(MAX_TAKE):
            if not self._queue or self._stopping.is_set():
                return
            # busy before the batch leaves the queue: a heartbeat never shows a held batch as idle
            self._busy = True
            self._work(self._queue.popleft())
        if self._queue:
            self._more.reset()

    def _drain_more(self) -> None:
        self._more.cancel()
        self._drain()

    def _enqueue(self, data: bytes) -> None:
        if self.auth is not None and not self.auth.verify(data):
            self.rejected += 1
            self.log.warning(
                "rejected a genome batch without the current run's HMAC",
                every=WARN_EVERY,
            )
            return
        try:
            batch = deserialize_message(data, GenomeBatch)
        except Exception as exc:  # noqa: BLE001 - a bad message must not kill the node
            self.rejected += 1
            self.log.warning(f"rejected a genome batch that does not deserialize: {exc}", every=WARN_EVERY)
            return
        if self.auth is not None:
            if batch.nonce <= self._genome_nonce:
                self.rejected += 1
                self.log.warning("rejected a replayed genome batch", every=WARN_EVERY)
                return
            self._genome_nonce = batch.nonce
        self._accept(batch.genomes, batch.revoked, batch.episodes)

    def _accept(self, genomes, revoked, episodes) -> None:
        """Queue the genomes of this worker in the current run, note the revocations; refuse the rest."""
        if len(genomes) > MAX_GENOMES_PER_MESSAGE or len(revoked) > MAX_RECIPES_PER_MESSAGE or not (genomes or revoked):
            self.rejected += 1
            self.log.warning(
                f"rejected genome batch of {len(genomes)} genomes and {len(revoked)} revocations: must hold "
                f"1 to {MAX_GENOMES_PER_MESSAGE} genomes or 1 to {MAX_RECIPES_PER_MESSAGE} revocations",
                every=WARN_EVERY,
            )
            return
        if len(episodes) not in (0, len(genomes)):
            self.rejected += 1
            self.log.warning(
                f"rejected genome batch of {len(genomes)} genomes with {len(episodes)} episode "
                f"indices: must have none (whole genomes) or one per genome (episode tasks)",
                every=WARN_EVERY,
            )
            return
        newest = self._newest
        for msg in genomes:
            if msg.run_id == self.run_id and msg.worker == self.worker_name:
                newest = max(newest, msg.generation)
                self._last_genome_at = time.monotonic()
        if newest != self._newest:
            self._newer(newest)
        self._note_revocations(revoked)
        tasks = list(zip(genomes, episodes)) if len(episodes) else [(g, None) for g in genomes]
        tasks = self._own(tasks)
        if tasks:
            self._queue.append(tasks)

    def on_pool(self, data: bytes, asked: bool = False) -> None:
        """Rebuild a generation from its parents; simulate the recipes that waited for it."""
        if self.recipes is not None:
            self._queue_recipes(self.recipes.on_pool(data, asked))
        elif not asked:
            # Latched, like the run description, and on another topic: the parents may come
            # first. Kept (the newest only) for the run that then configures this worker.
            self._early_pool = data

    def on_asked_pool(self, data: bytes) -> None:
        """The parents in full that this worker asked for."""
        self.on_pool(data, asked=True)

    def on_recipes(self, data: bytes) -> None:
        """Queue the genomes of a batch of recipes (or keep them until their generation is rebuilt)."""
        self._take_recipes(data)
        self._drain()

    def _take_recipes(self, data: bytes) -> None:
        if self.recipes is None:
            self.rejected += 1
            self.log.warning(f"rejected a recipe batch: run {self.run_id!r} does not send recipes", every=WARN_EVERY)
            return
        generation, tasks = self.recipes.on_recipes(data)
        if generation > self._newest:
            self._newer(generation)
        if generation >= 0:
            self._last_genome_at = time.monotonic()
        self._queue_recipes(tasks, drain=False)

    def _queue_recipes(self, tasks: list, drain: bool = True) -> None:
        if tasks:
            self._queue.append(tasks)
            if drain:
                self._drain()

    def _ask_for_parents(self) -> None:
        if self.recipes is not None:
            self.recipes.ask(self.request_pub, self.worker_name)

    def _own(self, tasks: list) -> list:
        """Return the tasks of this worker in the current run; count the others as rejected, said once per batch.

        Refused on arrival, not queued: a flood of genomes of another run (or of none
        yet) must not fill the queue that the run's own genomes wait in.
        """
        run, name = self.run_id, self.worker_name
        own, foreign = [], []
        for task in tasks:
            (own if run and task[0].run_id == run and task[0].worker == name else foreign).append(task)
        if foreign:
            bad = foreign[0][0]
            if not run or bad.run_id != run:
                fault = ConfigError("Genome.run_id", bad.run_id, f"the current run {run!r}")
            else:
                fault = ConfigError("Genome.worker", bad.worker, f"this worker's name {name!r}")
            self._refuse(len(foreign), f"genome (gen {bad.generation} ind {bad.individual})", fault)
        return own

    def _refuse(self, count: int, first: str, fault) -> None:
        """Count `count` refused items of one batch, and say the first of them once."""
        # counted one by one, said once per batch: a flood of them must not cost a log line each
        self.rejected += count
        more = f" (and {count - 1} more of the batch)" if count > 1 else ""
        self.log.warning(f"rejected {first}: {fault}{more}", every=WARN_EVERY)

    def _newer(self, generation: int) -> None:
        """Note a newer generation sent here; forget the revocations of older ones (skipped anyway)."""
        self._newest = generation
        self._revoked = {key for key in self._revoked if key[0] >= generation}
        if self._parked:
            parked, self._parked = self._parked, []
            self._note_revocations(parked)  # judged now, against the first generation held

    def _note_revocations(self, revoked) -> None:
        """Remember the genomes the coordinator took back; refuse, and count, any that name nothing held here."""
        bad, first = 0, None
        for ref in revoked:
            if self._newest < 0 and self.recipes is not None and len(self._parked) < MAX_REVOKED:
                # A worker that has just joined a recipe run holds no generation yet to judge
                # a revocation against, and one may overtake its recipes (another topic).
                self._parked.append(ref)
                continue
            fault = self._revocation_fault(ref)
            if fault is None:
                self._revoked.add((ref.generation, ref.individual, ref.attempt, ref.episode))
                continue
            bad += 1
            first = first or (ref, fault)
        if bad:
            ref, fault = first
            self._refuse(bad, f"revocation of gen {ref.generation} ind {ref.individual}", fault)

    def _revocation_fault(self, ref) -> str | None:
        """Return why a revocation names nothing held here, or None if it may."""
        # A revocation follows its genome on the same topic: it names a genome of the newest
        # generation sent here. Recipes come on a topic of their own, so there it may also
        # overtake the first recipes of the next. Anything else names nothing held here.
        ahead = 1 if self.recipes is not None else 0
        if ref.run_id != self.run_id:
            return f"run {ref.run_id!r} is not the current run {self.run_id!r}"
        if not self._newest <= ref.generation <= self._newest + ahead:
            return f"generation {ref.generation} is not the newest one sent here ({self._newest})" + (
                " or the next" if ahead else ""
            )
        if len(self._revoked) >= MAX_REVOKED:
            return f"{MAX_REVOKED} genomes of this generation are revoked already"
        return None

    def _take_waiting(self) -> None:
        """Queue the batches that arrived meanwhile, to learn of a newer generation.

        At most MAX_TAKE per call: under a flood of messages on this worker's topic,
        taking until none is left would never return to the genomes already queued.
        """
        for _ in range(MAX_TAKE):
            with self.genome_sub.handle:
                taken = self.genome_sub.handle.take_message(GenomeBatch, True)
            if taken is None:
                break
            self._enqueue(taken[0])
        if self.recipes is None:
            return
        for _ in range(MAX_TAKE):
            with self.recipe_sub.handle:
                taken = self.recipe_sub.handle.take_message(RecipeBatch, True)
            if taken is None:
                return
            self._take_recipes(taken[0])

    def _work(self, tasks) -> None:
        """Simulate one batch's tasks: (Genome, None) for a whole genome, (Genome, e) for its episode e."""
        answers, episodes = [], []
        # paced episodes (coordinator.time_scale) take wall time, not CPU time
        paced = self.config is not None and self.config.coordinator.time_scale > 0
        clock = time.perf_counter if paced else time.thread_time
        held_since = took_at = clock()
        self._take_waiting()
        for msg, episode in tasks:
            if self._stopping.is_set():
                break  # leaving: the coordinator re-sends what is unanswered
            if msg.run_id == self.run_id and msg.generation < self._newest and msg.generation <= self._finished:
                # The coordinator has moved on (another worker answered it first): its
                # answer would be dropped as stale. Both its summary of the generation and
                # a genome of a later one say so; one message alone (a genome of a generation
                # far ahead, say) never makes this worker skip real genomes.
                self.skipped += 1
                continue
            key = (msg.generation, msg.individual, msg.attempt, episode or 0)
            if key in self._revoked and msg.run_id == self.run_id:
                # Moved to an idle worker at the generation's tail: its answer comes from there.
                self.skipped += 1
                continue
            started = time.perf_counter()
            result = self.evaluate(msg, episode)
            if result is not None:
                # the window asks for this much work: a genome refused, in microseconds, is none
                self._task_seconds.append(time.perf_counter() - started)
                answers.append(evaluation_fields(msg, self.worker_name, result))
                if episode is not None:
                    episodes.append(episode)
            # A batch that came during the episode: it may tell of a newer generation
            # (the rest of this batch is then stale), and it counts as queued below.
            # Looked for once per TAKE_EVERY of work: after a task of microseconds,
            # its two takes would cost more than the task.
            now = clock()
            if now - took_at >= TAKE_EVERY:
                self._take_waiting()
                took_at = now
            if not self._queue and answers and now - held_since >= ANSWER_AT_ONCE_AFTER:
                # Nothing else is queued here: at a generation's tail the coordinator
                # waits for these answers, or moves part of this worker's queue to
                # idle workers. Answering each at once ends the generation sooner and
                # tells it which genomes are done, so that fewer of them are moved.
                self._answer(answers, episodes)
                answers, episodes = [], []
                held_since = clock()
        self._busy = False
        if answers:
            self._answer(answers, episodes)

    def _answer(self, answers: list, episodes: list) -> None:
        """Publish one EvaluationBatch of `answers` (EvaluationFields) and their `episodes`."""
        # CDR written directly (cdr.py): rclpy's message objects cost several times the bytes
        publish_cdr(self.eval_pub, lambda nonce: cdr.evaluation_batch_bytes(answers, episodes, nonce), self.auth)

    def evaluate(self, msg: Genome, episode: int | None = None):
        """Return the result of one genome message (of its episode `episode`, if given), or None if it is rejected."""
        try:
            if not self.run_id or msg.run_id != self.run_id:
                raise ConfigError("Genome.run_id", msg.run_id, f"the current run {self.run_id!r}")
            if msg.worker != self.worker_name:
                raise ConfigError("Genome.worker", msg.worker, f"this worker's name {self.worker_name!r}")
            genome = genome_from_msg(msg, self.config.genome, self.simulator.max_genes)
            if episode is None:
                result = self.simulator.evaluate(genome, growth_seed=msg.growth_seed, generation=msg.generation)
            elif hasattr(self.simulator, "evaluate_episode"):
                result = self.simulator.evaluate_episode(genome, msg.generation, episode)
            else:
                raise ConfigError("GenomeBatch.episodes", episode, "none: a force genome has one episode")
        except ConfigError as exc:  # sizes above, or values (NaN, out of range) in evaluate
            self.rejected += 1
            self.log.warning(f"rejected genome (gen {msg.generation} ind {msg.individual}): {exc}", every=WARN_EVERY)
            return None
        scale = self.config.coordinator.time_scale
        if scale > 0:
            # Pacing only delays the answer; the episode was computed as always.
            self._stopping.wait(max(0.0, result.sim_time / scale - result.wall_time))
        self.evaluated += 1
        self._recent.append(time.monotonic())
        return result

    def _heartbeat_loop(self) -> None:
        while not self._stopping.is_set():
            try:
                self.publish_status()
            except Exception:  # noqa: BLE001 - the context is shutting down
                return
            self._stopping.wait(self.heartbeat_period)

    def _auth_cpu(self) -> float:
        return self.auth_seconds + (0.0 if self.auth is None else self.auth.cpu_seconds)

    def destroy_node(self) -> None:
        """Stop the heartbeat thread, say what this worker did, then stop the node."""
        self._stopping.set()
        self._heartbeat.join(timeout=2)
        self.log.info(
            f"evaluated {self.evaluated} tasks, rejected {self.rejected} messages "
            f"({self.refused_rebuilds} recipes of another hash), skipped {self.skipped} tasks"
            + ("" if self._secret is None else f"; {self._auth_cpu():.3f} s of CPU computing HMACs")
        )
        super().destroy_node()

    def publish_status(self) -> None:
        """Send the heartbeat by which the coordinator knows this worker is alive."""
        msg = WorkerStatus()
        msg.name = self.worker_name
        msg.host = socket.gethostname()
        msg.pid = os.getpid()
        msg.run_id = self.run_id
        msg.state = "waiting" if not self.run_id else ("busy" if self._busy else "idle")
        msg.capacity = self.wanted_capacity()
        msg.queued = sum(len(batch) for batch in list(self._queue))
        msg.evaluated = self.evaluated
        msg.rejected = self.rejected
        msg.refused_rebuilds = self.refused_rebuilds
        msg.episodes_per_s = self._throughput()
        now = time.time()
        msg.stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
        publish(self.status_pub, msg, self.auth)

    def wanted_capacity(self) -> int:
        """Return the genomes this worker asks to have in flight: its `capacity`, or if that is 0,
        ADAPTIVE_WINDOW s of its recent tasks, from MIN_CAPACITY to MAX_RECIPES_PER_MESSAGE."""
        if self.capacity:
            return self.capacity
        return adaptive_capacity(list(self._task_seconds))  # a copy: the executor thread appends meanwhile

    def _throughput(self) -> float:
        if len(self._recent) < 2:
            return 0.0
        span = self._recent[-1] - self._recent[0]
        return (len(self._recent) - 1) / span if span > 0 else 0.0


def main(args=None) -> int:
    """Run one worker until a signal comes (or its run ends, with exit_when_run_ends)."""
    return run_node(lambda context: WorkerNode(context=context), "npc_ga worker", args=args)


if __name__ == "__main__":
    raise SystemExit(main())
