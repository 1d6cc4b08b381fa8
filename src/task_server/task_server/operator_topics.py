# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's operator topics: five command subscriptions and the latched state.

``tasks/cancel``, ``operator/assign``, ``operator/forbid``, ``operator/allow`` and
``operator/priority`` (docs/design.md) each become a
:class:`~mission_common.operator_state.Command`: a message of the wrong shape is rejected here
(``wrong_size``, ``not_an_index``), one within the shape is handed to the node, which validates
it against the task board and applies it. Every command that is not a flood, accepted or not,
counts in ``seq`` and republishes ``operator/state`` with its
:class:`~mission_common.operator_state.CommandResult`, so a sender (``mission-planner op``)
learns what became of it. A command refused as a flood is counted in ``floods`` and listed in
the next state's ``flooded`` (at most :data:`FLOODED_SHOWN`); during a flood the state goes
out at most every :data:`FLOOD_REPORT_PERIOD` for them, so a flood is not echoed message for
message, and its sender still learns that it was refused. Rejections are counted per
``<topic>:<reason>`` by the node's :class:`~mission_common.input_guard.InputGuard` (throttled
WARN line, ``/diagnostics``).
"""

import math

from std_msgs.msg import String

from mission_common.messages import RejectedInput
from mission_common.operator_state import Command, CommandResult, FloodReport, state_message
from mission_common.topics import (
    OPERATOR_ALLOW,
    OPERATOR_ASSIGN,
    OPERATOR_FORBID,
    OPERATOR_PRIORITY,
    OPERATOR_STATE,
    TASK_CANCEL,
)

#: Each command topic and the command kind it carries.
COMMAND_TOPICS = ((TASK_CANCEL, 'cancel'), (OPERATOR_ASSIGN, 'assign'),
                  (OPERATOR_FORBID, 'forbid'), (OPERATOR_ALLOW, 'allow'),
                  (OPERATOR_PRIORITY, 'priority'))
#: Most commands refused as floods one state message lists (the latest ones).
FLOODED_SHOWN = 16
#: Seconds between two state messages that report floods only.
FLOOD_REPORT_PERIOD = 0.2
#: What the two values of a ``[a, b]`` command message are, per kind.
PAIRS = {'assign': '[agent, task]', 'forbid': '[agent, task]', 'allow': '[agent, task]',
         'priority': '[task, priority]'}


def command_from_msg(kind: str, msg) -> Command:
    """Return the :class:`Command` a command message carries.

    :param kind: ``cancel`` (std_msgs/Int32 task), ``assign`` / ``forbid`` / ``allow``
        (std_msgs/Int32MultiArray ``[agent, task]``) or ``priority``
        (std_msgs/Float32MultiArray ``[task, priority]``).
    :raises RejectedInput: ``wrong_size`` (not two values), ``not_an_index`` (a priority's task
        that is not a whole number). Whether the indices exist is the board's to say.
    """
    if kind == 'cancel':
        return Command('cancel', task=int(msg.data))
    values = list(msg.data)
    if len(values) != 2 or msg.layout.data_offset != 0:
        raise RejectedInput('wrong_size', f'{len(values)} values (offset '
                            f'{msg.layout.data_offset}), expected {PAIRS[kind]}')
    if kind == 'priority':
        task = float(values[0])
        if not math.isfinite(task) or task != int(task):
            raise RejectedInput('not_an_index', f'task {task} in {PAIRS[kind]}')
        return Command('priority', task=int(task), value=float(values[1]))
    return Command(kind, agent=int(values[0]), task=int(values[1]))


class OperatorTopics:
    """A node's operator command subscriptions and its latched ``operator/state`` publisher.

    :param node: the task server node.
    :param guard: the node's input guard (floods, malformed messages, rejections).
    :param limiter: returns the flood limiter to use now (it changes with the parameters).
    :param handle: ``handle(topic, command)`` validates and applies a command, returning
        ``(reason, detail)`` when it is rejected, else None.
    :param state: returns the operator state to publish.
    :param agents: the agent names (index = agent index), published with the state.
    :ivar seq: commands received since start (accepted or not; floods not).
    :ivar floods: commands refused as floods since start.
    """

    def __init__(self, node, guard, limiter, handle, state, agents):
        self._guard = guard
        self._limiter = limiter
        self._handle = handle
        self._state = state
        self._agents = tuple(agents)
        self.seq = 0
        self.last = None
        self.floods = 0
        self._flooded = []
        self._pub = node.create_publisher(OPERATOR_STATE.msg_type, OPERATOR_STATE.name,
                                          OPERATOR_STATE.qos)
        self._subs = [node.create_subscription(
            topic.msg_type, topic.name, lambda msg, topic=topic, kind=kind:
            self._on_command(topic, kind, msg), topic.qos) for topic, kind in COMMAND_TOPICS]
        self._flood_timer = node.create_timer(FLOOD_REPORT_PERIOD, self._report_floods)

    def publish(self) -> None:
        """Publish the operator state with the latest command's result (latched)."""
        self._pub.publish(String(data=state_message(
            self._state(), self._agents, self.last, FloodReport(self.floods, self._flooded))))
        self._flooded = []

    def _report_floods(self) -> None:
        if self._flooded:
            self.publish()

    def _on_command(self, topic, kind: str, msg) -> None:
        if not self._guard.admit(topic.name, self._limiter()):
            self.floods += 1
            try:
                refused = command_from_msg(kind, msg)
            except RejectedInput:
                refused = Command(kind)
            self._flooded = [*self._flooded[1 - FLOODED_SHOWN:], refused]
            return
        try:
            cmd = command_from_msg(kind, msg)
        except RejectedInput as exc:
            self._guard.reject(topic.name, exc.reason, exc.detail)
            self._report(Command(kind), f'{exc.reason}: {exc.detail}')
            return
        refusal = self._handle(topic, cmd)
        if refusal is not None:
            self._guard.reject(topic.name, *refusal)
        self._report(cmd, '' if refusal is None else refusal[1])

    def _report(self, cmd: Command, reason: str) -> None:
        self.seq += 1
        self.last = CommandResult(self.seq, cmd, reason)
        self.publish()
