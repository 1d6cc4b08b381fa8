# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The default mission as separate processes: task server, one agent per name, planner.

    ros2 launch mission_planner mission.launch.py
    ros2 launch mission_planner mission.launch.py params_file:=/path/to/my_mission.yaml
    ros2 launch mission_planner mission.launch.py rviz:=true    # and RViz 2 (rviz/mission.rviz)
    ros2 launch mission_planner mission.launch.py dashboard:=true   # and the web dashboard

With ``rviz:=true`` and no ``rviz2`` installed it starts nothing and says in one line how to
install it (:func:`mission_common.launch_checks.launch_problem`).

Every node reads the same params file as the one-process ``mission`` (default: this package's
``config/mission.yaml``). The agents are started in their namespaces (``/robot1/agent``, ...)
with ``allocations`` remapped to the planner's ``/allocations``, at the start poses of the task
server's mission (computed from the same file by ``mission_planner.node.mission_main``), so the
launched mission is the one ``mission`` runs. Everything started here is also started without
launch by ``tests/test_multiprocess.py`` (the launch packages are not installable there).
"""

import os  # noqa: I001 (ruff takes launch/ for this package)

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from mission_common.launch_checks import launch_flag, launch_problem, operator_nodes
from mission_common.node_params import agent_names
from mission_planner.node.mission_main import agent_parameters, task_server_config_from_file
from task_server.task_server_params import server_mission


def _stack(context, *args, **kwargs):
    # Refuse before any node starts: a missing package would fail only after the others run.
    rviz = launch_flag('rviz', LaunchConfiguration('rviz').perform(context))
    problem = launch_problem(rviz, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep))
    if problem is not None:
        raise RuntimeError(problem)
    params_file = LaunchConfiguration('params_file').perform(context)
    server = task_server_config_from_file(params_file)
    mission = server_mission(server)
    nodes = [Node(package='task_server', executable='task_server', name='task_server',
                  parameters=[params_file], output='screen')]
    for i, name in enumerate(agent_names(server.agents)):
        nodes.append(Node(package='agent_sim', executable='agent', name='agent', namespace=name,
                          parameters=[params_file, agent_parameters(mission, i, server.seed)],
                          remappings=[('allocations', '/allocations'), ('map', '/map')],
                          output='screen'))
    nodes.append(Node(package='mission_planner', executable='planner', name='planner',
                      parameters=[params_file],
                      arguments=['--executor', LaunchConfiguration('executor')],
                      output='screen'))
    config = os.path.join(get_package_share_directory('mission_planner'), 'rviz', 'mission.rviz')
    dashboard = launch_flag('dashboard', LaunchConfiguration('dashboard').perform(context))
    return nodes + [Node(**spec) for spec in operator_nodes(
        dashboard=dashboard, rviz=rviz, params_file=params_file, rviz_config=config)]


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('mission_planner'), 'config',
                                  'mission.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='params file read by every node of the mission'),
        DeclareLaunchArgument('executor', default_value='events',
                              description="the planner's rclpy executor: events or single"),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='also start RViz 2 with rviz/mission.rviz'),
        DeclareLaunchArgument('dashboard', default_value='false',
                              description="also start the operator's web dashboard "
                                          '(mission_dashboard, 127.0.0.1:8080)'),
        OpaqueFunction(function=_stack),
    ])
