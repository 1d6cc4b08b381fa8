"""The ``main(args=None)`` of the stack's executables, in the Jazzy demo style, written once."""

from pathlib import Path
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

#: Exit code of a node that cannot start (bad parameters, mission, policy or database).
EXIT_STARTUP = 2


def setup_or_destroy(node, setup) -> None:
    """Run ``setup()`` for a just-created node; if it raises, destroy the node and re-raise.

    A node whose parameters or inputs are bad must not stay half-built in its context.
    """
    try:
        setup()
    except BaseException:
        node.destroy_node()
        raise


def split_args(args, default_prog: str):
    """Split a command line into ``(argv, prog, options)``.

    ``argv`` is the whole command line (``sys.argv`` when ``args`` is None, for ``rclpy.init``),
    ``prog`` the executable's name and ``options`` the non-ROS arguments after it.
    """
    argv = list(sys.argv if args is None else args)
    rest = remove_ros_args(argv)
    has_prog = bool(rest) and not rest[0].startswith('-')
    prog = Path(rest[0]).name if has_prog else default_prog
    if prog.endswith('.py'):    # python -m <module>
        prog = default_prog
    return argv, prog, rest[1:] if has_prog else rest


def run_node(default_prog: str, make_node, usage, startup_errors=(ValueError,), args=None):
    """Run one node until shutdown; ``--help`` prints ``usage(prog)`` without ``rclpy.init``.

    :param make_node: builds the node; raising one of ``startup_errors`` prints one line
        ``<prog>: <reason>`` (no traceback) and returns :data:`EXIT_STARTUP`.
    """
    argv, prog, options = split_args(args, default_prog)
    if '-h' in options or '--help' in options:
        print(usage(prog))
        return 0
    rclpy.init(args=argv)
    try:
        try:
            node = make_node()
        except startup_errors as exc:
            print(f'{prog}: {exc}', file=sys.stderr)
            return EXIT_STARTUP
        try:
            rclpy.spin(node)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0
