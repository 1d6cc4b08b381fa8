# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Which policy decides which fleet shape, and why (mission_planner.policy.resolution), no ROS."""

import pytest

from mission_planner.learning.policy_file import (
    DEFAULT_ENCODING,
    PolicyFileError,
    shipped_policy_path,
)
from mission_planner.peers.registry import PEER_NAMES
from mission_planner.policy import resolution as policy_resolution
from mission_planner.policy.protocol import DecidedBy
from mission_planner.policy.resolution import (
    load_policy_file,
    resolve_policy,
    shipped_counts,
)

SHIPPED = shipped_policy_path(2, 3, DEFAULT_ENCODING)
needs_shipped = pytest.mark.skipif(SHIPPED is None, reason='no shipped 2 x 3 policy')


def test_policy_greedy_is_greedy_for_every_count():
    for m in (1, 3, 9):
        found = resolve_policy(2, m, policy='greedy', policy_file='/nope.npz')
        assert (found.policy, found.decided_by, found.description) == (
            None, DecidedBy.GREEDY, 'greedy')
        assert found.problem is None and not found.fatal and found.loaded == ''


@needs_shipped
def test_the_shipped_policy_decides_a_shipped_count():
    found = resolve_policy(2, 3)
    assert found.decided_by == DecidedBy.LEARNED and found.problem is None
    assert (found.policy.n_agents, found.policy.n_tasks) == (2, 3)
    assert found.description == str(SHIPPED)
    assert found.loaded == f'shipped policy {SHIPPED.name}'


def test_a_count_no_policy_covers_is_decided_by_the_fleet_layer_or_greedy_with_fallback():
    found = resolve_policy(2, 7)
    counts = shipped_counts(2, DEFAULT_ENCODING)
    uncovered = (f'no Q-table policy covers 2 agents x 7 tasks (shipped {DEFAULT_ENCODING} '
                 f'policies for 2 agents: {counts} tasks)')
    assert found.problem is None and not found.fatal
    assert found.policy.name == 'fleet' and found.policy.plans_routes
    assert found.decided_by == DecidedBy.FLEET_NO_POLICY
    assert found.description == f'fleet ({uncovered}; set policy_file to use one)'
    # fallback:=greedy still means greedy, never fatal.
    greedy = resolve_policy(2, 7, fallback='greedy')
    assert not greedy.fatal and greedy.policy is None
    assert greedy.decided_by == DecidedBy.GREEDY_NO_POLICY
    assert greedy.problem == f'{uncovered}; set policy_file to use one'
    assert greedy.description == f'greedy ({greedy.problem})'


def test_every_peer_name_is_a_policy():
    for name in PEER_NAMES:
        found = resolve_policy(3, 5, policy=name)
        assert found.problem is None and str(found.decided_by) == name
        assert (found.policy is None) == (name == 'greedy')
    # One instance per resolution: the route planners keep a plan of their own.
    assert resolve_policy(2, 3, policy='auction').policy is not resolve_policy(
        2, 3, policy='auction').policy
    with pytest.raises(ValueError, match='auction_ls'):
        resolve_policy(2, 3, policy='nope')


@needs_shipped
def test_a_policy_file_decides_its_own_count_and_names_itself_otherwise():
    explicit = load_policy_file(str(SHIPPED), 2, DEFAULT_ENCODING)
    found = resolve_policy(2, 3, policy_file='my.npz', explicit=explicit)
    assert found.policy is explicit and found.decided_by == DecidedBy.LEARNED
    assert (found.description, found.loaded) == ('my.npz', 'policy file my.npz')
    other = resolve_policy(2, 2, policy_file='my.npz', explicit=explicit)
    assert other.problem == ('my.npz: policy is for 2 agents x 3 tasks, the mission has 2 '
                             'agents x 2 tasks')
    assert other.fatal and other.policy is None


def test_an_unloadable_policy_file_reports_why():
    found = resolve_policy(2, 3, policy_file='my.npz', explicit_error='my.npz: corrupt',
                           fallback='greedy')
    assert found.problem == 'my.npz: corrupt' and not found.fatal
    assert found.description == 'greedy (my.npz: corrupt)'
    assert resolve_policy(2, 3, policy_file='my.npz').problem == 'my.npz: unusable'


def test_a_corrupt_shipped_policy_is_a_problem_naming_it(tmp_path, monkeypatch):
    corrupt = tmp_path / 'order_2x3.npz'
    corrupt.write_bytes(b'PK\x03\x04 and then no zip archive')
    monkeypatch.setattr(policy_resolution, 'shipped_policy_path', lambda n, m, enc: corrupt)
    found = resolve_policy(2, 3)
    assert str(corrupt) in found.problem and 'corrupt' in found.problem and found.fatal


def test_a_fleet_without_shipped_policies_says_so_in_words():
    found = resolve_policy(3, 2)
    assert shipped_counts(3, DEFAULT_ENCODING) == 'none'
    assert found.description == (f'fleet (no Q-table policy covers 3 agents x 2 tasks (no '
                                 f'{DEFAULT_ENCODING} policy is shipped for 3 agents); set '
                                 'policy_file to use one)')
    assert 'none tasks' not in found.description


def test_shipped_counts_lists_the_task_counts_of_an_encoding():
    expected = [m for m in range(1, 10) if shipped_policy_path(2, m, DEFAULT_ENCODING)]
    assert shipped_counts(2, DEFAULT_ENCODING) == (', '.join(map(str, expected)) or 'none')
    assert shipped_counts(2, 'no_such_encoding') == 'none'


def test_load_policy_file_checks_the_fleet_and_the_encoding(tmp_path):
    with pytest.raises(PolicyFileError, match='no such policy file'):
        load_policy_file(str(tmp_path / 'missing.npz'), 2, DEFAULT_ENCODING)
    if SHIPPED is not None:
        with pytest.raises(PolicyFileError, match='expected 3 agents'):
            load_policy_file(str(SHIPPED), 3, DEFAULT_ENCODING)
        other = 'paper' if DEFAULT_ENCODING != 'paper' else 'order'
        with pytest.raises(PolicyFileError, match='encoding'):
            load_policy_file(str(SHIPPED), 2, other)
