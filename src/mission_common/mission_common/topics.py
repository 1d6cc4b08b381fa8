# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Every topic of the stack (name, message type, QoS, meaning), defined once.

Nodes create their publishers and subscriptions from these constants and build the topic part
of ``--help`` from them; docs/design.md holds the same table for readers (a test keeps the two
in agreement). Names are relative; a per-agent topic lives in the agent's namespace.
"""

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from std_msgs.msg import (
    Empty,
    Float32MultiArray,
    Float64MultiArray,
    Int32,
    Int32MultiArray,
    String,
    UInt8MultiArray,
)
from visualization_msgs.msg import MarkerArray

from mission_common import qos


@dataclass(frozen=True)
class Topic:
    """One topic of the contract.

    :ivar name: relative name (inside the agent's namespace when ``per_agent``).
    :ivar qos_name: a key of :data:`mission_common.qos.PROFILES`.
    """

    name: str
    msg_type: type
    qos_name: str
    meaning: str
    per_agent: bool = False

    @property
    def qos(self) -> QoSProfile:
        return qos.PROFILES[self.qos_name]

    @property
    def type_name(self) -> str:
        """``package/Type`` as ``ros2 topic`` prints it."""
        return f'{self.msg_type.__module__.split(".")[0]}/{self.msg_type.__name__}'

    @property
    def shown(self) -> str:
        """The name as docs and ``--help`` show it (``<agent>/odom`` for a per-agent topic)."""
        return f'<agent>/{self.name}' if self.per_agent else self.name

    def of(self, agent: str) -> str:
        """Return this per-agent topic of ``agent`` (an entry of the ``agents`` parameter)."""
        return f'{agent.rstrip("/")}/{self.name}'


# One line each: name, type, QoS profile, meaning.
TASK_POSES = Topic('tasks/poses', PoseArray, 'latched', 'task poses; task index = array index')
TASK_COSTS = Topic('tasks/costs', Float32MultiArray, 'latched', 'agents x tasks, inf = forbidden')
TASK_STATUS = Topic('tasks/status', UInt8MultiArray, 'latched',
                    '0 open, 1 in progress, 2 done, 3 cancelled')
TASK_WINDOWS = Topic('tasks/windows', Float64MultiArray, 'latched',
                     'mission start, then [open, close] per task (s from the start), inf = none')
TASK_NAMES = Topic('tasks/names', String, 'latched',
                   'JSON list of the task names; task index = list index')
TASK_ADD = Topic('tasks/add', PoseStamped, 'reliable', 'appends a task (RViz goal tool)')
ODOM = Topic('odom', Odometry, 'sensor', 'agent pose in frame_id', per_agent=True)
AMCL_POSE = Topic('amcl_pose', PoseWithCovarianceStamped, 'latched', 'map pose (Nav2 AMCL)',
                  per_agent=True)
GOAL_POSE = Topic('goal_pose', PoseStamped, 'reliable', 'goal (Nav2 convention)', per_agent=True)
ALLOCATIONS = Topic('allocations', Int32MultiArray, 'latched', 'task per agent, -1 = none')
TASK_CANCEL = Topic('tasks/cancel', Int32, 'reliable', 'cancels a task (its index)')
OPERATOR_ASSIGN = Topic('operator/assign', Int32MultiArray, 'reliable',
                        '[agent, task]: pins the agent (task -1 releases)')
OPERATOR_FORBID = Topic('operator/forbid', Int32MultiArray, 'reliable', '[agent, task]: forbids')
OPERATOR_ALLOW = Topic('operator/allow', Int32MultiArray, 'reliable', '[agent, task]: allows')
OPERATOR_PRIORITY = Topic('operator/priority', Float32MultiArray, 'reliable',
                          "[task, priority]: the task's priority")
OPERATOR_STATE = Topic('operator/state', String, 'latched',
                       'JSON: cancelled, pins, forbidden, priorities, last command')
SAVE_POLICY = Topic('operator/save_policy', Empty, 'reliable',
                    'the planner writes its adapted (guided) policy as a new versioned file')
EXPLANATION = Topic('mission/explanation', String, 'latched', 'JSON: why each agent has its task')
MARKERS = Topic('mission/markers', MarkerArray, 'reliable', 'tasks, agents, allocations (RViz)')
DIAGNOSTICS = Topic('/diagnostics', DiagnosticArray, 'reliable', 'state, counters, rejections')

#: Every topic, in the order of the table in docs/design.md.
ALL = (TASK_POSES, TASK_COSTS, TASK_STATUS, TASK_WINDOWS, TASK_NAMES, TASK_ADD, TASK_CANCEL,
       OPERATOR_ASSIGN, OPERATOR_FORBID, OPERATOR_ALLOW, OPERATOR_PRIORITY, OPERATOR_STATE,
       SAVE_POLICY, ODOM, AMCL_POSE, GOAL_POSE, ALLOCATIONS, EXPLANATION, MARKERS, DIAGNOSTICS)
