"""Fixtures of the node tests: a private rclpy context."""

import random

import pytest
import rclpy


@pytest.fixture
def context(monkeypatch):
    """A private rclpy context on a private domain, shut down afterwards."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(random.SystemRandom().randint(150, 230)))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)
