# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The learned fleet layer: Q-learned choice of plan edits on top of ``auction_ls``.

:class:`FleetPolicy` is ``auction_ls`` (the auction, local search and the commit rule of
:class:`~.auction.AuctionPolicy`) plus, at every decision, a short large-neighbourhood
search on the plan the commit rule chose: up to ``edits`` proposals, each made by one edit
of :mod:`~mission_planner.fleet.edits`, and taken only if it is strictly better by
:func:`~.routes.plan_key` (makespan, then routes at it, then total). Without a time budget
its plan is therefore never worse than the one ``auction_ls`` would follow from the same state;
within one (``bar_s``, :mod:`~.fleet.budget`: the planner's default) it does what fits,
continuation first, the work of ``auction_ls`` before the edits, and what it took is
remembered: the commit rule carries it to the next decision.

Which edit to try is a tabular Q-learning policy over a reduced state of the plan that
grows with neither the fleet nor the world (:func:`plan_state`: bins of the makespan's lead
over the next route, of the open tasks per agent, of the edits tried since the last improvement,
and which edit failed last; :data:`N_STATES` states; the stall count carries over to the
next decision when the commit rule kept the plan). Reward is the makespan drop of the edit, plus
0.1 for any key improvement, minus :data:`EDIT_COST` per edit; stopping is always allowed and
worth 0, so the table also learns where searching no longer pays (every edit's Q below 0:
stop). :mod:`~.fleet.training` learns the table in the batched simulator over random fleet
shapes. With ``table=None`` the edit is drawn uniformly at random and the search never
stops early (the yardstick that shows what the learning adds).

One policy file holds the table (:func:`save_guidance` / :func:`load_guidance`; ``.npz`` with
JSON metadata and a checksum, read with ``allow_pickle=False``), shipped as
``shipped_policies/fleet_guidance.npz`` (:func:`shipped_guidance_path`).
"""

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from mission_planner.fleet.budget import (
    BUDGET_CLOCK,
    decision_bar_s,
    DecisionBudget,
    moving_average,
)
from mission_planner.fleet.edits import EDIT_NAMES, EDITS, pick
from mission_planner.learning.policy_file import check_sizes, SHIPPED_DIR
from mission_planner.peers.auction import AuctionPolicy
from mission_planner.peers.local_search import improve
from mission_planner.peers.routes import plan_key
from mission_planner.policy.protocol import DecisionInputs

FORMAT = 'mission-planner-fleet-guidance'
FORMAT_VERSION = 1
SHIPPED_NAME = 'fleet_guidance.npz'
#: Upper bin edges of the makespan's lead over the next route, as a fraction of the makespan.
LEAD_EDGES = (0.0, 0.1, 0.25)
#: Upper bin edges of open tasks per planning agent.
LOAD_EDGES = (1.0, 2.0, 4.0)
#: Upper bin edges of edits tried since the last improvement (carried over decisions).
STALL_EDGES = (0, 2, 6, 16)
#: What an edit costs, in makespan steps: stop where the expected gain is below it.
EDIT_COST = 0.005
N_EDITS = len(EDITS)
#: Lead, load and stall bins, and the edit that failed last (N_EDITS: none failed).
_SIZES = (len(LEAD_EDGES) + 1, len(LOAD_EDGES) + 1, len(STALL_EDGES) + 1, N_EDITS + 1)
N_STATES = int(np.prod(_SIZES))
#: Edits per decision (at most; the table may stop sooner).
DEFAULT_EDITS = 32


def _bin(value, edges) -> int:
    for b, edge in enumerate(edges):
        if value <= edge:
            return b
    return len(edges)


def plan_state(problem, times, stall: int, failed: int = -1) -> int:
    """Return the reduced state of a plan: one index below :data:`N_STATES`.

    :param stall: edits tried since the last improvement.
    :param failed: the last edit if it failed, else -1.
    """
    spans = sorted((times[i] for i, ok in enumerate(problem.planning) if ok), reverse=True)
    span = spans[0] if spans else 0.0
    lead = 0.0
    if span > 0:
        lead = (span - spans[1]) / span if len(spans) > 1 else 1.0
    load = problem.n_tasks / max(len(spans), 1)
    index = 0
    for b, size in zip((_bin(lead, LEAD_EDGES), _bin(load, LOAD_EDGES),
                        _bin(stall, STALL_EDGES), N_EDITS if failed < 0 else failed),
                       _SIZES):
        index = index * size + b
    return index


def edit_reward(old_key, new_key) -> float:
    """Makespan drop of an edit, plus 0.1 for any strict key improvement, minus its cost."""
    if not new_key < old_key:
        return -EDIT_COST
    return float(old_key[0] - new_key[0]) + 0.1 - EDIT_COST


def greedy_edit(row, rng) -> int:
    """Return the edit of highest Q in ``row``, ties broken at random (unvisited state).

    -1 (stop searching) when every edit's value is below 0, the value of stopping.
    """
    top = row.max()
    if top < 0:
        return -1
    best = [a for a in range(N_EDITS) if row[a] == top]
    return best[0] if len(best) == 1 else pick(rng, best)


class GuidanceLearner:
    """Q-learning of the edit table along the edits of a decision (``gamma`` per edit).

    The step size is ``max(1 / visits, alpha)``: a sample average until ``1 / alpha`` visits
    (successful edits are rare, a few in a hundred: a fixed small step size would leave the
    table at its first few samples' noise).
    """

    def __init__(self, table=None, *, alpha=0.002, gamma=0.3, epsilon=0.2, seed=0):
        self.q = np.zeros((N_STATES, N_EDITS)) if table is None else np.array(table, float)
        self.visits = np.zeros((N_STATES, N_EDITS), dtype=np.int64)
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.rng = np.random.default_rng(seed)
        self.updates = 0

    def choose(self, state: int) -> int:
        if self.rng.random() < self.epsilon:
            return int(self.rng.integers(N_EDITS))
        return greedy_edit(self.q[state], self.rng)

    def update(self, state, action, reward, next_state, terminal) -> None:
        # Stopping is always allowed and worth 0.
        later = 0.0 if terminal else max(float(self.q[next_state].max()), 0.0)
        target = reward + self.gamma * later
        self.visits[state, action] += 1
        step = max(1.0 / self.visits[state, action], self.alpha)
        self.q[state, action] += step * (target - self.q[state, action])
        self.updates += 1


def search_plan(problem, routes, times, choose, rng, *, edits=DEFAULT_EDITS, deadline=None,
                edit_seconds=None, learner=None, polish=True, stall=0, unmeasured_s=math.nan):
    """Improve ``(routes, times)`` by guided edits.

    :param choose: ``state -> edit index``, or -1 to stop.
    :param stall: edits already tried on this plan without improvement (earlier decisions).
    :param deadline: the edits' :class:`~.budget.Deadline` (None: none): the search ends
        before an edit the rest of it does not afford, or a local-search round past it.
    :param edit_seconds: ``(N_EDITS,)`` what each edit took lately (updated in place: a
        moving average, NaN before its first use; needed with ``deadline``).
    :param unmeasured_s: what an edit of NaN ``edit_seconds`` is taken to cost (NaN: unknown,
        :meth:`~.budget.Deadline.affords`).
    :returns: ``(routes, times, edits taken, edits tried, edits tried since the last
        improvement)``.
    :param learner: a :class:`GuidanceLearner` to update after every edit (training).
    :param polish: run the local search of ``auction_ls`` on every plan taken.
    """
    in_time = None if deadline is None else deadline.in_time
    out_of_time = deadline is not None and not deadline.in_time()
    if problem.n_tasks < 2 or sum(problem.planning) < 2 or out_of_time:
        return routes, times, 0, 0, stall
    key = plan_key(times)
    taken = tried = 0
    state = plan_state(problem, times, stall)
    for k in range(edits):
        action = choose(state)
        if action < 0:
            break
        if deadline is not None:
            cost = edit_seconds[action]
            if not deadline.affords(unmeasured_s if math.isnan(cost) else cost):
                break
        tried += 1
        began = BUDGET_CLOCK()
        proposal = EDITS[action](problem, routes, times, rng)
        reward, failed = 0.0, action
        if proposal is not None:
            new_routes, new_times = proposal
            if polish and plan_key(new_times) < key:
                improve(problem, new_routes, new_times, in_time=in_time)
            new_key = plan_key(new_times)
            reward = edit_reward(key, new_key)
            if new_key < key:
                routes, times, key = new_routes, new_times, new_key
                stall, taken, failed = 0, taken + 1, -1
        if failed >= 0:
            stall += 1
        if edit_seconds is not None:
            edit_seconds[action] = moving_average(edit_seconds[action], BUDGET_CLOCK() - began)
        next_state = plan_state(problem, times, stall, failed)
        last = k + 1 == edits or (deadline is not None and not deadline.in_time())
        if learner is not None:
            learner.update(state, action, reward, next_state, last)
        state = next_state
        if last:
            break
    return routes, times, taken, tried, stall


class FleetPolicy(AuctionPolicy):
    """``auction_ls`` plus learned (or random) plan edits on the chosen plan (see module).

    :param table: ``(N_STATES, N_EDITS)`` Q table; None: edits drawn uniformly.
    :param edits: proposals per decision.
    :param bar_s: the bar of a decision in seconds, or ``n_tasks -> seconds`` (None: no cap;
        :func:`make_fleet_policy`: :func:`~.budget.decision_bar_s`). Each decision asks its
        :class:`~.budget.DecisionBudget`: the continuation of the kept plan is always made; a
        fresh plan starts only when what it took lately still fits the plan deadline, an edit
        only when what it took lately (not measured yet: an estimate from a fresh plan's) fits
        the edits' deadline, a local-search move only before the deadline of its part; the
        next decision goes on from the plan.
    :param learner: a :class:`GuidanceLearner` choosing (epsilon-greedy) and learning instead.
    :param seed: of the edits' random choices (reseeded by :meth:`reset`: reproducible).
    """

    def __init__(self, table=None, *, edits=DEFAULT_EDITS, bar_s=None, learner=None, seed=0,
                 name=None):
        self.table = None if table is None else np.asarray(table, float)
        self.edits, self.bar_s, self.learner, self.seed = edits, bar_s, learner, seed
        self.taken = self.tried = 0
        super().__init__(local_search=True)
        self.name = name or ('fleet' if table is not None or learner else 'fleet_random')

    def reset(self) -> None:
        super().reset()
        self.rng = np.random.default_rng(self.seed)
        self._stall = 0
        self._budget = None
        self.edit_seconds = np.full(N_EDITS, np.nan)
        self.fresh_seconds = math.nan

    def decide(self, inputs: DecisionInputs) -> np.ndarray:
        m = np.shape(inputs.costs)[1]
        bar = self.bar_s(m) if callable(self.bar_s) else self.bar_s
        self._budget = None if bar is None else DecisionBudget(bar)
        return super().decide(inputs)

    @property
    def in_time(self):
        return None if self._budget is None else self._budget.plan.in_time

    def _may_replan(self) -> bool:
        return self._budget is None or self._budget.plan.affords(self.fresh_seconds)

    def _fresh_plan(self, problem, order):
        began = BUDGET_CLOCK()
        plan = super()._fresh_plan(problem, order)
        self.fresh_seconds = moving_average(self.fresh_seconds, BUDGET_CLOCK() - began)
        return plan

    def _choose(self, state: int) -> int:
        if self.learner is not None:
            return self.learner.choose(state)
        if self.table is None:
            return int(self.rng.integers(N_EDITS))
        return greedy_edit(self.table[state], self.rng)

    def _offer(self, problem, routes, times):
        # The kept continuation was searched before: its stall count carries over.
        stall = 0 if self.replanned else self._stall
        budget = self._budget
        routes, times, taken, tried, self._stall = search_plan(
            problem, routes, times, self._choose, self.rng, edits=self.edits,
            deadline=None if budget is None else budget.edits, edit_seconds=self.edit_seconds,
            learner=self.learner, stall=stall,
            unmeasured_s=math.nan if budget is None else budget.edit_estimate_s(
                self.fresh_seconds))
        self.taken += taken
        self.tried += tried
        return routes, times


def _checksum(q: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(q, dtype='<f4').tobytes()).hexdigest()


def save_guidance(path, q, training: dict) -> Path:
    """Write the edit table ``q`` and its training metadata to ``path`` (``.npz``)."""
    path = Path(path)
    q = np.asarray(q, dtype='<f4')
    # 'operators' is the file format's (version 1) name of the edits.
    meta = {'format': FORMAT, 'format_version': FORMAT_VERSION, 'n_states': N_STATES,
            'operators': list(EDIT_NAMES), 'bins': {
                'lead': LEAD_EDGES, 'load': LOAD_EDGES,
                'stall': STALL_EDGES}, 'edit_cost': EDIT_COST, 'training': training,
            'checksum': _checksum(q)}
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'wb') as f:
        np.savez_compressed(f, q=q, meta=np.frombuffer(
            json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8))
    return path


def load_guidance(path):
    """Load ``(q, meta)`` of a guidance file; ValueError ``<path>: <problem>`` if unusable."""
    path = Path(path)
    try:
        check_sizes(path)   # nothing inflated past the bound, whatever the archive declares
        with np.load(path, allow_pickle=False) as npz:
            q, meta = npz['q'], json.loads(npz['meta'].tobytes().decode('utf-8'))
    except (OSError, KeyError, ValueError, EOFError) as exc:
        raise ValueError(f'{path}: not a fleet guidance file ({exc})') from None
    if meta.get('format') != FORMAT or meta.get('format_version') != FORMAT_VERSION:
        raise ValueError(f'{path}: not a fleet guidance file of version {FORMAT_VERSION}')
    if meta.get('operators') != list(EDIT_NAMES) or q.shape != (N_STATES, N_EDITS):
        raise ValueError(f'{path}: made for other edits or states ({q.shape})')
    if meta.get('checksum') != _checksum(q):
        raise ValueError(f'{path}: checksum mismatch: the table is corrupt')
    return q.astype(float), meta


def shipped_guidance_path():
    """Path of the shipped fleet guidance table, or None if it is not there."""
    path = SHIPPED_DIR / SHIPPED_NAME
    return path if path.is_file() else None


def make_fleet_policy(**kwargs) -> FleetPolicy:
    """Build the ``fleet`` peer: the shipped table (random edits if it is missing).

    Its decisions keep to the bar of :func:`~.budget.decision_bar_s` unless ``bar_s`` says
    otherwise.
    """
    path = shipped_guidance_path()
    table = load_guidance(path)[0] if path is not None else None
    kwargs.setdefault('bar_s', decision_bar_s)
    return FleetPolicy(table, name='fleet', **kwargs)
