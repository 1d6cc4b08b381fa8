# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The ``main(args=None)`` of the stack's executables, in the Jazzy demo style, written once.

:func:`run_node` parses the executable's own options (``--help`` and any a node adds), builds
the node, spins it on the chosen executor until its ``finished`` Future (if it has one) is done
or the context shuts down, and always destroys the node and shuts rclpy down. ``--help`` is
built by :func:`help_text` from the node's parameter dataclass and its topic constants, so it
cannot drift from what the node declares.
"""

import argparse
from pathlib import Path
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.task import Future
from rclpy.utilities import remove_ros_args

from mission_common.node_params import usage_lines

#: Exit code of a node that cannot start (bad parameters, mission, policy or database).
EXIT_STARTUP = 2
#: The rclpy executors an executable can run on (``--executor``).
EXECUTORS = ('events', 'single')
ROS_ARGS_USAGE = '[--ros-args -p NAME:=VALUE --params-file FILE -r FROM:=TO ...]'
#: What rcl raises for a malformed ``--ros-args`` part (bad ``-p`` value, missing params file).
RosArgsError = rclpy_implementation.RCLInvalidROSArgsError
#: What rcl raises when it cannot start (``RosArgsError`` is one).
RclError = rclpy_implementation.RCLError


class ArgumentError(ValueError):
    """A bad command line; ``str`` is the one line to print."""


class OptionParser(argparse.ArgumentParser):
    """argparse that reports a bad option as one :class:`ArgumentError`, never exiting itself."""

    def error(self, message):
        raise ArgumentError(f'{message} (see --help)')


def ros_args_problem(exc: Exception) -> str:
    """Return rcl's message for a bad ``--ros-args`` without its source locations."""
    return str(exc).split(', at /')[0].strip()


def split_args(args, default_prog: str):
    """Split a command line into ``(argv, prog, options)``.

    ``argv`` is the whole command line (``sys.argv`` when ``args`` is None, for ``rclpy.init``),
    ``prog`` the executable's name and ``options`` the non-ROS arguments after it.

    :raises ArgumentError: malformed ROS arguments (one line naming the problem).
    """
    argv = list(sys.argv if args is None else args)
    try:
        rest = remove_ros_args(argv)
    except RosArgsError as exc:
        raise ArgumentError(ros_args_problem(exc)) from None
    has_prog = bool(rest) and not rest[0].startswith('-')
    prog = Path(rest[0]).name if has_prog else default_prog
    if prog.endswith('.py'):    # python -m <module>
        prog = default_prog
    return argv, prog, rest[1:] if has_prog else rest


def topic_lines(publishes=(), subscribes=()) -> list[str]:
    """Build the ``topics`` section of ``--help`` from :class:`~mission_common.topics.Topic` s."""
    rows = [('publishes', t) for t in publishes] + [('subscribes', t) for t in subscribes]
    width = max((len(t.shown) for _, t in rows), default=0)
    type_width = max((len(t.type_name) for _, t in rows), default=0)
    lines = ['topics (relative names):']
    for way, t in rows:
        lines.append(f'  {way:<10} {t.shown:<{width}}  {t.type_name:<{type_width}}  '
                     f'{t.qos_name}: {t.meaning}')
    return lines


def help_text(prog: str, summary: str, config_cls, *, publishes=(), subscribes=(),
              options=(), ros_args: str = ROS_ARGS_USAGE) -> str:
    """``--help`` of a node: usage, ``summary``, options, parameters and topics.

    :param options: ``(flag, meaning)`` pairs of the executable's own options.
    """
    flags = ''.join(f' [{flag}]' for flag, _ in options)
    lines = [f'usage: {prog} [--help]{flags} {ros_args}', '', summary.strip(), '']
    if options:
        width = max(len(flag) for flag, _ in options)
        lines += ['options:', *(f'  {flag:<{width}}  {text}' for flag, text in options), '']
    lines += ['parameters:', *usage_lines(config_cls), '']
    lines += topic_lines(publishes, subscribes)
    return '\n'.join(lines)


def make_executor(kind: str, context=None):
    """``events`` (rclpy.experimental.EventsExecutor) or ``single`` (SingleThreadedExecutor)."""
    if kind == 'events':
        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {kind!r}; known: {", ".join(EXECUTORS)}')


def spin_until_done(executor, future, context=None, deadline=None) -> bool:
    """Spin until ``future`` is done, the context shuts down or ``deadline`` (monotonic) passes.

    Uses ``spin_until_future_complete`` with a timeout, which every executor supports (the
    EventsExecutor's plain ``spin()`` does not return on this rclpy). Returns ``future.done()``.
    """
    context = context if context is not None else rclpy.get_default_context()
    while context.ok() and not future.done():
        timeout = 1.0 if deadline is None else min(1.0, deadline - time.monotonic())
        if timeout <= 0:
            break
        executor.spin_until_future_complete(future, timeout_sec=timeout)
    return future.done()


def option_parser(prog: str, add_options=None) -> argparse.ArgumentParser:
    """Parse the executable's own options: ``--help`` and what ``add_options(parser)`` adds."""
    parser = OptionParser(prog=prog, add_help=False)
    parser.add_argument('-h', '--help', action='store_true')
    if add_options is not None:
        add_options(parser)
    return parser


def command_line(args, default_prog: str, add_options=None):
    """Return ``(argv, prog, options)`` of a command line, or None after one line on stderr.

    ``options`` is the argparse namespace of the executable's own options (:func:`option_parser`);
    a malformed ROS argument or an unknown option is reported as ``<prog>: <problem>``.
    """
    prog = default_prog
    try:
        argv, prog, rest = split_args(args, default_prog)
        return argv, prog, option_parser(prog, add_options).parse_args(rest)
    except ArgumentError as exc:
        print(f'{prog}: {exc}', file=sys.stderr)
        return None


def run_node(default_prog: str, make_node, describe, startup_errors=(ValueError,), args=None,
             *, add_options=None, executor: str = 'single') -> int:
    """Run one node until shutdown (or its ``finished`` Future); return the exit code.

    :param make_node: ``make_node()`` builds the node; raising one of ``startup_errors`` prints
        one line ``<prog>: <reason>`` (no traceback) and returns :data:`EXIT_STARTUP`.
    :param describe: ``describe(prog)`` is the ``--help`` text (printed without rclpy.init).
    :param add_options: adds the executable's own options to the argparse parser; an option
        named ``executor`` chooses the executor (else ``executor``).
    """
    parsed = command_line(args, default_prog, add_options)
    if parsed is None:
        return EXIT_STARTUP
    argv, prog, opts = parsed
    if opts.help:
        print(describe(prog))
        return 0
    rclpy.init(args=argv)
    code = 0
    try:
        try:
            node = make_node()
        except startup_errors as exc:
            print(f'{prog}: {exc}', file=sys.stderr)
            return EXIT_STARTUP
        spinner = make_executor(getattr(opts, 'executor', executor))
        spinner.add_node(node)
        finished = getattr(node, 'finished', None) or Future()
        try:
            if spin_until_done(spinner, finished):
                code = finished.result()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            spinner.remove_node(node)
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return code
