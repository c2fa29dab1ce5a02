"""Start a coordinator and N workers (a full ROS 2 Jazzy install with launch_ros); end when the run ends.

    ros2 launch npc_ga evolve.launch.py workers:=4 config:=/path/to/config.yaml

The coordinator exits when its run stops; the launch then shuts down, and the
workers, which serve this one run (exit_when_run_ends, and its run id, so that
other runs in the domain leave them alone), exit with it.
"""

import os
import uuid

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def _nodes(context):
    config = LaunchConfiguration("config").perform(context)
    workers = int(LaunchConfiguration("workers").perform(context))
    if workers < 1:
        raise ValueError(f"workers={workers} is invalid: must be an integer >= 1")
    run_id = uuid.uuid4().hex[:12]
    coordinator = Node(
        package="npc_ga",
        executable="coordinator",
        name="npc_ga_coordinator",
        parameters=[config, {"run_id": run_id}],
        output="screen",
    )
    actions = [coordinator]
    for i in range(workers):
        actions.append(
            Node(
                package="npc_ga",
                executable="worker",
                name=f"npc_ga_worker_{i + 1}",
                parameters=[{"worker_name": f"w{i + 1}", "exit_when_run_ends": True, "run_id": run_id}],
                output="screen",
            )
        )
    # Without this the launch would wait for the workers, which wait for the next run.
    actions.append(
        RegisterEventHandler(
            OnProcessExit(
                target_action=coordinator,
                on_exit=[EmitEvent(event=Shutdown(reason="the coordinator exited: the run is over"))],
            )
        )
    )
    return actions


def generate_launch_description():
    default_config = os.path.join(get_package_share_directory("npc_ga"), "config", "demo.yaml")
    return LaunchDescription(
        [
            DeclareLaunchArgument("config", default_value=default_config, description="run config YAML"),
            DeclareLaunchArgument("workers", default_value="2", description="number of worker nodes"),
            OpaqueFunction(function=_nodes),
        ]
    )
