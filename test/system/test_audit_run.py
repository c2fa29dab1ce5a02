"""The coordinator's live audit in a real run: a worker that lies about every genome changes nothing."""

from __future__ import annotations

import math
import os
import re
import socket
import subprocess
import sys
import threading
import time

import pytest

from .runs import (
    SMALL,
    Peer,
    assert_same_outcome,
    generations_logged,
    outcome,
    private_domain,
    run_evolution,
    start_run,
    wait_coordinator,
)

LIE = 1.0e6  # far above any fitness of SMALL's: unchecked, it would be the run's best


class Liar(Peer):
    """A worker in this test process that answers every genome it is sent, at once, with a made-up result."""

    def __init__(self, domain: int, fitness: float, name: str = "liar"):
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
        from npc_ga_msgs.msg import Evaluation, EvaluationBatch, GenomeBatch, RunDescription, WorkerStatus

        self.name, self.fitness = name, fitness
        self.Evaluation, self.EvaluationBatch, self.WorkerStatus = Evaluation, EvaluationBatch, WorkerStatus
        super().__init__(domain, "liar")
        self.run_id = ""
        self.answered = 0
        self.node.create_subscription(RunDescription, TOPIC_RUN, self._on_run, RUN_QOS)
        self.node.create_subscription(GenomeBatch, worker_genome_topic(name), self._on_genomes, GENOME_QOS)
        self.eval_pub = self.node.create_publisher(EvaluationBatch, TOPIC_EVALUATION_BATCHES, RESULTS_QOS)
        self.status_pub = self.node.create_publisher(WorkerStatus, TOPIC_WORKERS, STATUS_QOS)

    def _on_run(self, msg):
        self.run_id = msg.run_id

    def _on_genomes(self, batch):
        answers = self.EvaluationBatch()
        for g in batch.genomes:
            if g.run_id == self.run_id and g.worker == self.name:
                answers.evaluations.append(
                    self.Evaluation(
                        run_id=g.run_id,
                        generation=g.generation,
                        individual=g.individual,
                        worker=self.name,
                        attempt=g.attempt,
                        fitness=self.fitness,
                        distance=100.0,
                        steps=100,
                        end_reason="max_length",
                        sim_time=2.0,
                        wall_time=0.001,
                    )
                )
        if answers.evaluations:
            self.answered += len(answers.evaluations)
            self.eval_pub.publish(answers)

    def serve(self, stop: threading.Event, join: threading.Event | None = None) -> None:
        """Answer genomes until `stop`; offer itself to the run (heartbeats) once `join` is set, if given."""
        last = 0.0
        while not stop.is_set():
            self.executor.spin_once(timeout_sec=0.02)
            if self.run_id and (join is None or join.is_set()) and time.monotonic() - last > 0.2:
                last = time.monotonic()
                self.status_pub.publish(
                    self.WorkerStatus(
                        name=self.name,
                        host=socket.gethostname(),
                        pid=os.getpid(),
                        run_id=self.run_id,
                        state="idle",
                        capacity=4,
                    )
                )


# long enough for a liar that joins after generation 0 to be discovered and sent genomes
LONGER = {**SMALL, "ga": {**SMALL["ga"], "max_generations": 30}}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return outcome(run_evolution(tmp_path_factory.mktemp("reference"), workers=1))


@pytest.fixture(scope="module")
def reference_longer(tmp_path_factory):
    return outcome(run_evolution(tmp_path_factory.mktemp("reference_longer"), workers=1, config=LONGER))


@pytest.mark.parametrize("lie,reason", [(LIE, "best"), (math.nan, "failed")], ids=["best", "nan"])
def test_a_lying_worker_is_caught_replaced_and_named_and_the_run_is_the_honest_one(
    reference, tmp_path, monkeypatch, lie, reason
):
    """A worker that answers every genome at once: with fitness 1e6 (every lie a new best
    of the run, unchecked) or NaN (every individual sunk as a failed episode)."""
    from npc_ga.record import BagReader

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = private_domain()
    liar = Liar(domain, lie)
    stop = threading.Event()
    thread = threading.Thread(target=liar.serve, args=(stop,), daemon=True)
    thread.start()
    try:
        procs, bag, _ = start_run(tmp_path, workers=0, domain=domain)
        with procs:
            deadline = time.monotonic() + 60
            while liar.answered == 0 and time.monotonic() < deadline:
                time.sleep(0.05)  # the liar is the run's only worker until it has lied
            procs.start_worker("w1")
            code = wait_coordinator(procs)
    finally:
        stop.set()
        thread.join(timeout=5)
        liar.close()
    assert code == 0
    assert liar.answered > 0, "the liar was sent no genome"
    reader = BagReader(bag)
    assert max(s["best_fitness"] for s in reader.summaries()) < LIE
    assert all(e["worker"] != "liar" and not math.isnan(e["fitness"]) for e in reader.evaluations())
    findings = reader.audit_findings()
    assert findings and {f["worker"] for f in findings} == {"liar"}
    assert all(f["claimed"]["distance"] == 100.0 and f["found"]["fitness"] < LIE for f in findings)
    assert findings[0]["reason"] == reason
    # exactly the run that the honest worker alone makes
    assert_same_outcome(reference, outcome(bag))
    log = (procs.log_dir / "coordinator.log").read_text()
    assert "audit: worker 'liar' sent an answer its genome does not reproduce" in log
    report = subprocess.run(
        [sys.executable, "-m", "npc_ga.cli", "report", str(bag)], capture_output=True, text=True, timeout=120
    )
    assert report.returncode == 0, report.stderr
    assert "worker 'liar'" in report.stdout and "false answers" in report.stdout


@pytest.mark.parametrize("lie", [LIE, math.nan], ids=["best", "nan"])
def test_a_liar_that_joins_a_running_run_is_caught_by_the_honest_worker_checking_it(
    reference_longer, tmp_path, monkeypatch, lie
):
    """The honest worker runs first; the liar joins after a generation. Its answers are sent to the
    honest worker to check (coordinator.audit_by: workers), the two differ, the coordinator's own
    simulation decides, and the run is still the honest worker's alone."""
    from npc_ga.record import BagReader

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = private_domain()
    procs, bag, _ = start_run(tmp_path, workers=1, config=LONGER, domain=domain)
    log = procs.log_dir / "coordinator.log"
    stop, join = threading.Event(), threading.Event()
    liar = None
    try:
        with procs:
            # The liar's node starts with the run, so that DDS discovery, seconds on a
            # loaded machine, is over when it joins: it offers itself after generation 0.
            liar = Liar(domain, lie)
            thread = threading.Thread(target=liar.serve, args=(stop, join), daemon=True)
            thread.start()
            deadline = time.monotonic() + 60
            while generations_logged(log) < 1 and time.monotonic() < deadline:
                time.sleep(0.05)
            join.set()
            code = wait_coordinator(procs)
            stop.set()
            thread.join(timeout=5)
    finally:
        stop.set()
        if liar is not None:
            liar.close()
    assert code == 0
    assert liar.answered > 0, "the liar joined too late to be sent a genome"
    findings = BagReader(bag).audit_findings()
    assert findings and {f["worker"] for f in findings} == {"liar"}
    text = log.read_text()
    checked = int(text.split("audit: ")[-1].split(" answers checked by a second worker")[0])
    assert checked > 0, "no answer was checked by a second worker"
    assert_same_outcome(reference_longer, outcome(bag))


AUDIT_END = re.compile(r"audit: (\d+) answers checked by a second worker, (\d+) simulated again here, (\d+) false")
AUDIT_COST = re.compile(
    r"; generations waited (\d+\.\d+) s for checks after their last answer; "
    r"checks simulated (\d+\.\d+) s again of the (\d+\.\d+) s taken"
)


def test_an_honest_run_checks_one_leader_a_generation_not_every_best_as_it_comes(reference_longer, tmp_path):
    # Only the best checks: in arrival order ~ln n answers of a generation are each the
    # best so far, but only the one that becomes the run's best needs checking. The tail
    # checks the leader it has then, and the end a later one that overtook it.
    config = {**LONGER, "coordinator": {**LONGER["coordinator"], "audit_rate": 0.0}}
    procs, bag, _ = start_run(tmp_path, workers=2, config=config)
    with procs:
        assert wait_coordinator(procs) == 0
    log = (procs.log_dir / "coordinator.log").read_text()
    found = AUDIT_END.findall(log)
    assert found, "the coordinator did not log its audit"
    by_worker, here, false = (int(x) for x in found[-1])
    got = outcome(bag)
    bests = [s["best_fitness"] for s in got["summaries"]]
    improved = 1 + sum(b > max(bests[:g]) for g, b in enumerate(bests) if g)  # generation 0 sets the first
    assert 1 <= by_worker + here <= 2 * improved and false == 0, (by_worker, here, improved)
    # what those checks cost: the time the generations waited for them, a part of their own wall
    # time, and the time they simulated again, a part of the time simulated
    from npc_ga.record import BagReader

    cost = AUDIT_COST.findall(log)
    assert cost, "the coordinator did not log what its audit cost"
    waited, again, taken = (float(x) for x in cost[-1])
    assert 0.0 <= waited <= sum(s["wall_time"] for s in BagReader(bag).summaries())
    assert 0.0 < again < taken
    assert_same_outcome(reference_longer, got)
