# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Helpers shared by the planner core's tests: a ready core and a stub policy.

Two agents, three tasks in a 4 m world; costs are plain distances (the task server's default
cost model), so a test can move an agent and know the costs.
"""

from dataclasses import fields

import numpy as np

from mission_planner.core.planner_core import Configuration, Options, PlannerCore
from mission_planner.policy.protocol import DecidedBy, NO_TRACE, PolicyBase

AGENTS = ('robot1', 'robot2')
TASKS = np.array([[1.0, 1.0], [3.0, 3.0], [3.0, 1.0]])


def distance_costs(agent_xy, task_xy=TASKS):
    d = np.asarray(agent_xy)[:, None, :] - np.asarray(task_xy)[None, :, :]
    return np.sqrt((d * d).sum(-1))


def core_settings(**settings) -> tuple[Configuration, Options]:
    """Split keyword settings into the core's :class:`Configuration` and :class:`Options`."""
    names = {f.name for f in fields(Configuration)}
    config = Configuration(**{k: v for k, v in settings.items() if k in names})
    return config, Options(**{k: v for k, v in settings.items() if k not in names})


def ready_core(agent_xy=((0.5, 0.5), (3.5, 3.5)), status=(0, 0, 0), now=0.0, guided=None,
               **settings):
    """Build a core with tasks, costs and status for 2 agents x 3 tasks and fresh odometry."""
    core = PlannerCore(AGENTS, *core_settings(**settings), guided=guided)
    agent_xy = np.asarray(agent_xy, dtype=float)
    for i, xy in enumerate(agent_xy):
        core.set_odom(i, xy, now)
    core.set_tasks(TASKS)
    core.set_costs(distance_costs(agent_xy))
    core.set_status(status)
    core.set_policy(3, None, DecidedBy.GREEDY)
    return core


class Stub(PolicyBase):
    """A policy returning a fixed allocation, optionally reporting a learned-policy trace."""

    name = 'stub'

    def __init__(self, alloc, last=NO_TRACE):
        self.alloc = np.asarray(alloc, dtype=np.int64)
        self.last = last
        self.calls = 0

    def decide(self, inputs):
        self.calls += 1
        return self.alloc.copy()


class RoutePolicy(PolicyBase):
    """Follow fixed routes: each agent takes the first task of its route that is not done."""

    name = 'route'

    def __init__(self, routes):
        self.routes = [tuple(r) for r in routes]

    def decide(self, inputs) -> np.ndarray:
        out = np.full(len(self.routes), -1, dtype=np.int64)
        for i, route in enumerate(self.routes):
            for j in route:
                if not inputs.done[j]:
                    out[i] = j
                    break
        return out
