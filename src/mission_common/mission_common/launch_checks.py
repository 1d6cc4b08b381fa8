# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""What a launch file checks before it starts anything: the packages its options need.

``ros2 launch`` starts the actions a launch file returns one after the other; a node of a
package that is not installed fails only when its turn comes, after the others are up (and they
stay up). So the launch file asks :func:`launch_problem` first and refuses with its one line.
Pure: it reads the ament index's marker files (``share/ament_index/resource_index/packages``)
under the prefixes it is given.
"""

from pathlib import Path

#: ``rviz:=...`` values that mean yes / no (launch arguments are strings).
TRUE_WORDS = ('true', '1', 'yes', 'on')
FALSE_WORDS = ('false', '0', 'no', 'off', '')
#: How to get RViz 2 on a Jazzy install.
RVIZ_INSTALL = 'sudo apt install ros-jazzy-rviz2'


def launch_flag(name: str, value: str) -> bool:
    """Return a boolean launch argument's value; ValueError naming it when it is not one."""
    word = value.strip().lower()
    if word in TRUE_WORDS:
        return True
    if word in FALSE_WORDS:
        return False
    raise ValueError(f'{name}:={value} is not a boolean (true or false)')


def package_installed(package: str, prefixes) -> bool:
    """Return whether the ament index under one of ``prefixes`` has ``package``."""
    return any((Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages'
                / package).is_file() for prefix in prefixes if prefix)


def launch_problem(rviz: bool, prefixes) -> str | None:
    """Return the one line why the mission must not be launched so, or None when it may.

    :param rviz: whether RViz 2 was asked for (``rviz:=true``).
    :param prefixes: the ament prefixes (``AMENT_PREFIX_PATH`` split at ``os.pathsep``).
    """
    if rviz and not package_installed('rviz2', prefixes):
        return (f"rviz:=true needs the package 'rviz2', which is not installed: "
                f'{RVIZ_INSTALL} (or launch with rviz:=false); nothing was started')
    return None


def operator_nodes(*, dashboard: bool, rviz: bool, params_file: str, rviz_config: str) -> list:
    """Return the launch ``Node`` keyword arguments of what the operator asked for.

    The web dashboard (``mission_dashboard``, http://127.0.0.1:8080/ by default) with the
    mission's params file, and RViz 2 with ``rviz_config``; the same in every launch file.
    """
    nodes = []
    if dashboard:
        nodes.append({'package': 'mission_dashboard', 'executable': 'dashboard',
                      'name': 'dashboard', 'parameters': [params_file], 'output': 'screen'})
    if rviz:
        nodes.append({'package': 'rviz2', 'executable': 'rviz2', 'name': 'rviz2',
                      'arguments': ['-d', rviz_config], 'output': 'screen'})
    return nodes
