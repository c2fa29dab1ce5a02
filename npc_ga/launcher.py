"""Start a coordinator and N workers as separate ROS 2 processes, and stop them all.

Used by `npc-ga evolve` and by the system tests. Each node is its own Python
process talking over DDS, exactly as under `ros2 run`; the launcher only sets the
environment (a domain of the run's own, discovery kept on this machine unless
asked otherwise) and owns the process ids it started. The nodes end when the
process that started them ends, even if it is killed.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

# The variable by which a node learns the process whose end must end it (npc_ga.nodes.lifecycle).
PARENT_PID_ENV = "NPC_GA_PARENT_PID"

# Fast DDS maps a domain id to UDP ports; ids above 232 overflow the port range.
DOMAIN_ID_RANGE = (100, 232)


def ros_env(domain_id: int, localhost_only: bool = True, base: dict | None = None) -> dict:
    """Return an environment for ROS processes of one run."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    if localhost_only:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    else:
        env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


# Fast DDS's well-known ports (RTPS: port base 7400, domain gain 250): every port a
# participant of domain d binds lies in [7400 + 250 d, 7400 + 250 (d + 1)).
RTPS_PORT_BASE, RTPS_DOMAIN_GAIN = 7400, 250


def domains_in_use(tables=("/proc/net/udp", "/proc/net/udp6")) -> set[int]:
    """Return the DDS domains that processes of this machine have joined (from their UDP ports).

    Empty where the OS has no such tables: the pick is then random only.
    """
    used = set()
    for table in tables:
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and ":" in fields[1]:
                port = int(fields[1].rsplit(":", 1)[1], 16)
                if port >= RTPS_PORT_BASE:
                    used.add((port - RTPS_PORT_BASE) // RTPS_DOMAIN_GAIN)
    return used


def pick_domain_id(low: int = DOMAIN_ID_RANGE[0], high: int = DOMAIN_ID_RANGE[1]) -> int:
    """Return a random domain id in [low, high] that no process of this machine uses now.

    Random, so that runs started at the same moment rarely meet; two runs in one
    domain would see each other's run descriptions. If every id is taken, any one.
    """
    ids = list(range(low, high + 1))
    free = sorted(set(ids) - domains_in_use()) or ids
    return random.SystemRandom().choice(free)


def coordinator_command(config_path, overrides: dict | None = None) -> list[str]:
    """Return the argv that starts a coordinator with a parameter file and overrides."""
    cmd = [sys.executable, "-m", "npc_ga.nodes.coordinator", "--ros-args"]
    if config_path:
        cmd += ["--params-file", str(config_path)]
    for name, value in (overrides or {}).items():
        cmd += ["-p", f"{name}:={_param_text(value)}"]
    return cmd


def worker_command(
    name: str,
    capacity: int | None = None,
    cpu: int | None = None,
    exit_when_run_ends: bool = False,
    run_id: str = "",
) -> list[str]:
    """Return the argv that starts one worker named `name`: pinned to `cpu`, serving only run `run_id`, if given."""
    cmd = [sys.executable, "-m", "npc_ga.nodes.worker", "--ros-args", "-p", f"worker_name:={name}"]
    if run_id:
        cmd += ["-p", f"run_id:={_param_text(run_id)}"]
    if capacity is not None:
        cmd += ["-p", f"capacity:={int(capacity)}"]
    if cpu is not None:
        cmd += ["-p", f"cpu:={int(cpu)}"]
    if exit_when_run_ends:
        cmd += ["-p", "exit_when_run_ends:=true"]
    return cmd


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        # A quoted YAML string, so that '' or digits stay strings.
        return "'" + value.replace("'", "''") + "'"
    return str(value)


@dataclass
class RunProcesses:
    """The processes of one run, each in its own process group."""

    env: dict
    log_dir: Path
    coordinator: subprocess.Popen | None = None
    workers: dict = field(default_factory=dict)  # name -> Popen
    wrap: tuple = ()  # argv prefix, e.g. ('ip', 'netns', 'exec', 'ns1') to run elsewhere

    def start_coordinator(self, config_path, overrides: dict | None = None, wrap=None) -> subprocess.Popen:
        """Start the coordinator; its output goes to log_dir/coordinator.log."""
        self.coordinator = self._spawn("coordinator", coordinator_command(config_path, overrides), wrap)
        return self.coordinator

    def start_worker(
        self,
        name: str,
        capacity: int | None = None,
        wrap=None,
        cpu: int | None = None,
        exit_when_run_ends: bool = False,
        run_id: str = "",
    ) -> subprocess.Popen:
        """Start one worker (pinned to `cpu` if given); its output goes to log_dir/<name>.log.

        With `exit_when_run_ends` it serves one run and exits 0 when that run ends;
        with `run_id` it serves only that run, whatever else shares the domain.
        """
        proc = self._spawn(name, worker_command(name, capacity, cpu, exit_when_run_ends, run_id), wrap)
        self.workers[name] = proc
        return proc

    def _spawn(self, name: str, cmd: list[str], wrap=None) -> subprocess.Popen:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.log_dir / f"{name}.log", "ab")
        prefix = list(self.wrap if wrap is None else wrap)
        # A session of its own keeps the terminal's Ctrl-C and SIGHUP off the node
        # (this process stops it); the parent pid makes it stop when this process
        # ends, however it ends (npc_ga.nodes.lifecycle watches it).
        env = {**self.env, PARENT_PID_ENV: str(os.getpid())}
        try:
            return subprocess.Popen(
                prefix + cmd,
                env=env,
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        finally:
            log.close()

    def kill_worker(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Send `sig` to one worker (SIGKILL stands for a crash)."""
        proc = self.workers[name]
        if proc.poll() is None:
            os.killpg(proc.pid, sig)
        proc.wait(timeout=10)

    def all(self) -> list[subprocess.Popen]:
        """Return every process started, coordinator first."""
        procs = [self.coordinator] if self.coordinator else []
        return procs + list(self.workers.values())

    def stop(self, timeout: float = 5.0) -> None:
        """Stop every process: SIGINT, then SIGTERM, then SIGKILL."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            live = [p for p in self.all() if p.poll() is None]
            if not live:
                return
            for proc in live:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + timeout
            for proc in live:
                try:
                    proc.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass

    def __enter__(self) -> RunProcesses:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
