# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Real robots: the task server and the planner, no simulated agents (RViz 2 on request).

    ros2 launch mission_planner fleet.launch.py fleet_file:=/path/fleet.yaml \
        mission_file:=/path/mission.yaml
    ros2 launch mission_planner fleet.launch.py params_file:=/path/params.yaml rviz:=true \
        map_file:=/path/map.yaml
    ros2 launch mission_planner fleet.launch.py -s        # every argument, described

The robots (Nav2 or any base that takes ``<name>/goal_pose`` and publishes ``<name>/odom`` or
``<name>/amcl_pose``) run on their own; the fleet file names them once for both nodes
(``fleet_file``, docs/design.md "The fleet"). ``fleet_file`` and ``mission_file`` given here win
over the params file's; left empty, the params file says (or the nodes' defaults). A
``map_file`` is served on ``/map`` by Nav2's map server (a lifecycle node, activated by Nav2's
lifecycle manager), for RViz; the robots' own Nav2 stacks keep theirs. tests/test_launch_files.py
checks this file statically (no launch packages are installable there).
"""

import os  # noqa: I001 (ruff takes launch/ for this package)

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _given(values: dict) -> dict:
    """Return the overrides whose launch argument is not empty (empty: the params file says)."""
    return {name: value for name, value in values.items() if value}


def _stack(context, *args, **kwargs):
    params_file = LaunchConfiguration('params_file').perform(context)
    fleet_file = LaunchConfiguration('fleet_file').perform(context)
    mission_file = LaunchConfiguration('mission_file').perform(context)
    map_file = LaunchConfiguration('map_file').perform(context)
    nodes = [
        Node(package='task_server', executable='task_server', name='task_server',
             parameters=[params_file, _given({'fleet_file': fleet_file,
                                              'mission_file': mission_file})],
             output='screen'),
        Node(package='mission_planner', executable='planner', name='planner',
             parameters=[params_file, _given({'fleet_file': fleet_file})],
             arguments=['--executor', LaunchConfiguration('executor')], output='screen'),
    ]
    if map_file:
        nodes += [
            Node(package='nav2_map_server', executable='map_server', name='map_server',
                 parameters=[{'yaml_filename': map_file}], output='screen'),
            Node(package='nav2_lifecycle_manager', executable='lifecycle_manager',
                 name='lifecycle_manager_map',
                 parameters=[{'autostart': True, 'node_names': ['map_server']}],
                 output='screen'),
        ]
    if LaunchConfiguration('rviz').perform(context).lower() in ('true', '1'):
        config = os.path.join(get_package_share_directory('mission_planner'), 'rviz',
                              'mission.rviz')
        nodes.append(Node(package='rviz2', executable='rviz2', name='rviz2',
                          arguments=['-d', config], output='screen'))
    return nodes


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('mission_planner'), 'config',
                                  'mission.yaml')
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', default_value=default_params,
            description='params file of the task server and the planner (ROS 2 format)'),
        DeclareLaunchArgument(
            'fleet_file', default_value='',
            description='the fleet: a mission file (its agents) or a file of agents {name, '
                        'pose_source, speed, capabilities}; empty = the params file says'),
        DeclareLaunchArgument(
            'mission_file', default_value='',
            description="the task server's mission (tasks; its agents must be the fleet's); "
                        'empty = the params file says'),
        DeclareLaunchArgument(
            'map_file', default_value='',
            description="a map's YAML, served on /map by nav2_map_server for RViz; empty = "
                        'no map server'),
        DeclareLaunchArgument('executor', default_value='events',
                              description="the planner's rclpy executor: events or single"),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='also start RViz 2 with rviz/mission.rviz'),
        OpaqueFunction(function=_stack),
    ])
