# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Which policy decides a fleet of ``n`` agents and ``m`` tasks, and why.

The planner resolves a policy once per task count it meets: ``policy:=greedy`` is greedy,
``policy:=<peer>`` (any of :data:`~.registry.PEER_NAMES`) that peer planner; a
``policy_file`` (loaded at startup) decides the count it was trained for; otherwise the shipped
policy of the ``encoding`` for ``n x m`` is loaded. When no shipped policy covers ``n x m`` the
learned fleet layer decides (``fleet``: the auction with local search, the best peer that fits
a live decision, plus a learned search of plan edits that is never worse; docs/learning.md),
reported as :attr:`~.DecidedBy.FLEET_NO_POLICY`; ``fallback:=greedy``
keeps the old meaning, greedy. A policy file (or a shipped one) that cannot be used is a
problem reported in one line naming the file, and greedy decides. It is fatal (the planner
stops, exit code 2) only before the mission started and without ``fallback:=greedy``;
mid-mission (a task was added) stopping would strand the robots. Pure: no rclpy.
"""

from dataclasses import dataclass
from pathlib import Path

from mission_planner.learning.policy_file import (
    DEFAULT_ENCODING,
    load_policy,
    PolicyFileError,
    shipped_policy_path,
)
from mission_planner.peers.registry import (
    ALL_PEER_NAMES,
    make_peer,
    MISSING_ORTOOLS,
    ORTOOLS,
    PEER_NAMES,
)
from mission_planner.policy.protocol import DecidedBy

#: What the ``policy`` parameter accepts.
POLICY_CHOICES = ('learned', *ALL_PEER_NAMES)
#: The peer that decides a fleet shape no learned policy covers.
NO_POLICY_PEER = 'fleet'

#: Task counts :func:`shipped_counts` looks for.
_SHIPPED_TASK_COUNTS = range(1, 10)


@dataclass(frozen=True)
class PolicyResolution:
    """The policy of one task count.

    :ivar policy: the loaded policy, or None: greedy decides, reported as ``decided_by``.
    :ivar decided_by: :attr:`DecidedBy.LEARNED` with a policy, else why greedy decides.
    :ivar description: one line for ``/diagnostics``: the policy file, ``greedy``, or
        ``greedy (<problem>)``.
    :ivar loaded: what was loaded, for the log (``policy file <path>``); empty without a policy.
    :ivar problem: why no policy decides (one line naming the file), or None.
    :ivar fatal: the planner must stop: a problem before the mission started, without
        ``fallback:=greedy``.
    """

    policy: object
    decided_by: DecidedBy
    description: str
    loaded: str = ''
    problem: str | None = None
    fatal: bool = False


def shipped_counts(n_agents: int, encoding: str) -> str:
    """Return the task counts a policy of ``encoding`` is shipped for, e.g. ``'1, 2, 3'``."""
    counts = [str(m) for m in _SHIPPED_TASK_COUNTS
              if shipped_policy_path(n_agents, m, encoding) is not None]
    return ', '.join(counts) or 'none'


def load_policy_file(policy_file: str, n_agents: int, encoding: str):
    """Load the configured ``policy_file`` for ``n_agents`` (any task count).

    :raises PolicyFileError: the file is missing, corrupt or for another fleet or encoding.
    """
    return load_policy(Path(policy_file).expanduser(), expect_agents=n_agents,
                       expect_encoding=encoding)


class PolicyResolver:
    """Which policy decides each task count of one planner (see the module docstring).

    :param n_agents: the fleet; :param policy: ``learned``, ``greedy`` or a peer's name;
    :param policy_file: a policy file ('' = the shipped ones); :param encoding: of the shipped
        policies (and expected of ``policy_file``); :param fallback: ``none`` or ``greedy``.
    :param live: peers for the planner node (:func:`~.registry.make_peer`'s ``live``).
    :raises PolicyFileError: ``policy_file`` is unusable, without ``fallback:=greedy``.
    :raises ValueError: a peer that cannot be built here (``ortools`` without its package).
    """

    def __init__(self, n_agents: int, *, policy: str = 'learned', policy_file: str = '',
                 encoding: str = DEFAULT_ENCODING, fallback: str = 'none', live: bool = False):
        if policy not in POLICY_CHOICES:
            raise ValueError(f'policy must be one of {", ".join(POLICY_CHOICES)}, got '
                             f'{policy!r}')
        self.n_agents, self.policy, self.policy_file = n_agents, policy, policy_file
        self.encoding, self.fallback, self.live = encoding, fallback, live
        #: Problems met loading ``policy_file`` at start-up (with ``fallback:=greedy``).
        self.explicit_error = ''
        self._explicit = None
        if policy == ORTOOLS and ORTOOLS not in PEER_NAMES:
            raise ValueError(MISSING_ORTOOLS)   # at start-up, in one line
        if policy == 'learned' and policy_file:
            try:
                self._explicit = load_policy_file(policy_file, n_agents, encoding)
            except PolicyFileError as exc:
                if fallback != 'greedy':
                    raise
                self.explicit_error = str(exc)
        #: Every policy built so far (the node closes them at shutdown).
        self.built = []

    @property
    def explicit(self):
        """The ``policy_file`` loaded at start-up, or None."""
        return self._explicit

    def resolve(self, n_tasks: int, *, mission_started: bool = False) -> PolicyResolution:
        """Resolve the policy for ``n_tasks`` tasks (:func:`resolve_policy`)."""
        found = resolve_policy(self.n_agents, n_tasks, policy=self.policy,
                               policy_file=self.policy_file, encoding=self.encoding,
                               fallback=self.fallback, explicit=self._explicit,
                               explicit_error=self.explicit_error,
                               mission_started=mission_started, live=self.live)
        if found.policy is not None and found.policy is not self._explicit:
            self.built.append(found.policy)
        return found

    def close(self) -> None:
        """Release what the policies built hold (a worker process of ``ortools``)."""
        for policy in self.built:
            policy.close()
        self.built.clear()


def resolve_policy(n_agents: int, n_tasks: int, *, policy: str = 'learned',
                   policy_file: str = '', encoding: str = DEFAULT_ENCODING,
                   fallback: str = 'none', explicit=None, explicit_error: str = '',
                   mission_started: bool = False, live: bool = False) -> PolicyResolution:
    """Resolve the policy for ``n_agents x n_tasks`` (the node's parameters of the same names).

    :param explicit: ``policy_file`` loaded at startup (:func:`load_policy_file`), or None.
    :param explicit_error: why it could not be loaded (with ``fallback:=greedy``).
    :param mission_started: a decision was made already (a problem is then never fatal).
    :param live: build peers for the planner node (:func:`~.registry.make_peer`).
    """
    if policy == 'greedy':
        return PolicyResolution(None, DecidedBy.GREEDY, 'greedy')
    if policy != 'learned':
        if policy not in ALL_PEER_NAMES:
            raise ValueError(f'policy must be one of {", ".join(POLICY_CHOICES)}, got '
                             f'{policy!r}')
        return PolicyResolution(make_peer(policy, live=live), DecidedBy(policy), policy,
                                loaded=f'peer planner {policy}')
    n, m = n_agents, n_tasks
    if explicit is not None:
        if explicit.n_tasks == m:
            return PolicyResolution(explicit, DecidedBy.LEARNED, policy_file,
                                    loaded=f'policy file {policy_file}')
        problem = (f'{policy_file}: policy is for {explicit.n_agents} agents x '
                   f'{explicit.n_tasks} tasks, the mission has {n} agents x {m} tasks')
    elif policy_file:
        problem = explicit_error or f'{policy_file}: unusable'
    else:
        path = shipped_policy_path(n, m, encoding)
        if path is None:
            counts = shipped_counts(n, encoding)
            offered = (f'no {encoding} policy is shipped for {n} agents' if counts == 'none'
                       else f'shipped {encoding} policies for {n} agents: {counts} tasks')
            uncovered = f'no Q-table policy covers {n} agents x {m} tasks ({offered})'
            if fallback != 'greedy':
                return PolicyResolution(
                    make_peer(NO_POLICY_PEER, live=live), DecidedBy.FLEET_NO_POLICY,
                    f'{NO_POLICY_PEER} ({uncovered}; set policy_file to use one)',
                    loaded=f'learned fleet layer {NO_POLICY_PEER}: {uncovered}')
            problem = f'{uncovered}; set policy_file to use one'
        else:
            try:
                shipped = load_policy(path, expect_agents=n, expect_tasks=m,
                                      expect_encoding=encoding)
            except PolicyFileError as exc:
                problem = str(exc)
            else:
                return PolicyResolution(shipped, DecidedBy.LEARNED, str(path),
                                        loaded=f'shipped policy {path.name}')
    return PolicyResolution(None, DecidedBy.GREEDY_NO_POLICY, f'greedy ({problem})',
                            problem=problem,
                            fatal=fallback != 'greedy' and not mission_started)
