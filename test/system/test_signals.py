"""SIGINT and SIGTERM end every node with exit code 0, mid-episode, under either executor."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from npc_ga.launcher import RunProcesses, ros_env

from .runs import private_domain, write_config

REPO = Path(__file__).resolve().parents[2]
# What a node must never print on its way out: a C++ abort, a Python traceback,
# or rclpy's report of an exception raised inside a callback.
FAULTS = ("terminate called", "Traceback", "Exception in", "Error occurred", "[FATAL]")


def endless_demo(tmp: Path) -> Path:
    """Write config/demo.yaml as a run that never stops by itself, with a quick liveness timeout."""
    config = yaml.safe_load((REPO / "config" / "demo.yaml").read_text())["/**"]["ros__parameters"]
    config["ga"].update(max_generations=100000, target_fitness=None)
    # A killed worker's genomes come back after worker_timeout: keep the next worker fed.
    config["coordinator"].update(worker_timeout=1.0, heartbeat_period=0.2, bag_dir=str(tmp / "runs"))
    return write_config(tmp / "endless.yaml", config)


def wait_for_line(log: Path, text: str, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Wait until `text` appears in `log`; fail with the log if the process ends or time runs out."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    raise AssertionError(f"{text!r} never appeared in {log.name}:\n{log.read_text(errors='replace')[-3000:]}")


def assert_clean_exit(proc: subprocess.Popen, log: Path, timeout: float = 20.0) -> None:
    """Assert `proc` exits 0 within `timeout` and its log holds none of FAULTS."""
    try:
        code = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise AssertionError(
            f"{log.name} did not exit on its signal:\n{log.read_text(errors='replace')[-3000:]}"
        ) from None
    text = log.read_text(errors="replace")
    assert code == 0, f"{log.name} exited with {code}:\n{text[-3000:]}"
    assert not [f for f in FAULTS if f in text], text[-3000:]


@pytest.mark.parametrize("executor,signals", [("events", 20), ("single", 4)])
def test_sigint_mid_episode_ends_a_worker_with_code_0(tmp_path, monkeypatch, executor, signals):
    """Restart a worker `signals` times against one coordinator; each SIGINT lands while it simulates."""
    monkeypatch.setenv("NPC_GA_EXECUTOR", executor)
    rng = random.Random(20261216)
    procs = RunProcesses(env=ros_env(private_domain()), log_dir=tmp_path / "logs")
    with procs:
        procs.start_coordinator(endless_demo(tmp_path))
        # The next worker starts (Python, DART, discovery: the slow part) while the
        # current one simulates and then exits.
        upcoming = procs.start_worker("w1")
        for i in range(signals):
            name, worker = f"w{i + 1}", upcoming  # a new name each time: nothing of a predecessor held against it
            log = procs.log_dir / f"{name}.log"
            wait_for_line(log, "configured for run", worker)
            if i + 1 < signals:
                upcoming = procs.start_worker(f"w{i + 2}")
            time.sleep(rng.uniform(0.3, 0.8))  # well inside its first batch of episodes
            worker.send_signal(signal.SIGINT)
            assert_clean_exit(worker, log)
        assert procs.coordinator.poll() is None, "the coordinator died while its workers came and went"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("executor", ["events", "single"])
def test_coordinator_and_worker_end_with_code_0_on_a_signal(tmp_path, monkeypatch, executor, sig):
    """Mid-run, a signal to each node ends it with code 0; the coordinator's bag stays readable."""
    from npc_ga.record import BagReader

    monkeypatch.setenv("NPC_GA_EXECUTOR", executor)
    procs = RunProcesses(env=ros_env(private_domain()), log_dir=tmp_path / "logs")
    bag = tmp_path / "bag"
    with procs:
        procs.start_coordinator(endless_demo(tmp_path), {"coordinator.bag_path": str(bag)})
        worker = procs.start_worker("w1")
        coordinator_log = procs.log_dir / "coordinator.log"
        wait_for_line(coordinator_log, "generation 0:", procs.coordinator)
        worker.send_signal(sig)
        assert_clean_exit(worker, procs.log_dir / "w1.log")
        procs.coordinator.send_signal(sig)
        assert_clean_exit(procs.coordinator, coordinator_log)
    assert len(BagReader(bag).summaries()) >= 1


def test_a_worker_started_by_hand_ends_with_code_0_on_sigterm(tmp_path):
    """A worker started as `python -m npc_ga.nodes.worker` (no launcher) ends cleanly on SIGTERM."""
    log = tmp_path / "w.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "npc_ga.nodes.worker"],
            env=ros_env(private_domain()),
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    try:
        wait_for_line(log, "waiting for a run", proc)
        proc.send_signal(signal.SIGTERM)
        assert_clean_exit(proc, log)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
