"""ros2 launch rocker_bogie_sim rover.launch.py [model:=planar|spatial] [backend:=sim|vesc|odrive] [terrain:=...]

The plant (bond-graph simulation or the CAN motor controllers, by ``backend``), the
wheel-speed controller and robot_state_publisher with the shipped URDF of ``model``
(``urdf/rover.urdf``, or ``urdf/rover3d.urdf`` for the spatial rover with corner steering):
it publishes ``robot_description`` and the links' transforms from ``joint_states``, so the
plant runs with ``publish_link_tf`` false and publishes only ``odom`` -> ``base_link``.
``model:=spatial`` runs the plant and the controller on the spatial rover (the sim backend only;
``terrain`` then takes the 2.5D specs, e.g. ``rock:x=1.0,y=0.25,height=0.05,radius=0.25``); its
Foxglove layout is ``config/foxglove/rover3d.json``.
The keyboard teleop reads this terminal, so it runs in its own: ``ros2 run rocker_bogie_sim teleop``
(``--ros-args -p model:=spatial`` for the turning keys).
For ROS 2 Jazzy installs (launch_ros is not on PyPI); the same nodes run directly as
``<prefix>/lib/rocker_bogie_sim/plant`` and ``controller``.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

URDFS = {"planar": "rover.urdf", "spatial": "rover3d.urdf"}
"""The shipped URDF of each model (``rocker-bogie urdf [--model spatial]``)."""


def _nodes(context, *args, **kwargs):
    model = LaunchConfiguration("model").perform(context)
    if model not in URDFS:
        raise RuntimeError(f"model:={model!r}: use {' or '.join(URDFS)}")
    params = PathJoinSubstitution([FindPackageShare("rocker_bogie_sim"), "config", "plant.yaml"])
    urdf = (Path(get_package_share_directory("rocker_bogie_sim")) / "urdf" / URDFS[model]).read_text()
    return [
        Node(package="rocker_bogie_sim", executable="plant", name="plant", output="screen",
             parameters=[params, {"model": model,
                                  "backend": LaunchConfiguration("backend"),
                                  "terrain": LaunchConfiguration("terrain"),
                                  "publish_link_tf": False}]),
        Node(package="rocker_bogie_sim", executable="controller", name="controller", output="screen",
             parameters=[{"model": model}]),
        Node(package="robot_state_publisher", executable="robot_state_publisher", name="robot_state_publisher",
             output="screen", parameters=[{"robot_description": urdf}]),
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("model", default_value="planar", description="planar | spatial"),
        DeclareLaunchArgument("backend", default_value="sim", description="sim | vesc | odrive"),
        DeclareLaunchArgument("terrain", default_value="flat", description="flat | slope:angle=30,start=1.0 | ..."),
        OpaqueFunction(function=_nodes),
    ])
