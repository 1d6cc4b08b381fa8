# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task board tests' mission: two agents, three tasks in a 4 m world (no ROS)."""

from mission_common.mission import AgentSpec, Mission, TaskSpec

AGENTS = (AgentSpec('robot1', 0.0, 0.0), AgentSpec('robot2', 4.0, 4.0))
#: Where an agent is far from every task.
FAR = (0.0, 0.0)


def board_tasks(**third) -> tuple[TaskSpec, ...]:
    """Return tasks a, b (1 s of dwell) and c; ``third``: what else c has (a window, ...)."""
    return (TaskSpec('a', 1.0, 1.0, radius=0.1),
            TaskSpec('b', 3.0, 3.0, radius=0.1, dwell=1.0),
            TaskSpec('c', 2.0, 0.5, radius=0.1, **third))


def board_mission(tasks) -> Mission:
    return Mission(AGENTS, tasks, world_size=4.0)
