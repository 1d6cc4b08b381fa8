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
* ``ortools`` (only where the optional ``ortools`` package is installed): min-max routing by
  OR-Tools, warm-started from ``auction_ls`` (:mod:`~mission_planner.peers.ortools_routing`);
* ``fleet``: ``auction_ls`` plus learned plan edits (:mod:`~.fleet.policy`, the shipped
  operator table), within the decision budget of :mod:`~mission_planner.fleet.budget` (without one,
  never a worse plan than ``auction_ls`` from the same state).

The route planners (``uses_scene``) need the decision's
:class:`~.protocol.Scene`; pass it with :func:`~.protocol.decide_with_scene`.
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
if ortools_routing.AVAILABLE:
    # The optional extra: OR-Tools routing, 1 s per solve, solved in the decision (the
    # planner builds OrtoolsPolicy(asynchronous=True) so that no decision waits for it).
    _FACTORIES['ortools'] = ortools_routing.OrtoolsPolicy

#: Every peer's name.
PEER_NAMES = tuple(_FACTORIES)
#: The peers that fit a live decision budget (``optimal`` is exponential in the task count).
FAST_PEER_NAMES = ('greedy', 'hungarian', 'auction', 'auction_ls')


def make_peer(name: str):
    """Build a fresh policy of the peer ``name`` (one of :data:`PEER_NAMES`).

    :raises ValueError: for an unknown name.
    """
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(f'unknown peer {name!r}: expected one of {", ".join(PEER_NAMES)}') \
            from None
    return factory()
