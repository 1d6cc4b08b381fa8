"""Every node's parameters through its parameter services, the way ``ros2 param`` asks.

``ros2 param dump`` lists a node's parameters (``rcl_interfaces/srv/ListParameters``) and gets
them all in one request (``GetParameters``); rclpy answers an empty list for the whole request
when one of them has no value, and ``dump`` prints ``ros__parameters: {}``. Here a client in
the test's private context asks each node (task server, agent, planner) as ros2cli does: every
listed parameter has a value, of its declared type, and the dumped values started with again
(``--params-file`` of the dump, as ``parameter_overrides``) give the same values back.
"""

import array

import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.parameter import Parameter

from agent_sim.agent_node import Agent
from mission_planner.node.planner_node import Planner
from ros_helpers import overrides
from task_server.task_server_node import TaskServer

#: Seconds a parameter service may take to answer (a loaded 2-core machine).
SERVICE_TIMEOUT = 10.0


def call(executor, client, request):
    """Call a service once it is there; return the response (fail on a timeout)."""
    assert client.wait_for_service(timeout_sec=SERVICE_TIMEOUT), f'no {client.srv_name}'
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=SERVICE_TIMEOUT)
    assert future.done(), f'{client.srv_name} did not answer'
    return future.result()


def dump(executor, probe, node_name: str) -> dict:
    """Return ``name -> rcl_interfaces/ParameterValue`` of a node, as ``ros2 param dump`` does."""
    lister = probe.create_client(ListParameters, f'{node_name}/list_parameters')
    getter = probe.create_client(GetParameters, f'{node_name}/get_parameters')
    try:
        names = sorted(call(executor, lister, ListParameters.Request()).result.names)
        values = call(executor, getter, GetParameters.Request(names=names)).values
    finally:
        probe.destroy_client(lister)
        probe.destroy_client(getter)
    assert len(values) == len(names), (
        f'{node_name}: GetParameters answered {len(values)} values for {len(names)} names')
    return dict(zip(names, values))


def plain(dumped: dict) -> dict:
    """Return the node's own parameters of a dump (not ``use_sim_time``), as Python values."""
    values = {}
    for name, value in dumped.items():
        if name != 'use_sim_time':
            got = Parameter.from_parameter_msg(ParameterMsg(name=name, value=value)).value
            values[name] = list(got) if isinstance(got, (list, tuple, array.array)) else got
    return values


@pytest.fixture
def nodes(tmp_path):
    """Each node's class and the overrides it needs to start here."""
    return {
        '/task_server': (TaskServer, {'database': str(tmp_path / 'mission.db')}, '/again'),
        '/robot1/agent': (Agent, {}, '/robot2'),
        '/planner': (Planner, {'policy': 'greedy'}, '/again'),
    }


@pytest.mark.parametrize('node_name', ['/task_server', '/robot1/agent', '/planner'])
def test_every_parameter_has_a_value_that_dump_shows_and_a_restart_takes_back(
        spawn, executor, make_node, nodes, node_name):
    cls, needed, other_namespace = nodes[node_name]
    namespace, base_name = node_name.rsplit('/', 1)
    namespace = namespace or '/'
    node = spawn(cls, namespace=namespace, parameter_overrides=overrides(**needed))
    probe = make_node('param_probe')
    dumped = dump(executor, probe, node_name)
    # The empty-list defaults (pose_sources, detour_zones) are among them, typed as declared.
    for name, value in dumped.items():
        declared = node.describe_parameter(name).type
        assert value.type != ParameterType.PARAMETER_NOT_SET, f'{node_name}: {name} not set'
        assert value.type == declared, f'{node_name}: {name} is {value.type}, declared {declared}'
    values = plain(dumped)
    assert [] in values.values(), f'{node_name}: no empty-list parameter to check'
    # `--params-file` of the dump: the same values back. rcl gives a `[]` of a params file no
    # type (an unset override), as it does `-p NAME:=[]`. One node at a time (the database).
    spawn.stop(node)
    spawn(cls, namespace=other_namespace, parameter_overrides=[
        Parameter(name, value=value) if value != [] else Parameter(name)
        for name, value in values.items()])
    assert plain(dump(executor, probe, f'{other_namespace}/{base_name}')) == values


def ros2cli_value(value) -> ParameterValue:
    """Encode a params-file value as ``ros2 param load`` does (an empty list: a bool array)."""
    if isinstance(value, list):
        if all(isinstance(v, bool) for v in value):
            return ParameterValue(type=ParameterType.PARAMETER_BOOL_ARRAY, bool_array_value=value)
        if all(isinstance(v, int) for v in value):
            return ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY,
                                  integer_array_value=value)
        if all(isinstance(v, float) for v in value):
            return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                                  double_array_value=value)
        return ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=value)
    return Parameter('p', value=value).get_parameter_value()


@pytest.mark.parametrize('node_name', ['/task_server', '/robot1/agent', '/planner'])
def test_ros2_param_load_of_the_dump_takes_every_writable_parameter_back(
        spawn, executor, make_node, nodes, node_name):
    cls, needed, _ = nodes[node_name]
    namespace, _ = node_name.rsplit('/', 1)
    node = spawn(cls, namespace=namespace or '/', parameter_overrides=overrides(**needed))
    probe = make_node('param_probe')
    values = plain(dump(executor, probe, node_name))
    writable = {name: value for name, value in values.items()
                if not node.describe_parameter(name).read_only}
    setter = probe.create_client(SetParameters, f'{node_name}/set_parameters')
    request = SetParameters.Request(parameters=[
        ParameterMsg(name=name, value=ros2cli_value(value)) for name, value in writable.items()])
    results = call(executor, setter, request).results
    refused = {name: r.reason for name, r in zip(writable, results) if not r.successful}
    assert not refused, refused
    assert plain(dump(executor, probe, node_name)) == values
