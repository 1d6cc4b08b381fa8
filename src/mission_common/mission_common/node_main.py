# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The ``main(args=None)`` of the stack's executables, in the Jazzy demo style, written once.

:func:`run_node` parses the executable's own options (``--help`` and any a node adds), builds
the node, spins it on the chosen executor until its ``finished`` Future (if it has one) is done,
a stop signal comes or the context shuts down, and always destroys the node and shuts rclpy
down. ``--help`` is built by :func:`help_text` from the node's parameter dataclass and its topic
constants, so it cannot drift from what the node declares. The one-process ``mission`` uses the
same pieces: :func:`parse_command_line`, :class:`StopSignals`, :func:`init_without_signals`,
:func:`spin_until_done` and :func:`empty_list_overrides`.

**Signals.** SIGINT, SIGTERM and SIGHUP, once or repeated, at any moment (start-up included:
the entry points install :class:`~mission_common.stop_signals.StopSignals` before they import
the node), end every executable with exit code 0, its summary line and no traceback. rclpy's
own handlers (what ``rclpy.init`` installs by default) shut the context down from the signal
handler while the node still runs, so a timer's publish can fail ("publisher's
context is invalid"), and chain to Python's handler, so a second signal raises
``KeyboardInterrupt`` wherever the process is (inside ``destroy_node()``; inside a callback of
the C++ EventsExecutor, which aborts). Here rclpy installs none; :class:`StopSignals` only
records a signal, the spin loop sees it within :data:`STOP_LATENCY` (one that came while the
node was being built: at once), and the node is then torn down in order (executor, node,
context) with further signals absorbed.
"""

import argparse
import contextlib
from dataclasses import dataclass
from pathlib import Path
import re
import sys
import time

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rclpy.utilities import remove_ros_args

from mission_common.node_params import usage_lines
from mission_common.stop_signals import StopSignals

#: Exit code of a node that cannot start (bad parameters, mission, policy or database).
EXIT_STARTUP = 2
#: The rclpy executors an executable can run on (``--executor``).
EXECUTORS = ('events', 'single')
ROS_ARGS_USAGE = '[--ros-args -p NAME:=VALUE --params-file FILE -r FROM:=TO ...]'
#: What rcl raises for a malformed ``--ros-args`` part (bad ``-p`` value, missing params file).
RosArgsError = rclpy_implementation.RCLInvalidROSArgsError
#: What rcl raises when it cannot start (``RosArgsError`` is one).
RclError = rclpy_implementation.RCLError
#: Longest time (s) a spin loop runs on after a stop signal: a Python signal handler runs only
#: between two waits of the executor, so every wait is at most this long.
STOP_LATENCY = 0.1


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


def spin_until_done(executor, future, context=None, deadline=None, stop=None) -> bool:
    """Spin until ``future`` is done, ``stop`` or a deadline comes; return ``future.done()``.

    Also stops when the context shuts down; ``deadline`` is ``time.monotonic()`` based. Each
    wait lasts at most :data:`STOP_LATENCY`. A Python executor spins one callback at a time (its
    ``spin_until_future_complete`` adds a done callback to the future at every call); the
    EventsExecutor spins until the future completes (its plain ``spin()`` does not return on
    this rclpy; it removes its done callback again).

    :param stop: a :class:`StopSignals` (or anything with ``requested``), or None.
    """
    context = context if context is not None else rclpy.get_default_context()
    one_callback = isinstance(executor, Executor)
    while context.ok() and not future.done() and not (stop is not None and stop.requested):
        timeout = STOP_LATENCY
        if deadline is not None:
            timeout = min(timeout, deadline - time.monotonic())
            if timeout <= 0:
                break
        if one_callback:
            executor.spin_once(timeout_sec=timeout)
        else:
            executor.spin_until_future_complete(future, timeout_sec=timeout)
    return future.done()


def init_without_signals(args, context=None) -> None:
    """``rclpy.init`` installing no signal handler of rclpy's (:class:`StopSignals` has them)."""
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)


#: ``-p [node:]name:=[]`` (rcl's syntax; spaces inside the brackets allowed).
_EMPTY_LIST = re.compile(r'^(?:(?P<node>[^:=]+):)?(?P<name>[A-Za-z_][\w.]*):=\[\s*\]$')


def empty_list_overrides(argv, node_name: str) -> list:
    """Return the ``-p NAME:=[]`` of ``argv``'s ROS arguments for ``node_name`` as overrides.

    rcl gives such a value no type, and when a params file earlier on the command line sets
    the same parameter, rcl keeps the file's value: the command line would lose against the
    documented rule. Passed as ``parameter_overrides``, each is an unset parameter, which
    :mod:`mission_common.node_params` reads as the empty list (and a node that requires a value,
    as ``agents`` does, refuses with one line). ``-p node:NAME:=[]`` counts for ``node_name``
    only.
    """
    names, in_ros_args, args = [], False, list(argv)
    for k, arg in enumerate(args):
        if arg == '--ros-args':
            in_ros_args = True
        elif arg == '--':
            in_ros_args = False
        elif in_ros_args and arg in ('-p', '--param') and k + 1 < len(args):
            match = _EMPTY_LIST.match(args[k + 1])
            node = match and match.group('node')
            if match and (not node or node.lstrip('/').split('/')[-1] == node_name):
                names.append(match.group('name'))
    return [Parameter(name) for name in dict.fromkeys(names)]


def option_parser(prog: str, add_options=None) -> argparse.ArgumentParser:
    """Parse the executable's own options: ``--help`` and what ``add_options(parser)`` adds."""
    parser = OptionParser(prog=prog, add_help=False)
    parser.add_argument('-h', '--help', action='store_true')
    if add_options is not None:
        add_options(parser)
    return parser


@dataclass(frozen=True)
class CommandLine:
    """A parsed command line (:func:`parse_command_line`).

    :ivar argv: the whole command line (for ``rclpy.init``); :ivar prog: the executable's name;
        :ivar options: the argparse namespace of its own options.
    """

    argv: list
    prog: str
    options: argparse.Namespace

    @property
    def ros_args(self) -> list:
        """The command line from the first ``--ros-args`` on ([] if there is none)."""
        return self.argv[self.argv.index('--ros-args'):] if '--ros-args' in self.argv else []


def parse_command_line(args, default_prog: str, describe, add_options=None):
    """Parse an executable's command line: a :class:`CommandLine`, or the exit code when done.

    ``--help`` prints ``describe(prog)`` (no ROS needed) and gives 0; a malformed ROS argument
    or an unknown option prints one line ``<prog>: <problem>`` on stderr and gives
    :data:`EXIT_STARTUP`. The executable's own options are ``--help`` and what
    ``add_options(parser)`` adds.
    """
    prog = default_prog
    try:
        argv, prog, rest = split_args(args, default_prog)
        options = option_parser(prog, add_options).parse_args(rest)
    except ArgumentError as exc:
        print(f'{prog}: {exc}', file=sys.stderr)
        return EXIT_STARTUP
    if options.help:
        print(describe(prog))
        return 0
    return CommandLine(argv, prog, options)


def run_node(default_prog: str, make_node, describe, startup_errors=(ValueError,), args=None,
             *, add_options=None, executor: str = 'single', stop=None) -> int:
    """Run one node until shutdown, a stop signal or its ``finished`` Future; return the exit code.

    :param make_node: ``make_node(**kwargs)`` builds the node (``parameter_overrides`` when the
        command line empties a list, :func:`empty_list_overrides`); raising one of
        ``startup_errors`` prints one line ``<prog>: <reason>`` (no traceback) and returns
        :data:`EXIT_STARTUP`.
    :param describe: ``describe(prog)`` is the ``--help`` text (printed without rclpy.init).
    :param add_options: adds the executable's own options to the argparse parser; an option
        named ``executor`` chooses the executor (else ``executor``).
    :param stop: the entry point's :class:`StopSignals`, installed before the node's module was
        imported (None: installed here).
    :returns: 0 after SIGINT / SIGTERM / SIGHUP (``<prog>: stopped by <signal>`` printed) or a
        plain shutdown, else the ``finished`` result.
    """
    with contextlib.nullcontext(stop) if stop is not None else StopSignals() as stop:
        parsed = parse_command_line(args, default_prog, describe, add_options)
        if not isinstance(parsed, CommandLine):
            return parsed
        code = _run_parsed(parsed, default_prog, make_node, startup_errors, executor, stop)
        if stop.requested and code == 0:
            print(f'{parsed.prog}: stopped by {stop.name}', flush=True)
        return code


def _run_parsed(parsed, default_prog, make_node, startup_errors, executor, stop) -> int:
    if stop.requested:
        return 0    # before anything started
    code = 0
    init_without_signals(parsed.argv)
    try:
        overrides = empty_list_overrides(parsed.argv, default_prog)
        try:
            node = make_node(**({'parameter_overrides': overrides} if overrides else {}))
        except startup_errors as exc:
            print(f'{parsed.prog}: {exc}', file=sys.stderr)
            return EXIT_STARTUP
        spinner = make_executor(getattr(parsed.options, 'executor', executor))
        spinner.add_node(node)
        finished = getattr(node, 'finished', None) or Future()
        try:
            if spin_until_done(spinner, finished, stop=stop):
                code = finished.result()
        except ExternalShutdownException:
            pass
        finally:
            # The executor first: no callback runs (or is registered) once the node goes.
            spinner.shutdown()
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return code
