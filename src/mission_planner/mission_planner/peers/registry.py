# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The registry of the non-learned planners (peers): what a fleet operator would run instead.

``make_peer(name)`` builds a fresh policy (the route planners keep a plan between decisions:
one instance per mission). The names are the planner's ``policy`` parameter values and the
CLI's ``--policies``:

* ``greedy``: the paper's baseline (closest pair first, every step);
* ``hungarian``: min total cost matching every step, one task per agent;
* ``auction``: sequential single-item auction of routes, makespan objective, commit rule;
* ``auction_ls``: the auction plus local search on the plan;
* ``optimal``: the exact optimum where the DP fits (:func:`~.optimal.fits`), else
  ``auction_ls``;
* ``ortools`` (where the optional ``ortools`` package is installed): min-max routing by
  OR-Tools, warm-started from ``auction_ls`` (:mod:`~mission_planner.peers.ortools_routing`;
  live, its solve runs in a worker process, so no decision waits for it);
* ``fleet``: ``auction_ls`` plus learned plan edits (:mod:`~.fleet.policy`, the shipped
  edit table), within the decision budget of :mod:`~mission_planner.fleet.budget` (without one,
  never a worse plan than ``auction_ls`` from the same state).

The route planners (``plans_routes``) plan from the decision inputs'
:class:`~.protocol.Scene`.
"""

from mission_planner.fleet.policy import make_fleet_policy
from mission_planner.peers import ortools_routing
from mission_planner.peers.auction import AuctionPolicy
from mission_planner.peers.matching import HungarianPolicy
from mission_planner.peers.optimal import OptimalPolicy
from mission_planner.policy.greedy import GreedyPolicy

_FACTORIES = {
    'greedy': GreedyPolicy,
    'hungarian': HungarianPolicy,
    'auction': lambda: AuctionPolicy(),
    'auction_ls': lambda: AuctionPolicy(local_search=True),
    'optimal': OptimalPolicy,
    'fleet': make_fleet_policy,
}
#: The peer of the optional ``ortools`` extra.
ORTOOLS = 'ortools'
if ortools_routing.AVAILABLE:
    _FACTORIES[ORTOOLS] = ortools_routing.OrtoolsPolicy

#: Every peer's name here (``ortools`` only where its package is installed).
PEER_NAMES = tuple(_FACTORIES)
#: Every peer's name, whether its package is installed or not.
ALL_PEER_NAMES = PEER_NAMES if ORTOOLS in PEER_NAMES else (*PEER_NAMES, ORTOOLS)
#: The line that says what a missing extra needs.
MISSING_ORTOOLS = ("policy 'ortools' needs the optional ortools package "
                   '(pip install ortools)')
#: The peers that fit a live decision budget (``optimal`` is exponential in the task count).
FAST_PEER_NAMES = ('greedy', 'hungarian', 'auction', 'auction_ls')


def make_peer(name: str, *, live: bool = False):
    """Build a fresh policy of the peer ``name`` (one of :data:`PEER_NAMES`).

    :param live: for the planner node: a solve that takes longer than a decision (``ortools``)
        runs beside the decisions; otherwise (the benchmarks: reproducible) in the decision.
    :raises ValueError: for an unknown name, or ``ortools`` without its package.
    """
    if name == ORTOOLS and ORTOOLS not in _FACTORIES:
        raise ValueError(MISSING_ORTOOLS)
    if name == ORTOOLS:
        return ortools_routing.OrtoolsPolicy(asynchronous=live)
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(f'unknown peer {name!r}: expected one of {", ".join(PEER_NAMES)}') \
            from None
    return factory()
