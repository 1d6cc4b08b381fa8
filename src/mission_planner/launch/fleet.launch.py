# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Real robots: the task server and the planner, no simulated agents (RViz 2 on request).

    ros2 launch mission_planner fleet.launch.py fleet_file:=/path/fleet.yaml \
        mission_file:=/path/mission.yaml
    ros2 launch mission_planner fleet.launch.py params_file:=/path/params.yaml rviz:=true \
        map_file:=/path/map.yaml dashboard:=true
    ros2 launch mission_planner fleet.launch.py -s        # every argument, described

The robots (Nav2 or any base that takes ``<name>/goal_pose`` and publishes ``<name>/odom`` or
``<name>/amcl_pose``) run on their own; the fleet file names them once for both nodes
(``fleet_file``, docs/design.md "The fleet"). ``fleet_file``, ``mission_file`` and ``map_file``
given here win over the params file's; left empty, the params file says (or the nodes'
defaults). With a ``map_file`` both nodes read it and the task server publishes it (latched) on
``map`` for RViz and the dashboard; without one they read ``map`` (Nav2's map server).
``rviz:=true`` without rviz2 installed starts nothing and says how to install it.
tests/test_launch_files.py checks this file statically (no launch packages are installable
there).
"""

import os  # noqa: I001 (ruff takes launch/ for this package)

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from mission_common.launch_checks import launch_flag, launch_problem, operator_nodes


def _given(values: dict) -> dict:
    """Return the overrides whose launch argument is not empty (empty: the params file says)."""
    return {name: value for name, value in values.items() if value}


def _stack(context, *args, **kwargs):
    # Refuse before any node starts: a missing package would fail only after the others run.
    rviz = launch_flag('rviz', LaunchConfiguration('rviz').perform(context))
    problem = launch_problem(rviz, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep))
    if problem is not None:
        raise RuntimeError(problem)
    params_file = LaunchConfiguration('params_file').perform(context)
    fleet_file = LaunchConfiguration('fleet_file').perform(context)
    mission_file = LaunchConfiguration('mission_file').perform(context)
    map_file = LaunchConfiguration('map_file').perform(context)
    nodes = [
        Node(package='task_server', executable='task_server', name='task_server',
             parameters=[params_file, _given({'fleet_file': fleet_file,
                                              'mission_file': mission_file,
                                              'map_file': map_file})],
             output='screen'),
        Node(package='mission_planner', executable='planner', name='planner',
             parameters=[params_file, _given({'fleet_file': fleet_file, 'map_file': map_file})],
             arguments=['--executor', LaunchConfiguration('executor')], output='screen'),
    ]
    config = os.path.join(get_package_share_directory('mission_planner'), 'rviz', 'mission.rviz')
    dashboard = launch_flag('dashboard', LaunchConfiguration('dashboard').perform(context))
    return nodes + [Node(**spec) for spec in operator_nodes(
        dashboard=dashboard, rviz=rviz, params_file=params_file, rviz_config=config)]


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
            description='a map_server YAML both nodes read (the task server publishes it on '
                        'map); empty = the params file says, else the map topic'),
        DeclareLaunchArgument('executor', default_value='events',
                              description="the planner's rclpy executor: events or single"),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='also start RViz 2 with rviz/mission.rviz'),
        DeclareLaunchArgument('dashboard', default_value='false',
                              description="also start the operator's web dashboard "
                                          '(mission_dashboard, 127.0.0.1:8080)'),
        OpaqueFunction(function=_stack),
    ])
