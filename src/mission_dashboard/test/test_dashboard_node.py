# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The dashboard node in a private context: topics in, the page's JSON and commands out.

A fake task server (a plain node) publishes the topics and answers commands on
``operator/state`` as the real one does; HTTP requests run in a worker thread while the test
spins the executor until the request's Future completes.
"""

from concurrent.futures import ThreadPoolExecutor
import json
import math
import re
import socket
import urllib.error
import urllib.request

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np
import pytest
from std_msgs.msg import Int32, Int32MultiArray, String, UInt8MultiArray

from mission_common import messages, qos
from mission_common.testing import (
    overrides,
    shadowed_node_attributes,
    spin_until,
    wait_for_message,
)
from mission_dashboard import dashboard_node
from mission_dashboard.access import AccessError
from mission_dashboard.dashboard_node import Dashboard, DashboardStartupError

AGENTS = ['robot1', 'robot2']


def start(spawn, **values):
    return spawn(Dashboard, parameter_overrides=overrides(**{'port': 0, 'agents': AGENTS,
                                                             **values}))


class FakeTaskServer:
    """Publishers of the task topics, and a recorder of the commands that arrive."""

    def __init__(self, node):
        self.node = node
        self.pubs = {name: node.create_publisher(t, name, profile) for name, t, profile in (
            ('tasks/poses', PoseArray, qos.LATCHED),
            ('tasks/names', String, qos.LATCHED),
            ('tasks/status', UInt8MultiArray, qos.LATCHED),
            ('allocations', Int32MultiArray, qos.LATCHED),
            ('mission/explanation', String, qos.LATCHED),
            ('operator/state', String, qos.LATCHED),
            ('map', OccupancyGrid, qos.LATCHED),
            ('/diagnostics', DiagnosticArray, qos.RELIABLE))}
        self.odom = node.create_publisher(Odometry, 'robot1/odom', qos.SENSOR)
        self.commands = []
        node.create_subscription(Int32MultiArray, 'operator/assign', self._on_assign,
                                 qos.RELIABLE)
        node.create_subscription(Int32, 'tasks/cancel', lambda m: self.commands.append(
            ('cancel', m.data)), qos.RELIABLE)
        self.seq = 0

    def _on_assign(self, msg):
        self.commands.append(('assign', list(msg.data)))
        agent, task = msg.data
        self.seq += 1
        self.state(last={'seq': self.seq, 'command': {'kind': 'assign', 'agent': agent,
                                                      'task': task, 'value': 1.0},
                         'accepted': task != 2, 'reason': '' if task != 2 else
                         f'task {task} is done'}, pins=[[agent, task]] if task != 2 else [])

    def state(self, last=None, pins=()):
        self.pubs['operator/state'].publish(String(data=json.dumps({
            'agents': AGENTS, 'cancelled': [], 'pins': list(pins), 'forbidden': [],
            'priorities': [], 'last': last})))

    def mission(self):
        stamp = self.node.get_clock().now().to_msg()
        xy = np.array([[1.0, 1.0], [3.0, 3.0], [2.0, 0.5]])
        self.pubs['tasks/poses'].publish(messages.pose_array_msg(xy, 'map', stamp))
        self.pubs['tasks/names'].publish(messages.task_names_msg(['a', '<i>b</i>', 'c']))
        self.pubs['tasks/status'].publish(messages.status_msg(np.array([1, 0, 2])))
        self.pubs['allocations'].publish(messages.allocation_msg([0, -1]))
        self.pubs['mission/explanation'].publish(String(data=json.dumps({
            'decided_by': 'greedy', 'agents': [{'agent': 'robot1', 'task': 0, 'cost': 0.2,
                                                'why': 'greedy', 'forbidden': []}],
            'plan': None, 'late': []})))
        self.state()
        self.odom.publish(messages.odometry_msg(0.5, 0.25, math.pi / 2, 0.0, 'map',
                                                'base_link', stamp))
        status = DiagnosticStatus(name='planner: allocation', level=DiagnosticStatus.WARN,
                                  message='predicted late: task 0',
                                  values=[KeyValue(key='predicted_completion_s', value='7.5')])
        self.pubs['/diagnostics'].publish(DiagnosticArray(status=[status]))


def http(url, body=None, token=None, headers=None):
    """``(status, parsed JSON or text, headers)`` of one request."""
    data = None if body is None else (body if isinstance(body, bytes) else
                                      json.dumps(body).encode())
    request = urllib.request.Request(url, data=data, headers={
        'Content-Type': 'application/json', **({'X-Dashboard-Token': token} if token else {}),
        **(headers or {})})
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            status, text, head = response.status, response.read().decode(), response.headers
    except urllib.error.HTTPError as err:
        status, text, head = err.code, err.read().decode(), err.headers
    try:
        return status, json.loads(text), head
    except ValueError:
        return status, text, head


@pytest.fixture
def worker():
    with ThreadPoolExecutor(max_workers=1) as pool:
        yield pool


def in_thread(executor, worker, fn, *args, timeout=10.0, **kwargs):
    """Run ``fn`` in the worker while spinning ``executor`` until it returns."""
    future = worker.submit(fn, *args, **kwargs)
    assert spin_until(executor, future.done, timeout), f'{fn.__name__} did not return'
    return future.result()


def page_token(executor, worker, url):
    _, page, head = in_thread(executor, worker, http, url)
    assert "script-src 'self'" in head['Content-Security-Policy']
    return re.search(r'name="dashboard-token" content="([^"]*)"', page).group(1)


def test_the_topics_become_the_pages_mission(spawn, make_node, executor, worker):
    node = start(spawn)
    fake = FakeTaskServer(make_node('fake_task_server'))
    fake.mission()

    def seen():
        state = node.view.snapshot()
        return (len(state['tasks']) == 3 and state['tasks'][1]['name'] == '<i>b</i>'
                and state['agents'][0]['x'] is not None and state['planner']['level'] == 'WARN'
                and state['agents'][0]['why']['why'] == 'greedy')

    assert spin_until(executor, seen, 5.0)
    _, state, _ = in_thread(executor, worker, http, node.url + 'api/state')
    assert [t['status'] for t in state['tasks']] == [1, 0, 2]
    assert state['agents'][0]['task'] == 0 and state['agents'][0]['yaw'] == pytest.approx(
        math.pi / 2)
    assert (state['agents'][0]['x'], state['agents'][0]['y']) == (0.5, 0.25)
    assert state['planner']['predicted_completion_s'] == 7.5
    assert state['bounds'] == [0.0, 0.0, 4.0, 4.0]

    grid = OccupancyGrid()
    grid.info.width, grid.info.height, grid.info.resolution = 4, 2, 0.5
    grid.info.origin.position.x, grid.info.origin.orientation.w = -1.0, 1.0
    grid.data = [0, 0, 100, -1, 0, 0, 0, 0]
    fake.pubs['map'].publish(grid)
    assert spin_until(executor, lambda: node.view.map_dict() is not None, 5.0)
    assert node.view.bounds() == (-1.0, 0.0, 1.0, 1.0)
    _, grid_json, _ = in_thread(executor, worker, http, node.url + 'api/map')
    assert grid_json['cells'] == [0, 0, 100, -1, 0, 0, 0, 0]


def test_malformed_input_is_counted_and_the_last_good_kept(spawn, make_node, executor):
    node = start(spawn)
    fake = FakeTaskServer(make_node('fake_task_server'))
    fake.mission()
    assert spin_until(executor, lambda: node.view.snapshot()['decision']['decided_by'], 5.0)
    fake.pubs['mission/explanation'].publish(String(data='{"agents": [{"task": 0}]}'))
    fake.pubs['tasks/names'].publish(String(data='{"not": "a list"}'))
    fake.pubs['operator/state'].publish(String(data='[]'))
    bad = OccupancyGrid()
    bad.info.width, bad.info.height, bad.info.resolution = 3, 3, 0.1
    bad.data = [0, 0]
    fake.pubs['map'].publish(bad)
    keys = ('mission/explanation:malformed_explanation', 'tasks/names:malformed_names',
            'operator/state:malformed_state', 'map:wrong_size')
    assert spin_until(executor, lambda: all(node.rejected.get(k) for k in keys), 5.0)
    state = node.view.snapshot()
    assert state['decision']['decided_by'] == 'greedy'
    assert state['tasks'][1]['name'] == '<i>b</i>' and state['map_version'] == 0


def test_a_command_goes_on_the_clis_topic_and_the_answer_comes_back(spawn, make_node,
                                                                    executor, worker):
    node = start(spawn)
    fake = FakeTaskServer(make_node('fake_task_server'))
    fake.mission()
    assert spin_until(executor, lambda: node.view.task_count == 3, 5.0)
    token = page_token(executor, worker, node.url)
    url = node.url + 'api/command'
    status, body, _ = in_thread(executor, worker, http, url,
                                {'kind': 'assign', 'agent': 'robot2', 'task': 1}, token)
    assert (status, body) == (200, {'accepted': True, 'reason': '', 'task': -1})
    assert fake.commands == [('assign', [1, 1])]
    status, body, _ = in_thread(executor, worker, http, url,
                                {'kind': 'assign', 'agent': 'robot1', 'task': 2}, token)
    assert (status, body['accepted'], body['reason']) == (200, False, 'task 2 is done')
    # Refused before sending: nothing published, 400 with the reason.
    status, body, _ = in_thread(executor, worker, http, url,
                                {'kind': 'assign', 'agent': 'robot9', 'task': 1}, token)
    assert status == 400 and body['reason'].startswith('unknown_agent')
    status, body, _ = in_thread(executor, worker, http, url, b'{not json', token)
    assert status == 400 and body['reason'].startswith('malformed')
    # No answer from the task server (cancel is only recorded): 504 after answer_timeout.
    status, body, _ = in_thread(executor, worker, http, url, {'kind': 'cancel', 'task': 0},
                                token)
    assert status == 504 and body['reason'].startswith('no answer from the task server')
    assert fake.commands[-1] == ('cancel', 0) and len(fake.commands) == 3


def test_refused_requests_are_401_429_and_counted_in_diagnostics(spawn, make_node, executor,
                                                                  worker):
    node = start(spawn, token='t0ken', command_rate=1.0)
    probe = make_node('probe')
    FakeTaskServer(make_node('fake_task_server')).mission()
    assert spin_until(executor, lambda: node.view.task_count == 3, 5.0)
    _, page, _ = in_thread(executor, worker, http, node.url)
    assert 'content=""' in page          # a given token is never in the page
    url = node.url + 'api/command'
    cancel = {'kind': 'assign', 'agent': 'robot1', 'task': 1}
    assert in_thread(executor, worker, http, url, cancel)[0] == 401
    assert in_thread(executor, worker, http, url, cancel, 'wrong')[0] == 401
    assert in_thread(executor, worker, http, url, cancel, 't0ken')[0] == 200
    assert in_thread(executor, worker, http, url, cancel, 't0ken')[0] == 429
    assert in_thread(executor, worker, http, url, cancel, 't0ken',
                     headers={'Origin': 'http://evil.example'})[0] == 403

    def counted(msg):
        return any(kv.key == 'rejected/dashboard:unauthorized' and kv.value == '2'
                   for s in msg.status for kv in s.values)

    msg = wait_for_message(executor, probe, DiagnosticArray, '/diagnostics', qos.RELIABLE,
                           counted, timeout_sec=5.0)
    assert msg is not None, 'no /diagnostics with the refused requests'
    values = {kv.key: kv.value for s in msg.status for kv in s.values}
    assert values['rejected/dashboard:flood'] == '1'
    assert values['rejected/dashboard:cross_origin'] == '1'
    assert msg.status[0].level == DiagnosticStatus.WARN


def test_it_refuses_to_start_off_loopback_without_a_token_or_on_a_used_port(spawn, ros_context):
    with pytest.raises(AccessError, match='not loopback'):
        Dashboard(context=ros_context, parameter_overrides=overrides(host='10.9.8.7', port=0))
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(DashboardStartupError, match=f'cannot serve on 127.0.0.1:{port}'):
            Dashboard(context=ros_context, parameter_overrides=overrides(port=port))


def test_no_attribute_shadows_a_node_property(make_node):
    assert shadowed_node_attributes(dashboard_node, make_node('plain')) == []
