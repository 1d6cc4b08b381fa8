# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The OR-Tools peer (optional extra): min-max vehicle routing, warm-started from auction_ls.

What a fleet operator would run instead of this project: one vehicle per planning agent, open
routes (each from its agent's position to a free end), arc costs of
:func:`~.routes.leg_steps`, a time dimension whose global span cost makes the makespan the
objective (the total is the tie-break), guided local search within a time budget. It is solved
whenever the task set or the fleet changes, warm-started from the current ``auction_ls`` plan;
between solves, and when the solve does not beat it, the policy is ``auction_ls`` with the commit
rule, and a solved plan is taken only if it is strictly better by
:func:`~.routes.plan_key`. With ``asynchronous=True`` (the planner) the solve runs in a
worker process (the solver holds the GIL: a thread would stall the decisions) and its plan is
offered at the first decision after it finished, so it never delays a decision; with
``asynchronous=False`` (the benchmarks: reproducible) it is solved in the decision.

``ortools`` is not a requirement: :data:`AVAILABLE` says whether it is installed, and the
registry offers the peer only then.
"""

from concurrent.futures import ProcessPoolExecutor
import multiprocessing

from mission_planner.peers.auction import AuctionPolicy
from mission_planner.peers.routes import (
    INF,
    plan_key,
    regret_insert,
    route_times,
    to_global,
    to_local,
)

try:
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2
except ImportError:          # the optional extra is not installed
    pywrapcp = routing_enums_pb2 = None

#: Whether the ``ortools`` extra is installed.
AVAILABLE = pywrapcp is not None
#: Span cost per makespan step: makespan first, total steps as the tie-break.
_SPAN_WEIGHT = 1000


def solve_routes(problem, warm=None, time_limit: float = 1.0):
    """Min-max routes of ``problem`` (local indices) by OR-Tools, or None without a solution.

    :param warm: routes to start from (local indices), e.g. the ``auction_ls`` plan.
    """
    agents = [i for i, ok in enumerate(problem.planning) if ok]
    k = problem.n_tasks
    tasks = [j for j in range(k) if any(problem.start[i][j] != INF for i in agents)]
    if not agents or not tasks:
        return None
    node_of = {j: v for v, j in enumerate(tasks)}
    n_tasks, n_vehicles = len(tasks), len(agents)
    end = n_tasks + n_vehicles
    manager = pywrapcp.RoutingIndexManager(end + 1, n_vehicles,
                                           [n_tasks + v for v in range(n_vehicles)],
                                           [end] * n_vehicles)
    routing = pywrapcp.RoutingModel(manager)
    callbacks = []
    for v, i in enumerate(agents):
        start, between = problem.start[i], problem.between[i]
        # Rows: every node; columns: every node (to the end and to an agent's start: free).
        matrix = [[0] * (end + 1) for _ in range(end + 1)]
        for a, j in enumerate(tasks):
            leg = start[j]
            matrix[n_tasks + v][a] = int(leg) if leg != INF else 0
            row = between[j]
            for b, other in enumerate(tasks):
                matrix[a][b] = int(row[other])
        callbacks.append(routing.RegisterTransitMatrix(matrix))
        routing.SetArcCostEvaluatorOfVehicle(callbacks[-1], v)
    horizon = int(sum(max(problem.between[agents[0]][j]) for j in tasks) +
                  max(max(problem.start[i][j] for j in tasks if problem.start[i][j] != INF)
                      for i in agents)) + 1
    routing.AddDimensionWithVehicleTransits(callbacks, 0, horizon, True, 'steps')
    routing.GetDimensionOrDie('steps').SetGlobalSpanCostCoefficient(_SPAN_WEIGHT)
    for a, j in enumerate(tasks):
        banned = [v for v, i in enumerate(agents) if problem.start[i][j] == INF]
        if banned:
            routing.VehicleVar(manager.NodeToIndex(a)).RemoveValues(banned)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
    params.time_limit.FromMilliseconds(max(1, int(1000 * time_limit)))
    solution = None
    if warm is not None:
        initial = routing.ReadAssignmentFromRoutes(
            [[manager.NodeToIndex(node_of[j]) for j in warm[i] if j in node_of]
             for i in agents], True)
        if initial is not None:
            solution = routing.SolveFromAssignmentWithParameters(initial, params)
    if solution is None:
        solution = routing.SolveWithParameters(params)
    if solution is None:
        return None
    routes = [[] for _ in range(problem.n_agents)]
    for v, i in enumerate(agents):
        index = solution.Value(routing.NextVar(routing.Start(v)))
        while not routing.IsEnd(index):
            routes[i].append(tasks[manager.IndexToNode(index)])
            index = solution.Value(routing.NextVar(index))
    return routes


class OrtoolsPolicy(AuctionPolicy):
    """``auction_ls`` with OR-Tools re-solves of its plan (see the module docstring).

    :param time_limit: seconds of one solve.
    :param asynchronous: solve in a worker process (never delays a decision); :meth:`close`
        ends it.
    :ivar solves: solves started; :ivar adopted: solved plans taken over the auction's.
    """

    def __init__(self, *, time_limit: float = 1.0, asynchronous: bool = False):
        if not AVAILABLE:
            raise RuntimeError('the ortools peer needs the optional ortools package')
        super().__init__(local_search=True)
        self.name = 'ortools'
        self.time_limit = float(time_limit)
        self.asynchronous = bool(asynchronous)
        self.solves = 0
        self.adopted = 0
        self._solved_for = None
        self._pending = None
        self._worker = None

    def reset(self) -> None:
        super().reset()
        self._solved_for = None
        self._pending = None

    def _offer(self, problem, routes, times):
        ready = self._take_finished()
        if ready is not None:
            routes, times = self._better(problem, routes, times, ready)
        # Solve again when the fleet or the task set changed since the last solve.
        situation = (tuple(problem.planning), frozenset(problem.tasks))
        if self._solved_for is None or not situation[1] <= self._solved_for[1] \
                or situation[0] != self._solved_for[0]:
            self._solved_for = situation
            self.solves += 1
            warm = [list(r) for r in routes]
            if self.asynchronous:
                if self._worker is None:
                    # spawn: no fork of a process that runs threads (rclpy executors).
                    self._worker = ProcessPoolExecutor(
                        1, mp_context=multiprocessing.get_context('spawn'))
                self._pending = (self._worker.submit(solve_routes, problem, warm,
                                                     self.time_limit), problem)
            else:
                solved = solve_routes(problem, warm, self.time_limit)
                if solved is not None:
                    routes, times = self._better(problem, routes, times,
                                                 to_global(problem, solved))
        return routes, times

    def close(self) -> None:
        """End the worker process of the asynchronous mode (if any)."""
        if self._worker is not None:
            self._worker.shutdown(wait=False, cancel_futures=True)
            self._worker = None
        self._pending = None

    def _take_finished(self):
        if self._pending is None or not self._pending[0].done():
            return None
        future, problem = self._pending
        self._pending = None
        solved = future.result()
        return None if solved is None else to_global(problem, solved)

    def _better(self, problem, routes, times, solved_global):
        kept = to_local(problem, solved_global)
        if kept is None:
            return routes, times
        solved, free = kept
        solved_times = route_times(problem, solved)
        regret_insert(problem, solved, solved_times, free)
        if plan_key(solved_times) < plan_key(times):
            self.adopted += 1
            return solved, solved_times
        return routes, times
