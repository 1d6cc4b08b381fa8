# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Watching a topic's publishers in the ROS graph (pure: no ROS)."""

from types import SimpleNamespace

from mission_common.graph_watch import (
    Endpoint,
    endpoints,
    foreign_publishers,
    node_list,
    PublisherWatch,
)

PLANNER = Endpoint('planner', '/', (1, 2, 3))
ROGUE = Endpoint('planner', '/', (9, 9, 9))
OTHER = Endpoint('agent', '/robot1', (4,))


def test_endpoints_from_topic_endpoint_infos():
    infos = [SimpleNamespace(node_name='planner', node_namespace='/', endpoint_gid=[9, 9, 9]),
             SimpleNamespace(node_name='agent', node_namespace='/robot1', endpoint_gid=[4])]
    assert endpoints(infos) == (ROGUE, OTHER)  # sorted by node
    assert [e.node for e in endpoints(infos)] == ['/planner', '/robot1/agent']
    assert node_list(endpoints(infos)) == '/planner, /robot1/agent'
    assert node_list(()) == 'none'


def test_foreign_publishers_are_the_ones_without_an_own_gid():
    assert foreign_publishers([PLANNER, ROGUE], own_gids=[[1, 2, 3]]) == (ROGUE,)
    assert foreign_publishers([PLANNER], own_gids=[(1, 2, 3)]) == ()
    assert foreign_publishers([PLANNER, OTHER]) == (PLANNER, OTHER)


def test_a_second_publisher_is_an_error_logged_on_change_and_throttled():
    watch = PublisherWatch('/allocations', allowed=1, repeat_s=60.0)
    first = watch.update([PLANNER], 0.0)
    assert first.ok and not first.log and not first.message and watch.ok

    appeared = watch.update([PLANNER, ROGUE], 1.0)
    assert not appeared.ok and not watch.ok
    assert appeared.message == ('2 publishers on /allocations (at most 1 expected): /planner, '
                                '/planner')
    assert appeared.log == appeared.message
    # Still there: no new line until repeat_s has passed, the error stays.
    assert watch.update([ROGUE, PLANNER], 2.0).log == ''
    assert not watch.update([PLANNER, ROGUE], 30.0).ok
    assert watch.update([PLANNER, ROGUE], 61.5).log == appeared.message
    # A change of publishers is logged at once.
    changed = watch.update([PLANNER, ROGUE, OTHER], 62.0)
    assert changed.log.startswith('3 publishers') and '/robot1/agent' in changed.log
    assert watch.publishers == tuple(sorted((PLANNER, ROGUE, OTHER),
                                            key=lambda e: (e.node, e.gid)))

    gone = watch.update([PLANNER], 63.0)
    assert gone.ok and gone.log == '/allocations: back to 1 publishers (/planner)'
    assert watch.update([PLANNER], 64.0).log == ''
    # Back again later: logged again at once.
    assert watch.update([PLANNER, ROGUE], 65.0).log


def test_foreign_publishers_with_none_allowed():
    watch = PublisherWatch('/allocations', allowed=0, kind='foreign publishers')
    assert watch.update(foreign_publishers([PLANNER], [PLANNER.gid]), 0.0).ok
    report = watch.update(foreign_publishers([PLANNER, ROGUE], [PLANNER.gid]), 1.0)
    assert report.log == '1 foreign publishers on /allocations (at most 0 expected): /planner'
