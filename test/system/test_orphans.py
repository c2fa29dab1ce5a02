"""Nodes started by `npc-ga evolve` (the launcher) end with it, however it dies; nodes started by hand do not."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from npc_ga.launcher import ros_env

from .runs import SMALL, private_domain, write_config
from .test_signals import wait_for_line

# The venv's console script, beside the interpreter that runs the tests.
NPC_GA = str(Path(sys.executable).parent / "npc-ga")


def process_state(pid: int) -> str | None:
    """Return the state letter of process `pid` (R, S, Z, ...), or None if there is none."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return None


def running(pid: int) -> bool:
    """Return whether `pid` runs (exists and is not a zombie)."""
    return process_state(pid) not in (None, "Z", "X")


def children(pid: int) -> list[int]:
    """Return the pids of the processes whose parent is `pid`."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                ppid = int(Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                found.append(int(entry))
    return found


def wait_gone(pids, timeout: float) -> list[int]:
    """Wait up to `timeout` s for every pid to stop running; return those still running."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and any(running(p) for p in pids):
        time.sleep(0.05)
    return [p for p in pids if running(p)]


def end_by_pid(pids) -> None:
    """SIGKILL whatever of `pids` still runs (a failed test must not leave nodes behind)."""
    for pid in pids:
        if running(pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGHUP], ids=["SIGKILL", "SIGHUP"])
def test_nodes_end_when_evolve_dies(tmp_path, sig):
    """SIGKILL (no chance to clean up) or SIGHUP (the terminal closed) of evolve ends every node it started."""
    config = {**SMALL, "ga": {**SMALL["ga"], "max_generations": 100000}}
    path = write_config(tmp_path / "long.yaml", config)
    logs = tmp_path / "logs"
    evolve = subprocess.Popen(
        [
            NPC_GA,
            "evolve",
            "--config",
            str(path),
            "--workers",
            "2",
            "--quiet",
            "--bag",
            str(tmp_path / "bag"),
            "--log-dir",
            str(logs),
            "--domain-id",
            str(private_domain()),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
    )
    nodes: list[int] = []
    try:
        wait_for_line(logs / "coordinator.log", "generation 0:", evolve)
        nodes = children(evolve.pid)
        assert len(nodes) == 3, nodes  # the coordinator and two workers
        evolve.send_signal(sig)
        # Not reaped yet after SIGKILL: the nodes must see a zombie parent as gone.
        left = wait_gone(nodes, timeout=10)
        assert not left, f"nodes still running after {signal.Signals(sig).name} of evolve: {left}"
    finally:
        try:
            evolve.wait(timeout=20)  # after SIGHUP it stops its nodes, then exits by itself
        except subprocess.TimeoutExpired:
            evolve.kill()
            evolve.wait(timeout=30)
        end_by_pid(nodes)
    # SIGKILL: the nodes saw their parent go; SIGHUP: evolve stopped them as on Ctrl-C, and said so.
    if sig == signal.SIGHUP:
        assert evolve.returncode == 130
    # Either way the coordinator stopped as on SIGTERM: the bag it closed holds what it told.
    log = (logs / "coordinator.log").read_text()
    why = "stopping: the parent process" if sig == signal.SIGKILL else "stopping: SIGINT"
    assert why in log and "Traceback" not in log, log[-2000:]
    from npc_ga.record import BagReader

    assert len(BagReader(tmp_path / "bag").summaries()) >= 1


# Waits until the worker it started is up, prints its pid, exits.
WAIT_AND_PRINT = (
    "import time\nwhile 'waiting for a run' not in open(LOG).read():\n    time.sleep(0.05)\nprint(proc.pid)\n"
)


def start_and_leave(tmp_path: Path, start: str) -> int:
    """Run a Python process that starts a worker by `start`, waits until it is up and exits; return its pid."""
    starter = subprocess.run(
        [sys.executable, "-c", start + WAIT_AND_PRINT],
        capture_output=True,
        text=True,
        timeout=60,
        env=ros_env(private_domain()),
        cwd=tmp_path,
    )
    assert starter.returncode == 0, starter.stderr
    return int(starter.stdout.split()[-1])


def test_a_worker_started_by_hand_outlives_its_starter(tmp_path):
    pid = start_and_leave(
        tmp_path,
        (
            "import subprocess, sys\n"
            "LOG = 'w1.log'\n"
            "out = open(LOG, 'wb')\n"
            "proc = subprocess.Popen([sys.executable, '-m', 'npc_ga.nodes.worker'], stdout=out, stderr=out,\n"
            "                        start_new_session=True)\n"
        ),
    )
    try:
        time.sleep(2.0)  # ten times the period at which a launched node looks at its parent
        assert running(pid), (tmp_path / "w1.log").read_text()
        os.kill(pid, signal.SIGTERM)
        assert not wait_gone([pid], timeout=10)
    finally:
        end_by_pid([pid])
    assert "Traceback" not in (tmp_path / "w1.log").read_text()


def test_a_worker_started_by_the_launcher_ends_with_its_starter(tmp_path):
    pid = start_and_leave(
        tmp_path,
        (
            "import os\n"
            "from pathlib import Path\n"
            "from npc_ga.launcher import RunProcesses, ros_env\n"
            "LOG = 'logs/w1.log'\n"
            "procs = RunProcesses(env=ros_env(int(os.environ['ROS_DOMAIN_ID'])), log_dir=Path('logs'))\n"
            "proc = procs.start_worker('w1')\n"
        ),
    )
    try:
        assert not wait_gone([pid], timeout=10), (tmp_path / "logs" / "w1.log").read_text()
    finally:
        end_by_pid([pid])
    log = (tmp_path / "logs" / "w1.log").read_text()
    assert "is gone" in log and "Traceback" not in log, log
