# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Who may send commands: the token, the Host and Origin checks, the command rate.

The dashboard binds ``127.0.0.1`` by default. There it makes a token of its own per run and
puts it in the page it serves, so only a page it served can command (another site in the
operator's browser can post to ``127.0.0.1`` but cannot read the page: same-origin policy).
Bound anywhere else it needs a token given to it (``token`` or ``token_file``), which it never
puts in the page: the operator types it. Every command request passes :meth:`AccessGate.check`
(thread-safe, its counters read by the node for ``/diagnostics``). Pure: standard library only.
"""

from collections import Counter
import hmac
import ipaddress
import secrets
import threading

#: The header a command carries its token in.
TOKEN_HEADER = 'X-Dashboard-Token'


class AccessError(ValueError):
    """The dashboard cannot start with these settings (one line, the fix in it)."""


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address, or ``localhost``) is this machine's loopback only."""
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def resolve_token(host: str, token: str, token_file_text) -> tuple[str, bool]:
    """Return ``(token, embed)``: the token commands need, and whether the page carries it.

    :param token_file_text: the ``token_file``'s contents, or None when there is none.
    :raises AccessError: bound off loopback without a token, or an empty token file.
    """
    if token_file_text is not None:
        token = token_file_text.strip()
        if not token:
            raise AccessError('token_file is empty: put the token in it')
    if token:
        return token, False
    if not is_loopback(host):
        raise AccessError(f'host {host!r} is not loopback: commands need a token, give '
                          f'token:=... or token_file:=PATH (or bind 127.0.0.1)')
    return secrets.token_urlsafe(24), True


class AccessGate:
    """Checks a command request's token, Host and Origin and the command rate.

    :param token: the token every command must carry (:func:`resolve_token`).
    :param hosts: the ``host:port`` names the server answers to (a request naming another
        Host, as a DNS-rebinding page does, is refused); None: any (bound to every address).
    :param limiter: ``allow(key) -> bool``, a token bucket per key (the node passes
        :class:`mission_common.input_guard.RateLimiter`).
    """

    def __init__(self, token: str, hosts, limiter):
        self._token = token.encode()
        self._hosts = None if hosts is None else frozenset(hosts)
        self._limiter = limiter
        self._lock = threading.Lock()
        self._counters = Counter()

    def check(self, token, host, origin) -> tuple[int, str] | None:
        """Return ``(http status, reason)`` refusing a command, or None when it may go.

        ``reason`` is the counter name: ``wrong_host`` (421), ``cross_origin`` (403),
        ``unauthorized`` (401, no or wrong token), ``flood`` (429, over the command rate).
        """
        with self._lock:
            refusal = self._refusal(token, host, origin)
            if refusal is not None:
                self._counters[refusal[1]] += 1
            return refusal

    def _refusal(self, token, host, origin):
        if self._hosts is not None and host not in self._hosts:
            return 421, 'wrong_host'
        if origin is not None and origin.split('://', 1)[-1] != host:
            return 403, 'cross_origin'
        if not token or not hmac.compare_digest(token.encode(), self._token):
            return 401, 'unauthorized'
        if not self._limiter.allow('commands'):
            return 429, 'flood'
        return None

    def set_limiter(self, limiter) -> None:
        """Limit the command rate with ``limiter`` from now on (a parameter changed)."""
        with self._lock:
            self._limiter = limiter

    def set_hosts(self, hosts) -> None:
        """Answer to ``hosts`` from now on (the port is known once the server is bound)."""
        with self._lock:
            self._hosts = None if hosts is None else frozenset(hosts)

    def count(self, reason: str) -> None:
        """Count a request refused elsewhere (a malformed command: its reason)."""
        with self._lock:
            self._counters[reason] += 1

    def counters(self) -> dict:
        """Refused requests so far, by reason."""
        with self._lock:
            return dict(self._counters)
