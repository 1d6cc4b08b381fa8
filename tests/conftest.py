"""Test environment and shared ROS fixtures.

The environment is set here, at import time, before any test module imports rclpy or
matplotlib. The Makefile sets the same variables for `make test`; a ROS_DOMAIN_ID that is
already set is kept.
"""

import os
import sys

import pytest

# DDS discovery stays on this machine.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# A domain of our own (1..100) so that parallel pytest runs do not see each other's nodes.
if not os.environ.get('ROS_DOMAIN_ID'):
    os.environ['ROS_DOMAIN_ID'] = str(os.getpid() % 100 + 1)
# The ROS wheels do not set AMENT_PREFIX_PATH: the packages are pip-installed into sys.prefix.
_ament_prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
if not any(os.path.realpath(p) == os.path.realpath(sys.prefix) for p in _ament_prefixes):
    os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join([sys.prefix, *_ament_prefixes])
os.environ['MPLBACKEND'] = 'Agg'


@pytest.fixture
def ros_context():
    """Yield a private, initialised rclpy Context; shut it down afterwards."""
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
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    try:
        yield ex
    finally:
        ex.shutdown(timeout_sec=5.0)


@pytest.fixture
def spawn(ros_context, executor):
    """Return a factory ``spawn(cls, **kwargs)`` for nodes of class ``cls`` in the test context.

    Each node is added to ``executor`` and destroyed at teardown; ``spawn.stop(node)`` destroys
    one earlier (a node that goes away mid-test).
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
    """Return a factory `make_node(name, **kwargs)` for plain nodes in `ros_context`.

    Each node is added to `executor` and destroyed at teardown (see `spawn`).
    """
    from rclpy.node import Node

    return lambda name, **kwargs: spawn(Node, node_name=name, **kwargs)
