"""Every command the READMEs and docs show is right as written, checked without running it.

Commands are the lines of indented or fenced code blocks (continuations joined) that start
with one of the stack's executables, ``ros2 run <package> <executable>`` or ``ros2 launch
mission_planner <file>``. A node's command line goes through its own option parser (a ``-p``
before ``--ros-args`` is an unknown option, as it is for the real executable), each ``-p NAME``
after ``--ros-args`` must be a declared parameter of that node (for ``mission``: of one of the
nodes it runs), ``mission-planner`` through its argparse parsers, a launch file's ``NAME:=VALUE``
must be one of its declared arguments. Running them all would not fit in CI.
"""

import ast
import dataclasses
from pathlib import Path
import re
import shlex

import pytest

from agent_sim.agent_node import AgentConfig
from mission_common.node_main import EXIT_STARTUP, parse_command_line
from mission_dashboard.dashboard_params import DashboardParams
from mission_planner.cli import commands, operator
from mission_planner.node import dashboard_option
from mission_planner.node.mission_main import add_options as mission_options
from mission_planner.node.params import PlannerParams
from mission_planner.node.planner_node import add_options as planner_options
from task_server.task_server_params import TaskServerConfig

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md')),
             *sorted((ROOT / 'src').glob('*/README.md'))]
LAUNCH = ROOT / 'src' / 'mission_planner' / 'launch'
MISSION_YAML = ROOT / 'src' / 'mission_planner' / 'config' / 'mission.yaml'
#: executable -> (its own options, the parameter dataclasses whose names ``-p`` may set)
NODES = {'task_server': (None, (TaskServerConfig,)), 'agent': (None, (AgentConfig,)),
         'planner': (planner_options, (PlannerParams,)),
         'mission': (mission_options, (TaskServerConfig, AgentConfig, PlannerParams,
                                       DashboardParams)),
         'dashboard': (None, (DashboardParams,))}
#: Parameters an executable declares besides its nodes' dataclasses.
OWN_PARAMETERS = {'mission': {dashboard_option.PARAMETER}}


def code_lines(text: str):
    """Yield the lines of the indented (4 spaces) and fenced code blocks, continuations joined."""
    fenced, pending = False, ''
    for line in text.splitlines():
        if line.lstrip().startswith('```'):
            fenced = not fenced
            continue
        if not (fenced or line.startswith('    ')):
            pending = ''
            continue
        line = pending + line.strip()
        if line.endswith('\\'):
            pending = line[:-1] + ' '
            continue
        pending = ''
        yield line


def stack_command(line: str):
    """Return ``(executable, args)`` when ``line`` runs one of the stack's commands, else None."""
    try:
        words = shlex.split(line, comments=True)
    except ValueError:
        return None
    if words[:2] == ['ros2', 'run'] and len(words) >= 4:
        words = words[3:]
    elif words[:2] == ['ros2', 'launch'] and len(words) >= 4 and words[2] == 'mission_planner':
        return 'launch', words[3:]
    if words and words[0] in (*NODES, 'mission-planner'):
        return words[0], words[1:]
    return None


def launch_arguments(path: Path) -> set:
    tree = ast.parse(path.read_text())
    return {n.args[0].value for n in ast.walk(tree) if isinstance(n, ast.Call)
            and isinstance(n.func, ast.Name) and n.func.id == 'DeclareLaunchArgument'}


def problem(exe: str, args) -> str:
    """Return what is wrong with the command ``exe args`` (empty when nothing is)."""
    args = [re.sub(r'\$\(?[A-Za-z_][^ )]*\)?', 'VALUE', a) for a in args]
    # rcl reads a params file while it parses the arguments: the shipped one stands in (the
    # file a command names is the user's; its words are what is checked here).
    args = [str(MISSION_YAML) if k and args[k - 1] == '--params-file' else a
            for k, a in enumerate(args)]
    if exe == 'launch':
        path = LAUNCH / args[0]
        if not path.is_file():
            return f'no launch file {args[0]}'
        declared = launch_arguments(path)
        given = {a.split(':=')[0] for a in args[1:] if ':=' in a}
        return f'{args[0]} has no arguments {sorted(given - declared)}' if given - declared else ''
    if exe == 'mission-planner':
        parser = operator.build_parser() if args[:1] == ['op'] else commands.build_parser()
        try:
            parser.parse_args(args[1:] if args[:1] == ['op'] else args)
        except SystemExit:
            return f'mission-planner refuses {args}'
        return ''
    add_options, configs = NODES[exe]
    parsed = parse_command_line([exe, *args], exe, str, add_options)
    if parsed == EXIT_STARTUP:
        return f'{exe} refuses {args}'
    ros = args[args.index('--ros-args') + 1:] if '--ros-args' in args else []
    names = {f.name for cls in configs for f in dataclasses.fields(cls)}
    names |= OWN_PARAMETERS.get(exe, set())
    unknown = [ros[k + 1].split(':=')[0] for k, a in enumerate(ros[:-1]) if a == '-p'
               and ros[k + 1].split(':=')[0] not in names]
    return f'{exe} declares no parameter {unknown}' if unknown else ''


def documented_commands():
    found = []
    for path in DOCUMENTS:
        for line in code_lines(path.read_text()):
            command = stack_command(line)
            if command is not None:
                found.append((path.relative_to(ROOT).as_posix(), line, *command))
    return found


def test_the_documents_show_commands_of_every_kind():
    kinds = {exe for _, _, exe, _ in documented_commands()}
    assert {'task_server', 'agent', 'planner', 'mission', 'mission-planner', 'launch'} <= kinds


@pytest.mark.parametrize('where, line, exe, args', documented_commands(),
                         ids=lambda v: v if isinstance(v, str) and len(v) < 40 else None)
def test_a_documented_command_is_right_as_written(where, line, exe, args):
    assert problem(exe, args) == '', f'{where}: {line}'


@pytest.mark.parametrize('line, words', [
    ('mission -p agents:=[r1,r2] -p random_tasks:=24', 'mission refuses'),
    ('planner --ros-args -p agent_speeds:=1.0', "declares no parameter ['agent_speeds']"),
    ('mission-planner op cancel', ''),
    ('mission-planner table3 --bogus', 'mission-planner refuses'),
    ('ros2 launch mission_planner fleet.launch.py robots:=3', "no arguments ['robots']"),
    ('ros2 launch mission_planner nowhere.launch.py', 'no launch file'),
])
def test_the_check_finds_what_is_wrong(line, words):
    said = problem(*stack_command(line))
    assert (words in said) if words else said == '', said
