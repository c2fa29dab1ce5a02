"""`ros2 param` works on running nodes: their parameter services answer rclpy's parameter client."""

from __future__ import annotations

import re
import time

import pytest
import rclpy
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from npc_ga.launcher import RunProcesses, ros_env

from .runs import SMALL, private_domain, write_config
from .test_signals import wait_for_line


class ParameterProbe:
    """A node of this test process, in the run's private domain, that asks other nodes for their parameters."""

    def __init__(self, domain: int):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("parameter_probe", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def client(self, remote: str) -> AsyncParameterClient:
        """Return a parameter client of node `remote`, its services discovered."""
        client = AsyncParameterClient(self.node, remote)
        assert client.wait_for_services(timeout_sec=30), f"no parameter services of {remote}"
        return client

    def answer(self, future, timeout: float = 30.0):
        """Spin until `future` is done; return its result."""
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        assert future.done(), "no answer within the timeout"
        return future.result()

    def values(self, client: AsyncParameterClient, names: list[str]) -> dict:
        """Return the values of parameters `names` of the client's node."""
        result = self.answer(client.get_parameters(names))
        return {n: parameter_value_to_python(v) for n, v in zip(names, result.values)}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def run(tmp_path):
    """A long run (a coordinator and worker w1) in a private domain, and a probe in that domain."""
    domain = private_domain()
    config = {**SMALL, "ga": {**SMALL["ga"], "max_generations": 100000}}
    procs = RunProcesses(env=ros_env(domain), log_dir=tmp_path / "logs")
    procs.start_coordinator(
        write_config(tmp_path / "long.yaml", config), {"coordinator.bag_path": str(tmp_path / "bag")}
    )
    procs.start_worker("w1")
    probe = ParameterProbe(domain)
    try:
        yield procs, probe
    finally:
        probe.close()
        procs.stop()


def test_coordinator_parameters_can_be_listed_and_read(run):
    procs, probe = run
    client = probe.client("/npc_ga_coordinator")
    names = probe.answer(client.list_parameters()).result.names
    assert {"seed", "ga.population_size", "ga.max_generations", "coordinator.bag_path"} <= set(names)
    values = probe.values(client, ["seed", "ga.population_size", "ga.max_generations"])
    assert values == {
        "seed": SMALL["seed"],
        "ga.population_size": SMALL["ga"]["population_size"],
        "ga.max_generations": 100000,
    }
    assert procs.coordinator.poll() is None


def test_worker_parameters_can_be_listed_and_read(run):
    procs, probe = run
    log = procs.log_dir / "w1.log"
    wait_for_line(log, "waiting for a run", procs.workers["w1"])
    node = re.search(r"\[(npc_ga_worker_\d+)\]", log.read_text()).group(1)
    client = probe.client("/" + node)
    names = probe.answer(client.list_parameters()).result.names
    assert {"worker_name", "capacity", "cpu", "exit_when_run_ends"} <= set(names)
    assert probe.values(client, ["worker_name", "exit_when_run_ends"]) == {
        "worker_name": "w1",
        "exit_when_run_ends": False,
    }
    described = probe.answer(client.describe_parameters(["worker_name", "exit_when_run_ends"])).descriptors
    assert all(d.read_only for d in described)
    assert (
        "outlive" not in described[1].description and "instead of waiting for the next run" in described[1].description
    )


def test_parameters_read_once_refuse_a_change_and_say_why(run):
    """The config is read once at start: a set would change nothing, so it is refused, not ignored."""
    procs, probe = run
    client = probe.client("/npc_ga_coordinator")
    result = probe.answer(client.set_parameters([Parameter("ga.population_size", value=99)]))
    assert not result.results[0].successful
    assert "read-only" in result.results[0].reason
    # declared read-only with a description, so that tools can tell before they try
    described = probe.answer(client.describe_parameters(["ga.population_size"])).descriptors[0]
    assert described.read_only and "read once, when the node starts" in described.description
    assert probe.values(client, ["ga.population_size"]) == {"ga.population_size": SMALL["ga"]["population_size"]}
    time.sleep(0.5)
    assert procs.coordinator.poll() is None
