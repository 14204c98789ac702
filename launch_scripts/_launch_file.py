"""Turns a description.LaunchSpec into a real ROS 2 LaunchDescription (launch, launch_ros).

launch and launch_ros are imported here, only when a launch file is evaluated: they come with a
ROS install and are not on PyPI, and nothing else in the package needs them.
"""
from __future__ import annotations

from .description import Arg, describe


def _value(value, LaunchConfiguration):
    if isinstance(value, Arg):
        return LaunchConfiguration(value.name)
    return value


def launch_description(name: str):
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    spec = describe(name)
    actions = [DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
               for a in spec.arguments]
    for node in spec.nodes:
        params = {k: _value(v, LaunchConfiguration) for k, v in node.parameters.items()}
        actions.append(Node(package=node.package, executable=node.executable, name=node.name,
                            parameters=[params], remappings=list(node.remappings),
                            output="screen"))
    return LaunchDescription(actions)
