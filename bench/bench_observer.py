"""Observer benchmark: model correction on vs off when the world differs from the model.

Paired simulator episodes (:mod:`~.mismatch`): every row runs the same missions
and wander streams with the observer's correction off and on and prints mean steps, the paired
difference on - off with its 95% half width, and the gain (% fewer steps with correction).

Rows: true speeds 3:1 (1.5 and 0.5 x the modelled speed, unknown to the planner) with the
shipped learned policy at 2x3 and the ``auction_ls`` peer at 3x8, each without and with a
detour zone (the lower-left quarter at 0.4 x progress); a zone alone (no speed mismatch), with
a new observer each episode and ``warm`` (the on arm's observer goes on from one mission to the
next in the same world, as a running planner's does), for ``auction_ls`` and ``fleet`` also the
quarter at 0.25; and no mismatch at all (correction must cost <= 1%). A zone-only row also runs
the **oracle** arm (:class:`~.mismatch.OracleCorrection`: costs and a route
planner's legs from the true zone and speeds), the most any correction of the straight-line
model could gain. The region factors reach a route planner through the scene's leg factors
(``start_factor``, ``between_factor``). Also the estimated speed factors after 3 completed
tasks per agent (the observer's own test, ``test_observer.py``, checks them at 10%), and the
mission forecast (:meth:`~mission_planner.observer.correction.ModelCorrection.forecast`: a route
planner's plan, half a step more per leg of whole steps) made at the first decision with half
the tasks done, against the actual completion step (on arm).

The default seed (2027) is not one anything was tuned on (the zone layouts and the observer's
gain 0.01 and region prior 0.5 were chosen on seed 2031). ``--ros N`` first runs N
seeded missions (``--ros-fleet``, default 2x3, ``--ros-policy``) through the ROS stack
(:mod:`observer_ros`: agent nodes at 1.5 and 0.5 x the planner's ``agent_speed``) with
``model_correction`` off and on, and prints the mean mission seconds, the paired gain with its
95% interval and the error of the planner's ``predicted_completion_s`` at half-way. Run (about
2 minutes at the defaults on a shared core; ``--ros 20`` adds about 5 minutes at 2x3)::

    .venv/bin/python bench/bench_observer.py --episodes 300 --seed 2027
    ROS_DOMAIN_ID=48 .venv/bin/python bench/bench_observer.py --ros 20 --seed 3000 --sim 0
    ROS_DOMAIN_ID=48 .venv/bin/python bench/bench_observer.py --ros 30 --seed 4000 --sim 0 \
        --ros-fleet 3x8 --ros-policy auction_ls

``--ros-warm`` gives the on arm's planner a ``model_file`` it keeps from one mission to the
next (a planner restarted in the same world); ``--ros-speeds 1 --ros-zones 0,0,0.5,0.5,0.4`` is
the zone-only world.
"""

import argparse
import time

import bench_env  # noqa: F401 (first: source-tree packages)
import numpy as np

from mission_planner.experiments.mismatch import MismatchSpec, parse_zones, run_paired, summary
from mission_planner.learning.policy_file import DEFAULT_ENCODING, load_policy, shipped_policy_path
from mission_planner.peers.registry import make_peer

ZONE = '0,0,0.5,0.5,0.4'
#: A second layout: the same quarter, four times slower.
ZONE_SLOW = '0,0,0.5,0.5,0.25'
#: The arms of a zone-only row: off, on and the oracle (the correction from the true world).
WITH_ORACLE = ('off', 'on', 'oracle')


def rows(episodes, seed, peer_episodes):
    """Yield ``(name, policy factory, n, m, episodes, spec, arms, warm)`` per row."""
    learned = load_policy(shipped_policy_path(2, 3, DEFAULT_ENCODING))
    three_to_one = (1.5, 0.5)
    zone, slow = parse_zones(ZONE), parse_zones(ZONE_SLOW)
    arms = ('off', 'on')
    yield ('learned 2x3, speeds 3:1', lambda: learned, 2, 3, episodes,
           MismatchSpec(three_to_one), arms, False)
    yield ('learned 2x3, speeds 3:1 + zone', lambda: learned, 2, 3, episodes,
           MismatchSpec(three_to_one, zone), arms, False)
    yield ('learned 2x3, zone only', lambda: learned, 2, 3, episodes, MismatchSpec((1.0,), zone),
           WITH_ORACLE, False)
    yield ('learned 2x3, zone only, warm', lambda: learned, 2, 3, episodes,
           MismatchSpec((1.0,), zone), WITH_ORACLE, True)
    yield ('learned 2x3, no mismatch', lambda: learned, 2, 3, episodes, MismatchSpec((1.0,)),
           arms, False)
    for peer, cases in (('auction_ls', 'all'), ('fleet', 'zones')):
        def factory(peer=peer):
            return make_peer(peer)

        if cases == 'all':
            yield (f'{peer} 3x8, speeds 3:1', factory, 3, 8, peer_episodes,
                   MismatchSpec(three_to_one), arms, False)
            yield (f'{peer} 3x8, speeds 3:1 + zone', factory, 3, 8, peer_episodes,
                   MismatchSpec(three_to_one, zone), arms, False)
            yield (f'{peer} 3x8, zone only', factory, 3, 8, peer_episodes,
                   MismatchSpec((1.0,), zone), WITH_ORACLE, False)
        yield (f'{peer} 3x8, zone only, warm', factory, 3, 8, peer_episodes,
               MismatchSpec((1.0,), zone), WITH_ORACLE, True)
        yield (f'{peer} 3x8, zone x0.25, warm', factory, 3, 8, peer_episodes,
               MismatchSpec((1.0,), slow), WITH_ORACLE, True)
        if cases == 'all':
            yield (f'{peer} 3x8, no mismatch', factory, 3, 8, peer_episodes,
                   MismatchSpec((1.0,)), arms, False)
            yield (f'{peer} 3x8, no mismatch, warm', factory, 3, 8, peer_episodes,
                   MismatchSpec((1.0,)), arms, True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--episodes', type=int, default=300, help='paired episodes, 2x3 rows')
    parser.add_argument('--peer-episodes', type=int, default=150,
                        help='paired episodes, 3x8 rows')
    parser.add_argument('--seed', type=int, default=2027)
    parser.add_argument('--ros', type=int, default=0,
                        help='also this many ROS missions (about 15 s each), speeds 3:1')
    parser.add_argument('--ros-fleet', default='2x3', help='agents x tasks of the ROS rows')
    parser.add_argument('--ros-policy', default='learned', help="the planner's policy, ROS rows")
    parser.add_argument('--ros-speeds', default='1.5,0.5',
                        help='true over modelled speed, cycled over the fleet, ROS rows')
    parser.add_argument('--ros-zones', default='',
                        help="detour zones 'x0,y0,x1,y1,factor;...' (unit square), ROS rows")
    parser.add_argument('--ros-warm', action='store_true',
                        help="ROS rows: the on arm's planner keeps its observer across missions "
                        '(model_file)')
    parser.add_argument('--sim', type=int, default=1, help='0: skip the simulator rows')
    args = parser.parse_args(argv)
    if args.ros:
        from observer_ros import ros_rows  # ROS only here: the simulator rows need none of it

        n_agents, n_tasks = (int(v) for v in args.ros_fleet.split('x'))
        ros_rows(args.ros, args.seed, n_agents, n_tasks, args.ros_policy,
                 speeds=tuple(float(v) for v in args.ros_speeds.split(',')),
                 zones=parse_zones(args.ros_zones), warm=args.ros_warm)
    if not args.sim:
        return 0
    print(f'seed {args.seed}; zone {ZONE}, zone x0.25 {ZONE_SLOW} (x0,y0,x1,y1,factor, unit '
          'square)')
    print(f'| {"case":34s} | episodes | off steps | on steps | on - off (95%) | gain | '
          'oracle gain (95%) | speed factors (end) | forecast at half-way: mean abs error, '
          'within 15% |')
    print('|---|---|---|---|---|---|---|---|---|')
    start = time.perf_counter()
    for name, factory, n, m, episodes, spec, arms, warm in rows(args.episodes, args.seed,
                                                                 args.peer_episodes):
        runs = run_paired(factory, n, m, episodes, args.seed, spec, name=name, arms=arms,
                          warm=warm)
        s = summary(runs)
        oracle = '-'
        if 'oracle' in arms:
            o = summary(runs, 'oracle')
            oracle = f"{o['gain_pct']:+.1f}% +- {100 * o['ci95'] / o['off']:.1f}%"
        factors = ' '.join(f'{f:.2f}' for f in runs['speed_factor'].mean(0))
        error = np.abs(runs['forecast_error'][np.isfinite(runs['forecast_error'])])
        print(f"| {name:34s} | {episodes} | {s['off']:.3f} | {s['on']:.3f} | "
              f"{s['diff']:+.3f} +- {s['ci95']:.3f} | {s['gain_pct']:+.1f}% | {oracle} | "
              f'{factors} | {100 * error.mean():.1f}%, {100 * (error <= 0.15).mean():.0f}% of '
              'episodes |', flush=True)
    print(f'wall time {time.perf_counter() - start:.0f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
