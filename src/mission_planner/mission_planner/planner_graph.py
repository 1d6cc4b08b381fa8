# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node's checks of the ROS graph, once a second (the rclpy side of topic_watch).

:class:`GraphChecks` owns the planner's task-topic subscriptions and its ``allocations``
publisher's identity. Every :data:`GRAPH_CHECK_PERIOD` it lists the publishers of
``allocations`` and of the task topics: another ``allocations`` publisher is an ERROR in
``/diagnostics`` and a log line naming its node (:class:`mission_common.graph_watch.
PublisherWatch`); :class:`mission_planner.topic_watch.TaskTopicSync` says when to re-subscribe
the task topics (a log line; a WARN while they disagree).
"""

import time

from diagnostic_msgs.msg import DiagnosticStatus

from mission_common.graph_watch import endpoints, foreign_publishers, PublisherWatch, WatchReport
from mission_common.topics import ALLOCATIONS, TASK_COSTS, TASK_POSES, TASK_STATUS
from mission_planner.topic_watch import new_gids, TaskTopicSync

TASK_TOPICS = (TASK_POSES, TASK_COSTS, TASK_STATUS)
#: Seconds between two checks of the ROS graph.
GRAPH_CHECK_PERIOD = 1.0


class GraphChecks:
    """Watch who publishes the planner's topics; re-subscribe the task topics when stale.

    :param node: the planner node (its graph queries, subscriptions, timer and logger).
    :param core: its :class:`~mission_planner.planner_core.PlannerCore`.
    :param callbacks: the subscription callbacks of :data:`TASK_TOPICS`, in that order.
    :param resync_timeout: see :class:`~mission_planner.topic_watch.TaskTopicSync`.
    :param clock: seconds, monotonic (the node's clock for its core).
    :param on_others_gone: called when the other ``allocations`` publishers are gone: the
        task server and the agents hold the last message they got, which was theirs.
    :ivar others: the :class:`~mission_common.graph_watch.PublisherWatch` of the other
        ``allocations`` publishers (none allowed).
    :ivar sync: :class:`~mission_planner.topic_watch.TaskTopicSync` of the task topics.
    """

    def __init__(self, node, core, callbacks, resync_timeout: float, clock=time.monotonic,
                 on_others_gone=lambda: None):
        self._node = node
        self._on_others_gone = on_others_gone
        self._clock = clock
        self._core = core
        self._callbacks = tuple(callbacks)
        self.others = None  # made with the publisher: it needs the resolved topic name
        self._own_gids = frozenset()
        self._report = WatchReport(True)
        self.sync = TaskTopicSync([t.name for t in TASK_TOPICS], resync_timeout)
        self._subs = self._subscribe()
        self._timer = node.create_timer(GRAPH_CHECK_PERIOD, self.check)

    def create_allocations_publisher(self):
        """Create the node's ``allocations`` publisher, and learn its gid (its own)."""
        node = self._node
        before = self._publishers(ALLOCATIONS.name)
        pub = node.create_publisher(ALLOCATIONS.msg_type, ALLOCATIONS.name, ALLOCATIONS.qos)
        self._own_gids = new_gids(before, self._publishers(ALLOCATIONS.name))
        if not self._own_gids:
            node.get_logger().warning(
                f"cannot tell this planner's {pub.topic_name} publisher by its gid: another "
                f'publisher named {node.get_fully_qualified_name()} would go unnoticed')
        self.others = PublisherWatch(pub.topic_name, allowed=0, kind='other publishers')
        return pub

    def _other_allocation_publishers(self):
        found = self._publishers(ALLOCATIONS.name)
        if self._own_gids:
            return foreign_publishers(found, self._own_gids)
        own = self._node.get_fully_qualified_name()
        return tuple(e for e in found if e.node != own)

    def _publishers(self, topic: str):
        return endpoints(self._node.get_publishers_info_by_topic(topic))

    def _subscribe(self) -> list:
        return [self._node.create_subscription(topic.msg_type, topic.name,
                                               self._watched(topic.name, callback), topic.qos)
                for topic, callback in zip(TASK_TOPICS, self._callbacks)]

    def _watched(self, topic: str, callback):
        def on_message(msg):
            # Who could have sent it, while they are still in the graph (see TaskTopicSync.seen).
            self.sync.seen(topic, self._publishers(topic))
            callback(msg)
        return on_message

    def check(self) -> None:
        """Check the graph and the task topics now (the timer's callback)."""
        now = self._clock()
        log = self._node.get_logger()
        if self.others is not None:
            self._report = report = self.others.update(self._other_allocation_publishers(), now)
            if report.log and not report.ok:  # (one severity per call site: rclpy's rule)
                log.error(f'{report.log}: the task server and the agents may follow them '
                          'instead of this planner')
            elif report.log:
                log.info(report.log)
                self._on_others_gone()
        reason = self.sync.publishers({t.name: self._publishers(t.name) for t in TASK_TOPICS})
        reason = reason or self.sync.counts(self._core.task_topic_counts(), now)
        if reason:
            self.resync(reason)

    def resync(self, reason: str) -> None:
        """Subscribe the task topics anew, forgetting what they delivered; log ``reason``."""
        # A new subscription is a late joiner: every remaining publisher's latched sample
        # arrives again, and nothing a vanished one sent is left to complete a snapshot.
        for sub in self._subs:
            self._node.destroy_subscription(sub)
        self._core.resync_tasks()
        self._subs = self._subscribe()
        self.sync.resynced(reason)
        self._node.get_logger().warning(
            f're-synchronising the task topics from the publishers that remain: {reason}')

    def annotate(self, level, notes: list, values: dict):
        """Add the checks' findings to a diagnostics status; return its new level."""
        others = self.others.publishers if self.others is not None else ()
        values['other_allocation_publishers'] = ' '.join(e.node for e in others)
        values['task_topic_counts'] = ' '.join(str(m) for m in self._core.task_topic_counts())
        values['task_resyncs'] = self.sync.resyncs
        values['task_resync_reason'] = self.sync.reason
        if self.sync.notes:
            level = max(level, DiagnosticStatus.WARN)
            notes += self.sync.notes
        if not self._report.ok:  # the mission may stall: whoever else publishes is followed
            level = DiagnosticStatus.ERROR
            notes.insert(0, self._report.message)
        return level
