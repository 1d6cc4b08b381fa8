# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Shared inputs and checks of the peer planner tests."""

import dataclasses
import math

import numpy as np

from mission_common.mission import Coupling
from mission_planner.experiments.evaluation import episode_mission, wander_rng
from mission_planner.learning.simulator import MissionSim
from mission_planner.peers.routes import route_problem
from mission_planner.policy.protocol import DecisionInputs, Scene


def random_decision(rng, n, m, *, p_done=0.3, p_forbidden=0.15, p_unavailable=0.2):
    """``(alloc, costs, done, available, scene)`` of one random decision in the unit square."""
    agent_xy, task_xy = rng.random((n, 2)), rng.random((m, 2))
    costs = np.sqrt(((agent_xy[:, None] - task_xy[None]) ** 2).sum(-1))
    costs[rng.random((n, m)) < p_forbidden] = math.inf
    done = rng.random(m) < p_done
    costs[:, done] = 0.0
    available = rng.random(n) >= p_unavailable
    alloc = np.full(n, -1, dtype=np.int64)
    return alloc, costs, done, available, Scene(agent_xy, task_xy, 0.185)


def random_problem(rng, n, m, **kw):
    """Return a random decision's route problem and its ``(costs, done, available, scene)``."""
    _, costs, done, available, scene = random_decision(rng, n, m, **kw)
    return route_problem(costs, done, available, scene), (costs, done, available, scene)


def check_allocation(out, costs, done, available=None):
    """Assert the decide contract: shape, no dual allocation, no done / forbidden / idle agent."""
    n, _ = costs.shape
    out = np.asarray(out)
    assert out.shape == (n,) and out.dtype.kind == 'i'
    taken = out[out >= 0]
    assert taken.size == np.unique(taken).size, f'dual allocation {out}'
    for i, j in enumerate(out.tolist()):
        if j < 0:
            continue
        assert not done[j], f'agent {i} got done task {j}'
        assert math.isfinite(costs[i, j]), f'agent {i} got forbidden task {j}'
        assert available is None or available[i], f'unavailable agent {i} got task {j}'


def scene_of(sim: MissionSim) -> Scene:
    """Return the scene of a :class:`MissionSim` now (what the scale runner hands over)."""
    return Scene(sim.xy[0], sim.task_xy[0], sim.step_len[0], sim.tasks.radius,
                 sim.tasks.dwell - sim.dwell_done[0])


def run_with_scene(policy, mission, rng, max_steps=200, on_step=None):
    """Run one episode, handing the policy its scene; ``on_step(policy)`` after each decision."""
    sim = MissionSim()
    sim.reset(mission, rng)
    while not sim.finished and sim.steps < max_steps:
        alloc, costs, done = sim.observe()
        action = policy.decide(DecisionInputs(alloc, costs, done, None, scene_of(sim)))
        check_allocation(action, costs, done)
        if on_step is not None:
            on_step(policy)
        sim.step(action)
    return sim.steps


def paper_episode(seed, e, n, m):
    return episode_mission(seed, e, n, m), wander_rng(seed, e)


def with_forbidden(mission, rng, p=0.2):
    """Forbid some agent-task pairs of ``mission`` (every task keeps its first agent)."""
    names = [a.name for a in mission.agents]
    tasks = []
    for task in mission.tasks:
        banned = tuple(a for a in names[1:] if rng.random() < p)
        tasks.append(dataclasses.replace(task, coupling=Coupling(forbidden=banned)))
    return mission.with_tasks(tasks)


def decide_across_changing_inputs(policy, rounds: int, p_new_done: float, seed: int = 6):
    """Ask ``policy`` ``rounds`` times as tasks get done and agents drop out; check each answer.

    One 4 x 9 decision whose tasks are done at ``p_new_done`` a round and whose agents are
    unavailable a fifth of the time: a remembered plan must follow.
    """
    rng = np.random.default_rng(seed)
    n, m = 4, 9
    _, costs, done, available, scene = random_decision(rng, n, m, p_done=0.0)
    for _ in range(rounds):
        done = done | (rng.random(m) < p_new_done)
        costs[:, done] = 0.0
        available = rng.random(n) >= 0.2
        out = policy.decide(DecisionInputs(None, costs, done, available, scene))
        check_allocation(out, costs, done, available)
