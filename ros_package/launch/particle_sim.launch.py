"""Starts the particle_sim node with the package's parameters (and, with rviz:=true, RViz).

    ros2 launch particle_sim particle_sim.launch.py
    ros2 launch particle_sim particle_sim.launch.py namespace:=demo use_sim_time:=true rviz:=true
    ros2 launch particle_sim particle_sim.launch.py cloud_topic:=/robot/points
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("particle_sim")
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value=""),
        DeclareLaunchArgument("use_sim_time", default_value="false"),
        DeclareLaunchArgument("rviz", default_value="false"),
        # The cloud's topic: `cloud_topic:=/robot/points` remaps it (the node's other names stay).
        DeclareLaunchArgument("cloud_topic", default_value="particles"),
        Node(
            package="particle_sim",
            executable="particle_sim",
            name="particle_sim",
            namespace=LaunchConfiguration("namespace"),
            parameters=[
                os.path.join(share, "config", "particle_sim.yaml"),
                {"use_sim_time": LaunchConfiguration("use_sim_time")},
            ],
            remappings=[("particles", LaunchConfiguration("cloud_topic"))],
            output="screen",
        ),
        Node(
            package="rviz2",
            executable="rviz2",
            arguments=["-d", os.path.join(share, "rviz", "particle_sim.rviz")],
            condition=IfCondition(LaunchConfiguration("rviz")),
        ),
    ])
