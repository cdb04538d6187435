"""ros2 launch rocker_bogie_sim rover.launch.py [backend:=sim|vesc|odrive] [terrain:=...]

The plant (bond-graph simulation or the CAN motor controllers, by ``backend``), the
wheel-speed controller and robot_state_publisher with the shipped URDF (``urdf/rover.urdf``):
it publishes ``robot_description`` and the links' transforms from ``joint_states``, so the
plant runs with ``publish_link_tf`` false and publishes only ``odom`` -> ``base_link``.
The keyboard teleop reads this terminal, so it runs in its own: ``ros2 run rocker_bogie_sim teleop``.
For ROS 2 Jazzy installs (launch_ros is not on PyPI); the same nodes run directly as
``<prefix>/lib/rocker_bogie_sim/plant`` and ``controller``.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    params = PathJoinSubstitution([FindPackageShare("rocker_bogie_sim"), "config", "plant.yaml"])
    urdf = (Path(get_package_share_directory("rocker_bogie_sim")) / "urdf" / "rover.urdf").read_text()
    return LaunchDescription([
        DeclareLaunchArgument("backend", default_value="sim", description="sim | vesc | odrive"),
        DeclareLaunchArgument("terrain", default_value="flat", description="flat | slope:angle=30,start=1.0 | ..."),
        Node(package="rocker_bogie_sim", executable="plant", name="plant", output="screen",
             parameters=[params, {"backend": LaunchConfiguration("backend"),
                                  "terrain": LaunchConfiguration("terrain"),
                                  "publish_link_tf": False}]),
        Node(package="rocker_bogie_sim", executable="controller", name="controller", output="screen"),
        Node(package="robot_state_publisher", executable="robot_state_publisher", name="robot_state_publisher",
             output="screen", parameters=[{"robot_description": urdf}]),
    ])
