# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Helpers shared by the planner core's tests: a ready core and a stub policy.

Two agents, three tasks in a 4 m world; costs are plain distances (the task server's default
cost model), so a test can move an agent and know the costs.
"""

import numpy as np

from mission_planner.core.planner_core import CoreSettings, PlannerCore
from mission_planner.policy.protocol import DecidedBy, NO_TRACE

AGENTS = ('robot1', 'robot2')
TASKS = np.array([[1.0, 1.0], [3.0, 3.0], [3.0, 1.0]])


def distance_costs(agent_xy, task_xy=TASKS):
    d = np.asarray(agent_xy)[:, None, :] - np.asarray(task_xy)[None, :, :]
    return np.sqrt((d * d).sum(-1))


def ready_core(agent_xy=((0.5, 0.5), (3.5, 3.5)), status=(0, 0, 0), now=0.0, **settings):
    """Build a core with tasks, costs and status for 2 agents x 3 tasks and fresh odometry."""
    core = PlannerCore(AGENTS, CoreSettings(**settings))
    agent_xy = np.asarray(agent_xy, dtype=float)
    for i, xy in enumerate(agent_xy):
        core.set_odom(i, xy, now)
    core.set_tasks(TASKS)
    core.set_costs(distance_costs(agent_xy))
    core.set_status(status)
    core.set_policy(3, None, DecidedBy.GREEDY)
    return core


class Stub:
    """A policy returning a fixed allocation, optionally reporting a learned-policy trace."""

    name = 'stub'
    enc = None

    def __init__(self, alloc, last=NO_TRACE):
        self.alloc = np.asarray(alloc, dtype=np.int64)
        self.last = last
        self.calls = 0

    def decide(self, alloc, costs, done, available=None):
        self.calls += 1
        return self.alloc.copy()


class RoutePolicy:
    """Follow fixed routes: each agent takes the first task of its route that is not done."""

    name = 'route'
    enc = None

    def __init__(self, routes):
        self.routes = [tuple(r) for r in routes]
        self.last = NO_TRACE

    def decide(self, alloc, costs, done, available=None) -> np.ndarray:
        out = np.full(len(self.routes), -1, dtype=np.int64)
        for i, route in enumerate(self.routes):
            for j in route:
                if not done[j]:
                    out[i] = j
                    break
        return out
