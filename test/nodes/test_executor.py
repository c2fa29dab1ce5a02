"""The nodes' executor: the events executor by default, the single-threaded one on request."""

import pytest
from rclpy.executors import SingleThreadedExecutor

from npc_ga.errors import ConfigError
from npc_ga.nodes.executor import EXECUTOR_ENV, make_executor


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
