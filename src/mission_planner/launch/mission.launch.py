# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The default mission as separate processes: task server, one agent per name, planner.

    ros2 launch mission_planner mission.launch.py
    ros2 launch mission_planner mission.launch.py params_file:=/path/to/my_mission.yaml
    ros2 launch mission_planner mission.launch.py rviz:=true    # and RViz 2 (rviz/mission.rviz)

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
from mission_common.node_params import agent_names
from mission_planner.node.mission_main import agent_parameters, task_server_config_from_file
from task_server.task_server_params import server_mission


def _stack(context, *args, **kwargs):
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
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='params file read by every node of the mission'),
        DeclareLaunchArgument('executor', default_value='events',
                              description="the planner's rclpy executor: events or single"),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='also start RViz 2 with rviz/mission.rviz'),
        OpaqueFunction(function=_stack),
    ])
