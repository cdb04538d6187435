"""ros2 launch rocker_bogie_sim rover.launch.py [backend:=sim|vesc|odrive] [terrain:=...]

The plant (bond-graph simulation or the CAN motor controllers, by ``backend``) and the
wheel-speed controller. The keyboard teleop reads this terminal, so it runs in its own:
``ros2 run rocker_bogie_sim teleop``.
For ROS 2 Jazzy installs (launch_ros is not on PyPI); the same nodes run directly as
``<prefix>/lib/rocker_bogie_sim/plant`` and ``controller``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    params = PathJoinSubstitution([FindPackageShare("rocker_bogie_sim"), "config", "plant.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("backend", default_value="sim", description="sim | vesc | odrive"),
        DeclareLaunchArgument("terrain", default_value="flat", description="flat | slope:angle=30,start=1.0 | ..."),
        Node(package="rocker_bogie_sim", executable="plant", name="plant", output="screen",
             parameters=[params, {"backend": LaunchConfiguration("backend"),
                                  "terrain": LaunchConfiguration("terrain")}]),
        Node(package="rocker_bogie_sim", executable="controller", name="controller", output="screen"),
    ])
