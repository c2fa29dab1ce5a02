"""The ROS 2 workspace path: colcon builds both packages and installs the ros2 run executables."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _prefix() -> Path:
    """The prefix holding the ROS wheels' share/ (what sourcing a ROS setup.bash provides)."""
    import ament_package

    return Path(ament_package.__file__).resolve().parents[4]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    colcon = Path(sys.executable).with_name("colcon")
    if not colcon.exists():
        pytest.fail(f"colcon is not installed beside {sys.executable}: run `make venv`")
    ws = tmp_path_factory.mktemp("ws")
    src = ws / "src"
    src.mkdir()
    # A copy, not the tree itself: colcon must not see the repo's .venv or build dirs.
    shutil.copytree(
        REPO,
        src / "npc_ga",
        ignore=shutil.ignore_patterns(
            ".venv", ".git", "build", "install", "log", "runs", "__pycache__", "*.egg-info", "*.so"
        ),
    )
    env = {**os.environ, "AMENT_PREFIX_PATH": str(_prefix()), "CMAKE_PREFIX_PATH": str(_prefix())}
    # The repository root is itself the npc_ga package, so colcon does not look
    # inside it for msg_defs: name both package paths.
    proc = subprocess.run(
        [
            str(colcon),
            "build",
            "--paths",
            "src/npc_ga",
            "src/npc_ga/msg_defs",
            "--cmake-args",
            "-DNPC_GA_PIP_BUILD=ON",
            "-DBUILD_TESTING=OFF",
        ],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return ws


def test_colcon_installs_the_ros2_run_executables(workspace):
    lib = workspace / "install" / "npc_ga" / "lib" / "npc_ga"
    for exe in ("coordinator", "worker", "replay", "play"):
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), f"missing {lib / exe}"
    share = workspace / "install" / "npc_ga" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "npc_ga").is_file()
    assert (share / "npc_ga" / "launch" / "evolve.launch.py").is_file()
    assert (share / "npc_ga" / "config" / "demo.yaml").is_file()
    # every C kernel is compiled by the package's own build, not copied
    for kernel in ("_servo", "_simbicon", "_episode", "_mlp", "_levels", "_hash", "_evaluations"):
        assert list((workspace / "install" / "npc_ga").rglob(f"{kernel}.*.so")), f"colcon did not build {kernel}"


def test_colcon_built_messages_import_from_the_workspace(workspace):
    msgs = workspace / "install" / "npc_ga_msgs"
    site = next(msgs.glob("lib/python3*/site-packages"))
    env = {
        **os.environ,
        "PYTHONPATH": f"{site}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
        "LD_LIBRARY_PATH": f"{msgs / 'lib'}{os.pathsep}{os.environ.get('LD_LIBRARY_PATH', '')}",
    }
    code = (
        "import npc_ga_msgs.msg as m, sys; from rclpy.serialization import serialize_message;"
        "g = m.Genome(worker='w1'); print(m.__file__); print(len(serialize_message(g)))"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert str(site) in proc.stdout.splitlines()[0]


def test_installed_worker_executable_starts_and_refuses_a_bad_name(workspace):
    exe = workspace / "install" / "npc_ga" / "lib" / "npc_ga" / "worker"
    proc = subprocess.run(
        [str(exe), "--ros-args", "-p", "worker_name:=bad name!"],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": "201"},
    )
    assert proc.returncode == 2
    assert "worker_name" in proc.stdout + proc.stderr
