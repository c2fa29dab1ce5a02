"""Fixtures of the watch tests: a known episode, a genome file, and a bag from a real evolution."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from npc_ga.config import RunConfig
from npc_ga.genes import GeneSpec
from npc_ga.sim import Simulator
from watch.helpers import GROWTH_SEED, SMALL, private_domain, write_genome_file


@pytest.fixture(scope="session")
def run_config() -> RunConfig:
    """Return the run config of the small episodes."""
    return RunConfig.from_dict(SMALL)


@pytest.fixture(scope="session")
def simulator(run_config) -> Simulator:
    """Return a simulator of the small config, kept for the session."""
    return Simulator(run_config.sim, run_config.genome)


@pytest.fixture(scope="session")
def genome() -> np.ndarray:
    """Return a seeded random genome of 20 genes."""
    return GeneSpec(encoding="int").draw(np.random.default_rng(7), 20)


@pytest.fixture(scope="session")
def episode(simulator, genome):
    """Return the EpisodeResult, with its trajectory, of the known episode."""
    return simulator.evaluate(genome, growth_seed=GROWTH_SEED, record=True)


@pytest.fixture(scope="session")
def trajectory(episode):
    """Return the trajectory of the known episode."""
    assert episode.trajectory.frames > 5
    return episode.trajectory


@pytest.fixture(scope="session")
def genome_file(tmp_path_factory, genome, episode, run_config) -> Path:
    """Return a genome file of the known episode."""
    return write_genome_file(tmp_path_factory.mktemp("genome") / "g.json", genome, episode, run_config, GROWTH_SEED)


@pytest.fixture(scope="session")
def real_bag(tmp_path_factory) -> Path:
    """Run a short real evolution (a coordinator and one worker, separate ROS processes); return its bag."""
    from npc_ga.launcher import RunProcesses, ros_env

    tmp = tmp_path_factory.mktemp("evolution")
    cfg = tmp / "run.yaml"
    cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": SMALL}}))
    bag = tmp / "bag"
    procs = RunProcesses(env=ros_env(private_domain()), log_dir=tmp / "logs")
    with procs:
        procs.start_coordinator(cfg, {"coordinator.bag_path": str(bag)})
        procs.start_worker("w1")
        try:
            code = procs.coordinator.wait(timeout=90)
        except subprocess.TimeoutExpired:
            code = None
    log = (tmp / "logs" / "coordinator.log").read_text(errors="replace")
    assert code == 0, log[-3000:]
    return bag


@pytest.fixture
def ros_context(monkeypatch):
    """Yield a private rclpy Context on a random domain of this machine only; shut it down after."""
    import rclpy
    from rclpy.context import Context

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=private_domain())
    try:
        yield ctx
    finally:
        ctx.try_shutdown()
