# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node's human-guided reward: the ROS side of :mod:`.guided_learning`.

:class:`GuidedPlanner` owns the ``operator/save_policy`` subscription (``std_msgs/Empty``: write
the adapted policy as a new versioned file, at most one save per second, more are rejected as
``flood``), logs what each operator state taught, and saves at shutdown. The planner node calls
:meth:`GuidedPlanner.adopt` for every policy it resolves, :meth:`GuidedPlanner.on_operator`
before the core adopts a new operator state, and :meth:`GuidedPlanner.shutdown` when it is
destroyed.
"""

from mission_common.input_guard import RateLimiter
from mission_common.topics import SAVE_POLICY
from mission_planner.guided_learning import GuidedLearning

#: Saves per second the planner accepts on ``operator/save_policy`` (each writes a file).
SAVE_RATE = 1.0


class GuidedPlanner:
    """The guided learning of one planner node.

    :param node: the planner node; :param core: its core; :param cfg: its
        :class:`~mission_planner.planner_params.PlannerParams`; :param guard: its input guard.
    """

    def __init__(self, node, core, cfg, guard):
        self._log = node.get_logger()
        self._guard = guard
        self._limiter = RateLimiter(SAVE_RATE, 1.0)
        self.learning = GuidedLearning(core, cfg.world_size, cfg.guided_policy_dir,
                                       cfg.guided_learning)
        self._sub = node.create_subscription(SAVE_POLICY.msg_type, SAVE_POLICY.name,
                                             self._on_save, SAVE_POLICY.qos)

    def adopt(self, n_tasks: int, policy) -> None:
        self.learning.adopt(n_tasks, policy)

    def configure(self, cfg) -> None:
        """Follow a parameter change (``guided_learning``, ``guided_policy_dir``)."""
        self.learning.enabled = bool(cfg.guided_learning)
        self.learning.set_directory(cfg.guided_policy_dir)

    def on_operator(self, state) -> None:
        for line in self.learning.on_operator(state):
            self._log.info(line)

    def stats(self) -> dict:
        return self.learning.stats()

    def save(self, reason: str) -> list:
        paths, line = self.learning.save(reason)
        if line:
            (self._log.info if paths else self._log.warning)(line)
        return paths

    def shutdown(self) -> None:
        """Write what was learned since the last save (never over a shipped policy)."""
        self.save('shutdown')

    def _on_save(self, msg) -> None:
        if self._guard.admit(SAVE_POLICY.name, self._limiter):
            self.save('request')
