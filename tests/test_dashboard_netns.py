"""The dashboard bound off loopback: in a network namespace of its own, at a 10.x address.

The namespace (made here, with a veth pair holding 10.<k>.0.1 and its own loopback)
runs ``mission --ros-args -p dashboard:=true -p host:=10.<k>.0.1 -p token_file:=...``; the page
is driven from inside it (tests/dashboard_netns_client.py, headless Chromium): a command
without the token, or with a wrong one, is refused with 401 and counted; with it, it goes.
"""

import json
import os
import subprocess
import sys

import pytest

from dashboard_support import write_mission
from mission_common.testing import child_env, stop_processes, wait_for_text
from netns_hosts import netns_unavailable, owned_domain_id, PREFIX, remove_stale_namespaces

pytestmark = [pytest.mark.slow, pytest.mark.multiprocess]
HERE = os.path.dirname(os.path.abspath(__file__))
CLIENT = 'dashboard_netns_client.py'
#: Seconds the stack may take to start in the namespace and print the dashboard's URL.
START_TIMEOUT = 60.0


def ip(*args):
    subprocess.run(['ip', *args], check=True, capture_output=True, timeout=30)


@pytest.fixture
def namespace():
    """Yield ``(name, address)``: a namespace with loopback and a 10.x interface."""
    problem = netns_unavailable()
    assert not problem, problem
    remove_stale_namespaces()
    name = f'{PREFIX}{os.getpid()}_dash'
    address = f'10.{os.getpid() % 200 + 20}.0.1'
    ip('netns', 'add', name)
    try:
        ip('-n', name, 'link', 'set', 'lo', 'up')
        # A veth pair with both ends inside: an interface that is not loopback, going nowhere.
        ip('-n', name, 'link', 'add', 'dash0', 'type', 'veth', 'peer', 'name', 'dash1')
        ip('-n', name, 'addr', 'add', f'{address}/24', 'dev', 'dash0')
        for dev in ('dash0', 'dash1'):
            ip('-n', name, 'link', 'set', dev, 'up')
        yield name, address
    finally:
        subprocess.run(['ip', 'netns', 'del', name], capture_output=True, timeout=30)


def in_namespace(name, argv):
    return ['ip', 'netns', 'exec', name, *argv]


def test_off_loopback_commands_without_the_token_are_refused(namespace, tmp_path):
    name, address = namespace
    token_file = tmp_path / 'token'
    token_file.write_text('s3cret-token\n')
    mission = write_mission(tmp_path / 'mission.yaml')
    env = dict(child_env(), ROS_DOMAIN_ID=str(owned_domain_id()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    log_path = tmp_path / 'mission.log'
    with log_path.open('w') as log:
        proc = subprocess.Popen(in_namespace(name, [
            sys.executable, '-m', 'mission_planner.node.mission_main', '--png', '',
            '--timeout', '300', '--ros-args', '-p', f'mission_file:={mission}',
            '-p', 'speed:=0.01',
            '-p', 'dashboard:=true', '-p', f'host:={address}', '-p', 'port:=8080',
            '-p', f'token_file:={token_file}']),
            env=env, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
        try:
            url = f'http://{address}:8080/'
            assert wait_for_text(log_path, f'dashboard: {url}', START_TIMEOUT, proc), \
                log_path.read_text()[-3000:]
            client = subprocess.run(
                in_namespace(name, [sys.executable, os.path.join(HERE, CLIENT), url,
                                    's3cret-token']),
                env=env, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
            assert client.returncode == 0, client.stderr[-3000:]
            out = json.loads(client.stdout.strip().splitlines()[-1])
        finally:
            codes = stop_processes([proc], timeout_sec=20)
    assert out['token_box'], 'the page bound off loopback must ask for the token'
    assert out['without'] == 'cancel alpha: refused (401) unauthorized'
    assert out['wrong'] == 'cancel alpha: refused (401) unauthorized'
    assert out['refused'] == {'unauthorized': 2}
    assert out['with'] == 'cancel alpha: accepted'
    assert codes == [0], log_path.read_text()[-3000:]


def test_off_loopback_without_a_token_does_not_start(namespace, tmp_path):
    name, address = namespace
    env = dict(child_env(), ROS_DOMAIN_ID=str(owned_domain_id()))
    done = subprocess.run(in_namespace(name, [
        sys.executable, '-m', 'mission_planner.node.mission_main', '--png', '', '--ros-args',
        '-p', 'dashboard:=true', '-p', f'host:={address}']),
        env=env, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert done.returncode == 2, done.stdout + done.stderr
    assert f"host '{address}' is not loopback: commands need a token" in done.stderr
