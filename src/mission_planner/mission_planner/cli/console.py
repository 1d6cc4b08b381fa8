# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The ``mission-planner`` console script: the pure CLI (:mod:`.commands`) plus ``op``.

``op`` talks to the running mission over ROS (:mod:`mission_planner.cli.operator`); every other
subcommand is pure and runs where ROS cannot even be imported.
"""

import sys

from mission_planner.cli import commands


def main(argv=None) -> int:
    """Run ``mission-planner`` with ``argv`` (default ``sys.argv[1:]``)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ['op']:
        # Deferred: rclpy loads only for the one subcommand that needs it.
        from mission_planner.cli import operator

        return operator.main(argv[1:])
    return commands.main(argv)


if __name__ == '__main__':
    sys.exit(main())
