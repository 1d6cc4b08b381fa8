# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's human-guided reward: a :class:`~.reward.GuidedAdapter` composed into the core.

The planner core (:class:`~mission_planner.core.planner_core.PlannerCore`, built with a
:class:`GuidedLearning`) mirrors ``operator/state`` and asks :meth:`GuidedLearning.learn` with
every new state before it adopts it. A new pin ``[i, k]`` whose agent the planner's last
decision had elsewhere is an override: the adapter learns the preference term from it and, when
the last decision was the learned policy's own (every agent available, no pin in force), updates
that state's Q values with the human reward; a new forbid is a lesson with a loser only, and an
allow of that pair takes back what its forbids taught the preference term. The core adds the
preference term to every policy's costs (:meth:`GuidedLearning.adjust_costs`), and the updated
Q table :meth:`~GuidedLearning.learn` returns replaces the policy of its task count (the core is
the one writer of its policy table).
:meth:`GuidedLearning.save` writes every adapted learned policy as a new versioned file
(:func:`~mission_planner.learning.policy_file.save_versioned`), on ``operator/save_policy`` and at
shutdown, only when something was learned since the last save (a request otherwise is refused
and counted), keeping the newest :data:`MAX_GUIDED_VERSIONS` of a base. Pure: numpy only.
"""

import os
from pathlib import Path

import numpy as np

from mission_planner.guided.reward import GuidedAdapter, GuidedParams, is_learned
from mission_planner.learning.policy_file import PolicyFileError, save_versioned
from mission_planner.policy.protocol import DecidedBy

#: Saves of the adapted policy a second (``operator/save_policy``): more are refused as a flood.
SAVE_RATE = 1.0
#: Versioned files of one base kept in the directory: a save removes the older ones.
MAX_GUIDED_VERSIONS = 10


def default_policy_dir(environ=None) -> Path:
    """Return where guided policies go by default: ``$ROS_HOME/mission_planner/policies``.

    ``ROS_HOME`` defaults to ``~/.ros`` (where ROS keeps its logs).
    """
    env = os.environ if environ is None else environ
    home = env.get('ROS_HOME') or os.path.join('~', '.ros')
    return Path(home).expanduser() / 'mission_planner' / 'policies'


class GuidedLearning:
    """The human-guided reward of one planner (module docstring).

    :param agent_names: the agents, in the core's order; :param world_size: side of the world
        (task poses' units).
    :param directory: where versioned policies are written ('' = :func:`default_policy_dir`).
    :param enabled: learn and apply the preference term (the ``guided_learning`` parameter).
    """

    def __init__(self, agent_names, world_size: float, directory: str = '',
                 enabled: bool = True, params: GuidedParams = GuidedParams()):
        self.agent_names = tuple(agent_names)
        self.adapter = GuidedAdapter(len(self.agent_names), world_size, params)
        self.set_directory(directory)
        self.enabled = bool(enabled)
        self.dirty = False
        self.saves = 0
        self.requests = 0
        self.refusals = 0
        self.last_saved = ''

    def set_world(self, bounds) -> None:
        """Let the preference's regions tile ``bounds`` (a map's rectangle) from now on."""
        self.adapter.preference.bounds = bounds

    def set_directory(self, directory: str) -> None:
        """Write versioned policies to ``directory`` ('' = :func:`default_policy_dir`)."""
        self.directory = Path(directory).expanduser() if directory else default_policy_dir()

    def configure(self, enabled: bool, directory: str) -> None:
        """Follow the node's ``guided_learning`` and ``guided_policy_dir`` parameters."""
        self.enabled = bool(enabled)
        self.set_directory(directory)

    # -- what the core asks ------------------------------------------------------------------

    def adjust_costs(self, costs, snapshot):
        """Return the policy's costs (unit-square) with the learned preference term."""
        if not self.enabled:
            return costs
        return self.adapter.costs(costs, snapshot.xy, snapshot.done)

    def adopt(self, policy) -> None:
        """Adapt ``policy`` from now on: the core decides its task count with it."""
        self.adapter.adopt(policy)

    # -- the operator ------------------------------------------------------------------------

    def learn(self, old, state, snap, last) -> tuple[list[str], object]:
        """Learn from ``state`` (validated) against ``old``, the core's current one.

        :param snap: the core's task snapshot (None before one); :param last: its last
            :class:`~mission_planner.core.settings.Decision` (None before one).
        :returns: ``(log lines, the adapted policy of the snapshot's task count or None)``.
        """
        n = len(self.agent_names)
        if not self.enabled or snap is None or last is None or len(last.alloc) != n:
            return [], None
        m = snap.n_tasks
        if int(last.alloc.max(initial=-1)) >= m:   # decided for another task count
            return [], None
        inputs = self._free_inputs(last, m)
        names = self.agent_names
        before = self.adapter.q_updates
        lines = []
        # The planner's own choices: a pinned agent's task was the operator's.
        planner = last.alloc if last.pinned is None else np.where(last.pinned >= 0, -1,
                                                                  last.alloc)
        alloc = planner.tolist()
        for i, k in sorted(state.pins.items()):
            if old.pins.get(i) == k or not 0 <= k < m:
                continue
            if self.adapter.override(planner, i, k, snap.xy, inputs=inputs):
                lines.append(f'guided: override {names[i]} -> task {k} (the planner had '
                             f'{names[i]} on {_task(alloc[i])}); learned from it')
        for i, k in sorted(state.forbidden - old.forbidden):
            if 0 <= k < m:
                self.adapter.forbid(planner, i, k, snap.xy, inputs=inputs)
                lines.append(f'guided: forbid {names[i]} task {k}; learned from it')
        for i, k in sorted(old.forbidden - state.forbidden):
            if self.adapter.allow(i, k):
                lines.append(f'guided: allow {names[i]} task {k}; what its forbids taught '
                             f'is undone')
        if lines:
            self.dirty = True
        return lines, self.adapter.policy(m) if self.adapter.q_updates != before else None

    @staticmethod
    def _free_inputs(last, m: int):
        """Return the last decision's inputs if the learned policy made it freely, else None."""
        inputs = last.inputs
        if (inputs is None or last.pinned is not None or last.decided_by != DecidedBy.LEARNED
                or not is_learned(last.policy) or last.policy.n_tasks != m
                or not inputs.available.all()):
            return None
        return inputs.alloc, inputs.costs, inputs.done

    # -- versioned policy files --------------------------------------------------------------

    def save(self, reason: str) -> tuple[list[Path], str]:
        """Write every adapted learned policy as a new versioned file; ``(paths, log line)``.

        ``reason`` ``shutdown`` writes only when something was learned since the last save.
        """
        if reason == 'shutdown' and not self.dirty:
            return [], ''
        self.requests += reason != 'shutdown'
        if not self.dirty:
            # A request (anyone may send one, at any rate) writes only what is new.
            self.refusals += 1
            self.last_saved = 'nothing to save: nothing learned since the last save'
            return [], f'guided policy not saved ({reason}): {self.last_saved}'
        policies = self.adapter.policies()
        if not policies:
            self.last_saved = 'nothing to save: no learned policy decides'
            return [], f'guided policy not saved ({reason}): {self.last_saved}'
        paths = []
        try:
            for m in sorted(policies):
                paths.append(save_versioned(self.directory, policies[m], self.adapter.to_dict(),
                                            keep=MAX_GUIDED_VERSIONS))
        except (OSError, PolicyFileError) as exc:
            self.last_saved = f'failed: {exc}'
            return paths, f'guided policy not saved ({reason}): {exc}'
        self.dirty = False
        self.saves += 1
        self.last_saved = ' '.join(str(p) for p in paths)
        return paths, f'guided policy saved ({reason}): {self.last_saved}'

    def stats(self) -> dict:
        """Plain values for ``/diagnostics``."""
        effective = self.adapter.preference.effective()
        names = self.agent_names
        pref = ' '.join(f'{names[i]}@{f}={w[i]:.2f}' for f, w in sorted(effective.items())
                        for i in range(len(names)) if w[i] > 0)
        return {'guided_learning': self.enabled, 'guided_overrides': self.adapter.overrides,
                'guided_forbids': self.adapter.forbids,
                'guided_q_updates': self.adapter.q_updates, 'guided_preference': pref,
                'guided_saves': self.saves, 'guided_save_requests': self.requests,
                'guided_save_refusals': self.refusals,
                'guided_last_saved': self.last_saved}


def _task(j: int) -> str:
    return 'no task' if j < 0 else f'task {j}'
