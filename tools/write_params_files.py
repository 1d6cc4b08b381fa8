"""Write each node package's params file from its parameter dataclass (``make params``).

The files are generated, never edited by hand: the dataclasses hold the defaults and the
descriptions. ``tests/test_contract.py`` fails when a shipped file differs from what this writes.
"""

from pathlib import Path
import sys

SRC = Path(__file__).resolve().parents[1] / 'src'
# The dataclasses of this source tree, never an installed (maybe stale) copy of the packages.
sys.path[:0] = [str(SRC / pkg) for pkg in ('mission_common', 'task_server', 'agent_sim',
                                            'mission_planner', 'mission_dashboard')]

from agent_sim.agent_node import AgentConfig  # noqa: E402
from mission_common.params_file import params_file_text  # noqa: E402
from mission_dashboard.dashboard_params import DashboardParams  # noqa: E402
from mission_planner.node.params import PlannerParams  # noqa: E402
from task_server.task_server_node import TaskServerConfig  # noqa: E402

RUN = ('ros2 run {package} {exe} --ros-args --params-file \\\n'
       '    $(ros2 pkg prefix {package})/share/{package}/config/{file}')

#: (package, executable, node name, parameter dataclass, extra usage note)
NODES = (
    ('task_server', 'task_server', 'task_server', TaskServerConfig, ''),
    ('agent_sim', 'agent', 'agent', AgentConfig,
     "Run it in the agent's namespace: add -r __ns:=/robot1 -r allocations:=/allocations;\n"
     'per-agent values (start_x, start_y, seed, agent_name) go after the file with -p.'),
    ('mission_planner', 'planner', 'planner', PlannerParams, ''),
    ('mission_dashboard', 'dashboard', 'dashboard', DashboardParams, ''),
)


def params_files() -> dict[Path, str]:
    """Path of each shipped per-node params file -> the text it must hold."""
    out = {}
    for package, exe, node, cls, note in NODES:
        file = f'{node}.yaml'
        header = '\n'.join([
            f'Default parameters of the {node} node, generated from {cls.__name__} by',
            'tools/write_params_files.py (`make params`): edit the dataclass, not this file.',
            'The section is a wildcard, so it matches the node in any namespace.',
            f'  {RUN.format(package=package, exe=exe, file=file)}',
            *([note] if note else []),
        ])
        out[SRC / package / 'config' / file] = params_file_text(node, cls, header)
    return out


def main() -> int:
    for path, text in params_files().items():
        path.write_text(text)
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
