# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""What the planner makes of the graph (mission_planner.node.graph_check), without ROS."""

from mission_common.graph_watch import Endpoint
from mission_planner.node.graph_check import new_gids, TaskTopicSync

OWN = Endpoint('planner', '/', (1, 1))
NAMESAKE = Endpoint('planner', '/', (2, 1))
SCRIPT = Endpoint('pub_node', '/', (3, 1))
TOPICS = ('tasks/poses', 'tasks/costs', 'tasks/status')


def test_the_own_publisher_is_the_one_new_after_creating_it():
    assert new_gids([SCRIPT], [SCRIPT, OWN]) == {OWN.gid}
    assert new_gids([], [OWN]) == {OWN.gid}
    # Not shown, or two new at once (one discovered meanwhile): it cannot be told.
    assert new_gids([SCRIPT], [SCRIPT]) == frozenset()
    assert new_gids([SCRIPT], [SCRIPT, OWN, NAMESAKE]) == frozenset()


def test_a_publisher_that_goes_away_asks_for_a_resync():
    sync = TaskTopicSync(TOPICS, timeout=2.0)
    server, other = Endpoint('task_server', '/', (1,)), Endpoint('other', '/', (2,))
    everyone = {topic: [server, other] for topic in TOPICS}
    assert sync.publishers(everyone) is None  # the first look: nothing went away
    assert sync.crowded.startswith('tasks/poses has 2 publishers (/other, /task_server)')
    assert sync.notes == [sync.crowded]
    reason = sync.publishers({topic: [server] for topic in TOPICS})
    assert reason == ('/other stopped publishing tasks/poses; /other stopped publishing '
                      'tasks/costs; /other stopped publishing tasks/status')
    assert sync.crowded == '' and sync.notes == []
    assert sync.publishers({topic: [server] for topic in TOPICS}) is None


def test_a_publisher_seen_only_through_its_message_is_noticed_when_gone():
    sync = TaskTopicSync(TOPICS, timeout=2.0)
    server, other = Endpoint('task_server', '/', (1,)), Endpoint('other', '/', (2,))
    assert sync.publishers({topic: [server] for topic in TOPICS}) is None
    sync.seen('tasks/costs', [server, other])  # it came (and went) between two checks
    assert sync.publishers({topic: [server] for topic in TOPICS}) == (
        '/other stopped publishing tasks/costs')


def test_disagreeing_counts_warn_then_resync_after_the_timeout():
    sync = TaskTopicSync(TOPICS, timeout=2.0)
    assert sync.counts((None, None, None), 0.0) is None
    assert sync.counts((3, 3, 3), 0.0) is None and sync.disagreement == ''
    assert sync.counts((4, 3, None), 1.0) is None  # (adding a task: a moment)
    assert sync.disagreement == ('task topics disagree: tasks/poses 4, tasks/costs 3 tasks '
                                 'for 0.0 s')
    assert sync.counts((4, 3, 3), 2.5) is None
    assert sync.notes == ['task topics disagree: tasks/poses 4, tasks/costs 3, tasks/status '
                          '3 tasks for 1.5 s']
    reason = sync.counts((4, 3, 3), 3.1)
    assert reason == ('task topics disagree: tasks/poses 4, tasks/costs 3, tasks/status 3 '
                      'tasks for more than 2 s')
    sync.resynced(reason)
    assert (sync.resyncs, sync.reason) == (1, reason)
    # The clock starts again: the next re-sync only after another timeout.
    assert sync.counts((4, 3, 3), 4.0) is None
    assert sync.counts((4, 3, 3), 5.2) is not None
    assert sync.counts((3, 3, 3), 5.3) is None and sync.notes == []
