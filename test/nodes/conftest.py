"""Fixtures of the node tests: a private rclpy context."""

import os
import random
import subprocess
import sys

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


@pytest.fixture
def run_in_own_process(tmp_path):
    """Return run(code, **env): run Python `code` in a process of its own, on a private domain,
    with `env` added; assert that it ends with 0, and return its (stdout, stderr)."""

    def run(code: str, **env) -> tuple[str, str]:
        env = {
            **os.environ,
            "ROS_DOMAIN_ID": str(random.SystemRandom().randint(150, 230)),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            **env,
        }
        pipe = subprocess.PIPE
        command = [sys.executable, "-c", code]
        proc = subprocess.Popen(command, cwd=tmp_path, env=env, stdout=pipe, stderr=pipe, text=True)
        try:
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert proc.returncode == 0, err
        return out, err

    return run
