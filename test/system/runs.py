"""Run real evolutions (coordinator and workers as separate ROS processes) for the tests."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import yaml

from npc_ga.launcher import RunProcesses, pick_domain_id, ros_env

# Small enough for seconds per run, large enough that generations take several
# dispatch rounds over the workers.
SMALL = {
    "seed": 7,
    "genome": {"encoding": "int"},
    "sim": {"max_genes": 60},
    "ga": {"population_size": 12, "initial_genes": 15, "max_generations": 4, "target_fitness": 1.0e9},
    "coordinator": {"heartbeat_period": 0.2, "worker_timeout": 1.0, "in_flight_per_worker": 4, "batch_size": 2},
}

# Fields of a summary that depend on timing or on the run id, not on the evolution.
TIMING_FIELDS = ("run_id", "wall_time", "evaluations_per_s", "workers_alive", "resent", "dropped")


def private_domain() -> int:
    """Return a domain id for one test run that no other process of this machine uses (it is shared)."""
    return pick_domain_id()


def write_config(path: Path, config: dict) -> Path:
    """Write `config` as a ROS 2 parameter file."""
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": config}}))
    return path


def start_run(
    tmp: Path, workers: int, config: dict = SMALL, name: str = "run", domain: int | None = None, run_id: str = ""
):
    """Start a coordinator (of `run_id`, if given) and `workers` workers; return (procs, bag path, domain)."""
    domain = domain or private_domain()
    cfg = write_config(tmp / f"{name}.yaml", config)
    bag = tmp / f"{name}_bag"
    procs = RunProcesses(env=ros_env(domain), log_dir=tmp / f"{name}_logs")
    overrides = {"coordinator.bag_path": str(bag)}
    if run_id:
        overrides["run_id"] = run_id
    procs.start_coordinator(cfg, overrides)
    for i in range(workers):
        procs.start_worker(f"w{i + 1}", run_id=run_id)
    return procs, bag, domain


def wait_coordinator(procs: RunProcesses, timeout: float = 120.0) -> int:
    """Wait for the coordinator to exit; fail loudly with its log if it does not."""
    try:
        return procs.coordinator.wait(timeout=timeout)
    except Exception as exc:  # noqa: BLE001 - whatever the failure, stop the run and show its log
        procs.stop()
        log = (procs.log_dir / "coordinator.log").read_text(errors="replace")
        raise AssertionError(f"coordinator did not finish in {timeout} s ({exc!r}):\n{log[-3000:]}") from None


def run_evolution(tmp: Path, workers: int, config: dict = SMALL, name: str = "run") -> Path:
    """Run a whole evolution to its stop and return its bag."""
    procs, bag, _ = start_run(tmp, workers, config, name)
    with procs:
        code = wait_coordinator(procs)
    assert code == 0, (procs.log_dir / "coordinator.log").read_text(errors="replace")[-3000:]
    return bag


def generations_logged(log: Path) -> int:
    """Return how many generations the coordinator's log reports as told."""
    try:
        return log.read_text(errors="replace").count("]: generation ")
    except OSError:
        return 0


def outcome(bag: Path) -> dict:
    """Return what must not depend on workers or timing: summaries and every genome."""
    from npc_ga.record import BagReader

    reader = BagReader(bag)
    summaries = [{k: v for k, v in s.items() if k not in TIMING_FIELDS} for s in reader.summaries()]
    genomes = {}
    fitness = {}
    for g in reader.complete_generations():
        record = reader.generation(g)
        genomes[g] = [np.asarray(x["forces"]).copy() for x in record.genomes]
        fitness[g] = [(e["fitness"], e["steps"], e["genes_appended"], e["end_reason"]) for e in record.evaluations]
    return {"summaries": summaries, "genomes": genomes, "fitness": fitness}


def assert_same_outcome(a: dict, b: dict) -> None:
    """Assert two runs evolved identically, generation by generation."""
    assert a["summaries"] == b["summaries"]
    assert a["fitness"] == b["fitness"]
    assert a["genomes"].keys() == b["genomes"].keys()
    for g in a["genomes"]:
        assert len(a["genomes"][g]) == len(b["genomes"][g])
        for x, y in zip(a["genomes"][g], b["genomes"][g]):
            assert np.array_equal(x, y)


def local_outcome(config: dict) -> dict:
    """Return the in-process run of `config` (npc_ga.local), as `outcome` reads a bag: every
    generation's genomes and (fitness, steps, genes_appended, end_reason), and its summaries'
    (generation, best, mean, best index, diversity); `engine` is the engine at the end."""
    from npc_ga.config import RunConfig
    from npc_ga.local import evolve_local

    local = {"genomes": {}, "fitness": {}, "summaries": []}

    def keep(gen):
        g = gen.stats.generation
        local["genomes"][g] = [np.asarray(c.genome, dtype=np.float32) for c in gen.candidates]
        local["fitness"][g] = [(r.fitness, r.steps, r.genes_appended, r.end_reason.value) for r in gen.results]
        local["summaries"].append((g, gen.stats.best, gen.stats.mean, gen.stats.best_index, gen.stats.diversity))

    local["engine"] = evolve_local(RunConfig.from_dict(config), on_generation=keep)
    return local


class Peer:
    """A ROS node of this test process, in a context of its own on `domain`: another participant of the
    run's graph (a flood, a liar, a stand-in coordinator). Subclasses add its topics; `close` ends it."""

    def __init__(self, domain: int, name: str):
        import rclpy
        import rclpy.executors

        self.rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout: float) -> bool:
        """Spin until `predicate()` holds or `timeout` s have passed; return whether it holds."""
        deadline = time.monotonic() + timeout
        while not predicate() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def run_flooded(tmp_path, config: dict, domain: int, run_id: str, workers: int, send, period: float, ready) -> tuple:
    """Run `config` while `send()` floods it every `period` s from this process; return (procs, bag).

    The workers start first, and the coordinator only once `ready()` says the flood reaches them.
    """
    stop = threading.Event()

    def flood():
        while not stop.is_set():
            send()
            stop.wait(period)

    thread = threading.Thread(target=flood, daemon=True)
    thread.start()
    cfg = write_config(tmp_path / "run.yaml", config)
    bag = tmp_path / "run_bag"
    procs = RunProcesses(env=ros_env(domain), log_dir=tmp_path / "run_logs")
    try:
        with procs:
            for i in range(workers):
                procs.start_worker(f"w{i + 1}", run_id=run_id)
            deadline = time.monotonic() + 120
            while not ready() and time.monotonic() < deadline:
                time.sleep(0.05)
            assert ready(), "the flood never reached the workers"
            procs.start_coordinator(cfg, {"coordinator.bag_path": str(bag), "run_id": run_id})
            assert wait_coordinator(procs, timeout=240) == 0
    finally:
        stop.set()
        thread.join(timeout=5)
    return procs, bag
