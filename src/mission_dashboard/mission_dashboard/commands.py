# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The page's operator commands: checked requests, and the task server's answer to each.

A request is the JSON body the page posts (``{"kind": "assign", "agent": "robot1", "task":
2}``). :func:`parse_request` checks its shape as ``mission-planner op`` checks its arguments
(an agent by name or index, a task index, a finite priority, a point inside the drawn world for
``add``) and gives an :class:`OperatorRequest`; whether the command applies now is the task
server's to say, on the same topics as the CLI. :class:`PendingAnswers` matches what the task
server reports (``operator/state``'s ``last``, a new task on ``tasks/poses``, a ``tasks/add``
rejection counter in its ``/diagnostics``) to the requests waiting for it. Pure: standard
library only.
"""

from dataclasses import dataclass
import math

#: The commands the page sends: the CLI's, and ``add`` (a task at a point, ``tasks/add``).
KINDS = ('cancel', 'assign', 'release', 'forbid', 'allow', 'priority', 'add')
#: Which topic each kind goes on (mission_common.topics names).
TOPIC_OF = {'cancel': 'tasks/cancel', 'assign': 'operator/assign', 'release': 'operator/assign',
            'forbid': 'operator/forbid', 'allow': 'operator/allow',
            'priority': 'operator/priority', 'add': 'tasks/add'}
_NEEDS = {'cancel': ('task',), 'assign': ('agent', 'task'), 'release': ('agent',),
          'forbid': ('agent', 'task'), 'allow': ('agent', 'task'),
          'priority': ('task', 'value'), 'add': ('x', 'y')}


class RequestError(ValueError):
    """A request the dashboard refuses before sending: ``reason`` names its counter."""

    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True)
class OperatorRequest:
    """One checked command: indices resolved, values finite.

    :ivar agent: agent index (-1 for task-only kinds); :ivar task: task index (-1 when none:
        ``release``, ``add``); :ivar value: the priority; :ivar x, y: the point of ``add`` (m).
    """

    kind: str
    agent: int = -1
    task: int = -1
    value: float = 1.0
    x: float = 0.0
    y: float = 0.0

    @property
    def topic(self) -> str:
        return TOPIC_OF[self.kind]

    def reported(self) -> dict:
        """``kind``, ``agent`` and ``task`` as the task server reports this command."""
        if self.kind == 'release':
            return {'kind': 'assign', 'agent': self.agent, 'task': -1}
        return {'kind': self.kind, 'agent': self.agent, 'task': self.task}

    def describe(self, agents) -> str:
        """One line naming the command for the page (``assign robot1 -> task 2``)."""
        who = agents[self.agent] if 0 <= self.agent < len(agents) else ''
        return {'cancel': f'cancel task {self.task}',
                'assign': f'pin {who} to task {self.task}',
                'release': f'release {who}',
                'forbid': f'forbid {who} task {self.task}',
                'allow': f'allow {who} task {self.task}',
                'priority': f'priority of task {self.task} = {self.value:g}',
                'add': f'add a task at ({self.x:.2f}, {self.y:.2f})'}[self.kind]


def _agent(value, agents) -> int:
    if isinstance(value, str) and value in agents:
        return list(agents).index(value)
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < len(agents):
        return value
    raise RequestError('unknown_agent', f'unknown agent {value!r} (agents: {", ".join(agents)})')


def _task(value, n_tasks: int) -> int:
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < n_tasks:
        return value
    raise RequestError('unknown_task', f'unknown task {value!r} (the mission has {n_tasks} '
                                       f'tasks)')


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RequestError('not_a_number', f'{name} must be a finite number, got {value!r}')
    return float(value)


def parse_request(body, agents, n_tasks: int, bounds) -> OperatorRequest:
    """Return the checked :class:`OperatorRequest` of the page's JSON ``body``.

    :param agents: the agent names (index = agent index); :param n_tasks: tasks known now;
    :param bounds: ``(x0, y0, x1, y1)`` of the drawn world (``add`` must lie inside).
    :raises RequestError: ``malformed``, ``unknown_command``, ``unknown_agent``,
        ``unknown_task``, ``not_a_number``, ``outside_world``.
    """
    if not isinstance(body, dict):
        raise RequestError('malformed', 'a command is a JSON object')
    kind = body.get('kind')
    if kind not in KINDS:
        raise RequestError('unknown_command', f'unknown command {kind!r} (one of '
                                              f'{", ".join(KINDS)})')
    missing = [k for k in _NEEDS[kind] if k not in body]
    if missing:
        raise RequestError('malformed', f'{kind} needs {", ".join(_NEEDS[kind])}')
    agent = _agent(body['agent'], agents) if 'agent' in _NEEDS[kind] else -1
    task = _task(body['task'], n_tasks) if 'task' in _NEEDS[kind] else -1
    value = _real('value', body['value']) if kind == 'priority' else 1.0
    if kind != 'add':
        return OperatorRequest(kind, agent, task, value)
    x, y = _real('x', body['x']), _real('y', body['y'])
    x0, y0, x1, y1 = bounds
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise RequestError('outside_world', f'({x:.2f}, {y:.2f}) is outside the world '
                                            f'[{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]')
    return OperatorRequest('add', x=x, y=y)


@dataclass(frozen=True)
class Answer:
    """What became of a request: accepted, or the task server's one-line reason."""

    accepted: bool
    reason: str = ''
    task: int = -1

    def to_dict(self) -> dict:
        return {'accepted': self.accepted, 'reason': self.reason, 'task': self.task}


@dataclass
class _Pending:
    request: OperatorRequest
    key: object
    seq: int
    tasks: int
    add_rejections: dict


class PendingAnswers:
    """The requests sent and not answered yet, matched to what the task server reports.

    :meth:`sent` records a request with what was known when it went out (the latest ``seq`` of
    ``operator/state``, the task count, the task server's ``tasks/add`` rejection counters);
    each ``on_*`` returns ``(key, Answer)`` for the requests that report answers.
    """

    def __init__(self):
        self._pending = []
        self.seq = -1
        self.tasks = 0
        self.add_rejections = {}

    def __len__(self) -> int:
        return len(self._pending)

    def sent(self, request: OperatorRequest, key) -> None:
        self._pending.append(_Pending(request, key, self.seq, self.tasks,
                                      dict(self.add_rejections)))

    def forget(self, key) -> None:
        """Stop waiting for ``key`` (its sender gave up)."""
        self._pending = [p for p in self._pending if p.key != key]

    def _resolve(self, matches) -> list:
        done = [(p.key, answer) for p, answer in matches]
        keys = {id(p) for p, _ in matches}
        self._pending = [p for p in self._pending if id(p) not in keys]
        return done

    def on_operator_state(self, last) -> list:
        """``last``: the ``operator/state``'s latest command result (a dict), or None."""
        if last is None:
            return []
        seq = int(last['seq'])
        self.seq = max(self.seq, seq)
        command = last.get('command') or {}
        for p in self._pending:
            if (p.request.kind != 'add' and seq > p.seq
                    and all(command.get(k) == v for k, v in p.request.reported().items())):
                answer = Answer(bool(last.get('accepted')), str(last.get('reason', '')))
                return self._resolve([(p, answer)])
        return []

    def on_task_count(self, n_tasks: int) -> list:
        """Take a ``tasks/poses`` of ``n_tasks`` tasks: a new task answers the oldest ``add``."""
        matches = []
        for p in self._pending:
            if p.request.kind == 'add' and n_tasks > max(p.tasks, self.tasks):
                matches.append((p, Answer(True, task=max(p.tasks, self.tasks))))
                break
        self.tasks = max(self.tasks, n_tasks)
        return self._resolve(matches)

    def on_add_rejections(self, counters: dict) -> list:
        """Take the task server's ``rejected/tasks/add:<reason>`` counters (reason -> count)."""
        matches = []
        grown = [r for r, n in counters.items() if n > self.add_rejections.get(r, 0)]
        for p in self._pending:
            if p.request.kind == 'add' and grown:
                reason = grown[0]
                matches.append((p, Answer(False, f'the task server refused it: {reason}')))
                break
        self.add_rejections = dict(counters)
        return self._resolve(matches)
