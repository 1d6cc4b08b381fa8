# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The auction peers: sequential single-item auction on routes, with the commit rule.

At every decision the open tasks are auctioned into per-agent routes
(:func:`~mission_planner.peers.routes.regret_insert`: makespan objective, regret order, legs of
``ceil(d / step)`` steps) and every agent heads for the first task of its route. Re-planning
from scratch every step is not monotone (ties and the greedy order flip plans back and forth),
so the policy remembers its plan and keeps its **continuation** (the same routes minus what was
done, with new or freed tasks inserted) unless the fresh plan is strictly better by
:func:`~.routes.plan_key` (makespan, then routes at the makespan, then total). When nothing
unexpected happens the continuation's makespan drops by one every step, so the plan's makespan
never grows. ``auction_ls`` also improves both plans by local search
(:mod:`~.peers.local_search`) before they are compared, and re-plans from two starts: the
regret auction and the cheapest-first one (the better after local search).

The routes need task-task distances: the policy plans from the decision inputs'
:class:`~.protocol.Scene` (``plans_routes``). Given none it cannot plan routes and decides by
Hungarian matching instead (counted in :attr:`AuctionPolicy.without_scene`).

Every decision's :attr:`AuctionPolicy.last` lists the plans it compared (the followed one first,
then the others by key) as ``top_actions``: each plan's first tasks with its makespan in steps;
:meth:`AuctionPolicy.alternatives` adds the plans one relocation away, for the explanation.
"""

import numpy as np

from mission_planner.peers.local_search import improve
from mission_planner.peers.matching import hungarian_allocation
from mission_planner.peers.routes import (
    auction_plan,
    best_insertion,
    first_tasks,
    INF,
    plan_key,
    regret_insert,
    route_problem,
    route_time,
    route_times,
    to_global,
    to_local,
)
from mission_planner.policy.protocol import DecisionInputs, DecisionTrace, NO_TRACE, PolicyBase

#: Plans an explanation lists (the followed one first).
TOP_PLANS = 3


def same_tasks(old_xy, new_xy) -> bool:
    """Tell whether a remembered plan's tasks are still where they were (or tasks were added)."""
    return (old_xy is not None and new_xy.shape[0] >= old_xy.shape[0]
            and np.array_equal(new_xy[:old_xy.shape[0]], old_xy))


class AuctionPolicy(PolicyBase):
    """Route planning by auction, optionally with local search; the commit rule (see module).

    :param local_search: improve every plan by :func:`~mission_planner.peers.local_search.improve`.
    :param commit: keep the current plan's continuation unless the re-planned one is strictly
        better (False: re-plan from scratch every step, the memoryless auction).
    :ivar plan: the current routes (global task indices per agent), None before the first plan.
    :ivar plan_key: ``(makespan, routes at the makespan, total)`` of :attr:`plan`, in steps.
    :ivar replanned: whether the last decision took the fresh plan over the continuation.
    :ivar problem: the last decision's :class:`~.routes.RouteProblem` (the explanation's).
    """

    encoding = 'none'
    plans_routes = True
    #: What the scores in :attr:`last`'s ``top_actions`` are (the explanation's ``score_kind``).
    score_kind = 'makespan'

    def __init__(self, *, local_search: bool = False, commit: bool = True,
                 max_rounds: int | None = None):
        self.local_search = bool(local_search)
        self.commit = bool(commit)
        self.max_rounds = max_rounds
        self.name = 'auction_ls' if self.local_search else 'auction'
        if not self.commit:
            self.name += '_nocommit'
        self.last = NO_TRACE
        self.decisions = 0
        self.fallbacks = 0
        self.without_scene = 0
        self.replans = 0
        self.reset()

    def reset(self) -> None:
        """Forget the plan (a new mission)."""
        self.plan = None
        self.plan_key = None
        self.replanned = False
        self.problem = None
        self._task_xy = None

    def _offer(self, problem, routes, times):
        """Return the plan to follow, given the chosen one (a subclass may offer a better)."""
        return routes, times

    #: ``() -> bool`` of a planner with a time budget (None: none): may the decision go on?
    in_time = None

    def _may_replan(self) -> bool:
        """Whether the decision may make another fresh plan (always: no time budget)."""
        return True

    def _fresh_plan(self, problem, order):
        """Make a fresh plan by the auction of ``order``, polished: ``(routes, times)``."""
        plan = auction_plan(problem, order)
        self._polish(problem, *plan, self.in_time)
        return plan

    def _continuation(self, problem, in_time):
        """Return the remembered plan's continuation ``(routes, times)``, or None."""
        if self.plan is None or not same_tasks(self._task_xy, problem.task_xy):
            return None
        kept = to_local(problem, self.plan)
        if kept is None:
            return None
        routes, free = kept
        times = route_times(problem, routes)
        regret_insert(problem, routes, times, free)
        self._polish(problem, routes, times, in_time)
        return routes, times

    def _polish(self, problem, routes, times, in_time):
        if self.local_search:
            improve(problem, routes, times, self.max_rounds, in_time=in_time)

    def decide(self, inputs: DecisionInputs) -> np.ndarray:
        self.decisions += 1
        if inputs.scene is None:
            self.without_scene += 1
            self.reset()
            self.last = NO_TRACE
            return hungarian_allocation(inputs.costs, inputs.done, inputs.available)
        problem = route_problem(inputs.costs, inputs.done, inputs.available, inputs.scene)
        # The candidates in order of preference on equal keys: the kept continuation, the
        # regret auction, the cheapest-first one (a plan replaces the one before only when
        # strictly better). The continuation goes first: it is the cheapest to make and the
        # one a planner out of time (:meth:`_may_replan`) follows.
        kept = self._continuation(problem, self.in_time) if self.commit else None
        routes = times = None
        self.replanned = kept is None
        if kept is not None:
            routes, times = kept
        # auction_ls's second start, cheapest-first: local search ends in another optimum
        # often enough to pay for it.
        starts = ('regret', 'cheapest') if self.local_search else ('regret',)
        fresh = []
        for order in starts:
            if routes is not None and not self._may_replan():
                break
            plan = self._fresh_plan(problem, order)
            fresh.append(plan)
            if routes is None or plan_key(plan[1]) < plan_key(times):
                routes, times = plan
                self.replanned = True
        compared = fresh + ([kept] if kept is not None else [])
        routes, times = self._offer(problem, routes, times)
        self.replans += self.replanned
        self.plan = to_global(problem, routes)
        self.plan_key = plan_key(times)
        self._task_xy, self.problem = problem.task_xy.copy(), problem
        self.last = plans_trace(problem, routes, times, compared)
        return first_tasks(problem, routes)

    def preview(self, inputs: DecisionInputs) -> np.ndarray:
        """Return the first tasks of the plan kept, continued on ``inputs`` (changing nothing).

        Without a kept plan, of a fresh regret auction; no fresh plan is compared and no time
        budget applies: what event triggering signs is the plan the robots follow.
        """
        if inputs.scene is None:
            return hungarian_allocation(inputs.costs, inputs.done, inputs.available)
        problem = route_problem(inputs.costs, inputs.done, inputs.available, inputs.scene)
        kept = self._continuation(problem, None) if self.commit else None
        if kept is None:
            kept = auction_plan(problem, 'regret')
            self._polish(problem, *kept, None)
        return first_tasks(problem, kept[0])

    def alternatives(self, inputs: DecisionInputs, alloc) -> tuple:
        """Return ``('makespan', plans)``: the plans compared, then those one move away."""
        compared = list(self.last.top_actions)
        if not compared:
            return None, []
        extra = []
        if self.plan is not None and self.problem is not None:
            local = to_local(self.problem, self.plan)
            if local is not None:
                extra = relocations(self.problem, local[0])
        first, listed = compared[0], {tuple(compared[0][0])}
        rest = []
        for plan_alloc, score in sorted(compared[1:] + extra, key=lambda a: a[1]):
            if tuple(plan_alloc) not in listed:
                listed.add(tuple(plan_alloc))
                rest.append((plan_alloc, score))
        return self.score_kind, [first] + rest[:TOP_PLANS - 1]


def plans_trace(problem, routes, times, compared) -> DecisionTrace:
    """Return the trace listing the followed plan, then the other ``compared`` ones by key.

    Each is ``(first task per agent, makespan in steps)``; a plan met twice is listed once.
    """
    listed, top = set(), []
    for r, t in [(routes, times)] + sorted(compared, key=lambda plan: plan_key(plan[1])):
        alloc = tuple(first_tasks(problem, r).tolist())
        span = max(t, default=0.0)
        if (alloc, span) not in listed:
            listed.add((alloc, span))
            top.append((alloc, span))
    return DecisionTrace(top_actions=tuple(top))


def relocations(problem, routes) -> list:
    """Return the plans one move away: each route's first task relocated, with makespans.

    For every agent with a route, its first task goes to the cheapest place of the route of
    the agent that keeps the makespan lowest (then the total): ``[(first task per agent,
    makespan), ...]`` (local ``routes`` of ``problem``).
    """
    times = route_times(problem, routes)
    tasks = problem.tasks
    heads = [tasks[r[0]] if r else -1 for r in routes]
    # The three longest routes: the longest other than a and b is among them.
    longest = sorted(range(len(times)), key=times.__getitem__, reverse=True)[:3]
    out = []
    for a, route in enumerate(routes):
        if not route:
            continue
        task, kept = route[0], route_time(problem, a, route[1:])
        best = None
        for b, planning in enumerate(problem.planning):
            if b == a or not planning:
                continue
            added, where = best_insertion(problem, b, routes[b], task)
            if added == INF:
                continue
            rest = next((times[i] for i in longest if i != a and i != b), 0.0)
            key = (max(rest, kept, times[b] + added), kept + added)
            if best is None or key < best[0]:
                best = (key, b, where)
        if best is not None:
            key, b, where = best
            alloc = list(heads)
            alloc[a] = tasks[route[1]] if len(route) > 1 else -1
            if where == 0:
                alloc[b] = tasks[task]
            out.append((tuple(alloc), key[0]))
    return out
