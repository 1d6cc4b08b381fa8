# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Rejecting bad input without losing state: per-reason counters, throttled logs, diagnostics.

Used by every node of the stack. A node wraps each message conversion in :meth:`InputGuard.check`;
a rejected message is counted, logged at most once per ``throttle_sec`` per reason, and dropped,
so the node keeps its last good state.
"""

from collections import Counter
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from mission_common.messages import RejectedInput


class InputGuard:
    """Per-reason counters of rejected input, with throttled warnings."""

    def __init__(self, logger, throttle_sec: float = 5.0, clock=time.monotonic):
        self._logger = logger
        self._throttle_sec = throttle_sec
        self._clock = clock
        self._last_log = {}
        self.rejected = Counter()

    def reject(self, topic: str, reason: str, detail: str = '') -> None:
        key = f'{topic}:{reason}'
        self.rejected[key] += 1
        now = self._clock()
        if now - self._last_log.get(key, -float('inf')) >= self._throttle_sec:
            self._last_log[key] = now
            self._logger.warning(
                f'rejected {topic}: {reason}{" (" + detail + ")" if detail else ""}; '
                f'{self.rejected[key]} so far, keeping last good state')

    def check(self, topic: str, convert, *args, **kwargs):
        """Return ``convert(*args, **kwargs)``, or None after counting a :class:`RejectedInput`."""
        try:
            return convert(*args, **kwargs)
        except RejectedInput as exc:
            self.reject(topic, exc.reason, exc.detail)
            return None

    def admit(self, topic: str, limiter: 'RateLimiter') -> bool:
        """Whether a message on ``topic`` is within ``limiter``'s rate; else count a flood."""
        if limiter.allow(topic):
            return True
        self.reject(topic, 'flood')
        return False

    def annotate(self, status: DiagnosticStatus) -> DiagnosticStatus:
        """Add the rejection counters to ``status``; any rejection makes it at least WARN."""
        status.values += self.key_values()
        if self.total:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += f'{"; " if status.message else ""}{self.total} inputs rejected'
        return status

    @property
    def total(self) -> int:
        return sum(self.rejected.values())

    def key_values(self) -> list[KeyValue]:
        values = [KeyValue(key='inputs_rejected', value=str(self.total))]
        values += [KeyValue(key=f'rejected/{k}', value=str(v))
                   for k, v in sorted(self.rejected.items())]
        return values


class RateLimiter:
    """Token bucket per key: at most ``rate_hz`` messages per second, bursts up to ``burst``."""

    def __init__(self, rate_hz: float, burst: float, clock=time.monotonic):
        self._rate = rate_hz
        # A bucket smaller than one message would never let one through (a rate below 1 Hz).
        self._burst = max(float(burst), 1.0)
        self._clock = clock
        self._tokens = {}

    def allow(self, key) -> bool:
        now = self._clock()
        tokens, last = self._tokens.get(key, (self._burst, now))
        # Asked for every message of every topic: plain comparisons, no builtin calls.
        tokens += (now - last) * self._rate
        if tokens > self._burst:
            tokens = self._burst
        if tokens >= 1.0:
            self._tokens[key] = (tokens - 1.0, now)
            return True
        self._tokens[key] = (tokens, now)
        return False


def diagnostic_status(name: str, hardware_id: str, values, *, level=DiagnosticStatus.OK,
                      message: str = 'ok') -> DiagnosticStatus:
    """Build a DiagnosticStatus with ``values`` given as KeyValues or a mapping."""
    status = DiagnosticStatus(name=name, hardware_id=hardware_id, level=level, message=message)
    if isinstance(values, dict):
        values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    status.values = list(values)
    return status


def diagnostic_array(stamp, *statuses: DiagnosticStatus) -> DiagnosticArray:
    """Build a ``/diagnostics`` message holding ``statuses``."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg
