# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""A launch file run against stand-ins for launch / launch_ros (not installable here)."""

from pathlib import Path
import sys
import types

ROOT = Path(__file__).resolve().parents[1]


class Config:
    """``LaunchConfiguration``: performs to the context's value of its argument."""

    def __init__(self, name, default=None):
        self.name = name

    def perform(self, context):
        return context[self.name]


class Record:
    """Any launch action: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def load(path: Path, monkeypatch) -> list:
    """Return the entities of ``path``'s launch description, launch and launch_ros stood in for.

    A package's share directory is its source folder.
    """
    stand_ins = {'launch': {'LaunchDescription': list},
                 'launch.actions': {'DeclareLaunchArgument': Record, 'OpaqueFunction': Record},
                 'launch.substitutions': {'LaunchConfiguration': Config},
                 'launch_ros': {}, 'launch_ros.actions': {'Node': Record},
                 'ament_index_python.packages': {
                     'get_package_share_directory': lambda pkg: str(ROOT / 'src' / pkg)}}
    for name, members in stand_ins.items():
        module = types.ModuleType(name)
        for key, value in members.items():
            setattr(module, key, value)
        monkeypatch.setitem(sys.modules, name, module)
    namespace = {'__file__': str(path), '__name__': path.stem}
    exec(compile(path.read_text(), str(path), 'exec'), namespace)
    return namespace['generate_launch_description']()
