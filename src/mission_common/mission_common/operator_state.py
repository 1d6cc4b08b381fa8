# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The operator's standing commands (the paper's Section V): cancel, pin, forbid, priority.

A task is its index in ``tasks/poses``, an agent its index in ``agents``. The task server owns one
:class:`OperatorState`: it validates each command against the mission's shape and task status,
persists the accepted ones, applies them to the costs it publishes and publishes the state
(latched JSON); the planner mirrors that state and honours it in every policy. A rejected command
changes nothing and says why in one line. Pure: standard library and numpy only.

What each command means:

- ``cancel j``: task ``j`` gets status :data:`CANCELLED`, is never allocated again and counts as
  finished (a mission is complete when every task is done or cancelled).
- ``assign i j``: agent ``i`` is pinned to task ``j`` until ``j`` is finished; ``assign i -1``
  releases the pin. The planner decides the other agents and tasks without them.
- ``forbid i j`` / ``allow i j``: the pair's cost is ``inf`` (never allocated) / the model's
  again.
- ``priority j p``: the task's priority (``p > 0``, default 1) divides its cost (the cost model's
  ``priority`` term), so a high-priority task looks nearer to every agent.
"""

from dataclasses import dataclass
import json
import math

import numpy as np

from mission_common.progress import CANCELLED

#: The command kinds, in the order the docs list them.
KINDS = ('cancel', 'assign', 'forbid', 'allow', 'priority')
#: Largest priority accepted: beyond it a cost would round to zero against the others.
MAX_PRIORITY = 1e3
#: Why a command is rejected: the /diagnostics counter names (``<topic>:<reason>``);
#: ``forbidden_for_all`` is the task board's (it knows the mission's coupling too).
REASONS = ('unknown_command', 'unknown_agent', 'no_pin', 'unknown_task', 'task_done',
           'task_cancelled', 'forbidden_pair', 'task_pinned', 'pair_pinned',
           'priority_out_of_range', 'forbidden_for_all')


@dataclass(frozen=True)
class Command:
    """One operator command.

    :ivar kind: one of :data:`KINDS`.
    :ivar agent: agent index (``assign``, ``forbid``, ``allow``), else -1.
    :ivar task: task index; -1 with ``assign`` releases the agent's pin.
    :ivar value: the priority (``priority`` only).
    """

    kind: str
    agent: int = -1
    task: int = -1
    value: float = 1.0

    def to_dict(self) -> dict:
        """Return the command as a JSON-able dict (the mission log's form)."""
        return {'kind': self.kind, 'agent': self.agent, 'task': self.task, 'value': self.value}

    @classmethod
    def from_dict(cls, data: dict) -> 'Command':
        """Inverse of :meth:`to_dict`; raises ValueError on a malformed entry."""
        try:
            return cls(str(data['kind']), int(data.get('agent', -1)), int(data.get('task', -1)),
                       float(data.get('value', 1.0)))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'malformed operator command {data!r}: {exc}') from exc


def finished(status) -> np.ndarray:
    """Return the tasks no agent works on any more: done or cancelled, ``(m,)`` bool."""
    status = np.asarray(status)
    return status >= 2


class OperatorState:
    """Cancelled tasks, pins, forbidden pairs and priorities, with validation.

    :param n_agents: agents in the mission (the fleet is fixed at start-up).
    :param agent_names: optional names of the agents, by index: rejections name them.
    """

    def __init__(self, n_agents: int, agent_names=()):
        self.n_agents = n_agents
        self.agent_names = tuple(agent_names)
        self.cancelled: set[int] = set()
        self.pins: dict[int, int] = {}
        self.forbidden: set[tuple[int, int]] = set()
        self.priorities: dict[int, float] = {}

    # -- commands ---------------------------------------------------------------------------

    def rejection(self, cmd: Command, status, task_names=()) -> str | None:
        """Return why ``cmd`` cannot be applied now (one line), or None when it can.

        :param status: the task status array (its length is the task count).
        :param task_names: optional task names, by index: the line names the tasks too.
        """
        refusal = self.refusal(cmd, status, task_names)
        return None if refusal is None else refusal[1]

    def agent_label(self, i: int) -> str:
        """Return agent ``i``'s name (``agent 3`` when it has none)."""
        return self.agent_names[i] if 0 <= i < len(self.agent_names) else f'agent {i}'

    @staticmethod
    def task_label(j: int, task_names=()) -> str:
        """Return ``task 3 (north_west)`` (``task 3`` without a name)."""
        return f'task {j} ({task_names[j]})' if 0 <= j < len(task_names) else f'task {j}'

    def refusal(self, cmd: Command, status, task_names=()) -> tuple[str, str] | None:
        """Return ``(reason, detail)`` why ``cmd`` cannot be applied now, or None when it can.

        ``reason`` is one of :data:`REASONS` (a counter name), ``detail`` the one-line
        explanation :meth:`rejection` returns (agents and tasks by name where known).
        """
        m = len(status)
        agent = self.agent_label(cmd.agent)
        task = self.task_label(cmd.task, task_names)
        if cmd.kind not in KINDS:
            return 'unknown_command', f'unknown command {cmd.kind!r} (one of {", ".join(KINDS)})'
        if cmd.kind in ('assign', 'forbid', 'allow') and not 0 <= cmd.agent < self.n_agents:
            return 'unknown_agent', (f'unknown agent {cmd.agent} '
                                     f'(the mission has {self.n_agents} agents)')
        if cmd.kind == 'assign' and cmd.task == -1:
            return None if cmd.agent in self.pins else ('no_pin', f'{agent} has no pin')
        if not 0 <= cmd.task < m:
            return 'unknown_task', f'unknown task {cmd.task} (the mission has {m} tasks)'
        state = int(status[cmd.task])
        if cmd.kind in ('cancel', 'assign', 'priority') and state >= 2:
            if state == CANCELLED:
                return 'task_cancelled', f'{task} is cancelled'
            return 'task_done', f'{task} is done'
        if cmd.kind == 'assign':
            if (cmd.agent, cmd.task) in self.forbidden:
                return 'forbidden_pair', f'{agent} is forbidden {task}'
            holder = self.pinned_agent(cmd.task)
            if holder not in (None, cmd.agent):
                return 'task_pinned', f'{task} is pinned to {self.agent_label(holder)}'
        if cmd.kind == 'forbid' and self.pins.get(cmd.agent) == cmd.task:
            return 'pair_pinned', f'{agent} is pinned to {task}: release the pin first'
        if cmd.kind == 'priority' and not (math.isfinite(cmd.value)
                                           and 0.0 < cmd.value <= MAX_PRIORITY):
            return 'priority_out_of_range', (f'priority must be in (0, {MAX_PRIORITY:g}], '
                                             f'got {cmd.value}')
        return None

    def apply(self, cmd: Command, status, task_names=()) -> str | None:
        """Apply ``cmd`` if it is valid; return the rejection reason, or None when applied."""
        reason = self.rejection(cmd, status, task_names)
        if reason is not None:
            return reason
        if cmd.kind == 'cancel':
            self.cancelled.add(cmd.task)
            self.release_task(cmd.task)
        elif cmd.kind == 'assign':
            if cmd.task == -1:
                del self.pins[cmd.agent]
            else:
                self.pins[cmd.agent] = cmd.task
        elif cmd.kind == 'forbid':
            self.forbidden.add((cmd.agent, cmd.task))
        elif cmd.kind == 'allow':
            self.forbidden.discard((cmd.agent, cmd.task))
        else:
            self.priorities[cmd.task] = float(cmd.value)
        return None

    def release_task(self, task: int) -> None:
        """Release every pin on ``task`` (it is done or cancelled)."""
        self.pins = {i: j for i, j in self.pins.items() if j != task}

    def release_finished(self, status) -> None:
        """Release the pins on finished tasks."""
        for j in np.flatnonzero(finished(status)).tolist():
            self.release_task(j)

    def pinned_agent(self, task: int) -> int | None:
        """Return the agent pinned to ``task``, or None."""
        return next((i for i, j in self.pins.items() if j == task), None)

    # -- what the planner and the cost model see ---------------------------------------------

    def coupling(self, n_tasks: int) -> np.ndarray:
        """Return the operator's agent-task term, ``(n, m)``: 0, or inf where forbidden."""
        out = np.zeros((self.n_agents, n_tasks))
        for i, j in self.forbidden:
            if i < self.n_agents and j < n_tasks:
                out[i, j] = math.inf
        return out

    def priority(self, base) -> np.ndarray:
        """Return the task priorities: ``base`` ``(m,)`` with the operator's overrides."""
        out = np.array(base, dtype=float)
        for j, p in self.priorities.items():
            if j < out.shape[0]:
                out[j] = p
        return out

    def pinned(self, n_tasks: int) -> np.ndarray:
        """Return each agent's pinned task, ``(n,)`` int, -1 where not pinned."""
        out = np.full(self.n_agents, -1, dtype=np.int64)
        for i, j in self.pins.items():
            if j < n_tasks:
                out[i] = j
        return out

    # -- the latched topic and the mission log -----------------------------------------------

    def to_dict(self) -> dict:
        """Return the state as a JSON-able dict (the body of ``operator/state``)."""
        return {
            'cancelled': sorted(self.cancelled),
            'pins': [[i, j] for i, j in sorted(self.pins.items())],
            'forbidden': [list(p) for p in sorted(self.forbidden)],
            'priorities': [[j, p] for j, p in sorted(self.priorities.items())],
        }

    def to_json(self) -> str:
        """Return :meth:`to_dict` as compact JSON."""
        return json.dumps(self.to_dict(), separators=(',', ':'))

    @classmethod
    def from_json(cls, text: str, n_agents: int) -> 'OperatorState':
        """Inverse of :meth:`to_json`; raises ValueError on anything malformed."""
        try:
            data = json.loads(text)
            state = cls(n_agents)
            state.cancelled = {int(j) for j in data['cancelled']}
            state.pins = {int(i): int(j) for i, j in data['pins']}
            state.forbidden = {(int(i), int(j)) for i, j in data['forbidden']}
            state.priorities = {int(j): float(p) for j, p in data['priorities']}
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'malformed operator state: {exc}') from exc
        indices = [*state.cancelled, *state.pins.values(), *state.priorities,
                   *(j for _, j in state.forbidden)]
        agents = [*state.pins, *(i for i, _ in state.forbidden)]
        if any(j < 0 for j in indices) or any(not 0 <= i < n_agents for i in agents):
            raise ValueError('malformed operator state: index out of range')
        return state


def essential_commands(entries, state: OperatorState) -> list:
    """Return the fewest of ``entries`` whose replay gives ``state``, in their order.

    The mission log needs only what stands: the cancel of each cancelled task, the last forbid
    of each forbidden pair, the last pin of each pinned agent and the last priority of each
    task with one; allows, releases and everything superseded go. Each kept command keeps its
    mission time, and at that time the state its replay meets holds at most what the full
    replay met then (a kept forbid or pin stood from then on), so every one applies again.

    :param entries: ``(mission time, Command)`` accepted commands in order (the log).
    :param state: the state they led to (pins of finished tasks released).
    """
    keep = {}
    for k, (_, cmd) in enumerate(entries):
        if cmd.kind == 'cancel' and cmd.task in state.cancelled:
            keep.setdefault(('cancel', cmd.task), k)
        elif cmd.kind == 'forbid' and (cmd.agent, cmd.task) in state.forbidden:
            keep[('forbid', cmd.agent, cmd.task)] = k
        elif cmd.kind == 'assign' and cmd.task >= 0 and state.pins.get(cmd.agent) == cmd.task:
            keep[('assign', cmd.agent)] = k
        elif cmd.kind == 'priority' and state.priorities.get(cmd.task) == cmd.value:
            keep[('priority', cmd.task)] = k
    return [entries[k] for k in sorted(keep.values())]


def pin_allocation(alloc, pinned) -> np.ndarray:
    """Return ``alloc`` with every pinned agent on its pinned task and nobody else on it.

    :param alloc: ``(n,)`` the policy's allocation; :param pinned: ``(n,)`` from
        :meth:`OperatorState.pinned` (-1 = not pinned).
    """
    out = np.array(alloc, dtype=np.int64)
    pinned = np.asarray(pinned, dtype=np.int64)
    held = pinned[pinned >= 0]
    out[np.isin(out, held)] = -1
    mask = pinned >= 0
    out[mask] = pinned[mask]
    return out


@dataclass(frozen=True)
class CommandResult:
    """What became of the latest command, published with the state so a sender learns it.

    :ivar seq: commands received so far (accepted or not) since the task server started.
    :ivar reason: why it was rejected; empty when accepted.
    """

    seq: int
    command: Command
    reason: str = ''

    def to_dict(self) -> dict:
        return {'seq': self.seq, 'command': self.command.to_dict(),
                'accepted': not self.reason, 'reason': self.reason}


@dataclass(frozen=True)
class FloodReport:
    """Commands the task server refused as floods, published with the state.

    :ivar count: refused since the server started.
    :ivar commands: the latest ones refused since the state message before (a bounded few).
    """

    count: int = 0
    commands: tuple = ()


def state_message(state: OperatorState, agents, last: CommandResult | None = None,
                  floods: FloodReport = FloodReport()) -> str:
    """Return the ``operator/state`` JSON: the state, the agent names, the latest command.

    ``floods`` and ``flooded`` say which commands were refused as floods (:class:`FloodReport`).
    """
    body = {'agents': list(agents), **state.to_dict(),
            'last': None if last is None else last.to_dict(), 'floods': floods.count,
            'flooded': [cmd.to_dict() for cmd in floods.commands]}
    return json.dumps(body, separators=(',', ':'))


def parse_state_message(text: str) -> tuple[OperatorState, list, dict | None]:
    """Inverse of :func:`state_message`: ``(state, agent names, last as a dict or None)``.

    :raises ValueError: anything malformed.
    """
    try:
        body = json.loads(text)
        agents = [str(a) for a in body['agents']]
        last = body.get('last')
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f'malformed operator state: {exc}') from exc
    return OperatorState.from_json(text, len(agents)), agents, last
