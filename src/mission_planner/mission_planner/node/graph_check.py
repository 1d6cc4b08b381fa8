# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node's checks of the ROS graph, once a second: who else publishes, and re-syncs.

Anyone on the DDS domain may publish on any topic. Two things the planner checks about that,
once every :data:`GRAPH_CHECK_PERIOD` from the ROS graph (:class:`GraphChecks`, which owns the
planner's task-topic subscriptions and its ``allocations`` publisher's identity):

**Another publisher on ``allocations``.** The task server and the agents follow whatever
allocation arrived last, so a second publisher (a stale planner, a script, an adversary) stalls
the mission while every message stays well-formed. The planner's own publisher is told apart by
its endpoint gid (:func:`new_gids`), not its name: a node named ``planner`` can publish there
too. :class:`mission_common.graph_watch.PublisherWatch` says when to log and what
``/diagnostics`` shows (ERROR, and a log line naming the node).

**Another publisher on ``operator/state`` or ``tasks/windows``** (:data:`SINGLE_SOURCE`). Only
the task server publishes them, and a forged latched state (a pin, an agent forbidden every
task) or forged windows (every task late) would be believed: a message that arrives while the
graph shows more than one publisher of its topic is rejected (``<topic>:foreign_publisher``,
the last good one kept: the task server's, which guided learning alone learns from), the
planner's status is ERROR naming the publishers, and when they are down to one again the topic
is subscribed anew, so the remaining publisher's latched sample is the one held (also when a
forged one slipped in before its publisher showed in the graph).

**Stale latched task data** (:class:`TaskTopicSync`, pure). The task topics are latched: a
subscriber gets the last sample of every publisher it matches, and the planner's snapshot
(:mod:`mission_planner.core.snapshot`) keeps what arrived last. A second mission's task server
on the same domain leaves its task count behind when it goes away; the real task server
publishes again only when something changes, which with the planner on the wrong count (its
allocations rejected, the robots idle) may be never. So the planner re-synchronises, i.e.
forgets what the task topics delivered and subscribes them anew so that the remaining
publishers' latched samples arrive again, when a publisher of a task topic goes away, and when
the latest messages of the three topics disagree on the task count for longer than
``resync_timeout`` (adding a task makes them disagree for a moment). While they disagree,
``/diagnostics`` says so (WARN). A publisher is remembered when one of its samples arrives, so
one that comes and goes between two graph checks is noticed too.
"""

import time

from diagnostic_msgs.msg import DiagnosticStatus

from mission_common.graph_watch import (
    endpoints,
    foreign_publishers,
    node_list,
    PublisherWatch,
    WatchReport,
)
from mission_common.topics import (
    ALLOCATIONS,
    OPERATOR_STATE,
    TASK_COSTS,
    TASK_POSES,
    TASK_STATUS,
    TASK_WINDOWS,
)

TASK_TOPICS = (TASK_POSES, TASK_COSTS, TASK_STATUS)
#: The latched topics only the task server publishes (at most one publisher believed).
SINGLE_SOURCE = (OPERATOR_STATE, TASK_WINDOWS)
#: Seconds between two checks of the ROS graph.
GRAPH_CHECK_PERIOD = 1.0



def new_gids(before, after) -> frozenset:
    """Return the gid of the one endpoint in ``after`` that is not in ``before``, or nothing.

    A node's own endpoints enter its graph as it creates them, others' when discovered: listing
    a topic's publishers before and after creating one's own publisher tells its gid. Empty
    when not exactly one is new (then the caller cannot tell its own by gid).
    """
    new = {e.gid for e in after} - {e.gid for e in before}
    return frozenset(new) if len(new) == 1 else frozenset()


class TaskTopicSync:
    """When the planner re-synchronises its task topics (module docstring).

    :param topics: the task topics' names, in the order of the counts :meth:`counts` gets.
    :param timeout: seconds the topics may disagree on the task count before a re-sync.
    :ivar resyncs: re-synchronisations so far; :ivar reason: why the last one happened.
    :ivar disagreement: how the topics disagree now (empty while they agree).
    :ivar crowded: the task topics with more than one publisher now, and who.
    """

    def __init__(self, topics, timeout: float):
        self.topics = tuple(topics)
        self.timeout = timeout
        self.resyncs = 0
        self.reason = ''
        self.disagreement = ''
        self.crowded = ''
        self._known = {topic: None for topic in self.topics}
        self._since = None

    def seen(self, topic: str, found) -> None:
        """Remember ``found``, the publishers of ``topic`` now that a message arrived on it.

        Called on every task-topic message (they are rare): a publisher that delivered and
        went away before the next :meth:`publishers` check is still noticed as gone.
        """
        known = self._known[topic] or {}
        known.update((e.gid, e.node) for e in found)
        self._known[topic] = known

    def publishers(self, found: dict):
        """Record each topic's publishers ``found`` (``topic -> Endpoints``).

        Return the reason to re-sync when one seen at the last check is gone, else None.
        """
        gone, crowded = [], []
        for topic in self.topics:
            now_here = {e.gid: e.node for e in found.get(topic, ())}
            before = self._known[topic]
            if before is not None:
                gone += [f'{node} stopped publishing {topic}'
                         for gid, node in before.items() if gid not in now_here]
            if len(now_here) > 1:
                crowded.append(f'{topic} has {len(now_here)} publishers '
                               f'({", ".join(sorted(now_here.values()))})')
            self._known[topic] = now_here
        self.crowded = '; '.join(crowded)
        return '; '.join(gone) or None

    def counts(self, counts, now: float):
        """Record the task count of each topic's latest message (None: none yet).

        Return the reason to re-sync when they have disagreed for longer than ``timeout``
        (the clock then starts again), else None.
        """
        present = [(topic, m) for topic, m in zip(self.topics, counts) if m is not None]
        if len({m for _, m in present}) <= 1:
            self._since, self.disagreement = None, ''
            return None
        if self._since is None:
            self._since = now
        text = 'task topics disagree: ' + ', '.join(f'{topic} {m}' for topic, m in present)
        self.disagreement = f'{text} tasks for {now - self._since:.1f} s'
        if now - self._since <= self.timeout:
            return None
        self._since = now
        return f'{text} tasks for more than {self.timeout:g} s'

    def resynced(self, reason: str) -> None:
        """Count a re-synchronisation for ``reason``."""
        self.resyncs += 1
        self.reason = reason

    @property
    def notes(self) -> list:
        """WARN notes for ``/diagnostics``: disagreement, several publishers (may be empty)."""
        return [note for note in (self.disagreement, self.crowded) if note]


class GraphChecks:
    """Watch who publishes the planner's topics; re-subscribe the task topics when stale.

    :param node: the planner node (its graph queries, subscriptions, timer and logger).
    :param core: its :class:`~mission_planner.core.planner_core.PlannerCore`.
    :param callbacks: the subscription callbacks of :data:`TASK_TOPICS`, in that order.
    :param resync_timeout: see :class:`TaskTopicSync`.
    :param clock: seconds, monotonic (the node's clock for its core).
    :param on_others_gone: called when the other ``allocations`` publishers are gone: the
        task server and the agents hold the last message they got, which was theirs.
    :param single_source: the subscription callbacks of :data:`SINGLE_SOURCE`, in that order.
    :param reject: ``reject(topic, reason, detail)`` counts a rejected message (the node's
        input guard).
    :ivar others: the :class:`~mission_common.graph_watch.PublisherWatch` of the other
        ``allocations`` publishers (none allowed).
    :ivar sync: :class:`TaskTopicSync` of the task topics.
    """

    def __init__(self, node, core, callbacks, resync_timeout: float, clock=time.monotonic,
                 on_others_gone=lambda: None, single_source=(), reject=lambda *a: None):
        self._node = node
        self._reject = reject
        self._single = {topic.name: callback
                        for topic, callback in zip(SINGLE_SOURCE, single_source)}
        self._single_watch = {name: PublisherWatch(name, allowed=1) for name in self._single}
        self._single_reports = {name: WatchReport(True) for name in self._single}
        self._single_subs = {topic.name: self._subscribe_single(topic)
                             for topic in SINGLE_SOURCE if topic.name in self._single}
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

    def _subscribe_single(self, topic):
        callback = self._single[topic.name]

        def on_message(msg):
            # Anyone could have sent it while the graph shows more than the task server.
            found = self._publishers(topic.name)
            if len(found) > 1:
                self._reject(topic.name, 'foreign_publisher',
                             f'{len(found)} publishers ({node_list(found)}): keeping the last '
                             f'state of a single publisher')
                return
            callback(msg)
        return self._node.create_subscription(topic.msg_type, topic.name, on_message, topic.qos)

    def _check_single_sources(self, now: float) -> None:
        log = self._node.get_logger()
        for topic in SINGLE_SOURCE:
            if topic.name not in self._single:
                continue
            report = self._single_watch[topic.name].update(self._publishers(topic.name), now)
            self._single_reports[topic.name] = report
            if report.log and not report.ok:
                log.error(f'{report.log}: its messages are rejected, the last good one kept')
            elif report.log:
                # The one that remains: its latched sample again (a new subscription).
                self._node.destroy_subscription(self._single_subs[topic.name])
                self._single_subs[topic.name] = self._subscribe_single(topic)
                log.info(f'{report.log}: subscribed anew')

    def check(self) -> None:
        """Check the graph and the task topics now (the timer's callback)."""
        now = self._clock()
        log = self._node.get_logger()
        self._check_single_sources(now)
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
        for name, report in self._single_reports.items():
            values[f'{name}_publishers'] = node_list(self._single_watch[name].publishers)
            if not report.ok:  # a forged state or forged windows would be believed
                level = DiagnosticStatus.ERROR
                notes.insert(0, f'{report.message}: its messages are rejected')
        return level
