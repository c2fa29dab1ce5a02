"""The one start/stop path of every node: spinning until done or told, exit codes, the parent watch."""

import os
import subprocess
import sys
import threading

import pytest
import rclpy
from rclpy.node import Node
from rclpy.task import Future

from npc_ga.errors import ConfigError
from npc_ga.nodes.executor import EXECUTOR_ENV, make_executor
from npc_ga.nodes.lifecycle import (
    PARAMETER_SERVICES_ENV,
    PARENT_PID_ENV,
    ParentWatch,
    parameter_services,
    parent_from_env,
    run_node,
    spin,
)


class Ticker(Node):
    """Finishes after `ticks` timer callbacks."""

    def __init__(self, context, ticks: int = 3):
        super().__init__("npc_ga_lifecycle_test", context=context, start_parameter_services=False)
        self.finished = Future()
        self.count = 0
        self.ticks = ticks
        self.create_timer(0.02, self._tick)

    def _tick(self):
        self.count += 1
        if self.count == self.ticks:
            self.finished.set_result(True)


def guarded(context, seconds: float = 20.0) -> threading.Timer:
    """Shut `context` down after `seconds`: a hang fails the test instead of blocking it."""
    timer = threading.Timer(seconds, lambda: rclpy.try_shutdown(context=context))
    timer.start()
    return timer


@pytest.mark.parametrize("choice", ["events", "single"])
def test_spin_runs_callbacks_until_the_node_is_finished(context, monkeypatch, choice):
    monkeypatch.setenv(EXECUTOR_ENV, choice)
    node = Ticker(context)
    executor = make_executor(context)
    executor.add_node(node)
    timer = guarded(context)
    try:
        spin(executor, node, threading.Event())
    finally:
        timer.cancel()
        node.destroy_node()
    assert node.finished.done() and node.count == 3


@pytest.mark.parametrize("choice", ["events", "single"])
def test_spin_ends_soon_after_a_stop_from_another_thread(context, monkeypatch, choice):
    """The stop flag and the executor's wake() end the spin within a slice, though nothing else happens."""
    monkeypatch.setenv(EXECUTOR_ENV, choice)
    node = Ticker(context, ticks=10**9)
    executor = make_executor(context)
    executor.add_node(node)
    stop = threading.Event()

    def request():
        stop.set()
        executor.wake()

    threading.Timer(0.3, request).start()
    timer = guarded(context)
    try:
        spin(executor, node, stop)
    finally:
        timer.cancel()
        node.destroy_node()
    assert stop.is_set() and context.ok() and not node.finished.done()


def test_spin_ends_when_the_context_shuts_down(context, monkeypatch):
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    node = Ticker(context, ticks=10**9)
    executor = make_executor(context)
    executor.add_node(node)
    threading.Timer(0.3, lambda: rclpy.try_shutdown(context=context)).start()
    spin(executor, node, threading.Event())
    node.destroy_node()
    assert not context.ok()


def test_run_node_returns_0_once_the_node_finished_and_destroys_it(context):
    built = []

    def build(ctx):
        built.append(Ticker(ctx))
        return built[0]

    assert run_node(build, "test", context=context, linger=0.1) == 0
    assert built[0].count >= 3
    assert context.ok()  # a context given is left running
    assert not list(built[0].timers)  # destroyed, with everything it held


@pytest.mark.parametrize(
    "error,line",
    [
        (ConfigError("ga.population_size", 1, "an integer >= 2"), "test: bad parameter: ga.population_size=1"),
        (ValueError("/tmp/x: not a bag"), "test: /tmp/x: not a bag"),
    ],
)
def test_run_node_refuses_a_bad_value_in_one_line_with_code_2(context, capsys, error, line):
    def build(ctx):
        raise error

    assert run_node(build, "test", context=context) == 2
    err = capsys.readouterr().err
    assert err.startswith(line) and len(err.splitlines()) == 1


def test_parameter_services_are_on_unless_turned_off(monkeypatch):
    monkeypatch.delenv(PARAMETER_SERVICES_ENV, raising=False)
    assert parameter_services()
    monkeypatch.setenv(PARAMETER_SERVICES_ENV, "off")
    assert not parameter_services()
    monkeypatch.setenv(PARAMETER_SERVICES_ENV, "no")
    with pytest.raises(ConfigError, match=f"{PARAMETER_SERVICES_ENV}='no'"):
        parameter_services()


def test_parent_watch_sees_a_running_parent_and_a_dead_or_zombie_one():
    assert ParentWatch(os.getpid()).alive()
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    watch = ParentWatch(child.pid)
    assert watch.alive()
    child.kill()
    try:
        os.waitid(os.P_PID, child.pid, os.WEXITED | os.WNOWAIT)  # dead, not reaped: a zombie
        assert not watch.alive()
    finally:
        child.wait()
    assert not watch.alive()  # reaped: no such process


def test_parent_from_env(monkeypatch):
    monkeypatch.delenv(PARENT_PID_ENV, raising=False)
    assert parent_from_env() is None  # started by hand or by ros2 run: no parent to watch
    monkeypatch.setenv(PARENT_PID_ENV, str(os.getpid()))
    assert parent_from_env().pid == os.getpid()
    monkeypatch.setenv(PARENT_PID_ENV, "me")
    with pytest.raises(ConfigError, match=PARENT_PID_ENV):
        parent_from_env()
