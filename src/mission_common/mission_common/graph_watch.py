# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Watching the ROS graph for publishers a topic must not have (pure: no rclpy).

Anyone on the DDS domain can publish on any topic. A second publisher on ``allocations``
stalls a mission with every message looking valid, so the nodes that depend on one publisher
check the graph: they pass what ``Node.get_publishers_info_by_topic`` returns (anything with
``node_name``, ``node_namespace`` and ``endpoint_gid``) to :func:`endpoints`, keep the ones that
are not theirs with :func:`foreign_publishers`, and feed them to a :class:`PublisherWatch`, which
says when to log and what ``/diagnostics`` shows.

A publisher that died without a clean shutdown (SIGKILL) stays in the graph until its DDS
participant's lease expires, so a restarted node may briefly count twice.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class Endpoint:
    """One publisher or subscription: its node and its globally unique id."""

    node_name: str
    node_namespace: str = '/'
    gid: tuple[int, ...] = ()

    @property
    def node(self) -> str:
        """The node's fully qualified name, e.g. ``/planner`` or ``/robot1/agent``."""
        return f'{self.node_namespace.rstrip("/")}/{self.node_name}'


def endpoints(infos) -> tuple[Endpoint, ...]:
    """Return :class:`Endpoint` s of ``TopicEndpointInfo`` s (duck-typed), sorted by node."""
    return tuple(sorted((Endpoint(str(i.node_name), str(i.node_namespace),
                                  tuple(int(b) for b in i.endpoint_gid)) for i in infos),
                        key=lambda e: (e.node, e.gid)))


def foreign_publishers(publishers, own_gids=()) -> tuple[Endpoint, ...]:
    """Return the ``publishers`` whose gid is not one of ``own_gids`` (a node's own)."""
    own = {tuple(int(b) for b in gid) for gid in own_gids}
    return tuple(p for p in publishers if p.gid not in own)


def node_list(publishers) -> str:
    """Return the nodes of ``publishers`` for a log line, e.g. ``/planner, /planner``."""
    return ', '.join(p.node for p in publishers) or 'none'


@dataclass(frozen=True)
class WatchReport:
    """What a :class:`PublisherWatch` says after one look at the graph.

    :ivar ok: at most ``allowed`` publishers.
    :ivar message: for ``/diagnostics`` (empty when ok).
    :ivar log: a line to log now, or ``''``: an error when publishers appear, change or stay
        (throttled), an info line when they are gone.
    """

    ok: bool
    message: str = ''
    log: str = ''


class PublisherWatch:
    """Whether ``topic`` has more publishers than ``allowed``; when to say so in the log.

    :param topic: the topic's resolved name, for the messages.
    :param allowed: publishers that are expected (e.g. 1: the planner, as the task server sees
        ``allocations``; 0 for the foreign publishers of the planner's own topic).
    :param repeat_s: while the same publishers stay, the error is logged again this often.
    :param kind: what the messages call the publishers counted (e.g. ``foreign publishers``).
    """

    def __init__(self, topic: str, allowed: int = 1, repeat_s: float = 60.0,
                 kind: str = 'publishers'):
        self.topic = topic
        self.allowed = allowed
        self.kind = kind
        self.repeat_s = repeat_s
        self._seen = ()
        self._logged_at = None

    @property
    def ok(self) -> bool:
        return len(self._seen) <= self.allowed

    @property
    def publishers(self) -> tuple[Endpoint, ...]:
        """The publishers of the last :meth:`update`."""
        return self._seen

    def update(self, publishers, now: float) -> WatchReport:
        """Take the current ``publishers`` (:class:`Endpoint` s) at time ``now`` (seconds)."""
        publishers = tuple(sorted(publishers, key=lambda e: (e.node, e.gid)))
        was_ok, changed = self.ok, publishers != self._seen
        self._seen = publishers
        if self.ok:
            self._logged_at = None
            back = '' if was_ok else (f'{self.topic}: back to {len(publishers)} {self.kind} '
                                      f'({node_list(publishers)})')
            return WatchReport(True, log=back)
        message = (f'{len(publishers)} {self.kind} on {self.topic} (at most {self.allowed} '
                   f'expected): {node_list(publishers)}')
        due = changed or self._logged_at is None or now - self._logged_at >= self.repeat_s
        if due:
            self._logged_at = now
        return WatchReport(False, message, message if due else '')
