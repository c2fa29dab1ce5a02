"""Pin a process to one CPU core (Linux).

A worker simulates without pause; when the coordinator or anything else takes
its core for a moment, the scheduler may move the worker to the other core and
its warm caches stay behind. Pinned, each worker keeps its core and its caches
(measured on 2 cores: about 2 % more evaluations/s with the coordinator beside
them).
"""

from __future__ import annotations

import os

from npc_ga.errors import ConfigError


def allowed_cpus() -> list[int]:
    """Return the CPUs this process may run on, in order."""
    return sorted(os.sched_getaffinity(0))


def cpu_for(index: int) -> int:
    """Return the CPU of the index-th pinned process: the allowed CPUs in turn."""
    cpus = allowed_cpus()
    return cpus[index % len(cpus)]


def pin_process(cpu: int, field: str = "cpu") -> None:
    """Pin every thread of this process (DDS's included) to `cpu`; threads started later inherit it.

    Raises:
        ConfigError: `cpu` is not a CPU this process may run on.
    """
    cpus = allowed_cpus()
    if isinstance(cpu, bool) or not isinstance(cpu, int) or cpu not in cpus:
        raise ConfigError(field, cpu, f"one of the CPUs this process may use: {cpus}")
    for tid in os.listdir("/proc/self/task"):
        try:
            os.sched_setaffinity(int(tid), {cpu})
        except ProcessLookupError:
            pass  # a thread that has just ended
