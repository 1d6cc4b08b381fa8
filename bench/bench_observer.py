"""Observer benchmark: model correction on vs off when the world differs from the model.

Paired simulator episodes (:mod:`mission_planner.mismatch`): every row runs the same missions
and wander streams with the observer's correction off and on and prints mean steps, the paired
difference on - off with its 95% half width, and the gain (% fewer steps with correction).

Rows: true speeds 3:1 (1.5 and 0.5 x the modelled speed, unknown to the planner) with the
shipped learned policy at 2x3 and the ``auction_ls`` peer at 3x8, each without and with a
detour zone (the lower-left quarter at 0.4 x progress); a zone alone (no speed mismatch); and no
mismatch at all (correction must cost <= 1%). Also the estimated speed factors after 3 completed
tasks per agent (the observer's own test, ``test_observer.py``, checks them at 10%), and the
mission forecast (:meth:`~mission_planner.model_correction.ModelCorrection.forecast`: a route
planner's plan, half a step more per leg of whole steps) made at the first decision with half
the tasks done, against the actual completion step (on arm).

The default seed (2027) is not one anything was tuned on (the observer's gains are the lead's
defaults, unchanged). ``--ros N`` first runs N seeded missions (``--ros-fleet``, default 2x3,
``--ros-policy``) through the ROS stack (:mod:`observer_ros`: agent nodes at 1.5 and 0.5 x the
planner's ``agent_speed``) with ``model_correction`` off and on, and prints the mean mission
seconds, the paired gain with its 95% interval and the error of the planner's
``predicted_completion_s`` at half-way. Run (about 40 s at the defaults on a shared core;
``--ros 20`` adds about 5 minutes at 2x3)::

    .venv/bin/python bench/bench_observer.py --episodes 300 --seed 2027
    ROS_DOMAIN_ID=48 .venv/bin/python bench/bench_observer.py --ros 20 --seed 3000 --sim 0
    ROS_DOMAIN_ID=48 .venv/bin/python bench/bench_observer.py --ros 30 --seed 4000 --sim 0 \
        --ros-fleet 3x8 --ros-policy auction_ls
"""

import argparse
import time

import bench_env  # noqa: F401 (first: source-tree packages)
import numpy as np

from mission_planner.mismatch import MismatchSpec, parse_zones, run_paired, summary
from mission_planner.peers import make_peer
from mission_planner.policy_file import DEFAULT_ENCODING, load_policy, shipped_policy_path

ZONE = '0,0,0.5,0.5,0.4'


def rows(episodes, seed, peer_episodes):
    learned = load_policy(shipped_policy_path(2, 3, DEFAULT_ENCODING))
    three_to_one = (1.5, 0.5)
    zone = parse_zones(ZONE)
    yield ('learned 2x3, speeds 3:1', lambda: learned, 2, 3, episodes,
           MismatchSpec(three_to_one))
    yield ('learned 2x3, speeds 3:1 + zone', lambda: learned, 2, 3, episodes,
           MismatchSpec(three_to_one, zone))
    yield ('learned 2x3, zone only', lambda: learned, 2, 3, episodes, MismatchSpec((1.0,), zone))
    yield ('learned 2x3, no mismatch', lambda: learned, 2, 3, episodes, MismatchSpec((1.0,)))
    peer = 'auction_ls'
    yield (f'{peer} 3x8, speeds 3:1', lambda: make_peer(peer), 3, 8, peer_episodes,
           MismatchSpec(three_to_one))
    yield (f'{peer} 3x8, speeds 3:1 + zone', lambda: make_peer(peer), 3, 8, peer_episodes,
           MismatchSpec(three_to_one, zone))
    yield (f'{peer} 3x8, no mismatch', lambda: make_peer(peer), 3, 8, peer_episodes,
           MismatchSpec((1.0,)))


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
    parser.add_argument('--sim', type=int, default=1, help='0: skip the simulator rows')
    args = parser.parse_args(argv)
    if args.ros:
        from observer_ros import ros_rows  # ROS only here: the simulator rows need none of it

        n_agents, n_tasks = (int(v) for v in args.ros_fleet.split('x'))
        ros_rows(args.ros, args.seed, n_agents, n_tasks, args.ros_policy)
    if not args.sim:
        return 0
    print(f'seed {args.seed}; zone {ZONE} (x0,y0,x1,y1,factor, unit square)')
    print(f'| {"case":34s} | episodes | off steps | on steps | on - off (95%) | gain | '
          'speed factors (end) | forecast at half-way: mean abs error, within 15% |')
    print('|---|---|---|---|---|---|---|---|')
    start = time.perf_counter()
    for name, factory, n, m, episodes, spec in rows(args.episodes, args.seed,
                                                     args.peer_episodes):
        runs = run_paired(factory, n, m, episodes, args.seed, spec, name=name)
        s = summary(runs)
        factors = ' '.join(f'{f:.2f}' for f in runs['speed_factor'].mean(0))
        error = np.abs(runs['forecast_error'][np.isfinite(runs['forecast_error'])])
        print(f"| {name:34s} | {episodes} | {s['off']:.3f} | {s['on']:.3f} | "
              f"{s['diff']:+.3f} +- {s['ci95']:.3f} | {s['gain_pct']:+.1f}% | {factors} | "
              f'{100 * error.mean():.1f}%, {100 * (error <= 0.15).mean():.0f}% of episodes |',
              flush=True)
    print(f'wall time {time.perf_counter() - start:.0f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
