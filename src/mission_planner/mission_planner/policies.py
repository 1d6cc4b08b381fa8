# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Allocation policies: greedy (the paper's baseline), learned (Q-table) and the exact optimum.

Every policy here implements :class:`~mission_planner.policy_protocol.Policy` (the ``decide``
contract is documented there); greedy and learned also implement
:class:`~mission_planner.policy_protocol.BatchPolicy`.
"""

from dataclasses import dataclass
import itertools
import math

import numpy as np

from mission_common.costs import coupling_costs
from mission_planner.action_space import ActionSpace, canonical_to_real
from mission_planner.policy_protocol import DecisionTrace, NO_TRACE


def greedy_allocation(costs, done, available=None) -> np.ndarray:
    """Closest agent to closest task, repeatedly, with no dual allocation (ties: lowest index).

    Memoryless, as in the paper: recomputed from the current costs at every decision.
    """
    costs = np.asarray(costs, dtype=float)
    n, m = costs.shape
    alloc = np.full(n, -1, dtype=np.int64)
    free_agents = [i for i in range(n) if available is None or available[i]]
    open_tasks = [j for j in range(m) if not done[j]]
    pairs = sorted((costs[i, j], i, j) for i in free_agents for j in open_tasks
                   if math.isfinite(costs[i, j]))
    used_agents, used_tasks = set(), set()
    for _, i, j in pairs:
        if i in used_agents or j in used_tasks:
            continue
        alloc[i] = j
        used_agents.add(i)
        used_tasks.add(j)
        if len(used_agents) == len(free_agents) or len(used_tasks) == len(open_tasks):
            break
    return alloc


_INF = math.inf


def greedy_allocation_batch(costs, done) -> np.ndarray:
    """:func:`greedy_allocation` for a batch ``(B, n, m)`` (same result, same ties)."""
    costs = np.asarray(costs, dtype=float)
    b, n, m = costs.shape
    alloc = np.full((b, n), -1, dtype=np.int64)
    c = np.where(np.asarray(done, dtype=bool)[:, None, :], np.inf, costs).reshape(b, -1)
    rows = np.arange(b)
    for _ in range(min(n, m)):
        # argmin over the flattened (agent, task) pairs: lowest agent, then task, on ties,
        # like sorting (cost, agent, task) tuples.
        k = c.argmin(-1)
        ok = np.isfinite(c[rows, k])
        i, j = np.divmod(k, m)
        alloc[rows[ok], i[ok]] = j[ok]
        c = c.reshape(b, n, m)
        c[rows[ok], i[ok], :] = np.inf
        c[rows[ok], :, j[ok]] = np.inf
        c = c.reshape(b, -1)
    return alloc


class CostFunctionPolicy:
    """A policy that is a function of the live costs alone (no states, no memory).

    Subclasses set ``name`` and ``allocate(costs, done, available) -> (n,) allocation``.
    """

    encoding = 'none'
    enc = None

    def __init__(self):
        self.last = NO_TRACE
        self.decisions = 0
        self.fallbacks = 0

    def decide(self, alloc, costs, done, available=None) -> np.ndarray:
        self.decisions += 1
        return self.allocate(costs, done, available)


class GreedyPolicy(CostFunctionPolicy):
    """The paper's hand-coded baseline."""

    name = 'greedy'
    allocate = staticmethod(greedy_allocation)

    def decide_batch(self, alloc, costs, done):
        """``(B, n)`` allocations and ``(B,)`` fallback flags (all False) for a batch."""
        self.decisions += len(costs)
        return greedy_allocation_batch(costs, done), np.zeros(len(costs), dtype=bool)


class LearnedPolicy:
    """Masked argmax of a learned Q table; greedy in states never visited in training.

    The Q table holds only visited states (``keys``, sorted or not) with their Q rows. For the
    usual case (every agent available, no forbidden pair) the best allowed action and V(s) of
    every state are precomputed, so a decision is: encode in plain Python, one dict lookup,
    relabel. An unavailable agent or a forbidden pair takes the slow path: the mask is rebuilt
    and the argmax taken over the stored row.

    :param encoding: the :class:`~mission_planner.encoding.Encoding` trained with.
    :param keys: ``(K,)`` state codes; :param q: ``(K, A)`` Q values (masked entries may hold
        anything); :param open_bits: ``(K,)`` open-task bits of every state (canonical slots).
    :param rules: the action-mask rules of training (``no_done``, ``no_dual``,
        ``work_conserving``).
    :param meta: free metadata (what the policy file stores).
    """

    name = 'learned'

    def __init__(self, encoding, keys, q, open_bits, rules, meta=None, best_action=None,
                 values=None):
        self.enc = encoding
        self.encoding = encoding.name
        self.n_agents, self.n_tasks = encoding.n_agents, encoding.n_tasks
        self.space = ActionSpace(self.n_agents, self.n_tasks)
        self.rules = dict(rules)
        self.meta = dict(meta or {})
        self.keys = np.asarray(keys, dtype=np.int64)
        self.q = np.asarray(q)
        self.open_bits = np.asarray(open_bits, dtype=np.int64)
        if self.q.shape != (self.keys.size, self.space.size):
            raise ValueError(f'Q table shape {self.q.shape} does not match {self.keys.size} '
                             f'states x {self.space.size} actions')
        if best_action is None or values is None:
            valid = self.space.masks(self.open_bits, **self.rules)
            masked = np.where(valid, self.q, -np.inf)
            best_action = np.argmax(masked, axis=-1)
            values = masked.max(-1) if self.keys.size else np.zeros(0)
        #: ``(K,)`` the allowed action of highest Q with every agent available, per state.
        self.best_action = np.asarray(best_action, dtype=np.int64)
        #: ``(K,)`` V(s) under the same mask.
        self.values = np.asarray(values, dtype=np.float64)
        self._row = dict(zip(self.keys.tolist(), range(self.keys.size)))
        order = np.argsort(self.keys, kind='stable')
        self._sorted_keys, self._sorted_rows = self.keys[order], order
        allocs = self.space.allocs
        self._best = [allocs[a] for a in self.best_action.tolist()]
        self._value = self.values.tolist()
        self._answers = {}
        self._answers_get = self._answers.get
        self._decision_key = encoding.decision_key
        # Whether the encoding has decision keys (probed on an all-done input).
        self._keyed = encoding.decision_key([0.0] * (self.n_agents * self.n_tasks),
                                            [True] * self.n_tasks) is not None
        # Frozen traces take a while to build: one per visited state, made on first use.
        self._traces = [None] * self.keys.size
        self._uses_alloc = encoding.name == 'paper'
        self.last = NO_TRACE
        self.decisions = 0
        self.fallbacks = 0

    @property
    def n_states_visited(self) -> int:
        return int(self.keys.size)

    def decide(self, alloc, costs, done, available=None) -> np.ndarray:
        """Next allocation ``(n,)`` int64 (-1 none); sets :attr:`last`."""
        # The usual case (every agent available, no forbidden pair) decided before for an
        # equivalent input is one lookup: under the encoding's decision key (it fixes the
        # state and relabelling, and is cheaper than the code) or else under both.
        self.decisions += 1
        usual = available is None or all(available)
        key = None
        if self._keyed:
            try:
                flat, done_l = costs.ravel().tolist(), done.tolist()
            except AttributeError:          # plain sequences instead of arrays
                flat, done_l = [float(c) for r in costs for c in r], [bool(d) for d in done]
            usual = usual and _INF not in flat
            if usual:
                key = self._decision_key(flat, done_l)
                known = self._answers_get(key)
                if known is not None:
                    self.last = known[1]
                    return known[0].copy()
            m = self.n_tasks
            costs_l = [flat[i * m:(i + 1) * m] for i in range(self.n_agents)]
        else:
            try:
                costs_l, done_l = costs.tolist(), done.tolist()
            except AttributeError:
                costs_l, done_l = [list(r) for r in costs], [bool(d) for d in done]
            if usual:
                for r in costs_l:
                    if _INF in r:
                        usual = False
                        break
        alloc_l = (alloc.tolist() if isinstance(alloc, np.ndarray) else list(alloc)) \
            if self._uses_alloc else None
        if key is None:
            code, perm = self.enc.encode(alloc_l, costs_l, done_l)
        else:
            code, perm = self.enc.encode_keyed(key, alloc_l, costs_l, done_l)
        if usual and key is None:
            key = (code, perm)
            known = self._answers_get(key)
            if known is not None:
                self.last = known[1]
                return known[0].copy()
        row = self._row.get(code)
        if row is None:
            self.fallbacks += 1
            self.last = DecisionTrace(code, math.nan, True)
            return greedy_allocation(costs, done, available)
        if not usual:
            return self._decide_masked(code, row, perm, costs, done, available)
        trace = self._traces[row]
        if trace is None:
            trace = self._traces[row] = DecisionTrace(code, self._value[row], False)
        self.last = trace
        # The answer only depends on the key: cached arrays, returned as copies.
        out = np.array([perm[j] if j >= 0 else -1 for j in self._best[row]], dtype=np.int64)
        if len(self._answers) < 100_000:
            self._answers[key] = (out, trace)
        return out.copy()

    def decide_batch(self, alloc, costs, done):
        """Decisions for a batch (every agent available): ``((B, n) alloc, (B,) fallback)``.

        The same table lookup as :meth:`decide` through the batched encoder; states never
        visited, and forbidden pairs, are decided by greedy.
        """
        codes, perm = self.enc.encode_batch(alloc, costs, done)
        pos = np.clip(np.searchsorted(self._sorted_keys, codes), 0, max(self.keys.size - 1, 0))
        found = self._sorted_keys[pos] == codes if self.keys.size else np.zeros(len(codes), bool)
        rows = self._sorted_rows[pos]
        out = canonical_to_real(self.space.table[self.best_action[rows]], perm)
        slow = ~found | ~np.isfinite(np.asarray(costs)).all((-1, -2))
        if slow.any():
            out[slow] = greedy_allocation_batch(np.asarray(costs)[slow], np.asarray(done)[slow])
        self.decisions += len(codes)
        self.fallbacks += int((~found).sum())
        return out, ~found

    def _decide_masked(self, code, row, perm, costs, done, available):
        """Slow path: some agent unavailable or some pair forbidden.

        Training saw every agent available, so joint actions that leave an agent idle may never
        have been tried. Every tried action is therefore projected onto what is possible now
        (unavailable agents and forbidden pairs set to none) and a possible action scores the
        best Q of the actions projecting onto it: "agent 1 does task j" is worth the best joint
        plan in which agent 1 does j. The best possible action under the masks wins.
        """
        n = self.n_agents
        space = self.space
        avail_bits = sum(1 << i for i in range(n) if available is None or available[i])
        real = np.asarray(costs, dtype=float)
        allowed = np.isfinite(real[:, list(perm)])
        table = space.table
        keep = ((avail_bits >> np.arange(n)) & 1).astype(bool)[None, :] & (table >= 0)
        keep &= allowed[np.arange(n)[None, :], np.clip(table, 0, None)]
        projected = np.where(keep, table, -1) + 1
        proj_index = projected @ ((self.n_tasks + 1) ** np.arange(n - 1, -1, -1))
        score = np.full(space.size, -np.inf)
        np.maximum.at(score, proj_index, self.q[row].astype(float))
        valid = space.mask_one(int(self.open_bits[row]), avail_bits, allowed, **self.rules)
        masked = np.where(valid, score, -np.inf)
        a = int(np.argmax(masked))
        if masked[a] == -np.inf:
            # Nothing tried in this state leads to an allowed action: greedy decides.
            self.fallbacks += 1
            self.last = DecisionTrace(code, math.nan, True)
            return greedy_allocation(costs, done, available)
        self.last = DecisionTrace(code, float(masked[a]), False)
        return np.array([perm[j] if j >= 0 else -1 for j in space.allocs[a]], dtype=np.int64)


# --- exact optimum ---------------------------------------------------------------------------

def _route_leg(state, speed_step, goal, radius, dwell, window_open, dt):
    """Drive one agent from ``state`` = ``(x, y, t, steps)`` onto one task until it is done.

    The arithmetic is the scalar twin of ``mission_common.motion.step_toward`` and
    ``mission_common.progress.update_progress`` (same operations in the same order), so the count
    is the simulator's, including the last partial step of the leg.
    """
    x, y, t, k = state
    gx, gy = goal
    dwell_done = 0.0
    while True:
        dx, dy = gx - x, gy - y
        dist = math.sqrt(dx * dx + dy * dy)
        scale = speed_step / dist if dist > speed_step else 1.0
        x, y = x + dx * scale, y + dy * scale
        t += dt
        k += 1
        ex, ey = x - gx, y - gy
        if math.sqrt(ex * ex + ey * ey) <= radius + 1e-9 and t >= window_open:
            dwell_done += dt
            if dwell_done >= dwell - 1e-9:
                return x, y, t, k


def _route_steps(start, speed_step, order, task_xy, radius, dwell, window_open, dt):
    """Count the steps for one agent to do ``order`` alone, simulated like ``decision_step``."""
    state = (*start, 0.0, 0)
    for j in order:
        state = _route_leg(state, speed_step, task_xy[j], radius[j], dwell[j], window_open[j],
                           dt)
    return state[3]


def _best_by_subset(start, speed_step, tasks, allowed, dt):
    """Fewest steps for one agent to do each subset of tasks (bitmask -> steps), any order.

    Depth first over task orders, each route extended by one leg from its prefix's end state
    (the same arithmetic as simulating the whole route again).
    """
    xy = [tuple(p) for p in tasks.xy.tolist()]
    radius, dwell, w_open = tasks.radius.tolist(), tasks.dwell.tolist(), tasks.window_open.tolist()
    m = len(xy)
    best = {0: 0}

    def visit(state, mask):
        for j in range(m):
            if mask >> j & 1 or not allowed[j]:
                continue
            after = _route_leg(state, speed_step, xy[j], radius[j], dwell[j], w_open[j], dt)
            new_mask = mask | 1 << j
            if after[3] < best.get(new_mask, math.inf):
                best[new_mask] = after[3]
            visit(after, new_mask)

    visit((*start, 0.0, 0), 0)
    return best


@dataclass(frozen=True)
class OptimalPlan:
    """Minimum steps to finish every task and the routes (task order per agent) achieving it."""

    steps: int
    routes: tuple[tuple[int, ...], ...]


def optimal_plan(mission, dt: float = 1.0, speeds=None) -> OptimalPlan:
    """Exact optimum by exhaustive search over assignments and task orders (n <= 3, m <= 5).

    Each agent drives its route straight from task to task; the steps of a route are simulated
    exactly as the simulator moves an allocated agent, and the makespan is the slowest route. No
    policy can finish sooner: a task is only done by an agent standing on it, and no step moves
    an agent farther than its step length, so this is the lower bound for every policy.

    :param speeds: optional ``(n,)`` speeds overriding the mission's (robustness runs).
    :raises ValueError: when the problem is too big or some task cannot be done at all.
    """
    n, m = len(mission.agents), len(mission.tasks)
    if n > 3 or m > 5:
        raise ValueError(f'exhaustive optimum is limited to 3 agents x 5 tasks, got {n} x {m}')
    tasks = mission.task_arrays()
    allowed = np.isfinite(coupling_costs(mission))
    speeds = mission.agent_speeds() if speeds is None else np.asarray(speeds, dtype=float)
    starts = [tuple(p) for p in mission.agent_xy().tolist()]
    best = [_best_by_subset(starts[i], float(speeds[i]) * dt, tasks, allowed[i].tolist(), dt)
            for i in range(n)]
    result = (math.inf, None)
    # Every assignment of tasks to agents: mixed radix over agents, one digit per task.
    for code in range(n ** m):
        masks = [0] * n
        c = code
        for j in range(m):
            masks[c % n] |= 1 << j
            c //= n
        span = max(best[i].get(masks[i], math.inf) for i in range(n))
        if span < result[0]:
            result = (span, tuple(masks))
    if not math.isfinite(result[0]):
        raise ValueError('some task cannot be done by any allowed agent')
    routes = []
    for i, mask in enumerate(result[1]):
        routes.append(_best_order(starts[i], float(speeds[i]) * dt, mask, tasks, dt))
    return OptimalPlan(int(result[0]), tuple(routes))


def _best_order(start, speed_step, mask, tasks, dt):
    xy = [tuple(p) for p in tasks.xy.tolist()]
    members = [j for j in range(len(xy)) if mask >> j & 1]
    radius, dwell, w_open = tasks.radius.tolist(), tasks.dwell.tolist(), tasks.window_open.tolist()
    return min(itertools.permutations(members),
               key=lambda o: _route_steps(start, speed_step, o, xy, radius, dwell, w_open, dt))


def optimal_steps(mission, dt: float = 1.0, speeds=None) -> int:
    """Return the minimum number of decision steps for ``mission`` (:func:`optimal_plan`)."""
    return optimal_plan(mission, dt, speeds).steps


class RoutePolicy:
    """Follow fixed routes (e.g. :attr:`OptimalPlan.routes`).

    Each agent takes the first task of its route that is not done; used to check that the
    optimum is reached in the simulator.
    """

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
