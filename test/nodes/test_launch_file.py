"""launch/evolve.launch.py, run against stand-ins of launch and launch_ros (not installable from PyPI).

The stand-ins record what each action is built with; a real `ros2 launch` needs a
full ROS 2 install.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import pytest

LAUNCH_FILE = Path(__file__).resolve().parents[2] / "launch" / "evolve.launch.py"


class Recorded:
    """An action of the stand-in launch API: keeps the arguments it was built with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class LaunchConfiguration(Recorded):
    def perform(self, context):
        return context[self.args[0]]


def stand_in_modules() -> dict:
    """Return stand-ins of every module the launch file imports, each name a Recorded subclass."""
    names = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument", "EmitEvent", "OpaqueFunction", "RegisterEventHandler"],
        "launch.event_handlers": ["OnProcessExit"],
        "launch.events": ["Shutdown"],
        "launch.substitutions": [],
        "launch_ros.actions": ["Node"],
    }
    modules = {"launch_ros": types.ModuleType("launch_ros"), "ament_index_python": types.ModuleType("a")}
    for module, classes in names.items():
        modules[module] = types.ModuleType(module)
        for name in classes:
            setattr(modules[module], name, type(name, (Recorded,), {}))
    modules["launch.substitutions"].LaunchConfiguration = LaunchConfiguration
    packages = modules["ament_index_python.packages"] = types.ModuleType("ament_index_python.packages")
    packages.get_package_share_directory = lambda package: f"/share/{package}"
    return modules


@pytest.fixture
def launch_file(monkeypatch):
    """Return the launch file's module, loaded against the stand-ins."""
    for name, module in stand_in_modules().items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("evolve_launch", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_shuts_down_when_the_coordinator_exits(launch_file):
    actions = launch_file._nodes({"config": "/tmp/run.yaml", "workers": "3"})
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    coordinator = next(n for n in nodes if n.kwargs["executable"] == "coordinator")
    handlers = [a for a in actions if type(a).__name__ == "RegisterEventHandler"]
    assert len(handlers) == 1
    on_exit = handlers[0].args[0]
    assert type(on_exit).__name__ == "OnProcessExit"
    assert on_exit.kwargs["target_action"] is coordinator
    emitted = on_exit.kwargs["on_exit"]
    assert [type(e).__name__ for e in emitted] == ["EmitEvent"]
    shutdown = emitted[0].kwargs["event"]
    assert type(shutdown).__name__ == "Shutdown" and shutdown.kwargs["reason"]


def test_workers_serve_one_run_under_their_own_names(launch_file):
    actions = launch_file._nodes({"config": "/tmp/run.yaml", "workers": "3"})
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    coordinator = next(n for n in nodes if n.kwargs["executable"] == "coordinator")
    config, ids = coordinator.kwargs["parameters"]
    run_id = ids["run_id"]
    assert config == "/tmp/run.yaml" and len(run_id) == 12
    workers = [n for n in nodes if n.kwargs["executable"] == "worker"]
    # the run id too: another run in the domain cannot take them over
    assert [w.kwargs["parameters"] for w in workers] == [
        [{"worker_name": f"w{i}", "exit_when_run_ends": True, "run_id": run_id}] for i in (1, 2, 3)
    ]
    again = launch_file._nodes({"config": "/tmp/run.yaml", "workers": "1"})
    assert next(n for n in again if n.kwargs["executable"] == "coordinator").kwargs["parameters"][1] != ids


def test_launch_refuses_no_workers(launch_file):
    with pytest.raises(ValueError, match="workers=0"):
        launch_file._nodes({"config": "/tmp/run.yaml", "workers": "0"})


def test_launch_description_defaults_to_the_demo_config(launch_file):
    description = launch_file.generate_launch_description()
    arguments = {
        a.args[0]: a.kwargs["default_value"] for a in description.args[0] if type(a).__name__ == "DeclareLaunchArgument"
    }
    assert arguments == {"config": "/share/npc_ga/config/demo.yaml", "workers": "2"}
