"""Coordinator node: owns the GA engine; asks, dispatches, collects, tells, records.

One generation: the engine proposes genomes (ask); each goes to one worker, a
few in flight per worker (Dispatcher); evaluations are collected by individual
index, so their arrival order changes nothing; then the engine updates (tell),
the summary is published and the whole generation is written to the bag.

With coordinator.episode_tasks, a controller genome's N episodes are N tasks,
task i * N + e being episode e of individual i, each sent to whichever worker is
free; the N answers are combined in episode order (messages.episode_evaluation)
into the one Evaluation the bag records, equal to a whole-genome evaluation.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
import uuid
from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from rcl_interfaces.srv import ListParameters
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.task import Future
from std_msgs.msg import String

import npc_ga
from npc_ga.config import MAX_GENOMES_PER_MESSAGE, MAX_RECIPES_PER_MESSAGE, RunConfig, unflatten
from npc_ga.errors import ConfigError
from npc_ga.nodes import cdr
from npc_ga.nodes.audit import AUDITOR, BEST, LiveAudit, leader_to_check
from npc_ga.nodes.auth import NonceWindow, RunAuth, load_secret, publish_cdr
from npc_ga.nodes.dispatch import ACCEPTED, Dispatcher
from npc_ga.nodes.kept_rows import KeptRows
from npc_ga.nodes.lifecycle import make_read_only, parameter_services, refuse_parameter_changes, run_node
from npc_ga.nodes.logs import WARN_EVERY, NodeLog
from npc_ga.nodes.messages import (
    check_evaluation,
    episode_evaluation,
    evaluation_msg,
    refused_evaluations,
    summary_msg,
    validation_msg,
)
from npc_ga.nodes.qos import (
    BEST_QOS,
    GENOME_QOS,
    HOT_PUBLISHER,
    HOT_SUBSCRIPTION,
    RESULTS_QOS,
    RUN_QOS,
    STATUS_QOS,
    SUMMARY_QOS,
    TOPIC_AUDIT,
    TOPIC_BEST,
    TOPIC_EVALUATION_BATCHES,
    TOPIC_EVALUATIONS,
    TOPIC_GENERATIONS,
    TOPIC_GENOMES,
    TOPIC_PARENT_POOLS,
    TOPIC_ROBOT_DESCRIPTION,
    TOPIC_RUN,
    TOPIC_VALIDATION,
    TOPIC_WORKERS,
    valid_worker_name,
    worker_genome_topic,
)
from npc_ga.nodes.recipe_wire import RecipeSender, recorded_pool
from npc_ga.nodes.validation import LeaderValidation
from npc_ga.sim.robot.model import description_text
from npc_ga_msgs.msg import (
    AuditFinding,
    Evaluation,
    EvaluationBatch,
    GenerationSummary,
    Genome,
    GenomeBatch,
    RunDescription,
    Validation,
    WorkerStatus,
)

NON_CONFIG_PARAMETERS = ("use_sim_time", "run_id", "start_type_description_service")


def stamp_now() -> Time:
    """Return the wall clock as a builtin_interfaces/Time."""
    now = time.time_ns()
    return Time(sec=now // 1_000_000_000, nanosec=now % 1_000_000_000)


def from_ros_value(value):
    """Return None for a YAML null, which ROS 2 parameter files pass on as the string 'null'."""
    return None if isinstance(value, str) and value in ("null", "~", "Null", "NULL") else value


def run_config(params: dict) -> RunConfig:
    """Return the validated config of the parameters; on resume, the bag's config.

    A resumed run must simulate and select exactly as the recorded one, so only
    the coordinator section (where to record, timeouts) may be overridden then.
    """
    resume = (params.get("coordinator") or {}).get("resume_bag")
    if not resume:
        return RunConfig.from_dict(params)
    from npc_ga.record import BagReader

    data = RunConfig.from_json(BagReader(resume).last_run_description()["config_json"]).to_dict()
    coordinator = dict(data["coordinator"], bag_path="", resume_bag="")
    coordinator.update(params.get("coordinator") or {})
    return RunConfig.from_dict({**data, "coordinator": coordinator})


def carry_model(config: RunConfig) -> tuple[RunConfig, list[str]]:
    """Return `config` with its model's prepared description in it, so that the run description carries
    it and a worker on another machine needs no file (the built-in NPC ships with every worker), and
    what the preparation has to tell the user (a joint without an effort limit, a foot given a box).

    Raises:
        ModelError: a bad description, named by file, element and fault (before anything starts).
    """
    if config.model.builtin or config.model.text is not None:
        return config, []
    from npc_ga.sim.robot.model import carried

    model, robot = carried(config.model)
    notes = [f"model: {line}" for line in (*robot.warnings, *robot.collision_notes)]
    notes += [f"model: {f.describe()}" for f in robot.frames]
    return dataclasses.replace(config, model=model), notes


def as_message(answer) -> Evaluation:
    """Return an answer (an Evaluation, or the EvaluationFields read from one) as an Evaluation message."""
    if isinstance(answer, Evaluation):
        return answer
    return Evaluation(**answer._asdict())


class CoordinatorNode(Node):
    """Runs one evolution over whatever workers announce themselves."""

    def __init__(self, context=None):
        # The config is read once, here; the parameter services only let tools
        # (`ros2 param`) see what this run was started with.
        super().__init__(
            "npc_ga_coordinator",
            context=context,
            automatically_declare_parameters_from_overrides=True,
            start_parameter_services=parameter_services(),
        )
        self.log = NodeLog(self.get_logger())
        names = self.list_parameters([], ListParameters.Request.DEPTH_RECURSIVE).names
        params = {
            p.name: from_ros_value(p.value) for p in self.get_parameters(names) if p.name not in NON_CONFIG_PARAMETERS
        }
        refuse_parameter_changes(self)
        make_read_only(self, {"run_id": "the run's id (default: a random one)"})
        self.config, notes = carry_model(run_config(unflatten(params)))
        for line in notes:
            self.log.info(line)
        run_id = self.get_parameter("run_id").value if self.has_parameter("run_id") else ""
        self.run_id = str(run_id or uuid.uuid4().hex[:12])
        # A controller's summed reward can be below 0; the paper's R = L x T cannot.
        self.negative_fitness = self.config.genome.kind == "controller" and self.config.controller.fitness == "reward"
        coord = self.config.coordinator
        controller = self.config.genome.kind == "controller"
        self.per_individual = self.config.controller.episodes if controller and coord.episode_tasks else 1
        self.dispatcher = Dispatcher(
            coord.in_flight_per_worker, coord.worker_timeout, coord.eval_deadline, batch_size=coord.batch
        )
        self.parent_run_id = ""
        self.engine, self.history = self._make_engine()
        self.start_generation = self.engine.generation
        self.elapsed = sum(s["wall_time"] for s in self.history)
        self.bag = self._open_bag()
        self.finished = Future()
        self.failure = ""  # why the run stopped early, if it failed (the exit code is then 3)
        self.last_recorded = None  # the last generation whose summary the bag made durable
        self.stop_reason = ""
        # A generation's wall time runs from the previous one's end (so tell, ask and
        # recording count too); the first one's from its first dispatch.
        self.gen_started = None
        self.record_seconds = 0.0

        self.run_pub = self.create_publisher(RunDescription, TOPIC_RUN, RUN_QOS)
        self.robot_pub = self.create_publisher(String, TOPIC_ROBOT_DESCRIPTION, RUN_QOS)
        self.summary_pub = self.create_publisher(GenerationSummary, TOPIC_GENERATIONS, SUMMARY_QOS)
        self.best_pub = self.create_publisher(Genome, TOPIC_BEST, BEST_QOS)
        self.audit = LiveAudit(self.config, lambda claimed, result: evaluation_msg(claimed, AUDITOR, result))
        if self.audit.enabled:
            self.audit.prepare()  # before the workers wait on this process
        else:
            self.audit = None
        self.audit_pub = self.create_publisher(AuditFinding, TOPIC_AUDIT, RESULTS_QOS)
        self.validation = self._make_validation() if controller else None
        self.validation_pub = self.create_publisher(Validation, TOPIC_VALIDATION, SUMMARY_QOS)
        self.sent_checks = 0  # tasks sent to a second worker to check an answer
        self.backups = 0  # late genomes copied to an idle worker (Dispatcher._back_up), over the run
        # seconds generations waited for the audit after their last answer of a first attempt
        self.audit_wait = 0.0
        self.last_answer = 0.0  # time.monotonic() of the generation's last answer not a check
        # simulated seconds of the answers taken, and of those the audit checked: checks pick the
        # leaders, whose episodes are the run's longest, so a count of checks understates their cost
        self.simulated = self.audit_simulated = 0.0
        self.genome_pubs: dict = {}
        secret = load_secret()
        self.auth = None if secret is None else RunAuth(secret, self.run_id)
        self._heartbeat_nonces = NonceWindow()
        self.unauthenticated = 0  # messages of this run dropped for a missing or wrong HMAC, or a replayed nonce
        self._bad_names: set = set()  # worker names of heartbeats dropped, each warned of once
        self.eval_sub = self.create_subscription(
            EvaluationBatch,
            TOPIC_EVALUATION_BATCHES,
            self.on_evaluation,
            RESULTS_QOS,
            raw=True,
            event_callbacks=HOT_SUBSCRIPTION,
        )
        self.create_subscription(WorkerStatus, TOPIC_WORKERS, self.on_status, STATUS_QOS, raw=True)
        # coordinator.genomes_on_wire: recipes; `wire_recipes`: the current generation goes so
        self.recipes = RecipeSender(self, self.run_id, self.auth) if coord.genomes_on_wire == "recipes" else None
        self.genome_bytes = 0  # bytes of genomes sent in full
        self.wire_recipes = False
        if self.auth is not None:
            self.log.info("authenticated run: messages without this run's HMAC are dropped")

        self.publish_run()
        self._begin_generation()
        self.create_timer(0.1, self.on_tick)
        self._last_wait_log = time.monotonic()

    # -- set-up -----------------------------------------------------------
    def _make_engine(self):
        from npc_ga.local import new_engine

        coord = self.config.coordinator
        if coord.resume_bag:
            from npc_ga.resume import rebuild_engine

            engine, history, parent = rebuild_engine(coord.resume_bag, self.config)
            if engine.stop_reason:
                raise ValueError(
                    f"{coord.resume_bag}: run {parent} already stopped "
                    f"({engine.stop_reason}) at generation {engine.generation - 1}: nothing to resume"
                )
            self.parent_run_id = parent
            self.log.info(f"resumed run {parent} from {coord.resume_bag} at generation {engine.generation}")
            return engine, history
        return new_engine(self.config), []

    def _make_validation(self) -> LeaderValidation | None:
        """The leaders' validation (nodes/validation.py), counted up to a resumed run's last generation."""
        validation = LeaderValidation(self.config)
        if not validation.enabled:
            return None
        resume = self.config.coordinator.resume_bag
        if resume:
            from npc_ga.record import BagReader

            # The same leaders are validated as in a run that was never stopped: those counted before
            # the resume are counted again, and those validated then are not validated again.
            with BagReader(resume) as reader:
                done = [(v["generation"], v["individual"]) for v in reader.validations()]
                validation = LeaderValidation(self.config, done=done)
                for summary in self.history:
                    g, i = summary["generation"], summary["best_individual"]
                    genome = next((x for x in reader.generation(g).genomes if x["individual"] == i), None)
                    if genome is not None:
                        validation.consider(g, i, summary["best_fitness"], genome["forces"])
        validation.start()  # before the workers wait on this process
        return validation

    def _record_validations(self, finalists: list) -> None:
        """Publish and record validations that have finished (written with the next generation's commit)."""
        for f in finalists:
            msg = validation_msg(self.run_id, f, self.config.controller, stamp_now())
            self.validation_pub.publish(msg)
            walked = "walks" if f.nominal_walked else "falls"
            self.log.info(
                f"validated generation {f.generation} individual {f.individual} (training fitness {f.fitness:.3f}): "
                f"{walked} the {msg.nominal_seconds:g} s nominal episode ({f.nominal_distance:.2f} m), "
                f"walks {f.walked} of {msg.episodes} pushed episodes"
            )
            if self.bag is not None:
                try:
                    self.bag.write(TOPIC_VALIDATION, serialize_message(msg), time.time_ns())
                except OSError as exc:
                    self._bag_failed(exc)

    def _open_bag(self):
        coord = self.config.coordinator
        if not coord.record:
            return None
        from npc_ga.record import BagError, BagWriter

        path = Path(coord.bag_path or os.path.join(coord.bag_dir, self.run_id))
        self.bag_path = str(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            bag = BagWriter(path, storage=coord.storage, compression=coord.compression or None)
        except OSError as exc:
            raise BagError(path, f"cannot be written: {exc.strerror or exc}") from None
        if coord.resume_bag:
            # The new bag holds the whole run, so that it alone can be read or resumed again.
            from npc_ga.record.carry import carry_history

            started = time.monotonic()
            copied = carry_history(coord.resume_bag, bag)
            self.log.info(
                f"carried {copied} recorded generations from {coord.resume_bag} ({time.monotonic() - started:.1f} s)"
            )
        self.log.info(f"recording to {path}")
        return bag

    def publish_run(self) -> None:
        """Latch the run description, and record it first in the bag."""
        msg = RunDescription()
        msg.run_id = self.run_id
        msg.seed = self.config.seed
        msg.config_json = self.config.to_json()
        msg.parent_run_id = self.parent_run_id
        msg.start_generation = self.start_generation
        msg.body_count = self.config.genome.bodies
        msg.gene_size = self.config.genome.size
        msg.npc_ga_version = npc_ga.__version__
        msg.stamp = stamp_now()
        data = serialize_message(msg)
        self.run_pub.publish(msg)
        robot = String(data=description_text(self.config.model))
        self.robot_pub.publish(robot)
        if self.bag is not None:
            now = time.time_ns()
            self.bag.write(TOPIC_RUN, data, now)
            self.bag.write(TOPIC_ROBOT_DESCRIPTION, serialize_message(robot), now)
            self.bag.end_generation()

    # -- one generation ---------------------------------------------------
    def _begin_generation(self) -> None:
        self.candidates = self.engine.ask()
        self.generation = self.engine.generation
        count = len(self.candidates)
        per = self.per_individual
        lengths = np.array([len(c.genome) for c in self.candidates], dtype=np.int64)
        longest_first = np.argsort(-lengths, kind="stable").tolist()  # equal lengths by index
        order = longest_first if per == 1 else [i * per + e for i in longest_first for e in range(per)]
        self.dispatcher.start_generation(self.generation, count * per, order=order)
        self.wire_recipes = self.recipes is not None and self.recipes.begin(self.engine)
        # coordinator.record_genomes: recipes: the bag holds this, not the genomes, of a bred generation
        recipes = self.bag is not None and self.config.coordinator.record_genomes == "recipes"
        self.recorded_pool = recorded_pool(self.run_id, self.engine) if recipes else None
        self.evaluations: list = [None] * count  # the accepted Evaluation of each individual
        self.recorded_genomes: list = [None] * count  # the serialized Genome recorded with it
        self.answers: list = [None] * count  # the answers it was made of: one per episode task, or itself
        self.kept = KeptRows(count)  # the same Evaluations as rows: what the bag records
        self.episode_answers: dict = {}  # individual -> [Evaluation or None] * per
        self.findings: list = []  # the generation's AuditFindings, serialized, for the bag
        self.held: dict = {}  # individual -> (its answers, why checked): sent to another worker to check
        self.check_answers: dict = {}  # individual -> [the other worker's answer or None] per task
        self.run_best = self.engine.best_fitness  # the run's best before this generation (NaN for none)
        self.verified: set = set()  # individuals whose answers the audit has checked
        self.tail = False  # every task of the generation has been sent at least once
        if self.audit is not None:
            self.audit.start_generation(self.generation, count)
            self.checks_before = self.sent_checks + self.audit.checked

    def _authentic(self, data: bytes, msgtype, run_of, decode=None) -> object | None:
        """Return message `data` deserialized, or None if it is to be dropped (counted if it claims this run).

        In an authenticated run, a message must carry this run's HMAC, checked on the
        bytes first; one of another run (another key) is ignored, one of this run that
        fails is counted and logged. `decode` reads the bytes in place of rclpy.
        """
        authentic = self.auth is None or self.auth.verify(data)
        try:
            msg = deserialize_message(data, msgtype) if decode is None else decode(data)
        except Exception as exc:  # noqa: BLE001 - a bad message must not kill the node
            self.dispatcher.dropped += 1
            self.log.warning(f"dropped a malformed {msgtype.__name__}: {exc}", every=WARN_EVERY)
            return None
        if authentic:
            return msg
        # deserialized only to tell a forgery of this run from another run's message
        if run_of(msg) == self.run_id:
            self.unauthenticated += 1
            self.dispatcher.dropped += 1
            self.log.warning(
                f"dropped {self.unauthenticated} {msgtype.__name__} of this run so far without its HMAC",
                every=WARN_EVERY,
            )
        return None

    def on_status(self, data: bytes) -> None:
        """Track a worker; create its genome publisher; send it work when ready."""
        msg = self._authentic(data, WorkerStatus, lambda m: m.run_id)
        if msg is None or msg.run_id != self.run_id:
            return  # still configuring, or serving another run
        if self.auth is not None and not self._heartbeat_nonces.fresh(msg.name, msg.nonce):
            self.unauthenticated += 1
            self.dispatcher.dropped += 1
            self.log.warning(f"dropped a replayed heartbeat of {msg.name[:64]!r}", every=WARN_EVERY)
            return
        if not valid_worker_name(msg.name):
            # Its genome topic could not even be named: one such heartbeat must not end the run.
            self.dispatcher.dropped += 1
            if len(self._bad_names) < 100 and msg.name not in self._bad_names:  # heartbeats repeat: say it once
                self._bad_names.add(msg.name)
                self.log.warning(
                    f"dropped the heartbeats of a worker named {msg.name[:80]!r}: not a valid "
                    f"worker name (letters, digits and single '_', a letter first, at most 64)"
                )
            return
        idle = msg.state == "idle" and msg.queued == 0
        self.dispatcher.heartbeat(msg.name, msg.capacity, time.monotonic(), (msg.host, msg.pid), idle=idle)
        pub = self.genome_pubs.get(msg.name)
        if pub is None:
            pub = self.genome_pubs[msg.name] = self.create_publisher(
                GenomeBatch, worker_genome_topic(msg.name), GENOME_QOS, event_callbacks=HOT_PUBLISHER
            )
            if self.recipes is not None:
                self.recipes.add_worker(msg.name)
        self._set_ready(msg.name, time.monotonic())
        self.dispatch()

    def dispatch(self) -> None:
        """Send genomes to free worker slots, in batches of coordinator.batch_size, in turns over the workers."""
        if self.finished.done():
            return
        if not self.tail and self.dispatcher.queued == 0:
            self.tail = True
            self._check_leader()  # while workers fall idle at the tail, not after the last answer
        now = time.monotonic()
        size = self.config.coordinator.batch
        if not self.wire_recipes:  # a generation in full, even in a run of recipes (CMA-ES, say)
            size = min(size, MAX_GENOMES_PER_MESSAGE)
        assigned: dict[str, list] = {}
        for a in self.dispatcher.assign(now):
            assigned.setdefault(a.worker, []).append(a)
        if not assigned:
            return
        # Genomes moved to an idle worker at the tail: tell their first worker first,
        # while it is still busy with the genome before them.
        for worker, pairs in self.dispatcher.take_revocations().items():
            pub = self.genome_pubs.get(worker)
            if pub is None:
                continue
            per = self.per_individual
            refs = [(task // per, a, task % per) for task, a in pairs]
            for start in range(0, len(refs), MAX_RECIPES_PER_MESSAGE):
                part = refs[start : start + MAX_RECIPES_PER_MESSAGE]
                publish_cdr(pub, functools.partial(cdr.revocation_batch, self.run_id, self.generation, part), self.auth)
        if self.gen_started is None:
            self.gen_started = now
        # Several batches per worker, not one: a worker answers a batch as a whole,
        # so the next must already be waiting when it does. Built and sent one
        # batch at a time, in turns over the workers: at the start of a generation
        # every worker gets its first batch before anyone's second is even built.
        chunks = {w: [lst[i : i + size] for i in range(0, len(lst), size)] for w, lst in assigned.items()}
        for turn in range(max(len(c) for c in chunks.values())):
            for worker, worker_chunks in chunks.items():
                if turn < len(worker_chunks):
                    self._send(worker, worker_chunks[turn])

    def _send(self, worker: str, assignments: list) -> None:
        per = self.per_individual
        if self.wire_recipes:
            attempts = [a.attempt for a in assignments]
            if per == 1:
                self.recipes.send(worker, [a.individual for a in assignments], attempts, [])
            else:
                tasks = [divmod(a.individual, per) for a in assignments]
                self.recipes.send(worker, [i for i, _ in tasks], attempts, [e for _, e in tasks])
            return
        sends, episodes = [], []
        for a in assignments:
            individual, episode = divmod(a.individual, per)
            sends.append((self.candidates[individual], a.worker, a.attempt))
            if per > 1:
                episodes.append(episode)
        # CDR written directly (cdr.py): building message objects for rclpy to convert
        # cost more than everything else the coordinator does per genome.
        self.genome_bytes += publish_cdr(
            self.genome_pubs[worker],
            lambda nonce: cdr.genome_batch(self.run_id, self.generation, sends, episodes, nonce),
            self.auth,
        )

    def on_evaluation(self, data: bytes) -> None:
        """Collect a batch of evaluations, and every other batch already waiting, then dispatch."""
        self._collect_batch(data)
        # A burst of answers costs one executor wake-up, not one each: the
        # executor's per-callback overhead is the coordinator's largest cost.
        while not self.finished.done():
            with self.eval_sub.handle:
                taken = self.eval_sub.handle.take_message(EvaluationBatch, True)
            if taken is None:
                break
            self._collect_batch(taken[0])
        self.dispatch()

    def _collect_batch(self, data: bytes) -> None:
        batch = self._authentic(
            data,
            EvaluationBatch,
            lambda b: b.texts[0][0] if b.texts else "",  # the first evaluation's run id
            decode=cdr.evaluation_columns,  # rclpy's message objects cost more than the rest of an answer
        )
        if batch is None:
            return
        count, episodes = len(batch.rows), batch.episodes
        per = self.per_individual
        expected = count if per > 1 else 0
        if len(episodes) != expected:
            self.dispatcher.dropped += max(1, count)
            self.log.warning(
                f"dropped an evaluation batch with {len(episodes)} episode indices for {count} "
                f"evaluations: this run expects {expected} ("
                + ("one per episode task)" if expected else "none: its genomes run all their episodes)"),
                every=WARN_EVERY,
            )
            return
        # The rules checked for the whole batch at once; an evaluation they refuse goes the
        # way of one at a time, which drops it and says why.
        refused = refused_evaluations(batch, negative_fitness=self.negative_fitness, episode=per > 1)
        if expected:
            refused |= np.asarray(episodes) >= per
        fields = batch.fields()
        if not expected and not refused.any() and self._take_batch(batch, fields):
            return
        for k, msg in enumerate(fields):
            if self.finished.done():
                return
            episode = episodes[k] if expected else 0
            if refused[k]:
                self._collect(msg, episode)
            elif msg.run_id == self.run_id:  # else another run shares the domain: not ours to count
                self._answer(msg, episode)

    def _take_batch(self, batch, fields: list) -> bool:
        """Take a batch of whole-genome answers, all of this run, one worker and one generation, as
        _answer takes each, in order, with its bookkeeping made for all at once; return False for
        any other batch (then each answer goes on its own).

        The dispatcher judges the whole batch first (Dispatcher.accept_batch: accept()'s
        verdicts and effects), and the answers the audit passes as they come
        (LiveAudit.unchecked) are kept as they are; the rest are taken one by one.
        """
        texts, rows = batch.texts, batch.rows
        if not texts or self.finished.done():
            return False
        worker = texts[0][1]
        if any(run_id != self.run_id or name != worker for run_id, name, _ in texts):
            return False
        generation = rows["generation"]
        if (generation != generation[0]).any():
            return False
        tasks = rows["individual"].tolist()
        verdicts = self.dispatcher.accept_batch(
            int(generation[0]), tasks, worker, rows["attempt"].tolist(), time.monotonic()
        )
        took = [v == ACCEPTED for v in verdicts]
        every = all(took)
        if not every:
            dropped = sorted({v for v in verdicts if v != ACCEPTED})
            self.log.debug(
                f"dropped {took.count(False)} evaluations of generation {int(generation[0])} from {worker}: {dropped}"
            )
            if not any(took):
                return True
        self.last_answer = time.monotonic()
        # the rows of those checked, or taken one by one, are kept again once they are decided
        self.kept.add_batch(rows if every else rows[np.array(took)], texts)
        audit = self.audit
        passed = took
        if audit is not None:
            passed = [a and b for a, b in zip(took, audit.unchecked(tasks, worker, rows["fitness"].tolist()))]
        if all(passed) and self.recorded_pool is not None and self.held.keys().isdisjoint(tasks):
            # the common batch: every answer is kept as it is
            evaluations, answers = self.evaluations, self.answers
            for individual, msg in zip(tasks, fields):
                evaluations[individual] = msg
                answers[individual] = [msg]
        else:
            for individual, msg, accepted, kept in zip(tasks, fields, took, passed):
                if not accepted:
                    continue
                if individual in self.held:
                    self._checked(individual, 0, msg)
                # one answer can show the worker false (the coordinator checks some at once): check the rest then
                elif kept and (audit is None or worker not in audit.untrusted):
                    self._keep(individual, msg, [msg], kept=True)
                else:
                    self._take(individual, [msg])
        self._finish_when_done()
        return True

    def _collect(self, msg: Evaluation, episode: int) -> None:
        """Judge the answer to one task; drop foreign, stale, duplicate and malformed ones."""
        if msg.run_id != self.run_id:
            return  # another run shares the domain: not ours to count
        per = self.per_individual
        try:
            check_evaluation(msg, negative_fitness=self.negative_fitness, episode=per > 1)
            if episode >= per:
                raise ConfigError("EvaluationBatch.episodes", episode, f"an episode index in [0, {per - 1}]")
        except ConfigError as exc:
            self.dispatcher.dropped += 1
            self.log.warning(f"dropped malformed evaluation: {exc}", every=WARN_EVERY)
            return
        self._answer(msg, episode)

    def _answer(self, msg: Evaluation, episode: int) -> None:
        """Judge a well-formed answer of this run to one task; drop stale, duplicate and unassigned ones."""
        per = self.per_individual
        task = msg.individual * per + episode
        verdict = self.dispatcher.accept(msg.generation, task, msg.worker, msg.attempt, time.monotonic())
        if verdict != ACCEPTED:
            self.log.debug(
                f"dropped {verdict} evaluation gen {msg.generation} ind {msg.individual} "
                f"episode {episode} from {msg.worker}"
            )
            return
        if msg.individual in self.held:
            self._checked(msg.individual, episode, msg)
            self._finish_when_done()
            return
        self.last_answer = time.monotonic()
        if per > 1:
            answers = self.episode_answers.setdefault(msg.individual, [None] * per)
            answers[episode] = msg
            if any(a is None for a in answers):
                return
            del self.episode_answers[msg.individual]
            self._take(msg.individual, answers)
        else:
            self._take(msg.individual, [msg])
        self._finish_when_done()

    def _finish_when_done(self) -> None:
        """End the generation once every task has its answer and the answer that would be the run's new
        best has been checked."""
        # done again after the check: a leader found false distrusts its worker, whose genomes go out again
        if self.dispatcher.done and not self._check_leader() and self.dispatcher.done:
            self._finish_generation()

    def _take(self, individual: int, answers: list, reason: str | None = None, checked: bool = False) -> None:
        """Keep an individual's complete answers as its evaluation, once the audit has passed them."""
        msg = episode_evaluation(answers) if self.per_individual > 1 else answers[0]  # episode 0's worker, attempt
        audit = self.audit
        if audit is not None and not checked:
            # a new best of the run is checked as the generation's leader (_check_leader), not as it comes
            reason = reason or audit.reason(individual, [a.worker for a in answers], msg.fitness, math.inf)
            if reason is not None:
                if not self._send_check(individual, answers, reason):
                    self._judge(individual, answers, reason)
                return  # taken by _judge, now or once another worker's answers are in
        if checked:
            self.verified.add(individual)
        self._keep(individual, msg, answers)

    def _keep(self, individual: int, msg, answers: list, kept: bool = False) -> None:
        """Keep `msg` as an individual's evaluation, made of `answers` (and its row, unless `kept` already)."""
        if self.recorded_pool is None:
            # The bag records the genome as it was sent to the worker whose answer counts.
            candidate = self.candidates[individual]
            self.recorded_genomes[individual] = cdr.genome(
                self.run_id, self.generation, candidate, msg.worker, msg.attempt
            )
        self.evaluations[individual] = msg
        self.answers[individual] = answers
        if not kept:
            self.kept.add(msg)

    def _check_leader(self) -> bool:
        """Check the generation's leader (audit.leader_to_check), until it is a checked answer; return whether a second
        worker is now checking one (the generation then waits for it).

        Only the answer that would become the run's best is checked, not each answer
        that was the best when it came: in arrival order those are ~ln n of n. It is
        checked once every task has been sent (the tail, where workers fall idle) and
        again, if another answer has taken the lead since, before the generation ends.
        """
        if self.audit is None or not self.audit.best:
            return False
        while (leader := leader_to_check(self.evaluations, self.verified, self.run_best)) is not None:
            answers = self.answers[leader]
            if self._send_check(leader, answers, BEST):
                return True
            self._judge(leader, answers, BEST)  # simulated here: checked now, or replaced
        return False

    def _send_check(self, individual: int, answers: list, reason: str) -> bool:
        """Send an individual's tasks to another trusted worker, whose answers check these;
        False if the coordinator checks them itself (coordinator.audit_by, or no such worker)."""
        if self.config.coordinator.audit_by != "workers":
            return False
        untrusted = self.audit.untrusted
        exclude = {a.worker for a in answers} | set(untrusted)
        now = time.monotonic()
        slots = self.dispatcher.workers
        if not any(slots[n].ready for n in self.dispatcher.alive(now) if n not in exclude):
            return False
        self.held[individual] = (answers, reason)
        self.check_answers[individual] = [None] * len(answers)
        self.evaluations[individual] = self.recorded_genomes[individual] = self.answers[individual] = None
        per = self.per_individual
        for episode in range(len(answers)):
            self.dispatcher.check(individual * per + episode, exclude)
        self.sent_checks += len(answers)
        return True

    def _checked(self, individual: int, episode: int, msg) -> None:
        """Take another worker's answer to a task being checked; judge the individual once all are in."""
        got = self.check_answers[individual]
        got[episode] = msg
        if any(a is None for a in got):
            return
        answers, reason = self.held.pop(individual)
        del self.check_answers[individual]
        self._judge(individual, answers, reason, got)

    def _judge(self, individual: int, answers: list, reason: str, checks: list | None = None) -> None:
        """Take checked answers: each where a second worker's answer (`checks`) agrees, else the
        coordinator's own simulation of its task (of every task if `checks` is None)."""
        candidate = self.candidates[individual]
        genome = np.asarray(candidate.genome, dtype=np.float32)  # as the workers get it
        before = set(self.audit.untrusted)
        episodes = self.per_individual > 1
        if checks is None:
            used, findings = self.audit.check(genome, candidate.growth_seed, self.generation, answers, episodes, reason)
        else:
            used, findings = self.audit.judge(
                genome, candidate.growth_seed, self.generation, answers, checks, episodes, reason
            )
        for finding in findings:
            self._report_finding(finding)
        self.audit_simulated += sum(a.sim_time for a in used)  # as simulated again, not as claimed
        self._take(individual, used, checked=True)
        for worker in sorted(set(self.audit.untrusted) - before):
            self._distrust(worker, individual)

    def _report_finding(self, finding) -> None:
        self.log.warning(f"audit: {finding.describe()}; the run uses the simulated result", every=WARN_EVERY)
        out = AuditFinding()
        out.run_id = self.run_id
        out.generation = finding.generation
        out.individual = finding.individual
        out.episode = finding.episode
        out.worker = finding.worker
        out.reason = finding.reason
        out.claimed = as_message(finding.claimed)
        out.found = as_message(finding.found)
        out.stamp = stamp_now()
        self.findings.append(serialize_message(out))
        self.audit_pub.publish(out)

    def _distrust(self, worker: str, checking: int) -> None:
        """Stop trusting `worker`: check its other answers of the generation, and send it no more work."""
        self.log.warning(
            f"audit: worker {worker[:64]!r} sent an answer its genome does not reproduce: every answer of it "
            "is checked from now on, and it gets no work while a trusted worker is alive"
        )
        lost = self.dispatcher.release(worker)
        if lost:
            self.log.info(f"re-sending {lost} genomes in flight to {worker[:64]!r}")
        for individual, answers in enumerate(self.answers):
            if individual != checking and answers is not None and any(a.worker == worker for a in answers):
                self.answers[individual] = None
                self._take(individual, answers, reason="untrusted")
        self._update_readiness()

    def _resolve_unservable(self) -> None:
        """Check held individuals that no worker may check now (say, the only other one left) here."""
        per = self.per_individual
        for task in self.dispatcher.unservable(time.monotonic()):
            individual = task // per
            if individual not in self.held:
                continue
            for episode in range(per):
                self.dispatcher.withdraw(individual * per + episode)
            answers, reason = self.held.pop(individual)
            del self.check_answers[individual]
            self._judge(individual, answers, reason)

    def _may_work(self, worker: str, now: float) -> bool:
        """Whether `worker` may get work: it is trusted, or no trusted worker is alive (a forger of
        the only worker's name must slow the run, never stop it)."""
        untrusted = self.audit.untrusted if self.audit is not None else {}
        if worker not in untrusted:
            return True
        return all(name in untrusted for name in self.dispatcher.alive(now))

    def _set_ready(self, name: str, now: float) -> None:
        # Volatile samples published before the subscription matches are lost.
        pub = self.genome_pubs.get(name)
        matched = pub is not None and pub.get_subscription_count() > 0
        if self.recipes is not None:
            matched = matched and self.recipes.matched(name)
        self.dispatcher.set_ready(name, matched and self._may_work(name, now))

    def _update_readiness(self) -> None:
        now = time.monotonic()
        for name in list(self.dispatcher.workers):
            self._set_ready(name, now)

    def on_tick(self) -> None:
        """Re-send the genomes of silent workers; nudge dispatch; report waiting."""
        if self.finished.done():
            return
        now = time.monotonic()
        requeued = self.dispatcher.expire(now)
        if requeued:
            self.log.warning(f"re-sending {len(requeued)} genomes of silent workers")
        self._update_readiness()
        if self.held:
            generation = self.generation
            self._resolve_unservable()
            self._finish_when_done()
            if self.finished.done() or self.generation != generation:
                return  # the generation ended: the next one is sent already
        self.dispatch()
        if self.validation is not None:
            self._record_validations(self.validation.poll())
        if not self.dispatcher.alive(now) and now - self._last_wait_log > 10:
            self._last_wait_log = now
            self.log.info("waiting for workers")

    def _finish_generation(self) -> None:
        end = time.monotonic()
        wall = end - (self.gen_started or end)
        if self.audit is not None:
            if self.sent_checks + self.audit.checked > self.checks_before:
                # what the audit cost the generation's wall time: checks still out, or simulated
                # here, once every other answer was in (0 when they were done before)
                self.audit_wait += max(0.0, end - self.last_answer)
        if self.audit is not None or self.validation is not None:
            self.simulated += sum(a.sim_time for answers in self.answers for a in answers)
        self.gen_started = end
        self.elapsed += wall
        evals, genomes, findings, pool = self.evaluations, self.recorded_genomes, self.findings, self.recorded_pool
        texts = self.kept.texts
        kept = self.kept.last()  # each individual's evaluation as a row, as the bag records it
        stats = self.engine.tell(
            kept["fitness"], genes_appended=kept["genes_appended"].astype(np.int64), wall_time=self.elapsed
        )
        self.stop_reason = self.engine.stop_reason or ""
        best_eval = evals[stats.best_index] if 0 <= stats.best_index < len(evals) else None
        leader = None if best_eval is None else self.candidates[best_eval.individual]  # before the next ask
        best_genome = None
        if self.config.coordinator.publish_best and best_eval is not None:
            best_genome = genomes[best_eval.individual]
            if best_genome is None:  # recorded as a recipe
                best = self.candidates[best_eval.individual]
                best_genome = cdr.genome(self.run_id, self.generation, best, best_eval.worker, best_eval.attempt)
        # What the summary reports of this generation, read before the next one resets it.
        resent, dropped = self.dispatcher.resent, self.dispatcher.dropped
        self.backups += self.dispatcher.backups
        alive = len(self.dispatcher.alive(time.monotonic()))
        if not self.stop_reason:
            # Both workers wait from the last answer until the next genomes arrive:
            # send them first. Nothing of the next generation reaches the bag before
            # this generation's summary (answers are recorded as they arrive, and none
            # can arrive before this callback returns), so a crash still loses at most
            # the generation in progress.
            self._begin_generation()
            self.dispatch()
        summary = summary_msg(
            self.run_id,
            stats,
            best_eval,
            resent=resent,
            dropped=dropped,
            workers_alive=alive,
            wall_time=wall,
            evaluations=len(evals),
            stop_reason=self.stop_reason,
        )
        summary_cdr = serialize_message(summary)  # once, for the bag and the topic
        self._record_answers(kept, texts, genomes, findings, pool)
        if self.validation is not None and leader is not None:
            self.validation.consider(stats.generation, best_eval.individual, stats.best, leader.genome)
            if self.stop_reason:
                self._record_validations(self.validation.drain())
            else:
                self._record_validations(self.validation.poll())
        self._record(summary_cdr, stats.generation)
        self.summary_pub.publish(summary_cdr)
        if best_genome is not None:
            self.best_pub.publish(best_genome)
        self.log.info(
            f"generation {stats.generation}: best {stats.best:.3f} mean {stats.mean:.3f} "
            f"({len(evals) / wall if wall > 0 else 0:.1f} evals/s)"
        )
        if self.stop_reason:
            done = self.engine.generation - self.start_generation
            self.log.info(
                f"stopped: {self.stop_reason} ({done} generations in {self.elapsed:.3f} s of evolution, "
                f"{self.record_seconds:.3f} s of it recording)"
            )
            if self.auth is not None:
                self.log.info(
                    f"authentication: dropped {self.unauthenticated} messages of this run without its HMAC "
                    f"or with a replayed nonce; {self.auth.cpu_seconds:.3f} s of CPU computing HMACs"
                )
            if self.recipes is not None:
                r = self.recipes
                self.log.info(
                    f"recipes: {r.generations} generations sent as recipes, {r.requests} requests for "
                    f"parents in full answered, {r.refused_requests} refused"
                )
            if self.backups:
                self.log.info(f"{self.backups} late genomes were copied to idle workers at generations' tails")
            sent = self.genome_bytes + (0 if self.recipes is None else self.recipes.bytes)
            individuals = max(1, done * self.config.ga.population_size)
            self.log.info(
                f"wire: {sent} bytes of genomes, parents and recipes sent to workers, "
                f"{sent / individuals:.1f} per individual"
            )
            if self.audit is not None:
                false = sum(self.audit.untrusted.values())
                who = ", ".join(f"{w[:64]!r} {n}" for w, n in sorted(self.audit.untrusted.items()))
                self.log.info(
                    f"audit: {self.sent_checks} answers checked by a second worker, {self.audit.checked} "
                    f"simulated again here, {false} false"
                    + (f" (untrusted workers: {who})" if who else "")
                    + f"; generations waited {self.audit_wait:.3f} s for checks after their last answer; "
                    f"checks simulated {self.audit_simulated:.1f} s again of the {self.simulated:.1f} s taken"
                )
            if self.validation is not None:
                v = self.validation
                share = 100.0 * v.sim_time / self.simulated if self.simulated > 0 else 0.0
                self.log.info(
                    f"validation: {v.validated} leaders validated, {v.sim_time:.1f} s simulated "
                    f"({share:.1f} % of the {self.simulated:.1f} s of training)"
                )
            self.close()
            self.finished.set_result(self.stop_reason)

    def _record_answers(self, kept: np.ndarray, texts: list, genomes: list, findings: list, pool: bytes | None) -> None:
        """Write a generation's evaluations (as `kept`: KeptRows.last() and its `texts`) and genomes (serialized;
        or the ParentPool `pool` they were bred from, in place of the genomes), by index, and its
        audit findings.

        Written once the generation is complete, so that the audit can still replace
        an answer, and after the next generation is sent, so that the workers do not
        wait for it. Readers and repair take a generation only once its summary is
        in, so a kill still loses at most the generation in progress.
        """
        if self.bag is None:
            return
        started = time.perf_counter()
        now = time.time_ns()
        try:
            records = []
            if pool is not None:  # recipes: the pool, then every evaluation in one block
                self.bag.write_many([(TOPIC_PARENT_POOLS, pool)], now)
                self.bag.write_block(TOPIC_EVALUATIONS, *cdr.evaluation_block(kept, texts), now)
            else:  # each genome before its evaluation
                for genome, evaluation in zip(genomes, cdr.evaluation_records(kept, texts)):
                    if genome is not None:
                        records.append((TOPIC_GENOMES, genome))
                    records.append((TOPIC_EVALUATIONS, evaluation))
            records += [(TOPIC_AUDIT, data) for data in findings]
            self.bag.write_many(records, now)
        except OSError as exc:
            self._bag_failed(exc)
        self.record_seconds += time.perf_counter() - started

    def _record(self, summary: bytes, generation: int) -> None:
        """Complete generation `generation` in the bag: its summary (CDR), then make it durable."""
        if self.bag is None:
            return
        started = time.perf_counter()
        try:
            self.bag.write(TOPIC_GENERATIONS, summary, time.time_ns())
            self.bag.end_generation()
            self.last_recorded = generation
        except OSError as exc:
            self._bag_failed(exc)
        self.record_seconds += time.perf_counter() - started

    def _bag_failed(self, exc: OSError) -> None:
        """Stop the run: it can no longer be recorded (a full or lost disk). The bag keeps every
        generation completed before, readable as a killed run's."""
        self.failure = f"the bag {self.bag_path} cannot be written ({exc.strerror or exc})"
        last = self.last_recorded
        kept = "no complete generation" if last is None else f"every generation up to {last}"
        self.log.error(f"{self.failure}: the run stops; the bag holds {kept}")
        self.bag = None  # nothing more is written; the file stays as the last commit left it
        if not self.finished.done():
            self.finished.set_result("bag_error")

    def close(self) -> None:
        """Close the bag and the validation process (idempotent)."""
        if self.validation is not None:
            self.validation.close()
        if self.bag is not None:
            self.bag.close()
            self.bag = None

    def destroy_node(self) -> None:
        """Close the bag, then the node: a run stopped by a signal leaves a complete bag."""
        self.close()
        super().destroy_node()


def main(args=None) -> int:
    """Run the coordinator until the run stops or a signal comes."""
    # The linger lets reliable DDS deliver the last summary before the process goes.
    return run_node(lambda context: CoordinatorNode(context=context), "npc_ga coordinator", args=args, linger=0.5)


if __name__ == "__main__":
    raise SystemExit(main())
