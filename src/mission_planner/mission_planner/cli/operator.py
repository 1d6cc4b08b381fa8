# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""``mission-planner op``: send one operator command and print what the task server made of it.

Examples::

    mission-planner op cancel north_west      # a task by its name (tasks/names) or index
    mission-planner op assign robot1 centre   # pin robot1 (a name or index) to task centre
    mission-planner op release robot1
    mission-planner op forbid robot2 0
    mission-planner op allow robot2 0
    mission-planner op priority east 4.0
    mission-planner op state                  # every task's name, status, agent; the commands
    mission-planner op state --json           # the same as JSON
    mission-planner op save-policy            # the planner writes its adapted policy file

The command reads the latched ``operator/state`` (the agent names, the command count) and
``tasks/names`` first, resolves names and checks indices against them (an index is never
packed into a message it does not fit), publishes the command on its topic, then waits until
the state reports it (a later ``seq`` with this command's kind, agent and task) and prints what
the server applied: exit 0 when accepted, 1 when rejected (the reason is printed; ``refused:
flood`` when the server lists it among the commands it refused as floods) or when no task
server answers within ``--timeout``. ``save-policy`` asks the planner
(``operator/save_policy``) to write its adapted policy as a new versioned file and prints the
file (from the planner's ``/diagnostics``): exit 0 when written, 1 otherwise.
"""

import argparse
from contextlib import contextmanager
import json
import math

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Empty, Float32MultiArray, Int32, Int32MultiArray

from mission_common import topics
from mission_common.operator_state import OperatorState, parse_state_message
from mission_planner.guided.learning import SAVE_RATE

#: Command word -> (topic, what the arguments are).
COMMANDS = {
    'cancel': (topics.TASK_CANCEL, 'TASK'),
    'assign': (topics.OPERATOR_ASSIGN, 'AGENT TASK'),
    'release': (topics.OPERATOR_ASSIGN, 'AGENT'),
    'forbid': (topics.OPERATOR_FORBID, 'AGENT TASK'),
    'allow': (topics.OPERATOR_ALLOW, 'AGENT TASK'),
    'priority': (topics.OPERATOR_PRIORITY, 'TASK PRIORITY'),
}


#: Every word ``mission-planner op`` takes (the commands, ``state``, ``save-policy``).
WORDS = (*COMMANDS, 'state', 'save-policy')


class OperatorError(Exception):
    """A command that cannot be sent (bad arguments, no task server)."""


def build_parser(prog: str = 'mission-planner op') -> argparse.ArgumentParser:
    """Return the parser of ``mission-planner op``."""
    parser = argparse.ArgumentParser(
        prog=prog, formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Send one operator command to the running task server and print what it\n'
                    'made of it (exit 0 accepted, 1 rejected or no answer).',
        epilog='examples:' + __doc__.split('Examples::', 1)[1].split('The command reads')[0]
        .rstrip())
    add_arguments(parser)
    return parser


def main(argv=None) -> int:
    """Run ``mission-planner op`` with ``argv`` (the arguments after ``op``)."""
    args = build_parser().parse_args(argv)
    if args.command == 'save-policy':
        return save_policy(args.timeout)
    return send(args.command, args.args, args.timeout, as_json=args.json)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``op`` arguments to ``parser``."""
    parser.add_argument('command', choices=WORDS)
    parser.add_argument('args', nargs='*', help='; '.join(
        f'{name} {what}' for name, (_, what) in COMMANDS.items()))
    parser.add_argument('--timeout', type=float, default=5.0,
                        help='seconds to wait for the task server (default 5)')
    parser.add_argument('--json', action='store_true',
                        help='state: print it as JSON (the operator state with a tasks list)')


#: What a command message's index fields can hold (std_msgs Int32 / Int32MultiArray).
INT32_MAX = 2 ** 31 - 1
#: Task status numbers -> words (tasks/status).
STATUS_WORDS = ('open', 'in progress', 'done', 'cancelled')


def _index(token: str, names, what: str) -> int:
    """Return the index of ``token``: one of ``names``, or a number in range of them.

    ``names`` None: the count is not known; the number must fit an int32 and be >= 0.
    """
    if names is not None and token in names:
        found = [k for k, name in enumerate(names) if name == token]
        if len(found) > 1:
            raise OperatorError(f'{what} name {token!r} is ambiguous ({what}s '
                                f'{", ".join(map(str, found))}): give the index')
        return found[0]
    try:
        index = int(token)
    except ValueError:
        known = '' if names is None else f' ({what}s: {", ".join(names)})'
        raise OperatorError(f'unknown {what} {token!r}{known}') from None
    limit = INT32_MAX if names is None else len(names) - 1
    if not 0 <= index <= limit:
        count = ('' if names is None else
                 f': the mission has {len(names)} {what}s' + (f', 0..{limit}' if names else ''))
        raise OperatorError(f'{what} {index} is out of range{count}')
    return index


def agent_index(token: str, agents) -> int:
    """Return the index of the agent named (or numbered, in range) ``token``."""
    return _index(token, list(agents), 'agent')


def task_index(token: str, tasks=None) -> int:
    """Return the index of the task named (or numbered, in range) ``token``.

    :param tasks: the task names (``tasks/names``); None: a number that fits the message.
    """
    return _index(token, None if tasks is None else list(tasks), 'task')


def reported(command: str, msg) -> dict:
    """Return the ``kind``, ``agent`` and ``task`` the server reports for ``msg``."""
    if command == 'cancel':
        return {'kind': 'cancel', 'agent': -1, 'task': int(msg.data)}
    if command == 'priority':
        return {'kind': 'priority', 'agent': -1, 'task': int(msg.data[0])}
    return {'kind': 'assign' if command == 'release' else command, 'agent': int(msg.data[0]),
            'task': int(msg.data[1])}


def build_message(command: str, args, agents, tasks=None):
    """Return the message of ``command`` with ``args`` (strings).

    Agents by name or index, tasks by name (from ``tasks``, the ``tasks/names`` list) or
    index; every index is checked against the known names (or, without them, the message's
    int32) before it is packed.

    :raises OperatorError: wrong arguments.
    """
    topic, what = COMMANDS[command]
    if len(args) != len(what.split()):
        raise OperatorError(f'usage: op {command} {what}')
    if command == 'cancel':
        return Int32(data=task_index(args[0], tasks))
    if command == 'priority':
        try:
            value = float(args[1])
        except ValueError:
            raise OperatorError(f'op priority: {args[1]!r} is not a number') from None
        if not math.isfinite(value) or abs(value) > 3.4e38:
            raise OperatorError(f'op priority: {args[1]} does not fit the message (float32)')
        return Float32MultiArray(data=[float(task_index(args[0], tasks)), value])
    task = -1 if command == 'release' else task_index(args[1], tasks)
    return Int32MultiArray(data=[agent_index(args[0], agents), task])


def describe_command(command: dict, agents, tasks) -> str:
    """Return what a reported command did, by name: ``assign robot1 to task 2 (east)``."""
    labels = OperatorState(len(agents), agents)
    kind, agent = command['kind'], labels.agent_label(int(command['agent']))
    task = OperatorState.task_label(int(command['task']), tasks)
    if kind == 'cancel':
        return f'cancel {task}'
    if kind == 'priority':
        return f'priority of {task} = {float(command["value"]):g}'
    if kind == 'assign':
        return f'release {agent}' if int(command['task']) == -1 else f'assign {agent} to {task}'
    return f'{kind} {agent} {task}'


class _StateProbe:
    """The latest ``operator/state``, ``tasks/names``, ``tasks/status`` and ``allocations``.

    Every operator state is looked at as it comes (a later one may follow before the spin loop
    looks): once :meth:`watch` is set, the first message that reports the command sets
    :attr:`verdict` to ``('answered', last)`` or, when it lists the command among the ones
    refused as floods, ``('flood', None)``.
    """

    def __init__(self, node: Node):
        self.text = None
        self.verdict = None
        self._seq = None
        self._mine = None
        self.names = None
        self.status = None
        self.alloc = None
        for topic, callback in ((topics.OPERATOR_STATE, self._on_state),
                                (topics.TASK_NAMES, self._on_names),
                                (topics.TASK_STATUS, self._on_status),
                                (topics.ALLOCATIONS, self._on_alloc)):
            node.create_subscription(topic.msg_type, topic.name, callback, topic.qos)

    def watch(self, seq: int, mine: dict) -> None:
        """Look for the report of a command ``mine`` sent after the state of ``seq``."""
        self._seq, self._mine = seq, mine

    def _is_mine(self, command: dict) -> bool:
        return all(command.get(k) == v for k, v in self._mine.items())

    def _on_state(self, msg):
        self.text = msg.data
        if self._mine is None or self.verdict is not None:
            return
        body = json.loads(msg.data)
        last = body.get('last')
        # A later command of the same kind, agent and task: this one (not another operator's
        # sent meanwhile).
        if last is not None and int(last['seq']) > self._seq and self._is_mine(last['command']):
            self.verdict = ('answered', last)
        elif any(self._is_mine(command) for command in body.get('flooded', ())):
            self.verdict = ('flood', None)

    def _on_names(self, msg):
        try:
            names = json.loads(msg.data)
        except ValueError:
            return
        if isinstance(names, list):
            self.names = [str(name) for name in names]

    def _on_status(self, msg):
        self.status = list(msg.data)

    def _on_alloc(self, msg):
        self.alloc = list(msg.data)


def _spin_until(executor, condition, timeout: float) -> bool:
    future = Future(executor=executor)
    # A timer checks the condition, so the spin ends with the future (no sleeping).
    timer = executor.get_nodes()[0].create_timer(
        0.02, lambda: condition() and not future.done() and future.set_result(True))
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    executor.get_nodes()[0].destroy_timer(timer)
    return future.done()


class _GuidedProbe:
    """The planner's latest guided-learning values from ``/diagnostics``."""

    def __init__(self, node: Node):
        self.values = None
        node.create_subscription(topics.DIAGNOSTICS.msg_type, topics.DIAGNOSTICS.name,
                                 self._on_diagnostics, topics.DIAGNOSTICS.qos)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if 'guided_save_requests' in values:
                self.values = values

    def requests(self) -> int:
        return -1 if self.values is None else int(self.values['guided_save_requests'])

    def floods(self) -> int:
        """Save requests the planner refused as too soon after the one before."""
        key = f'rejected/{topics.SAVE_POLICY.name}:flood'
        return 0 if self.values is None else int(self.values.get(key, 0))


def save_policy(timeout: float = 5.0, out=print) -> int:
    """Ask the planner to write its adapted policy; print the file; return the exit code."""
    with _operator_node() as (node, executor):
        return _save_policy(node, executor, timeout, out)


def _save_policy(node, executor, timeout, out) -> int:
    try:
        probe = _GuidedProbe(node)
        if not _spin_until(executor, lambda: probe.values is not None, timeout):
            raise OperatorError(f'no planner reported guided learning on '
                                f'{topics.DIAGNOSTICS.name} within {timeout:g} s')
        before = probe.requests()
        topic = topics.SAVE_POLICY
        publisher = node.create_publisher(topic.msg_type, topic.name, topic.qos)
        if not _spin_until(executor, lambda: publisher.get_subscription_count() > 0, timeout):
            raise OperatorError(f'nobody subscribes to {topic.name}')
        for attempt in range(2):
            floods = probe.floods()
            publisher.publish(Empty())
            if not _spin_until(executor, lambda: probe.requests() > before
                               or probe.floods() > floods, timeout):
                raise OperatorError(f'the planner did not report the save within {timeout:g} s')
            if probe.requests() > before:
                break
            if attempt:
                raise OperatorError('the planner refused the save twice as too soon after another')
            # Refused: within 1 / SAVE_RATE of the save before. Once more, past that window.
            out(f'the planner refused a save so soon after the last: again in '
                f'{1.0 / SAVE_RATE:g} s')
            _spin_until(executor, lambda: False, 1.0 / SAVE_RATE)
        saved = probe.values['guided_last_saved']
        written = not saved.startswith(('nothing to save', 'failed'))
        out(f'saved: {saved}' if written else f'not saved: {saved}')
        return 0 if written else 1
    except OperatorError as exc:
        out(f'error: {exc}')
        return 1


@contextmanager
def _operator_node():
    """Yield ``(node, executor)`` of a private context, shut down afterwards."""
    context = Context()
    rclpy.init(context=context)
    node = Node('mission_operator', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def send(command: str, args, timeout: float = 5.0, out=print, as_json: bool = False) -> int:
    """Send one command (or, for ``state``, print the state); return the exit code."""
    with _operator_node() as (node, executor):
        return _send(node, executor, command, args, timeout, out, as_json)


#: Seconds ``state`` waits for a planner's latched ``allocations`` (none: no agent shown).
ALLOCATIONS_WAIT = 1.0


def state_lines(text: str, names, status, alloc) -> list[str]:
    """Return ``op state``'s lines: every task's name, status and agent, then the commands."""
    state, agents, last = parse_state_message(text)
    names = list(names or [])
    doing = {j: agents[i] for i, j in enumerate(alloc or []) if j >= 0 and i < len(agents)}
    lines = [f'agents: {", ".join(agents)}', 'tasks:']
    width = max([len(n) for n in names] + [4])
    for j, name in enumerate(names):
        word = (STATUS_WORDS[status[j]] if status is not None and j < len(status)
                and 0 <= status[j] < len(STATUS_WORDS) else '?')
        lines.append(f'  {j:>3}  {name:<{width}}  {word:<11}  {doing.get(j, "-")}')
    label = OperatorState(len(agents), agents).agent_label
    lines.append('pins: ' + (', '.join(f'{label(i)} -> {state.task_label(j, names)}'
                                       for i, j in sorted(state.pins.items())) or 'none'))
    lines.append('forbidden: ' + (', '.join(f'{label(i)} x {state.task_label(j, names)}'
                                            for i, j in sorted(state.forbidden)) or 'none'))
    lines.append('priorities: ' + (', '.join(f'{state.task_label(j, names)} = {p:g}'
                                             for j, p in sorted(state.priorities.items()))
                                   or 'none'))
    if last is not None:
        what = describe_command(last['command'], agents, names)
        lines.append(f'last: #{last["seq"]} {what}: ' + (
            'accepted' if last['accepted'] else f'rejected ({last["reason"]})'))
    return lines


def state_json(text: str, names, status, alloc) -> str:
    """Return the operator state JSON with ``tasks``: each task's name, status and agent."""
    body = json.loads(text)
    agents = body['agents']
    doing = {j: agents[i] for i, j in enumerate(alloc or []) if j >= 0 and i < len(agents)}
    body['tasks'] = [{'name': name, 'status': None if status is None or j >= len(status)
                      else STATUS_WORDS[status[j]], 'agent': doing.get(j)}
                     for j, name in enumerate(names or [])]
    return json.dumps(body, indent=2)


def _send(node, executor, command, args, timeout, out, as_json=False) -> int:
    try:
        probe = _StateProbe(node)
        if not _spin_until(executor, lambda: probe.text is not None
                           and probe.names is not None, timeout):
            what = (topics.OPERATOR_STATE.name if probe.text is None else
                    topics.TASK_NAMES.name)
            raise OperatorError(f'no task server answered on {what} within {timeout:g} s')
        _, agents, last = parse_state_message(probe.text)
        if command == 'state':
            _spin_until(executor, lambda: probe.status is not None, timeout)
            _spin_until(executor, lambda: probe.alloc is not None, min(timeout, ALLOCATIONS_WAIT))
            if as_json:
                out(state_json(probe.text, probe.names, probe.status, probe.alloc))
            else:
                for line in state_lines(probe.text, probe.names, probe.status, probe.alloc):
                    out(line)
            return 0
        msg = build_message(command, args, agents, probe.names)
        seq = -1 if last is None else int(last['seq'])
        topic = COMMANDS[command][0]
        publisher = node.create_publisher(topic.msg_type, topic.name, topic.qos)
        if not _spin_until(executor, lambda: publisher.get_subscription_count() > 0, timeout):
            raise OperatorError(f'nobody subscribes to {topic.name}')
        probe.watch(seq, reported(command, msg))
        publisher.publish(msg)
        if not _spin_until(executor, lambda: probe.verdict is not None, timeout):
            raise OperatorError(f'the task server did not report the command within {timeout:g} s')
        kind, latest = probe.verdict
        if kind == 'flood':
            out(f'refused: flood (more commands a second on {topic.name} than the task '
                f"server's max_command_rate): send it again in a moment")
            return 1
        if latest['accepted']:
            out(f'accepted: {describe_command(latest["command"], agents, probe.names)}')
            return 0
        out(f'rejected: {latest["reason"]}')
        return 1
    except (OperatorError, ValueError) as exc:
        out(f'error: {exc}')
        return 1
