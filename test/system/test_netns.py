"""Coordinator and workers on 'separate machines': Linux network namespaces joined by veth."""

from __future__ import annotations

import os
import random
import shutil
import subprocess

import pytest

from npc_ga.launcher import RunProcesses, ros_env

from .runs import SMALL, assert_same_outcome, outcome, wait_coordinator, write_config


def _sh(*args) -> subprocess.CompletedProcess:
    return subprocess.run(list(args), capture_output=True, text=True, timeout=30)


@pytest.fixture
def two_hosts():
    """Two namespaces, each with one end of a veth pair and an address of its own."""
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("making network namespaces needs root and iproute2 (ip)")
    tag = f"{os.getpid() % 10000}{random.randint(0, 99)}"
    a, b = f"npcga_a{tag}", f"npcga_b{tag}"
    probe = _sh("ip", "netns", "add", a)
    if probe.returncode != 0:
        pytest.skip(f"this machine cannot make network namespaces: {probe.stderr.strip()}")
    try:
        # 10.253.x.y exists only inside these two namespaces, on their veth pair.
        subnet = random.randint(0, 250)
        steps = [
            ("ip", "netns", "add", b),
            ("ip", "link", "add", f"va{tag}", "type", "veth", "peer", "name", f"vb{tag}"),
            ("ip", "link", "set", f"va{tag}", "netns", a),
            ("ip", "link", "set", f"vb{tag}", "netns", b),
            ("ip", "-n", a, "addr", "add", f"10.253.{subnet}.1/24", "dev", f"va{tag}"),
            ("ip", "-n", b, "addr", "add", f"10.253.{subnet}.2/24", "dev", f"vb{tag}"),
            ("ip", "-n", a, "link", "set", f"va{tag}", "up", "multicast", "on"),
            ("ip", "-n", b, "link", "set", f"vb{tag}", "up", "multicast", "on"),
            ("ip", "-n", a, "link", "set", "lo", "up"),
            ("ip", "-n", b, "link", "set", "lo", "up"),
        ]
        for step in steps:
            done = _sh(*step)
            assert done.returncode == 0, f"{' '.join(step)}: {done.stderr}"
        ping = _sh("ip", "netns", "exec", a, "ping", "-c", "1", "-W", "2", f"10.253.{subnet}.2")
        assert ping.returncode == 0 or shutil.which("ping") is None, ping.stdout + ping.stderr
        yield a, b
    finally:
        _sh("ip", "netns", "del", a)
        _sh("ip", "netns", "del", b)


def test_workers_in_another_namespace_evolve_the_same_run(two_hosts, tmp_path):
    ns_coordinator, ns_workers = two_hosts
    reference = outcome(_run(tmp_path, "local", None, None))
    remote = outcome(_run(tmp_path, "netns", ns_coordinator, ns_workers))
    assert_same_outcome(reference, remote)


def _run(tmp_path, name, ns_coordinator, ns_workers):
    cfg = write_config(tmp_path / f"{name}.yaml", SMALL)
    bag = tmp_path / f"{name}_bag"
    # Across hosts, discovery must leave localhost: the namespaces' only link is the veth.
    env = ros_env(random.randint(150, 230), localhost_only=ns_coordinator is None)

    def wrap(ns):
        return ("ip", "netns", "exec", ns) if ns else ()

    with RunProcesses(env=env, log_dir=tmp_path / f"{name}_logs") as procs:
        procs.start_coordinator(cfg, {"coordinator.bag_path": str(bag)}, wrap=wrap(ns_coordinator))
        for i in range(2):
            procs.start_worker(f"w{i + 1}", wrap=wrap(ns_workers))
        code = wait_coordinator(procs, timeout=120)
    assert code == 0, (procs.log_dir / "coordinator.log").read_text(errors="replace")[-2000:]
    return bag
