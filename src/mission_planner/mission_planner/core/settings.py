# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner core's configuration and options, and the record of one decision.

:class:`Configuration` is what a core is built with and keeps for its life (the planner node's
read-only parameters); :class:`Options` are the tunables every decision reads, replaced as a
whole (:meth:`~.planner_core.PlannerCore.set_options`) when the node's parameters change.
Pure: numpy only.
"""

from dataclasses import dataclass

import numpy as np

from mission_planner.core.trigger import EVENT_MODES
from mission_planner.observer.estimator import ObserverParams
from mission_planner.policy.protocol import DecidedBy, DecisionInputs


@dataclass(frozen=True)
class Configuration:
    """What a planner core is built with (fixed for its life).

    :ivar world_size: costs are divided by it before the policy sees them (unit-square units).
    :ivar speed: the modelled (nominal) agent speed (m/s) the observer's factors are relative to.
    :ivar task_radius: a task's completion radius (m), for the route planners.
    :ivar speeds: each agent's modelled speed (m/s; the fleet's), or empty: ``speed`` for all.
        A route planner's step is ``step * speeds[i] / speed``; the observer starts each agent's
        speed factor at ``speeds[i] / speed``.
    """

    world_size: float = 4.0
    speed: float = 1.48
    task_radius: float = 0.05
    speeds: tuple[float, ...] = ()

    def nominal_speeds(self):
        """Return ``speeds`` as an array, or None when every agent has ``speed``."""
        return np.array(self.speeds, dtype=float) if self.speeds else None


@dataclass(frozen=True)
class Options:
    """The tunables of the planner core's decisions (a subset of the node's parameters).

    :ivar odom_timeout: an agent whose last pose is older (s) is unavailable: one value, or one
        per agent (an agent localised by AMCL has a timeout of its own).
    :ivar goal_retry_s: a goal is sent again when its agent made no progress toward it for this
        long (s).
    :ivar livelock_steps: regular decisions without task progress before the watchdog switches
        to greedy (0 = no watchdog).
    :ivar progress_eps: a distance must shrink by more than this (m) to count as progress.
    :ivar arrive_tol: an agent this close (m) to its goal is there: no progress expected.
    :ivar hold_s: with ``events='all'``, no non-urgent event decision this long (s) after an
        allocation change (0 = no hold).
    :ivar events: which input changes decide at once: ``urgent``, ``all`` or ``none``.
    :ivar step: how far an agent moves in one decision period (m): speed / decision rate (the
        route planners' :class:`~mission_planner.policy.protocol.Scene`).
    :ivar model_correction: every policy decides from the observer's corrected costs
        (:mod:`mission_planner.observer.correction`); off, the observer still estimates.
    :ivar stuck_timeout_s: an agent with a fresh pose and no progress toward its goal this long
        (s) is stuck (:mod:`mission_planner.core.stuck`; 0 = never).
    :ivar stuck_penalty_s: how long (s) a stuck agent's pair with its task stays penalised.
    :ivar stuck_release_m: a stuck agent that moved this far (m) from where it stopped is
        released.
    :ivar observer: the observer's gains (:class:`~.estimator.ObserverParams`).
    """

    odom_timeout: float | tuple[float, ...] = 1.0
    goal_retry_s: float = 1.0
    livelock_steps: int = 20
    progress_eps: float = 0.01
    arrive_tol: float = 0.05
    hold_s: float = 0.0
    events: str = 'urgent'
    step: float = 0.74
    model_correction: bool = True
    stuck_timeout_s: float = 5.0
    stuck_penalty_s: float = 30.0
    stuck_release_m: float = 0.1
    observer: ObserverParams = ObserverParams()

    def __post_init__(self):
        if self.events not in EVENT_MODES:
            raise ValueError(f'events must be one of {", ".join(EVENT_MODES)}, got '
                             f'{self.events!r}')

    @property
    def decides_on_events(self) -> bool:
        """Whether any input may decide at once (``events`` is not ``none``)."""
        return self.events != 'none'


@dataclass(frozen=True)
class Decision:
    """One decision of the planner.

    :ivar alloc: ``(n,)`` the allocation to publish (-1 none).
    :ivar previous: ``(n,)`` the allocation published before.
    :ivar goals: agents whose allocation changed to a task: they need a ``goal_pose`` now.
    :ivar decided_by: who decided (``learned``, ``greedy:watchdog``, ...).
    :ivar state_index: the learned policy's state code (-1 when it did not decide).
    :ivar value: V(s) = max Q of that state (nan when not known).
    :ivar trigger: ``timer`` (regular decision) or what changed the reduced state.
    :ivar time: when it was decided.
    :ivar trace: the policy's :class:`~mission_planner.policy.protocol.DecisionTrace`.
    :ivar pinned: ``(n,)`` the operator's pins in force (-1 none), or None without any.
    :ivar inputs: the live inputs it was decided from, and :ivar policy: who was asked (both
        for the decision's explanation).
    """

    alloc: np.ndarray
    previous: np.ndarray
    goals: tuple
    decided_by: DecidedBy
    state_index: int
    value: float
    trigger: str
    time: float
    trace: object = None
    pinned: np.ndarray | None = None
    inputs: DecisionInputs | None = None
    policy: object = None

    @property
    def changed(self) -> bool:
        return bool((self.alloc != self.previous).any())
