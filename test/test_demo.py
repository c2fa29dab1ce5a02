"""`make demo`: an evolution over ROS, then the walk of its best rendered and its gait printed."""

import subprocess
import sys
from pathlib import Path

from npc_ga.config import RunConfig, load_yaml

ROOT = Path(__file__).resolve().parents[1]


def test_make_demo_runs_the_walk_demo_and_demo_paper_the_papers():
    plan = subprocess.run(["make", "-n", "-B", "demo", "demo-paper"], cwd=ROOT, capture_output=True, text=True)
    assert plan.returncode == 0, plan.stderr
    assert "npc_ga.demo --config config/demo_walk.yaml --workers 2" in plan.stdout
    assert "npc-ga evolve --config config/demo.yaml --workers 2" in plan.stdout
    demo, walk = load_yaml(ROOT / "config/demo_walk.yaml"), load_yaml(ROOT / "config/walk.yaml")
    assert demo.ga.wall_time == 180.0  # about 3 minutes
    # walk.yaml but the seed and the budget
    assert RunConfig.from_dict({**demo.to_dict(), "seed": walk.seed, "ga": walk.ga.to_dict()}) == walk


def test_the_demo_renders_the_best_and_names_what_to_do_next(tmp_path):
    config = tmp_path / "tiny.yaml"
    config.write_text(
        "/**:\n  ros__parameters:\n    seed: 3\n    genome: {kind: controller}\n"
        "    ga: {optimizer: cmaes, population_size: 4, initial_genes: 23, max_generations: 2, cma_batch: 0,"
        " target_fitness: null}\n"
        "    controller: {episodes: 1, episode_time: 0.5, validate_episodes: 1}\n"
    )
    # npc-ga evolve runs on a random domain of its own, this machine only
    out = subprocess.run(
        [sys.executable, "-m", "npc_ga.demo", "--config", str(config), "--runs", str(tmp_path / "runs")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    (bag,) = (tmp_path / "runs").iterdir()
    assert (bag / "walk.gif").stat().st_size > 0 and (bag / "walk.png").stat().st_size > 0
    assert "touchdowns" in out.stdout and f"walk: {bag / 'walk.gif'}" in out.stdout
    assert f"npc-ga play {bag} --best --loop" in out.stdout
    assert "validated best:" in out.stderr + out.stdout
