# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Test support shared by every package's tests: the environment, ROS fixtures and helpers.

A package's ``test/conftest.py`` (and the repository's ``tests/conftest.py``) imports the
fixtures and :func:`pytest_configure` from here and calls :func:`set_test_environment` at import
time, before any test module imports rclpy or matplotlib: this module is the one place where the
test environment is set. It imports rclpy only inside the functions that need it, so importing it
sets nothing up.

Fixtures: :func:`ros_context`, :func:`executor`, :func:`spawn`, :func:`make_node`. Helpers:
:func:`wait_for_message`, :func:`spin_until`, :func:`spin_for`, :func:`send_until_counted`,
:func:`overrides`, :func:`child_env`, :func:`shadowed_node_attributes` and :data:`NODE_MODULES`;
for child processes: :func:`stop_processes`, :func:`send_signals`, :func:`wait_for_text`.
"""

import importlib.util
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

from mission_common.maps import FREE, GridMap, OCCUPIED
from mission_common.package_checks import CheckUnavailable

#: What a conftest takes with ``from mission_common.testing import *``: fixtures and the hook.
__all__ = ['executor', 'make_node', 'pytest_collection_modifyitems', 'pytest_configure',
           'ros_context', 'spawn']
#: The stack's packages, below-first.
PACKAGES = ('mission_common', 'task_server', 'agent_sim', 'mission_planner', 'mission_dashboard')
#: Module of each node executable (``python -m <module>`` in a child process).
NODE_MODULES = {'task_server': 'task_server.task_server_node', 'agent': 'agent_sim.agent_node',
                'planner': 'mission_planner.node.planner_node'}
#: The markers the stack's tests use (registered by :func:`pytest_configure`).
MARKERS = {
    'slow': 'takes more than a few seconds (deselect with -m "not slow")',
    'multiprocess': 'starts ROS nodes in other processes',
    'linter': 'a package check: style, docstrings, copyright, package.xml (-m "not linter")',
    'ros': 'uses an rclpy context (set on every test that asks for ros_context, directly or not)',
}


def set_test_environment(environ=None):
    """Set the variables every test process (and its children) runs with.

    DDS discovery stays on this machine; a ROS_DOMAIN_ID of its own (1..100, from the process
    id) unless one is set, so that parallel runs do not see each other's nodes; ``sys.prefix``
    on AMENT_PREFIX_PATH (the ROS wheels do not set it: they and ``make install`` put the
    packages there), after any prefix already there (a colcon workspace's come first); the Agg
    matplotlib backend; a ROS_HOME of its own (a new temporary folder) unless one is set, so the
    files nodes write there (logs, the planner's guided policies) never land in the user's.

    :param environ: the mapping to update (default ``os.environ``).
    """
    env = os.environ if environ is None else environ
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    if not env.get('ROS_DOMAIN_ID'):
        env['ROS_DOMAIN_ID'] = str(os.getpid() % 100 + 1)
    prefixes = [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if not any(os.path.realpath(p) == os.path.realpath(sys.prefix) for p in prefixes):
        env['AMENT_PREFIX_PATH'] = os.pathsep.join([*prefixes, sys.prefix])
    env['MPLBACKEND'] = 'Agg'
    if not env.get('ROS_HOME'):
        env['ROS_HOME'] = tempfile.mkdtemp(prefix='mission-ros-home-')


def pytest_configure(config):
    """Register :data:`MARKERS` (also where no pytest configuration file is read, as in colcon)."""
    known = {line.split(':')[0].strip() for line in config.getini('markers')}
    for name, text in MARKERS.items():
        if name not in known:
            config.addinivalue_line('markers', f'{name}: {text}')


def pytest_collection_modifyitems(config, items):
    """Mark every test that uses an rclpy context ``ros``: ``-m "not ros"`` keeps the pure ones."""
    for item in items:
        if isinstance(item, pytest.Function) and 'ros_context' in item.fixturenames:
            item.add_marker('ros')


# -- fixtures ---------------------------------------------------------------------------------

@pytest.fixture
def ros_context():
    """Yield a private, initialised rclpy Context; shut it down afterwards."""
    # rclpy here, not at the top: importing this module sets nothing up.
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def executor(ros_context):
    """Yield a SingleThreadedExecutor bound to `ros_context`; shut it down afterwards."""
    # rclpy here, not at the top: importing this module sets nothing up.
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    try:
        yield ex
    finally:
        ex.shutdown(timeout_sec=5.0)


@pytest.fixture
def spawn(ros_context, executor):
    """Return a factory of nodes of a given class in the test context.

    ``spawn(cls, **kwargs)`` makes a node of class ``cls``. Each node is added to
    ``executor`` and destroyed at teardown; ``spawn.stop(node)`` destroys one earlier (a node
    that goes away mid-test).
    """
    nodes = []

    def factory(cls, **kwargs):
        node = cls(context=ros_context, **kwargs)
        nodes.append(node)
        executor.add_node(node)
        return node

    def stop(node):
        nodes.remove(node)
        executor.remove_node(node)
        node.destroy_node()

    factory.stop = stop
    try:
        yield factory
    finally:
        for node in reversed(nodes):
            executor.remove_node(node)
            node.destroy_node()


@pytest.fixture
def make_node(spawn):
    """Return a factory of plain nodes in `ros_context`.

    ``make_node(name, **kwargs)`` makes a plain rclpy Node. Each node is added to `executor`
    and destroyed at teardown (see `spawn`).
    """
    # rclpy here, not at the top: importing this module sets nothing up.
    from rclpy.node import Node

    return lambda name, **kwargs: spawn(Node, node_name=name, **kwargs)


# -- helpers ----------------------------------------------------------------------------------

def child_env():
    """Return the test environment for a child process that imports what this one imports.

    The folders this process imports the stack's packages from (the source tree under
    ``make test``, the install space or the package's source folder under ``colcon test``) go
    first on PYTHONPATH.
    """
    paths = []
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.submodule_search_locations:
            root = str(Path(list(spec.submodule_search_locations)[0]).parent)
            if root not in paths:
                paths.append(root)
    paths += [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(paths), PYTHONUNBUFFERED='1')


def stop_processes(procs, timeout_sec=5.0, signum=signal.SIGINT) -> list:
    """Stop child processes (``subprocess.Popen``); return their exit codes, in order.

    ``signum`` (SIGINT: a clean exit leaves no stale DDS endpoints) goes to each one still
    running, then each is waited for up to ``timeout_sec`` and SIGKILLed if it has not exited.
    """
    procs = list(procs)
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signum)
    for proc in procs:
        try:
            proc.wait(timeout=timeout_sec)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    return [proc.returncode for proc in procs]


def send_signals(procs, signals, gap_sec=0.02) -> None:
    """Send each of ``signals`` to every process of ``procs`` still running, ``gap_sec`` apart.

    ``(SIGINT, SIGINT)``: a second signal while the first one's shutdown is under way, as a
    group SIGINT plus ``ros2 launch`` forwarding its own gives every node.
    """
    for k, signum in enumerate(signals):
        if k:
            time.sleep(gap_sec)  # the gap between two signals itself, not a wait for a message
        for proc in procs:
            if proc.poll() is None:
                proc.send_signal(signum)


def wait_for_text(path, text: str, timeout_sec: float, proc=None, period_sec=0.05) -> bool:
    """Read the file ``path`` (a child's output) until it holds ``text``; return whether it did.

    Stops early when ``proc`` (the child writing it) exits; between reads it waits on ``proc``
    (or for ``period_sec``).
    """
    deadline = time.monotonic() + timeout_sec
    path = Path(path)
    while True:
        if path.exists() and text in path.read_text(errors='replace'):
            return True
        if time.monotonic() > deadline or (proc is not None and proc.poll() is not None):
            return path.exists() and text in path.read_text(errors='replace')
        if proc is None:
            time.sleep(period_sec)
        else:
            try:
                proc.wait(timeout=period_sec)
            except subprocess.TimeoutExpired:
                pass


def wait_for_message(executor, node, msg_type, topic, qos, predicate=None, timeout_sec=5.0):
    """Spin `executor` until a message on `topic` satisfies `predicate`.

    A probe subscription is created on `node` (added to `executor` for the call if it is not
    there yet) and destroyed afterwards. Return the first matching message, or None on timeout.
    """
    # rclpy here, not at the top: importing this module sets nothing up.
    from rclpy.task import Future

    future = Future(executor=executor)

    def callback(msg):
        if not future.done() and (predicate is None or predicate(msg)):
            future.set_result(msg)

    added = node not in executor.get_nodes()
    if added:
        executor.add_node(node)
    sub = node.create_subscription(msg_type, topic, callback, qos)
    try:
        executor.spin_until_future_complete(future, timeout_sec=timeout_sec)
    finally:
        node.destroy_subscription(sub)
        if added:
            executor.remove_node(node)
    return future.result() if future.done() else None


def spin_until(executor, condition, timeout_sec=5.0, period_sec=0.05):
    """Spin `executor` until `condition()` is true; return whether it became true in time."""
    deadline = time.monotonic() + timeout_sec
    while True:
        if condition():
            return True
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        executor.spin_once(timeout_sec=min(period_sec, remaining))


def send_until_counted(executor, node, key, publish, timeout_sec=3.0):
    """Call ``publish()`` while spinning until ``node.rejected[key]`` grows; assert it does."""
    before = node.rejected.get(key, 0)

    def counted():
        if node.rejected.get(key, 0) > before:
            return True
        publish()
        return False

    assert spin_until(executor, counted, timeout_sec), f'{key} never rejected'


def spin_for(executor, duration_sec):
    """Spin `executor` for `duration_sec` seconds."""
    deadline = time.monotonic() + duration_sec
    while (remaining := deadline - time.monotonic()) > 0:
        executor.spin_once(timeout_sec=remaining)


def overrides(**values):
    """Return ``parameter_overrides`` for a node: one Parameter per keyword."""
    # rclpy here, not at the top: importing this module sets nothing up.
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in values.items()]


def shadowed_node_attributes(module, node):
    """Return the ``self.<name> =`` attributes in ``module`` that shadow rclpy Node's own.

    :param node: a plain rclpy Node (its instance attributes count as Node's too).
    """
    # rclpy here, not at the top: importing this module sets nothing up.
    from rclpy.node import Node

    reserved = {a.lstrip('_') for a in list(dir(Node)) + list(vars(node))} | {
        'publishers', 'subscriptions', 'timers', 'clients', 'services', 'context', 'executor',
        'handle', 'parameters'}
    names = set(re.findall(r'self\.(\w+)\s*=', Path(module.__file__).read_text()))
    assert names, f'{module.__name__} assigns no attributes'
    return sorted(name for name in names if name.lstrip('_') in reserved)


# -- package checks ---------------------------------------------------------------------------

def assert_package_check(check, test_file):
    """Run a :mod:`mission_common.package_checks` check over the package of ``test_file``.

    The package is the folder above the test's ``test/`` folder. Fail listing every problem;
    skip (with the reason) when the check's tools are not installed.

    :param check: a function of the package folder returning ``(tool, problems)``.
    """
    package = Path(test_file).resolve().parents[1]
    try:
        tool, problems = check(package)
    except CheckUnavailable as err:
        pytest.skip(str(err))
    assert not problems, (f'{package.name}: {len(problems)} problem(s) found by {tool}:\n'
                          + '\n'.join(problems))


def wall_map(door: bool = True) -> GridMap:
    """Return the tests' map: 10 m x 10 m at 0.1 m from (-5, -5), a wall at x = 0 .. 0.2.

    The wall runs from the bottom up to y = 3 with a gap above it (``door``), or closes the map
    off into two halves.
    """
    cells = np.full((100, 100), FREE, dtype=np.int8)
    cells[:, 50:52] = OCCUPIED
    if door:
        cells[80:, 50:52] = FREE
    return GridMap(cells, 0.1, -5.0, -5.0)
