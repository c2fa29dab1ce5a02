"""A controller evolution over ROS (coordinator and 2 workers over DDS) is the in-process one, bit for bit:
with whole genomes as tasks, and with each genome's episodes as tasks of their own."""

from __future__ import annotations

import re

import numpy as np
import pytest

from npc_ga.record import BagReader

from .runs import local_outcome, outcome, run_evolution

CONTROLLER = {
    "seed": 11,
    "genome": {"kind": "controller"},
    "ga": {
        "population_size": 6,
        "initial_genes": 23,
        "max_generations": 3,
        "target_fitness": None,
        "elitism": 1,
        "selection": {"name": "tournament"},
        "crossover": {"name": "uniform", "rate": 0.5},
        "mutation": {"name": "gaussian", "rate": 0.2, "sigma": 0.1},
    },
    "controller": {"episodes": 2, "episode_time": 0.6, "physics_dt": 0.005, "control_dt": 0.02},
    "coordinator": {"heartbeat_period": 0.2, "worker_timeout": 1.0, "in_flight_per_worker": 2, "batch_size": 1},
}


def logs(tmp_path):
    return sorted((tmp_path / "run_logs").glob("w*.log"))


@pytest.mark.parametrize(
    ("optimizer", "episode_tasks", "genomes"),
    # genomes as recipes, on the wire and in the bag: a GA's bred generations (CMA-ES's go in full)
    [
        ("ga", False, "full"),
        ("cmaes", False, "full"),
        ("ga", True, "full"),
        ("ga", True, "recipes"),
        ("cmaes", False, "recipes"),
    ],
)
def test_a_controller_run_over_ros_equals_the_in_process_run(tmp_path, optimizer, episode_tasks, genomes):
    config = {
        **CONTROLLER,
        "ga": {**CONTROLLER["ga"], "optimizer": optimizer},
        "coordinator": {
            **CONTROLLER["coordinator"],
            "episode_tasks": episode_tasks,
            "genomes_on_wire": genomes,
            "record_genomes": genomes,
        },
    }
    bag = run_evolution(tmp_path, workers=2, config=config)
    over_ros = outcome(bag)
    local = local_outcome(config)
    assert over_ros["fitness"] == local["fitness"]
    for g, genomes in local["genomes"].items():
        assert all(a.shape == (23, 1) for a in over_ros["genomes"][g])
        assert all(np.array_equal(a, b) for a, b in zip(genomes, over_ros["genomes"][g], strict=True))
    if episode_tasks:
        # one Evaluation per individual in the bag, but one task per episode on the wire
        assert len(list(BagReader(bag).evaluations())) == 3 * 6
        done = [re.search(r"evaluated (\d+) tasks, rejected (\d+)", p.read_text()) for p in logs(tmp_path)]
        assert all(done) and sum(int(m[1]) for m in done) >= 3 * 6 * 2
        assert all(int(m[1]) > 0 and int(m[2]) == 0 for m in done)
    if genomes == "recipes":
        pools = BagReader(bag).counts["/npc_ga/parent_pools"]
        assert pools == (3 if optimizer == "ga" else 0)
    # the episodes of a generation differ from the next one's, so the same genome scores differently
    assert len({f for gen in local["fitness"].values() for f, *_ in gen}) > len(local["fitness"][0])


def test_a_controller_run_validates_its_leaders_and_its_best_is_the_best_validated(tmp_path):
    """Defect: the best by training fitness of a controller run can fall on the next episode; the run's
    best is now the leader that walks the held-out episodes best, as the bag records them."""
    from npc_ga.config import RunConfig
    from npc_ga.record.genome_file import export_genome
    from npc_ga.record.reader import validation_rank
    from npc_ga.sim.behaviour import BehaviourSimulator
    from npc_ga.watch.select import validate

    top = 3
    config = {
        **CONTROLLER,
        "ga": {**CONTROLLER["ga"], "max_generations": 6},
        "controller": {**CONTROLLER["controller"], "validate_top": top, "validate_episodes": 2},
    }
    bag = run_evolution(tmp_path, workers=2, config=config)
    reader = BagReader(bag)
    summaries = reader.summaries()
    # Which leaders are validated: each whose training fitness ranks among the `top` best leaders so
    # far; an elite that leads again is the same controller, counted once.
    expected, scores, seen = [], [], set()
    for s in summaries:
        genes = reader.individual(s["generation"], s["best_individual"]).genome["forces"].tobytes()
        if genes not in seen and (len(scores) < top or s["best_fitness"] > min(scores)):
            seen.add(genes)
            expected.append((s["generation"], s["best_individual"]))
            scores = sorted([*scores, s["best_fitness"]])[-top:]
    validations = reader.validations()
    assert [(v["generation"], v["individual"]) for v in validations] == expected
    assert len(expected) < len(summaries)  # the rule left some leaders out
    # Each recorded validation is what the leader's genes do on the held-out episodes.
    sim = BehaviourSimulator(RunConfig.from_dict(config))
    for v in validations[:2]:
        genes = reader.individual(v["generation"], v["individual"]).genome["forces"]
        found = validate(sim, v["generation"], v["individual"], v["training_fitness"], genes, 2, 20.0)
        assert (v["nominal_walked"], v["walked"], v["mean_reward"]) == (
            found.nominal_walked,
            found.walked,
            pytest.approx(found.mean_reward, rel=1e-12),
        )
        assert v["nominal_time"] == pytest.approx(found.nominal_time) and v["sim_time"] > 0
    best = max(validations, key=validation_rank)
    picked = reader.individual(best=True)
    assert (picked.generation, picked.individual) == (best["generation"], best["individual"])
    from npc_ga.sim.robot.model import NPC_URDF

    assert reader.robot_description() == NPC_URDF.read_text()  # from the start, as Foxglove and RViz read a robot
    doc = export_genome(reader, tmp_path / "best.json", best=True)
    assert (doc["generation"], doc["individual"]) == (best["generation"], best["individual"])


G1 = "package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
G1_CONTROLLER = {
    "seed": 5,
    "genome": {"kind": "controller"},
    "model": {"urdf": G1, "lock": ["waist_.*", ".*_shoulder_.*", ".*_elbow_joint", ".*_wrist_.*"]},
    "sim": {"friction": 1.0},
    "ga": {
        "optimizer": "cmaes",
        "population_size": 4,
        "initial_genes": 24,
        "max_generations": 2,
        "target_fitness": None,
        "cma_batch": 0,
    },
    "controller": {
        "family": "biped",
        "episodes": 1,
        "episode_time": 0.4,
        "physics_dt": 0.002,
        "control_dt": 0.002,
        "validate_top": 0,
    },
    "coordinator": {"heartbeat_period": 0.2, "worker_timeout": 2.0, "in_flight_per_worker": 2, "batch_size": 1},
}


def test_a_g1_controller_run_over_ros_equals_the_in_process_run_and_carries_its_robot(tmp_path):
    """The workers build the G1 from the run description's text alone, and simulate what one process does."""
    bag = run_evolution(tmp_path, workers=2, config=G1_CONTROLLER)
    over_ros = outcome(bag)
    local = local_outcome(G1_CONTROLLER)
    assert over_ros["fitness"] == local["fitness"]
    assert len({f for gen in local["fitness"].values() for f, *_ in gen}) > 1  # the genomes differ
    reader = BagReader(bag)
    text = reader.robot_description()
    assert "left_ankle_roll_link" in text and 'name="left_shoulder_pitch_joint" type="fixed"' in text
    from npc_ga.config import RunConfig

    # the run description carries the same prepared text: a worker elsewhere needs no file
    assert RunConfig.from_json(reader.run_description()["config_json"]).model.text == text
    # the coordinator said what the preparation did: the G1's 4 sensor frames welded into their links
    log = (tmp_path / "run_logs" / "coordinator.log").read_text()
    assert "model: imu_in_torso: welded into torso_link" in log
    # the bag alone re-simulates every recorded evaluation
    from npc_ga.cli import main

    assert main(["audit", str(bag)]) == 0


def test_a_humanoid_npc_ga_was_never_tuned_on_starts_from_a_config_of_a_few_lines(tmp_path):
    """Talos (example-robot-data), from its URDF: the map is inferred, and a run over ROS starts and records."""
    talos = {
        "genome": {"kind": "controller"},
        "model": {
            "urdf": "package://example-robot-data/robots/talos_data/robots/talos_reduced.urdf",
            "lock": ["(?!leg_).*"],
        },
        "controller": {"family": "biped", "episodes": 1, "episode_time": 0.3, "physics_dt": 0.002, "control_dt": 0.002},
        "ga": {"optimizer": "cmaes", "initial_genes": 24, "population_size": 4, "max_generations": 1, "cma_batch": 0},
    }
    bag = run_evolution(tmp_path, workers=2, config=talos)
    reader = BagReader(bag)
    assert len(reader.summaries()) == 1 and len(reader.generation(0).evaluations) == 4
    assert 'name="leg_left_4_joint" type="revolute"' in reader.robot_description()
