"""The distributed system for real: coordinator and workers as ROS 2 processes over DDS."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from npc_ga.launcher import RunProcesses, ros_env

from .runs import (
    SMALL,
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
    write_config,
)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The outcome of SMALL on one worker: what every other run must equal."""
    bag = run_evolution(tmp_path_factory.mktemp("reference"), workers=1)
    return outcome(bag)


def test_short_run_completes_with_every_generation(reference):
    summaries = reference["summaries"]
    assert [s["generation"] for s in summaries] == list(range(SMALL["ga"]["max_generations"]))
    assert summaries[-1]["stop_reason"] == "max_generations"
    assert all(len(reference["genomes"][g]) == SMALL["ga"]["population_size"] for g in reference["genomes"])


def test_the_run_over_ros_is_the_in_process_reference_loop(reference):
    import numpy as np

    local = local_outcome(SMALL)
    engine = local["engine"]
    assert engine.stop_reason == "max_generations"
    assert local["fitness"] == reference["fitness"]
    assert local["genomes"].keys() == reference["genomes"].keys()
    for g, genomes in local["genomes"].items():
        assert all(np.array_equal(a, b) for a, b in zip(genomes, reference["genomes"][g], strict=True))
    assert local["summaries"] == [
        (s["generation"], s["best_fitness"], s["mean_fitness"], s["best_individual"], s["diversity"])
        for s in reference["summaries"]
    ]


def test_three_workers_give_the_same_run_as_one(reference, tmp_path):
    bag = run_evolution(tmp_path, workers=3)
    assert_same_outcome(reference, outcome(bag))


def test_pinned_workers_stay_on_their_cpus_and_change_nothing(reference, tmp_path):
    from npc_ga.affinity import cpu_for

    cfg = write_config(tmp_path / "run.yaml", SMALL)
    bag = tmp_path / "bag"
    procs = RunProcesses(env=ros_env(private_domain()), log_dir=tmp_path / "logs")
    with procs:
        procs.start_coordinator(cfg, {"coordinator.bag_path": str(bag)})
        workers = [procs.start_worker(f"w{i + 1}", cpu=cpu_for(i)) for i in range(2)]
        assert wait_coordinator(procs) == 0
        for i, worker in enumerate(workers):  # still waiting for the next run
            threads = os.listdir(f"/proc/{worker.pid}/task")
            assert len(threads) > 2  # DDS's threads and the heartbeat's, not only the main one
            assert all(os.sched_getaffinity(int(t)) == {cpu_for(i)} for t in threads)
    assert_same_outcome(reference, outcome(bag))


def test_worker_refuses_a_cpu_it_may_not_use(tmp_path):
    procs = RunProcesses(env=ros_env(private_domain()), log_dir=tmp_path / "logs")
    with procs:
        worker = procs.start_worker("w1", cpu=os.cpu_count() + 7)
        code = worker.wait(timeout=30)
    text = (tmp_path / "logs" / "w1.log").read_text()
    assert code == 2
    assert "cpu" in text and str(os.cpu_count() + 7) in text and "Traceback" not in text


def test_worker_killed_mid_generation_changes_nothing(reference, tmp_path):
    from npc_ga.record import BagReader

    # Paced episodes (time_scale changes nothing else) make a generation last long
    # enough that the kill surely lands while the worker holds genomes. One genome in
    # flight per worker: with two, an idle worker may take over the dead one's queue
    # at the tail before its heartbeats time out, and nothing is re-sent.
    paced = {
        **SMALL,
        "coordinator": {**SMALL["coordinator"], "time_scale": 4.0, "in_flight_per_worker": 1, "batch_size": 1},
    }
    procs, bag, _ = start_run(tmp_path, workers=3, config=paced)
    with procs:
        log = procs.log_dir / "coordinator.log"
        deadline = time.monotonic() + 60
        # Right after generation 0 is told, generation 1 is in flight on every worker.
        while generations_logged(log) < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert generations_logged(log) >= 1, log.read_text(errors="replace")
        procs.kill_worker("w1")
        assert wait_coordinator(procs) == 0
    raw = BagReader(bag).summaries()
    assert sum(s["resent"] for s in raw) >= 1, "the killed worker's genomes were never re-sent"
    assert_same_outcome(reference, outcome(bag))


FAR_AHEAD = 10**3  # the nearest generation of the flood's genomes far ahead

# worker names that no topic can carry, or that are too long for one
BAD_NAMES = ("bad name", "", "9x", "a" * 300, "a" * 250, "w__1", "w1_", "\u00e9t\u00e9")


class Injector(Peer):
    """A node in this test process that floods the run's topics with bad messages."""

    def __init__(self, domain: int, run_id: str = "", genome_topic: bool = True, watch_answers: bool = False):
        import rclpy.qos

        from npc_ga.nodes.qos import (
            GENOME_QOS,
            RESULTS_QOS,
            RUN_QOS,
            STATUS_QOS,
            TOPIC_EVALUATION_BATCHES,
            TOPIC_RUN,
            TOPIC_WORKERS,
            worker_genome_topic,
        )
        from npc_ga_msgs.msg import Evaluation, EvaluationBatch, Genome, GenomeBatch, RunDescription, WorkerStatus

        self.Genome, self.Evaluation = Genome, Evaluation
        self.GenomeBatch, self.EvaluationBatch = GenomeBatch, EvaluationBatch
        super().__init__(domain, "injector")
        # Known in advance, the run id lets the flood begin with the run: a 4-generation
        # run can end before this node would have discovered its latched description.
        self.run_id = run_id
        self.max_rejected = 0
        self.node.create_subscription(RunDescription, TOPIC_RUN, self._on_run, RUN_QOS)
        self.node.create_subscription(WorkerStatus, TOPIC_WORKERS, self._on_status, STATUS_QOS)
        # w1's answers to the genomes far ahead: proof that they reached it and were simulated.
        # Best effort: a reliable reader that this slow node acknowledges late would hold up
        # the writers of the run's answers.
        self.future_answers = 0
        if watch_answers:
            self.node.create_subscription(
                EvaluationBatch, TOPIC_EVALUATION_BATCHES, self._on_answers, rclpy.qos.qos_profile_sensor_data
            )
        if genome_topic:  # a publisher there keeps w1 on the run until it reports its stop
            self.genome_pub = self.node.create_publisher(GenomeBatch, worker_genome_topic("w1"), GENOME_QOS)
        self.eval_pub = self.node.create_publisher(EvaluationBatch, TOPIC_EVALUATION_BATCHES, RESULTS_QOS)
        self.status_pub = self.node.create_publisher(WorkerStatus, TOPIC_WORKERS, STATUS_QOS)
        self.WorkerStatus = WorkerStatus
        self.sent = 0

    def _on_run(self, msg):
        self.run_id = msg.run_id

    def _on_status(self, msg):
        if msg.name == "w1":  # not this node's own heartbeats
            self.max_rejected = max(self.max_rejected, msg.rejected)

    def _on_answers(self, msg):
        self.future_answers += sum(1 for e in msg.evaluations if e.worker == "w1" and e.generation >= FAR_AHEAD)

    def bad_genomes(self):
        def genome(**fields):
            msg = self.Genome(run_id=self.run_id, generation=0, individual=0, worker="w1", gene_count=2, body_count=12)
            msg.forces = [0.0] * 72
            for k, v in fields.items():
                setattr(msg, k, v)
            return msg

        return [
            genome(run_id="foreign"),
            genome(forces=[0.0] * 71),  # wrong size
            genome(forces=[math.nan] * 72),
            genome(forces=[500.0] * 72),  # out of range
            genome(body_count=11),
            genome(gene_count=100000, forces=[0.0] * 72),
            genome(worker="someone_else"),
            # valid, but of a generation far ahead: the worker must not skip the real ones
            genome(generation=10**6),
        ]

    def bad_revocations(self):
        from npc_ga_msgs.msg import GenomeRef

        # A foreign run's, and one of a generation far ahead (it names no genome ever sent)
        return [
            GenomeRef(run_id="foreign", generation=0, individual=0, attempt=0),
            GenomeRef(run_id=self.run_id, generation=10**6, individual=0, attempt=0),
        ]

    def bad_evaluations(self):
        E = self.Evaluation
        return [
            E(run_id="foreign", generation=0, individual=0, worker="w1", fitness=1e6),
            E(run_id=self.run_id, generation=0, individual=9999, worker="w1", fitness=1e6),
            E(run_id=self.run_id, generation=0, individual=0, worker="intruder", fitness=1e6),
            E(run_id=self.run_id, generation=0, individual=1, worker="w1", attempt=5, fitness=1e6),
            E(run_id=self.run_id, generation=0, individual=2, worker="w1", fitness=math.inf),
            E(run_id=self.run_id, generation=0, individual=3, worker="w1", fitness=1.0, wall_time=-1.0),
        ]

    def flood(self, stop: threading.Event, case: str = "all"):
        """Publish bad messages, ~10 rounds a second: all kinds, or one ('future': genomes of a
        generation far ahead; 'names': heartbeats of the live run under names no topic can carry)."""
        while not stop.is_set():
            # a round every 0.1 s however many callbacks come (w1's answers, when watched)
            end = time.monotonic() + 0.1
            while not stop.is_set() and time.monotonic() < end:
                self.executor.spin_once(timeout_sec=max(0.0, end - time.monotonic()))
            if self.run_id and case == "future":
                future = self.bad_genomes()[-1]
                for g in (FAR_AHEAD, 10**6, 2**32 - 1):
                    future.generation = g
                    self.genome_pub.publish(self.GenomeBatch(genomes=[future]))
                    self.sent += 1
            elif self.run_id and case == "names":
                for name in BAD_NAMES:
                    self.status_pub.publish(self.WorkerStatus(name=name, run_id=self.run_id, capacity=4))
                    self.sent += 1
            elif self.run_id:
                bad = self.bad_genomes()
                for msg in bad:
                    self.genome_pub.publish(self.GenomeBatch(genomes=[msg]))
                self.genome_pub.publish(self.GenomeBatch(genomes=bad))  # all bad, in one batch
                self.genome_pub.publish(self.GenomeBatch())  # empty
                self.genome_pub.publish(self.GenomeBatch(genomes=bad * 10))  # over the batch limit
                self.genome_pub.publish(self.GenomeBatch(revoked=self.bad_revocations()))
                self.genome_pub.publish(self.GenomeBatch(revoked=self.bad_revocations()[:1] * 65))  # over
                self.eval_pub.publish(self.EvaluationBatch(evaluations=self.bad_evaluations()))
                # Heartbeats of the live run under names that no topic can carry; now and then,
                # so that the real worker's heartbeats still reach this node's small queue.
                if self.sent % 25 == 0:
                    for name in BAD_NAMES:
                        self.status_pub.publish(self.WorkerStatus(name=name, run_id=self.run_id, capacity=4))
                self.sent += 1


def wait_for_reader(publisher, timeout: float = 30.0) -> None:
    """Wait until `publisher` has matched a reader (a node just started), for at most `timeout` s."""
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)


def run_under_flood(procs, injector) -> int:
    """Start worker w1 once the flood reaches the coordinator (the run waits for its worker); wait for the end."""
    wait_for_reader(injector.eval_pub)
    procs.start_worker("w1")
    return wait_coordinator(procs)


@pytest.mark.parametrize("case", ["all", "future", "names"])
def test_malformed_messages_are_rejected_and_change_nothing(reference, tmp_path, monkeypatch, case):
    """Every kind of bad message at once; genomes of a generation far ahead alone (the worker
    must not skip the real ones); heartbeats of the live run under bad names alone."""
    from npc_ga.record import BagReader

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = private_domain()
    run_id = f"injected{case[:4]}"
    injector = Injector(domain, run_id, watch_answers=case == "future")
    stop = threading.Event()
    thread = threading.Thread(target=injector.flood, args=(stop, case), daemon=True)
    thread.start()
    try:
        procs, bag, _ = start_run(tmp_path, workers=0, domain=domain, run_id=run_id)
        with procs:
            code = run_under_flood(procs, injector)
            # A short run may end before the worker's next heartbeat reports its
            # rejections: it stays configured for the run, so keep flooding until it does.
            deadline = time.monotonic() + 15
            while case == "all" and injector.max_rejected == 0 and time.monotonic() < deadline:
                time.sleep(0.1)
            # Likewise, on a loaded machine the flood's publisher may meet w1 only as the run
            # ends: keep on until w1 has answered a genome far ahead, so the attack is real.
            while case == "future" and injector.future_answers == 0 and time.monotonic() < deadline:
                time.sleep(0.1)
            # The worker keeps running after the bad messages: it still answers heartbeats.
            assert procs.workers["w1"].poll() is None
    finally:
        stop.set()
        thread.join(timeout=5)
        injector.close()
    assert code == 0
    assert injector.sent > 0
    if case == "all":
        assert injector.max_rejected > 0, "the worker reported no rejected genome"
    raw = BagReader(bag).summaries()
    if case == "future":
        # w1 simulated them; its answers are stale to the coordinator (dropped, if they came
        # before the last summary), and the run below is the reference's all the same
        assert injector.future_answers > 0, "no genome far ahead reached the worker"
    else:
        # the bad evaluations or the bad heartbeats
        assert sum(s["dropped"] for s in raw) > 0, "the coordinator dropped nothing injected"
    if case == "names":
        assert "dropped the heartbeats of a worker named" in (procs.log_dir / "coordinator.log").read_text()
    assert_same_outcome(reference, outcome(bag))


def test_forged_stop_summaries_never_take_a_worker_from_its_run(reference, tmp_path, monkeypatch):
    """Workers that exit when their run ends (as evolve.launch.py starts them) serve on through
    summaries of the live run that claim it stopped, and exit when it really ends."""
    from npc_ga.nodes.qos import RESULTS_QOS, TOPIC_GENERATIONS
    from npc_ga_msgs.msg import GenerationSummary

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = private_domain()
    run_id = "forgedstop01"
    injector = Injector(domain, run_id, genome_topic=False)
    summaries = injector.node.create_publisher(GenerationSummary, TOPIC_GENERATIONS, RESULTS_QOS)
    stop = threading.Event()

    def forge():
        while not stop.is_set():
            injector.executor.spin_once(timeout_sec=0.05)
            for g in (0, 1, 10**6):
                summaries.publish(GenerationSummary(run_id=run_id, generation=g, stop_reason="max_generations"))

    thread = threading.Thread(target=forge, daemon=True)
    thread.start()
    try:
        procs, bag, _ = start_run(tmp_path, workers=0, domain=domain, run_id=run_id)
        with procs:
            wait_for_reader(summaries)
            worker = procs.start_worker("w1", exit_when_run_ends=True, run_id=run_id)
            code = wait_coordinator(procs)
            worker_code = worker.wait(timeout=30)
    finally:
        stop.set()
        thread.join(timeout=5)
        injector.close()
    assert (code, worker_code) == (0, 0)
    log = (tmp_path / "run_logs" / "w1.log").read_text()
    assert "reports its stop" in log and "its coordinator is gone" in log
    assert_same_outcome(reference, outcome(bag))


def test_an_authenticated_run_drops_every_forgery_and_equals_the_open_run(reference, tmp_path, monkeypatch):
    """With a shared secret, the flood above and a liar's answers for every real individual
    (fitness 1e9, the real worker's name and attempt, no HMAC) change nothing, and are counted."""
    from npc_ga.nodes.auth import SECRET_ENV

    monkeypatch.setenv(SECRET_ENV, "a run secret of more than sixteen bytes")
    domain = private_domain()
    run_id = "authrun00001"
    injector = Injector(domain, run_id)
    liar = injector.EvaluationBatch(
        evaluations=[
            injector.Evaluation(run_id=run_id, generation=g, individual=i, worker="w1", fitness=1e9, distance=1.0)
            for g in range(4)
            for i in range(12)
        ]
    )
    stop = threading.Event()

    def flood():
        while not stop.is_set():
            injector.eval_pub.publish(liar)
            time.sleep(0.02)

    threads = [threading.Thread(target=injector.flood, args=(stop,), daemon=True), threading.Thread(target=flood)]
    for t in threads:
        t.start()
    rejected = "rejected a genome batch without the current run's HMAC"
    try:
        procs, bag, _ = start_run(tmp_path, workers=0, domain=domain, run_id=run_id)
        with procs:
            code = run_under_flood(procs, injector)
            # On a loaded machine the flood's publisher may meet w1 only as the short run ends:
            # w1 stays configured for the run, so keep flooding until it has refused a forgery.
            deadline = time.monotonic() + 15
            while rejected not in (procs.log_dir / "w1.log").read_text() and time.monotonic() < deadline:
                time.sleep(0.1)
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=5)
        injector.close()
    assert code == 0
    log = (procs.log_dir / "coordinator.log").read_text()
    assert "authenticated run" in log and "without its HMAC" in log
    assert rejected in (procs.log_dir / "w1.log").read_text()
    from npc_ga.record import BagReader

    assert sum(s["dropped"] for s in BagReader(bag).summaries()) > 0
    assert max(s["best_fitness"] for s in BagReader(bag).summaries()) < 1e9
    assert_same_outcome(reference, outcome(bag))


FORGED = 25  # of each kind in the next test


def test_an_authenticated_run_counts_every_forgery_it_drops(reference, tmp_path, monkeypatch):
    """Forged answers to the coordinator and forged genome batches to a worker, each kind sent once its
    reader is matched (reliable topics): every one is counted, none is lost, and the run is undisturbed."""
    from npc_ga.nodes.auth import SECRET_ENV

    monkeypatch.setenv(SECRET_ENV, "a run secret of more than sixteen bytes")
    domain = private_domain()
    run_id = "authcount001"
    injector = Injector(domain, run_id)
    try:
        procs, bag, _ = start_run(tmp_path, workers=0, domain=domain, run_id=run_id)
        with procs:
            wait_for_reader(injector.eval_pub)
            for i in range(FORGED):  # the run waits for its worker meanwhile
                liar = injector.Evaluation(run_id=run_id, generation=0, individual=i % 12, worker="w1", fitness=1e9)
                injector.eval_pub.publish(injector.EvaluationBatch(evaluations=[liar]))
                time.sleep(0.02)
            procs.start_worker("w1", exit_when_run_ends=True)
            wait_for_reader(injector.genome_pub)
            genome = injector.bad_genomes()[-1]  # well formed, of this run, for w1: only its HMAC is missing
            genome.generation = 0
            for _ in range(FORGED):
                injector.genome_pub.publish(injector.GenomeBatch(genomes=[genome]))
                time.sleep(0.02)
            code = wait_coordinator(procs)
            injector.node.destroy_publisher(injector.genome_pub)  # else w1 stays on the run: a peer is on its topic
            procs.workers["w1"].wait(timeout=60)
    finally:
        injector.close()
    assert code == 0
    log = (procs.log_dir / "coordinator.log").read_text()
    assert f"authentication: dropped {FORGED} messages of this run without its HMAC" in log
    assert f"{FORGED} messages rejected since it started" in (procs.log_dir / "w1.log").read_text()
    assert_same_outcome(reference, outcome(bag))


# CDR that no GenomeBatch deserializes from: a sequence claiming 2**31 - 1 genomes
GARBAGE_CDR = b"\x00\x01\x00\x00\xff\xff\xff\x7f" + b"\xab" * 40


def test_garbage_bytes_on_a_workers_topic_are_counted_as_rejected(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = private_domain()
    injector = Injector(domain, "")
    try:
        with RunProcesses(env=ros_env(domain), log_dir=tmp_path / "logs") as procs:
            procs.start_worker("w1")
            deadline = time.monotonic() + 60
            while injector.genome_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
                injector.executor.spin_once(timeout_sec=0.1)
            for _ in range(10):
                injector.genome_pub.publish(GARBAGE_CDR)
            deadline = time.monotonic() + 30
            while injector.max_rejected < 10 and time.monotonic() < deadline:
                injector.executor.spin_once(timeout_sec=0.1)
            assert procs.workers["w1"].poll() is None  # alive after the garbage
    finally:
        injector.close()
    assert injector.max_rejected == 10
    log = (tmp_path / "logs" / "w1.log").read_text(errors="replace")
    assert "does not deserialize" in log and "Traceback" not in log


@pytest.mark.parametrize(
    "key,value,name",
    [
        ("ga", {"population_size": 1}, "ga.population_size"),
        ("sim", {"physics_dt": -1.0}, "sim.physics_dt"),
        ("coordinator", {"storage": "tape"}, "coordinator.storage"),
    ],
)
def test_bad_parameter_file_fails_fast_naming_the_parameter(tmp_path, key, value, name):
    config = {**SMALL, key: {**SMALL.get(key, {}), **value}}
    path = write_config(tmp_path / "bad.yaml", config)
    procs = RunProcesses(env=ros_env(private_domain()), log_dir=tmp_path / "logs")
    with procs:
        procs.start_coordinator(path)
        code = procs.coordinator.wait(timeout=30)
    text = (tmp_path / "logs" / "coordinator.log").read_text()
    assert code == 2
    assert name in text and "Traceback" not in text


def test_cli_refuses_a_bad_config_before_starting_anything(tmp_path):
    path = write_config(tmp_path / "bad.yaml", {**SMALL, "ga": {"keep_best": 0.8, "keep_random": 0.5}})
    proc = subprocess.run(
        [sys.executable, "-m", "npc_ga.cli", "evolve", "--config", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
    )
    assert proc.returncode == 2
    assert "ga.keep" in proc.stderr and "Traceback" not in proc.stderr


def test_yaml_null_in_a_parameter_file_means_off(tmp_path):
    from npc_ga.record import BagReader

    config = {**SMALL, "ga": {**SMALL["ga"], "target_fitness": None, "max_generations": 2}}
    bag = run_evolution(tmp_path, workers=1, config=config)
    description = BagReader(bag).run_description()
    import json

    assert json.loads(description["config_json"])["ga"]["target_fitness"] is None
    assert [s["stop_reason"] for s in BagReader(bag).summaries()][-1] == "max_generations"


def test_time_scale_changes_the_pace_never_the_result(reference, tmp_path):
    from npc_ga.record import BagReader

    scale = 6.0
    config = {**SMALL, "coordinator": {**SMALL["coordinator"], "time_scale": scale}}
    bag = run_evolution(tmp_path, workers=3, config=config)
    assert_same_outcome(reference, outcome(bag))
    reader = BagReader(bag)
    simulated = sum(e["sim_time"] for g in reader.complete_generations() for e in reader.generation(g).evaluations)
    evolution = sum(s["wall_time"] for s in reader.summaries())
    # Three workers in parallel, each holding every answer until sim_time / scale.
    assert evolution >= simulated / scale / 3


def test_live_run_can_be_inspected_without_ros2cli(tmp_path):
    paced = {
        **SMALL,
        "ga": {**SMALL["ga"], "max_generations": 40},
        "coordinator": {**SMALL["coordinator"], "time_scale": 2.0},
    }
    procs, _bag, domain = start_run(tmp_path, workers=1, config=paced)
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}

    def cli(*args):
        return subprocess.run(
            [sys.executable, "-m", "npc_ga.cli", *args, "--domain-id", str(domain)],
            capture_output=True,
            text=True,
            timeout=60,
            env=env,
        )

    with procs:
        topics = cli("topics", "--wait", "3")
        # Node names come by their own discovery messages, eventually (later under load):
        # ask again, as a user would, for up to 30 s rather than wait long every time.
        asked_until = time.monotonic() + 30
        while True:
            nodes = cli("nodes", "--wait", "2")
            if "/npc_ga_coordinator" in nodes.stdout or time.monotonic() > asked_until:
                break
        summary = cli("echo", "/npc_ga/generations", "--count", "1", "--timeout", "30")
        heartbeat = cli("echo", "/npc_ga/workers", "--count", "1", "--timeout", "30")
        # Until Ctrl-C: what it printed stands, and it stops without a traceback.
        endless = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "npc_ga.cli",
                "echo",
                "/npc_ga/workers",
                "--count",
                "0",
                "--timeout",
                "0",
                "--domain-id",
                str(domain),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        try:
            first = endless.stdout.readline()  # blocks until the first heartbeat is printed
            endless.send_signal(signal.SIGINT)
            rest, endless_err = endless.communicate(timeout=30)
        finally:
            if endless.poll() is None:
                endless.kill()
        assert procs.coordinator.poll() is None, "the run ended before it was inspected"
    assert "/npc_ga/generations [npc_ga_msgs/msg/GenerationSummary]" in topics.stdout
    assert "/npc_ga/worker/w1/genomes [npc_ga_msgs/msg/GenomeBatch]" in topics.stdout
    assert "/npc_ga_coordinator" in nodes.stdout
    assert summary.returncode == 0 and "best_fitness: " in summary.stdout
    assert heartbeat.returncode == 0 and "name: w1" in heartbeat.stdout
    assert "name: w1" in first + rest and endless.returncode == 130
    assert "Traceback" not in endless_err and "Exception ignored" not in endless_err, endless_err


def test_ctrl_c_stops_the_whole_run_cleanly(tmp_path):
    import re

    config = {**SMALL, "ga": {**SMALL["ga"], "max_generations": 500}}
    path = write_config(tmp_path / "long.yaml", config)
    logs = tmp_path / "logs"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "npc_ga.cli",
            "evolve",
            "--config",
            str(path),
            "--workers",
            "2",
            "--quiet",
            "--log-dir",
            str(logs),
            "--bag",
            str(tmp_path / "bag"),
            "--domain-id",
            str(private_domain()),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
    )
    try:
        deadline = time.monotonic() + 60
        while generations_logged(logs / "coordinator.log") < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert "interrupted (SIGINT), stopping the run" in err and "Traceback" not in err
    # Every node it started is gone (worker node names carry their pids).
    pids = {int(p) for w in ("w1", "w2") for p in re.findall(r"npc_ga_worker_(\d+)", (logs / f"{w}.log").read_text())}
    assert len(pids) == 2
    for pid in pids:
        assert not os.path.exists(f"/proc/{pid}") or open(f"/proc/{pid}/stat").read().split()[2] == "Z"


class StandInCoordinator(Peer):
    """A node in this test process that announces a run and sends one worker genome batches."""

    def __init__(self, domain: int, run_id: str, config: dict):
        from npc_ga.config import RunConfig
        from npc_ga.nodes.qos import (
            GENOME_QOS,
            RESULTS_QOS,
            RUN_QOS,
            STATUS_QOS,
            TOPIC_EVALUATION_BATCHES,
            TOPIC_RUN,
            TOPIC_WORKERS,
            worker_genome_topic,
        )
        from npc_ga_msgs.msg import EvaluationBatch, GenomeBatch, RunDescription, WorkerStatus

        self.GenomeBatch = GenomeBatch
        self.config = RunConfig.from_dict(config)
        self.run_id = run_id
        super().__init__(domain, "stand_in")
        self.answers: list[tuple[int, int, int]] = []  # (generation, individual, attempt)
        self.status = None
        self.node.create_subscription(
            EvaluationBatch,
            TOPIC_EVALUATION_BATCHES,
            lambda b: self.answers.extend((e.generation, e.individual, e.attempt) for e in b.evaluations),
            RESULTS_QOS,
        )
        self.node.create_subscription(WorkerStatus, TOPIC_WORKERS, self._on_status, STATUS_QOS)
        self.genome_pub = self.node.create_publisher(GenomeBatch, worker_genome_topic("w1"), GENOME_QOS)
        run = RunDescription(
            run_id=run_id,
            seed=self.config.seed,
            config_json=self.config.to_json(),
            body_count=self.config.genome.bodies,
            gene_size=self.config.genome.size,
        )
        self.node.create_publisher(RunDescription, TOPIC_RUN, RUN_QOS).publish(run)

    def _on_status(self, msg):
        if msg.run_id == self.run_id:
            self.status = msg

    def genome(self, individual: int, attempt: int):
        import numpy as np

        from npc_ga.ga.engine import Candidate
        from npc_ga.nodes.messages import genome_msg

        genes = np.random.default_rng(individual).integers(-100, 101, size=(5, self.config.genome.size))
        cand = Candidate(0, individual, genes.astype(np.int8), (), "random", individual)
        return genome_msg(self.run_id, 0, cand, "w1", attempt)

    def ref(self, individual: int, attempt: int, run_id: str | None = None):
        from npc_ga_msgs.msg import GenomeRef

        return GenomeRef(
            run_id=self.run_id if run_id is None else run_id, generation=0, individual=individual, attempt=attempt
        )


def test_worker_skips_a_revoked_genome_but_not_its_resend_nor_a_foreign_revocation(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = private_domain()
    coordinator = StandInCoordinator(domain, "revoketest01", SMALL)
    try:
        with RunProcesses(env=ros_env(domain), log_dir=tmp_path / "logs") as procs:
            procs.start_worker("w1")
            assert coordinator.spin_until(
                lambda: coordinator.status is not None and coordinator.genome_pub.get_subscription_count() > 0, 60
            ), "the worker never took up the run"
            # In order on one reliable topic: the worker takes the revocations before it
            # gets to the second batch, whatever the timing.
            coordinator.genome_pub.publish(coordinator.GenomeBatch(genomes=[coordinator.genome(0, 0)]))
            coordinator.genome_pub.publish(
                coordinator.GenomeBatch(revoked=[coordinator.ref(1, 0), coordinator.ref(2, 0, run_id="someotherrun")])
            )
            coordinator.genome_pub.publish(
                coordinator.GenomeBatch(
                    genomes=[coordinator.genome(1, 0), coordinator.genome(1, 1), coordinator.genome(2, 0)]
                )
            )
            assert coordinator.spin_until(lambda: len(coordinator.answers) >= 3, 30), coordinator.answers
            # an answer to the revoked attempt would come in the same batches, before the last one
            coordinator.spin_until(lambda: coordinator.status.rejected > 0, 5)
            assert sorted(coordinator.answers) == [(0, 0, 0), (0, 1, 1), (0, 2, 0)]
            assert coordinator.status.rejected == 1  # the foreign revocation, named in the log
            assert procs.workers["w1"].poll() is None
        log = (tmp_path / "logs" / "w1.log").read_text()
        assert "rejected revocation of gen 0 ind 2" in log and "someotherrun" in log
    finally:
        coordinator.close()


def test_spoofed_revocations_of_real_genomes_cost_a_worker_timeout_not_a_deadline(reference, tmp_path, monkeypatch):
    """Revocations of every real genome of the run, attempts 0-2, flooded onto w1's topic: w1 skips
    the genomes they name and says it is idle with nothing queued, so the coordinator sends them
    again after worker_timeout (1 s here), not after eval_deadline (300 s here); and the flood
    never keeps w1 from the genomes it holds."""
    from npc_ga.record import BagReader
    from npc_ga_msgs.msg import GenomeRef

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = private_domain()
    run_id = "spoofrevoke1"
    injector = Injector(domain, run_id)
    count, generations = SMALL["ga"]["population_size"], SMALL["ga"]["max_generations"]
    spoofs = [
        injector.GenomeBatch(
            revoked=[
                GenomeRef(run_id=run_id, generation=g, individual=i, attempt=a) for i in range(count) for a in range(3)
            ]
        )
        for g in range(generations)
    ]
    stop = threading.Event()

    def spoof():
        while not stop.is_set():
            injector.executor.spin_once(timeout_sec=0.05)
            for batch in spoofs:
                injector.genome_pub.publish(batch)
                injector.sent += 1

    thread = threading.Thread(target=spoof, daemon=True)
    thread.start()
    try:
        config = {**SMALL, "coordinator": {**SMALL["coordinator"], "eval_deadline": 300.0}}
        cfg, bag = write_config(tmp_path / "run.yaml", config), tmp_path / "run_bag"
        procs = RunProcesses(env=ros_env(domain), log_dir=tmp_path / "run_logs")
        with procs:
            # w1 first, and the run only once the spoofs reach it: a short run whose worker
            # is discovered late would end before any spoof arrived
            procs.start_worker("w1", run_id=run_id)
            wait_for_reader(injector.genome_pub)
            started = time.monotonic()
            procs.start_coordinator(cfg, {"coordinator.bag_path": str(bag), "run_id": run_id})
            code = wait_coordinator(procs, timeout=280)
            elapsed = time.monotonic() - started
    finally:
        stop.set()
        thread.join(timeout=5)
        injector.close()
    assert code == 0
    summaries = BagReader(bag).summaries()
    assert sum(s["resent"] for s in summaries) >= count, "the spoofed revocations made w1 skip nothing"
    assert elapsed < 200, f"{elapsed:.0f} s: a generation waited for eval_deadline"
    assert injector.sent > 100
    assert_same_outcome(reference, outcome(bag))


@pytest.mark.parametrize("secured", ["authenticated", "audited"])
def test_injected_genomes_of_real_individuals_never_change_the_run(reference, tmp_path, monkeypatch, secured):
    """Valid genomes of the live run, under real individuals, w1's name and attempts 0-2, flooded
    onto w1's topic: w1 would answer them as its own. An authenticated run drops them unread; an
    open run with every answer audited (audit_rate 1) replaces each answer they produced."""
    import numpy as np

    from npc_ga.ga.engine import Candidate
    from npc_ga.nodes.auth import SECRET_ENV
    from npc_ga.nodes.messages import genome_msg
    from npc_ga.record import BagReader

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    config = SMALL
    if secured == "authenticated":
        monkeypatch.setenv(SECRET_ENV, "a run secret of more than sixteen bytes")
    else:
        monkeypatch.delenv(SECRET_ENV, raising=False)
        config = {**SMALL, "coordinator": {**SMALL["coordinator"], "audit_rate": 1.0}}
    domain = private_domain()
    run_id = f"inject{secured[:6]}"
    injector = Injector(domain, run_id)
    count, generations = SMALL["ga"]["population_size"], SMALL["ga"]["max_generations"]
    size = 12 * 3
    rng = np.random.default_rng(0)
    fakes = [
        injector.GenomeBatch(
            genomes=[
                genome_msg(
                    run_id,
                    g,
                    Candidate(g, i, rng.integers(-100, 101, (15, size)).astype(np.int8), (), "random", i),
                    "w1",
                    a,
                )
                for i in range(count)
            ]
        )
        for g in range(generations)
        for a in range(3)
    ]

    def inject():
        injector.executor.spin_once(timeout_sec=0.05)
        for batch in fakes:
            injector.genome_pub.publish(batch)
            injector.sent += len(batch.genomes)

    try:
        # w1 first, serving only this run, and the coordinator once the forgeries reach w1:
        # a short run could otherwise end before the injector has matched w1's genome topic
        procs, bag = run_flooded(
            tmp_path, config, domain, run_id, 1, inject, 0.0, lambda: injector.genome_pub.get_subscription_count() > 0
        )
    finally:
        injector.close()
    assert injector.sent >= 1000
    reader = BagReader(bag)
    if secured == "authenticated":
        log = (procs.log_dir / "w1.log").read_text()
        assert "rejected a genome batch without the current run's HMAC" in log
    else:
        # w1 answered injected genomes, and each such answer was replaced
        assert reader.audit_findings(), "no injected genome was ever answered"
    assert_same_outcome(reference, outcome(bag))
