# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Stop signals (SIGINT, SIGTERM, SIGHUP) as a request to stop, installed before anything else.

Standard library only, so an executable's entry point (each package's ``entry_points``)
installs :class:`StopSignals` before it imports rclpy and the node (which takes a while): a
signal at any moment of start-up is recorded, never lost (an inherited SIG_IGN is replaced)
and never a ``KeyboardInterrupt`` traceback or a silent exit 143 / 129; the executable then
stops as soon as it can, with its summary. Before the entry point runs, only the interpreter
itself is starting.
"""

import importlib
import signal
import threading


class StopSignals:
    """SIGINT, SIGTERM and SIGHUP as a request to stop, while in a ``with`` block.

    The handlers are installed explicitly, so an inherited SIG_IGN (``cmd &`` in a script) is
    replaced; they only record the signal (no lock, no rclpy call: a handler may run between
    any two bytecodes of the main thread). Leaving the block restores the previous handlers,
    unless a signal came: the process is then on its way out and ignores any further one
    (SIG_IGN, which interpreter finalisation keeps). Outside the main thread it installs
    nothing (Python allows handlers only there).

    :ivar received: the signal numbers received, in order.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self):
        self.received = []
        self._previous = {}

    @property
    def requested(self) -> bool:
        return bool(self.received)

    @property
    def name(self) -> str:
        """The first signal's name (``SIGINT``), or '' if none came."""
        return signal.Signals(self.received[0]).name if self.received else ''

    def _record(self, signum, frame):
        self.received.append(signum)

    def __enter__(self) -> 'StopSignals':
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._record)
        return self

    def __exit__(self, *exc_info) -> None:
        for signum, previous in self._previous.items():
            if self.requested:
                previous = signal.SIG_IGN
            signal.signal(signum, signal.SIG_DFL if previous is None else previous)
        self._previous = {}


def run_main(module: str, args=None) -> int:
    """Return ``module.main(args, stop=...)``, the handlers installed before it is imported.

    What each executable's entry point runs: ``module`` is its node's module (rclpy and the node
    are imported inside the ``with`` block, so a signal while they load is recorded).
    """
    with StopSignals() as stop:
        return importlib.import_module(module).main(args, stop=stop)
