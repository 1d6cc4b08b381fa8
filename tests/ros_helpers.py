"""Helpers for tests that talk to ROS nodes (use with the fixtures in conftest.py)."""

import os
from pathlib import Path
import time

from rclpy.task import Future

SRC = Path(__file__).resolve().parents[1] / 'src'
#: Module of each node executable (``python -m <module>`` in a child process).
NODE_MODULES = {'task_server': 'task_server.task_server_node', 'agent': 'agent_sim.agent_node',
                'planner': 'mission_planner.planner_node'}


def child_env():
    """Return the test environment, with the packages imported from the source tree."""
    paths = [str(SRC / p) for p in ('mission_common', 'task_server', 'agent_sim',
                                    'mission_planner')]
    paths += [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(paths), PYTHONUNBUFFERED='1')


def wait_for_message(executor, node, msg_type, topic, qos, predicate=None, timeout_sec=5.0):
    """Spin `executor` until a message on `topic` satisfies `predicate`.

    A probe subscription is created on `node` (added to `executor` for the call if it is not
    there yet) and destroyed afterwards. Return the first matching message, or None on timeout.
    """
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
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in values.items()]
