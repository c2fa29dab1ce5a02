"""Two runs in one domain: each completes, equal to the same run alone.

A worker serves the run it joined until that run ends, and only then takes the
run that announced itself meanwhile; a worker given a run id serves that run only.
"""

from __future__ import annotations

import time

from .runs import (
    SMALL,
    assert_same_outcome,
    generations_logged,
    outcome,
    private_domain,
    run_evolution,
    start_run,
    wait_coordinator,
)

# paced (results never change with the pace), so that run b starts while run a is running
RUN_A = {
    **SMALL,
    "ga": {**SMALL["ga"], "max_generations": 8},
    "coordinator": {**SMALL["coordinator"], "time_scale": 4.0},
}
RUN_B = {**SMALL, "seed": 8}


def test_a_run_keeps_its_workers_when_a_second_run_starts_in_its_domain(tmp_path):
    domain = private_domain()
    procs_a, bag_a, _ = start_run(tmp_path, 2, RUN_A, name="a", domain=domain)
    with procs_a:
        deadline = time.monotonic() + 60
        while generations_logged(procs_a.log_dir / "coordinator.log") < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert generations_logged(procs_a.log_dir / "coordinator.log") >= 2
        # a second coordinator, with no workers of its own, announces its run in the same domain
        procs_b, bag_b, _ = start_run(tmp_path, 0, RUN_B, name="b", domain=domain)
        with procs_b:
            assert generations_logged(procs_a.log_dir / "coordinator.log") < 8, "run a ended before run b began"
            assert wait_coordinator(procs_a) == 0
            # once run a has stopped, its workers serve run b
            assert wait_coordinator(procs_b) == 0
    # run b, with no workers of its own, got a worker of run a's that heard it while serving run a
    # (one that discovers run b only after run a ended, as on a loaded machine, takes it as a new run)
    logs = [(procs_a.log_dir / f"{w}.log").read_text() for w in ("w1", "w2")]
    assert any("waits: serving run" in log and "joining run" in log for log in logs)
    alone = {**RUN_A, "coordinator": SMALL["coordinator"]}
    assert_same_outcome(outcome(bag_a), outcome(run_evolution(tmp_path, 2, alone, name="a_alone")))
    assert_same_outcome(outcome(bag_b), outcome(run_evolution(tmp_path, 2, RUN_B, name="b_alone")))


def test_runs_whose_workers_know_their_run_id_share_a_domain_at_once(tmp_path):
    domain = private_domain()
    procs_a, bag_a, _ = start_run(tmp_path, 2, RUN_A, name="a", domain=domain, run_id="sharedruna01")
    procs_b, bag_b, _ = start_run(tmp_path, 2, RUN_B, name="b", domain=domain, run_id="sharedrunb01")
    with procs_a, procs_b:
        assert wait_coordinator(procs_a) == 0
        assert wait_coordinator(procs_b) == 0
    for procs, other in ((procs_a, "sharedrunb01"), (procs_b, "sharedruna01")):
        for w in ("w1", "w2"):
            assert f"configured for run {other}" not in (procs.log_dir / f"{w}.log").read_text()
    assert_same_outcome(outcome(bag_a), outcome(run_evolution(tmp_path, 2, RUN_A, name="a_alone")))
    assert_same_outcome(outcome(bag_b), outcome(run_evolution(tmp_path, 2, RUN_B, name="b_alone")))
