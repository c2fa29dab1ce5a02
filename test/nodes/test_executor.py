"""The coordinator's and workers' executor: the events executor, and spinning it in slices."""

import random
import threading

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.task import Future

from npc_ga.errors import ConfigError
from npc_ga.nodes.executor import EXECUTOR_ENV, make_executor, spin_until_done


@pytest.fixture
def context(monkeypatch):
    """A private rclpy context on a private domain, shut down afterwards."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(random.SystemRandom().randint(150, 230)))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_events_executor_by_default(context, monkeypatch):
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    executor = make_executor(context)
    assert not isinstance(executor, SingleThreadedExecutor)
    assert type(executor).__name__ == "EventsExecutor"


def test_single_threaded_on_request(context, monkeypatch):
    monkeypatch.setenv(EXECUTOR_ENV, "single")
    assert isinstance(make_executor(context), SingleThreadedExecutor)


def test_bad_choice_names_the_variable(context, monkeypatch):
    monkeypatch.setenv(EXECUTOR_ENV, "fast")
    with pytest.raises(ConfigError, match=f"{EXECUTOR_ENV}='fast'"):
        make_executor(context)


@pytest.mark.parametrize("choice", ["events", "single"])
def test_spin_until_done_runs_callbacks_and_returns(context, monkeypatch, choice):
    """Timer callbacks run, and spinning ends once the future is done (events: no busy hang)."""
    monkeypatch.setenv(EXECUTOR_ENV, choice)
    node = rclpy.create_node("npc_ga_executor_test", context=context, start_parameter_services=False)
    try:
        executor = make_executor(context)
        executor.add_node(node)
        done = Future()
        ticks = []

        def tick():
            ticks.append(1)
            if len(ticks) == 3:
                done.set_result(True)
        node.create_timer(0.05, tick)
        timer = threading.Timer(20.0, lambda: rclpy.try_shutdown(context=context))  # a hang fails, never blocks
        timer.start()
        try:
            spin_until_done(executor, done, context)
        finally:
            timer.cancel()
        assert done.done() and done.result() is True
        assert len(ticks) == 3
    finally:
        node.destroy_node()


def test_spin_until_done_returns_on_shutdown(context, monkeypatch):
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    node = rclpy.create_node("npc_ga_executor_test2", context=context, start_parameter_services=False)
    try:
        executor = make_executor(context)
        executor.add_node(node)
        never = Future()
        threading.Timer(0.3, lambda: rclpy.try_shutdown(context=context)).start()
        try:
            spin_until_done(executor, never, context)
        except rclpy.executors.ExternalShutdownException:
            pass
        assert not never.done()
        assert not context.ok()
    finally:
        node.destroy_node()
