# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""When the planner re-synchronises its task topics, and which publisher is its own (pure).

Anyone on the DDS domain may publish on any topic. Two things the planner checks about that,
once a second from the ROS graph (:mod:`mission_planner.planner_graph` lists each topic's
publishers as :class:`mission_common.graph_watch.Endpoint` s):

**Another publisher on ``allocations``.** The task server and the agents follow whatever
allocation arrived last, so a second publisher (a stale planner, a script, an adversary) stalls
the mission while every message stays well-formed. The planner's own publisher is told apart by
its endpoint gid (:func:`new_gids`), not its name: a node named ``planner`` can publish there
too. :class:`mission_common.graph_watch.PublisherWatch` says when to log and what
``/diagnostics`` shows (ERROR).

**Stale latched task data** (:class:`TaskTopicSync`). The task topics are latched: a
subscriber gets the last sample of every publisher it matches, and the planner's snapshot
(:mod:`mission_planner.snapshot`) keeps what arrived last. A second mission's task server on the
same domain leaves its task count behind when it goes away; the real task server publishes
again only when something changes, which with the planner on the wrong count (its allocations
rejected, the robots idle) may be never. So the planner re-synchronises, i.e. forgets what the
task topics delivered and subscribes them anew so that the remaining publishers' latched samples
arrive again, when a publisher of a task topic goes away, and when the latest messages of the
three topics disagree on the task count for longer than ``resync_timeout`` (adding a task makes
them disagree for a moment). While they disagree, ``/diagnostics`` says so (WARN). A publisher
is remembered when one of its samples arrives, so one that comes and goes between two graph
checks is noticed too.

Pure: the standard library only, no rclpy (an endpoint is anything with ``node`` and ``gid``).
"""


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
