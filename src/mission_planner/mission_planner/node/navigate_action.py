# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Goals as Nav2's ``NavigateToPose`` action, per agent, where ``nav2_msgs`` is importable.

The planner's other goal interface is the ``<agent>/goal_pose`` topic (no outcome). With the
action (``<agent>/navigate_to_pose``) a goal has one: :class:`NavigateGoals` sends it, cancels
the previous one when the agent is given another task or none, keeps the feedback's
``distance_remaining``, and reports a goal that was rejected, aborted or cancelled by the robot
(``on_failure(agent, task, outcome)``); the planner then gives the task back to the fleet. Per
agent ``goal_interfaces``: ``auto`` (the action when ``nav2_msgs`` is importable and the robot's
action server answers, else the topic), ``topic`` or ``action``. Results of a goal that was
replaced are ignored (each send is a new generation).
"""

import math

from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient

from mission_common.fleet import GOAL_INTERFACES  # noqa: F401 (the interfaces named here)

try:   # Nav2's interface: on a Jazzy install with Nav2, or built by `make nav2-msgs`
    from nav2_msgs.action import NavigateToPose
except ImportError:
    NavigateToPose = None

#: The action's name in the agent's namespace (Nav2's BT navigator serves it).
ACTION_NAME = 'navigate_to_pose'
_OUTCOMES = {GoalStatus.STATUS_ABORTED: 'aborted', GoalStatus.STATUS_CANCELED: 'cancelled'}


class NavigateGoals:
    """The ``NavigateToPose`` clients of every agent that may use the action.

    :param node: the planner node; :param agents: the agent names (namespaces).
    :param interfaces: one of ``GOAL_INTERFACES`` (:mod:`mission_common.fleet`) per agent.
    :param on_failure: ``on_failure(agent, task, outcome)``: ``rejected``, ``aborted`` or
        ``cancelled`` (by the robot, not by this planner).
    :raises ValueError: an agent says ``action`` where ``nav2_msgs`` cannot be imported.
    """

    def __init__(self, node, agents, interfaces, on_failure):
        wanted = [i for i, kind in enumerate(interfaces) if kind == 'action']
        if wanted and NavigateToPose is None:
            raise ValueError(f'goal_interfaces says action for {agents[wanted[0]]}, but '
                             'nav2_msgs (NavigateToPose) cannot be imported')
        self._interfaces = tuple(interfaces)
        self._clients = [
            ActionClient(node, NavigateToPose, f'{agent.rstrip("/")}/{ACTION_NAME}')
            if NavigateToPose is not None and kind != 'topic' else None
            for agent, kind in zip(agents, interfaces)]
        n = len(self._clients)
        self._generation = [0] * n
        self._handle = [None] * n
        self._task = [-1] * n
        self._on_failure = on_failure
        #: Per agent the last feedback's distance remaining (m; nan before any).
        self.distance_remaining = [math.nan] * n
        self.counts = {'sent': 0, 'rejected': 0, 'aborted': 0, 'cancelled': 0, 'succeeded': 0}

    def uses_action(self, i: int) -> bool:
        """Whether agent ``i``'s goals go out as the action now."""
        client = self._clients[i]
        if client is None:
            return False
        return self._interfaces[i] == 'action' or client.server_is_ready()

    def active(self, i: int, task: int) -> bool:
        """Whether agent ``i`` has a goal for ``task`` sent and not finished."""
        return self._task[i] == task

    def send(self, i: int, task: int, pose) -> bool:
        """Send agent ``i`` the goal ``pose`` (PoseStamped) for ``task``; cancel its last one.

        Nothing is sent while the robot's action server is not discovered (a request to no
        server would be lost): False, and the planner's goal retry asks again.
        """
        self.cancel(i)
        if not self._clients[i].server_is_ready():
            return False
        self._task[i] = task
        generation = self._generation[i]
        goal = NavigateToPose.Goal()
        goal.pose = pose
        future = self._clients[i].send_goal_async(
            goal, feedback_callback=lambda msg: self._on_feedback(i, generation, msg))
        future.add_done_callback(lambda f: self._on_response(i, task, generation, f))
        self.counts['sent'] += 1
        return True

    def cancel(self, i: int) -> None:
        """Cancel agent ``i``'s goal, if any; its results are ignored from now on."""
        self._generation[i] += 1
        self._task[i] = -1
        handle, self._handle[i] = self._handle[i], None
        if handle is not None:
            handle.cancel_goal_async()

    def _on_feedback(self, i, generation, msg) -> None:
        if generation == self._generation[i]:
            self.distance_remaining[i] = float(msg.feedback.distance_remaining)

    def _on_response(self, i, task, generation, future) -> None:
        handle = future.result()
        if generation != self._generation[i]:
            if handle is not None and handle.accepted:
                handle.cancel_goal_async()   # replaced while it was on its way
            return
        if handle is None or not handle.accepted:
            self._finished(i, task, 'rejected')
            return
        self._handle[i] = handle
        handle.get_result_async().add_done_callback(
            lambda f: self._on_result(i, task, generation, f))

    def _on_result(self, i, task, generation, future) -> None:
        if generation != self._generation[i]:
            return
        self._handle[i] = None
        result = future.result()
        status = GoalStatus.STATUS_UNKNOWN if result is None else result.status
        self._finished(i, task, _OUTCOMES.get(status, 'succeeded'
                                              if status == GoalStatus.STATUS_SUCCEEDED
                                              else 'aborted'))

    def _finished(self, i, task, outcome: str) -> None:
        self.counts[outcome] += 1
        self._task[i] = -1
        if outcome != 'succeeded':
            self._on_failure(i, task, outcome)
