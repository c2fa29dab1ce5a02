"""64 worker processes through a Fast DDS discovery server: the run is the in-process one, bit for bit."""

from __future__ import annotations

import time

import numpy as np

from npc_ga.discovery import SERVER_ENV, DiscoveryServer
from npc_ga.launcher import RunProcesses, ros_env
from npc_ga.record import BagReader

from .runs import local_outcome, outcome, private_domain, wait_coordinator, write_config

WORKERS = 64
NULL_RUN = {
    "seed": 9,
    "sim": {"backend": "null"},
    "ga": {"population_size": 256, "initial_genes": 30, "max_generations": 30, "target_fitness": None},
    # 64 processes start on 2 cores: heartbeats come late while they do. Two genomes
    # in flight per worker spread each generation over every worker already matched,
    # and 30 generations give the last ones seconds to be.
    "coordinator": {"heartbeat_period": 0.5, "worker_timeout": 15.0, "in_flight_per_worker": 2, "batch_size": 1},
}


def waiting(log) -> bool:
    """Return whether a worker's log says it is up and waiting for a run."""
    try:
        return "waiting for a run" in log.read_text(errors="replace")
    except OSError:
        return False


def test_64_workers_through_a_discovery_server_equal_the_in_process_run(tmp_path, no_shared_memory_zombies):
    cfg = write_config(tmp_path / "run.yaml", NULL_RUN)
    bag = tmp_path / "bag"
    with DiscoveryServer(log=tmp_path / "server.log") as server:
        time.sleep(0.5)
        assert server.proc.poll() is None, (tmp_path / "server.log").read_text()
        env = {**ros_env(private_domain()), SERVER_ENV: server.address}
        logs = tmp_path / "logs"
        with RunProcesses(env=env, log_dir=logs) as procs:
            # All workers up first, so that the run meets all of them (64 processes take
            # a minute to start on 2 cores; a null generation takes milliseconds).
            for i in range(WORKERS):
                procs.start_worker(f"w{i + 1}")
            deadline = time.monotonic() + 300
            while (
                time.monotonic() < deadline and sum(waiting(logs / f"w{i + 1}.log") for i in range(WORKERS)) < WORKERS
            ):
                time.sleep(0.5)
            procs.start_coordinator(cfg, {"coordinator.bag_path": str(bag)})
            code = wait_coordinator(procs, timeout=300)
            alive = server.proc.poll() is None
    assert code == 0 and alive
    local = local_outcome(NULL_RUN)
    over_ros = outcome(bag)
    assert over_ros["fitness"] == local["fitness"]
    for g, genomes in local["genomes"].items():
        assert all(np.array_equal(a, b) for a, b in zip(genomes, over_ros["genomes"][g], strict=True))
    answered = {e["worker"] for e in BagReader(bag).evaluations()}
    assert len(answered) >= WORKERS * 3 // 4, f"only {len(answered)} of {WORKERS} workers answered"
