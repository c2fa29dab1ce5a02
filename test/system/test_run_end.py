"""exit_when_run_ends: a worker that serves one run exits 0 when that run ends; by default it waits for the next."""

from __future__ import annotations

import signal
import time

from npc_ga.launcher import RunProcesses, ros_env

from .runs import SMALL, private_domain, wait_coordinator, write_config
from .test_signals import assert_clean_exit, wait_for_line


def start(tmp_path, config: dict) -> RunProcesses:
    """Start a coordinator, worker `once` (exit_when_run_ends) and worker `always` (the default)."""
    procs = RunProcesses(env=ros_env(private_domain()), log_dir=tmp_path / "logs")
    procs.start_coordinator(
        write_config(tmp_path / "run.yaml", config), {"coordinator.bag_path": str(tmp_path / "bag")}
    )
    procs.start_worker("once", exit_when_run_ends=True)
    procs.start_worker("always")
    return procs


def test_worker_exits_when_its_run_stops(tmp_path):
    with start(tmp_path, SMALL) as procs:
        assert wait_coordinator(procs) == 0
        assert_clean_exit(procs.workers["once"], procs.log_dir / "once.log", timeout=15)
        time.sleep(1.5)  # past the once-a-second look at the coordinator
        assert procs.workers["always"].poll() is None, "a worker without exit_when_run_ends left"
    # it leaves once the coordinator that reported the stop is gone: a stop summary alone may be forged
    log = (procs.log_dir / "once.log").read_text()
    assert "its coordinator is gone after its stop (max_generations): exiting (exit_when_run_ends)" in log


def test_worker_exits_when_the_coordinator_leaves_without_a_final_summary(tmp_path):
    """A coordinator stopped mid-run sends no stop summary: the worker sees it leave the graph."""
    config = {**SMALL, "ga": {**SMALL["ga"], "max_generations": 100000}}
    with start(tmp_path, config) as procs:
        wait_for_line(procs.log_dir / "coordinator.log", "generation 0:", procs.coordinator)
        procs.coordinator.send_signal(signal.SIGTERM)
        assert_clean_exit(procs.coordinator, procs.log_dir / "coordinator.log")
        assert_clean_exit(procs.workers["once"], procs.log_dir / "once.log", timeout=20)
        assert procs.workers["always"].poll() is None
    assert "is gone: exiting (exit_when_run_ends)" in (procs.log_dir / "once.log").read_text()
