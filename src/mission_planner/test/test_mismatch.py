# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Model mismatch in the simulator: true speeds, detour zones, correction on vs off."""

import numpy as np
import pytest

from mission_planner.cli import commands as cli
from mission_planner.experiments.evaluation import episode_mission, wander_rng
from mission_planner.experiments.mismatch import (
    DetourZone,
    MismatchSpec,
    parse_zones,
    run_episode,
    run_paired,
    summary,
    zone_factor,
)
from mission_planner.peers.registry import make_peer
from mission_planner.policy.greedy import GreedyPolicy


def test_zones_parse_and_multiply_where_they_overlap():
    zones = parse_zones('0,0,0.5,0.5,0.5; 0.25,0,1,1,0.5')
    assert zones == (DetourZone(0, 0, 0.5, 0.5, 0.5), DetourZone(0.25, 0, 1, 1, 0.5))
    np.testing.assert_allclose(zone_factor([[0.1, 0.1], [0.3, 0.3], [0.9, 0.9]], zones),
                               [0.5, 0.25, 0.5])
    assert parse_zones('') == ()
    with pytest.raises(ValueError):
        parse_zones('0,0,1,1')
    with pytest.raises(ValueError):
        parse_zones('1,0,0,1,0.5')
    with pytest.raises(ValueError):
        MismatchSpec((0.0,))


def test_true_speeds_cycle_over_the_fleet_and_slow_agents_take_longer():
    assert MismatchSpec((1.5, 0.5)).speeds(3).tolist() == [1.5, 0.5, 1.5]
    mission = episode_mission(3, 0, 2, 3)
    fast, _ = run_episode(GreedyPolicy(), mission, wander_rng(3, 0), MismatchSpec((2.0,)), False)
    slow, _ = run_episode(GreedyPolicy(), mission, wander_rng(3, 0), MismatchSpec((0.5,)), False)
    assert slow > fast


def test_the_observer_learns_the_true_speeds_in_an_episode():
    mission = episode_mission(5, 1, 2, 4)
    _, model = run_episode(GreedyPolicy(), mission, wander_rng(5, 1), MismatchSpec((1.5, 0.5)),
                           True)
    np.testing.assert_allclose(model.observer.speed_factor, [1.5, 0.5], rtol=0.1)


def test_correction_is_free_without_mismatch_and_helps_with_it():
    # Greedy (fast, and a policy the correction reaches only through the costs).
    same = summary(run_paired(GreedyPolicy, 2, 3, 40, 17, MismatchSpec((1.0,))))
    assert same['diff'] == 0.0
    mismatched = summary(run_paired(GreedyPolicy, 2, 3, 80, 17, MismatchSpec((1.5, 0.5))))
    assert mismatched['on'] < mismatched['off']


def test_a_route_peer_plans_with_the_corrected_steps():
    runs = run_paired(lambda: make_peer('auction_ls'), 3, 5, 20, 23, MismatchSpec((1.5, 0.5)))
    s = summary(runs)
    assert s['on'] < s['off']
    assert (runs['speed_factor'][:, 1] < 0.7).all()


def test_the_cli_prints_the_paired_comparison(capsys):
    assert cli.main(['mismatch', '--policy', 'greedy', '--episodes', '5', '--seed', '2',
                     '--zones', '0,0,0.5,0.5,0.5']) == 0
    out = capsys.readouterr().out
    assert 'correction off' in out and 'estimated speed factors' in out
    assert cli.main(['mismatch', '--policy', 'greedy', '--zones', '0,0,1']) == 2
    assert cli.main(['mismatch', '--policy', 'greedy', '--episodes', '3', '--warm']) == 0
    assert 'warm observer' in capsys.readouterr().out


def test_a_warm_observer_learns_a_zone_as_the_zone_and_a_route_peer_gains():
    # Every robot drives at the modelled speed; the lower-left quarter is slow. Carried from
    # mission to mission, the observer puts the slowness in the zone's regions (not in the
    # robots' speed factors), and the route planner, planning with it, finishes sooner.
    runs = run_paired(lambda: make_peer('auction_ls'), 3, 6, 40, 41,
                      MismatchSpec((1.0,), parse_zones('0,0,0.5,0.5,0.4')), warm=True)
    np.testing.assert_allclose(runs['speed_factor'][-10:], 1.0, atol=0.1)
    assert summary(runs)['diff'] < 0


def test_the_forecast_at_half_way_is_recorded_and_close_without_mismatch():
    runs = run_paired(GreedyPolicy, 2, 4, 30, 31, MismatchSpec((1.0,)))
    error = runs['forecast_error']
    assert np.isfinite(error).sum() >= 25
    # Steps are whole and the unallocated agents wander: close, not exact.
    assert np.nanmean(np.abs(error)) < 0.25
