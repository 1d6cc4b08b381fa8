"""Simulated hosts for the multi-host tests: network namespaces on one bridge, DDS over UDP.

A :class:`Network` is a *hub* namespace holding a bridge and one namespace per host, each joined
to the bridge by a veth pair (``eth0`` in the host, ``p<k>`` on the bridge) with an address
``10.<subnet>.0.<k>/24``. Nothing is created in the root namespace: no address, no route, no
interface, so every packet of the namespaced processes stays on that bridge, and deleting the
namespaces removes it all. A host's link is cut by setting its bridge port down.

The namespaced processes run with :func:`host_environment`: a ROS_DOMAIN_ID this run owns
(:func:`owned_domain_id`), ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (so nodes find each other
over the bridge) and Fast DDS's UDPv4 transport only: the namespaces share ``/dev/shm``, and a
real second host has no shared memory with the first, so no DDS traffic may bypass the bridge.

The probe (``python netns_hosts.py probe OUT``, :func:`run_probe`) runs inside a host and
writes every task status, allocation and planner / task-server diagnostics message it receives
as a JSON line with its ``time.monotonic()`` (one clock for every namespace); the test process,
in the root namespace, reads that file (:class:`ProbeLog`) and never joins the DDS traffic.
"""

import itertools
import json
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import sysconfig
import time

from mission_common.testing import child_env, stop_processes

#: Every namespace made here is named ``mh<pid>_<n>...`` (pid of the test process).
PREFIX = 'mh'
#: The Fast DDS discovery server's default UDP port.
DISCOVERY_PORT = 11811
#: 239.255.0.1, the group of DDS simple discovery, as ``/proc/net/igmp`` prints it.
SPDP_GROUP = '0100FFEF'
_NETWORKS = itertools.count()


class NetnsError(RuntimeError):
    """An ``ip`` command that failed, with its command line and error output."""


def _run(argv, check=True) -> subprocess.CompletedProcess:
    done = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=30,
                          stdin=subprocess.DEVNULL)
    if check and done.returncode != 0:
        raise NetnsError(f'{" ".join(map(str, argv))}: {done.stderr.strip()}')
    return done


def netns_unavailable() -> str:
    """Return why network namespaces cannot be made here, or '' when they can."""
    if os.geteuid() != 0:
        return 'network namespaces need root'
    if shutil.which('ip') is None:
        return 'no `ip` command (iproute2)'
    name = f'{PREFIX}{os.getpid()}_check'
    made = _run(['ip', 'netns', 'add', name], check=False)
    if made.returncode != 0:
        return f'`ip netns add` failed: {made.stderr.strip()}'
    _run(['ip', 'netns', 'del', name], check=False)
    return ''


def remove_stale_namespaces() -> list[str]:
    """Delete the namespaces of earlier runs whose test process is gone; return their names."""
    listed = _run(['ip', 'netns', 'list'], check=False).stdout.split('\n')
    removed = []
    for line in listed:
        match = re.match(rf'({PREFIX}(\d+)_\S*)', line.strip())
        if not match:
            continue
        try:
            os.kill(int(match.group(2)), 0)
        except ProcessLookupError:
            _run(['ip', 'netns', 'del', match.group(1)], check=False)
            removed.append(match.group(1))
        except PermissionError:
            pass
    return removed


def owned_domain_id(environ=None) -> int:
    """Return the ROS_DOMAIN_ID of the namespaced hosts, 101..200.

    Derived like ``tests/conftest.py``'s 1..100 (the run's ROS_DOMAIN_ID, else the process id),
    moved up by 100, so the hosts never share a domain with the root-namespace processes of any
    run.
    """
    env = os.environ if environ is None else environ
    return 101 + int(env.get('ROS_DOMAIN_ID') or os.getpid()) % 100


def ros_library_path() -> str:
    """Return the ROS wheels' library folders, as their bootstrap puts them on LD_LIBRARY_PATH.

    ``<venv>/lib`` (libfastrtps, libfastcdr) and ``site-packages/ros_*.libs`` (the bundled
    tinyxml2 and OpenSSL); what ``fast-discovery-server``, a plain executable, needs.
    """
    site = Path(sysconfig.get_paths()['purelib'])
    return os.pathsep.join(str(p) for p in [Path(sys.prefix, 'lib'),
                                            *sorted(site.glob('ros_*.libs'))])


def discovery_server_command(address: str, port: int = DISCOVERY_PORT) -> list[str]:
    """Return the command line of a Fast DDS discovery server (id 0) at ``address:port``."""
    return [str(Path(sys.prefix, 'bin', 'fast-discovery-server')), '-i', '0', '-l', address,
            '-p', str(port)]


def host_environment(domain_id: int, discovery_server: str = '') -> dict:
    """Return the environment of a process in a host namespace.

    :param discovery_server: ``address:port`` of a discovery server (``ROS_DISCOVERY_SERVER``),
        or '' for simple discovery (multicast on the bridge).
    """
    env = child_env()
    for name in ('ROS_LOCALHOST_ONLY', 'ROS_STATIC_PEERS', 'ROS_DISCOVERY_SERVER',
                 'FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
        env.pop(name, None)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
               FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    if discovery_server:
        env['ROS_DISCOVERY_SERVER'] = discovery_server
    libs = [ros_library_path(), env.get('LD_LIBRARY_PATH', '')]
    env['LD_LIBRARY_PATH'] = os.pathsep.join(p for p in libs if p)
    return env


class Host:
    """One simulated host: a namespace with ``eth0`` at ``address`` on the bridge port ``port``."""

    def __init__(self, name: str, netns: str, address: str, port: str):
        self.name, self.netns, self.address, self.port = name, netns, address, port

    def command(self, argv) -> list[str]:
        """Return ``argv`` run inside this host (``ip netns exec`` execs it: same pid)."""
        return ['ip', 'netns', 'exec', self.netns, *map(str, argv)]

    def __repr__(self):
        return f'Host({self.name!r}, {self.netns!r}, {self.address!r})'


class Network:
    """A bridge in a hub namespace and hosts on it (see the module docstring).

    :param subnet: the second byte of the hosts' 10.x.0.k/24 addresses.
    """

    def __init__(self, subnet: int = 77):
        remove_stale_namespaces()
        self.prefix = f'{PREFIX}{os.getpid()}_{next(_NETWORKS)}'
        self.hub = f'{self.prefix}hub'
        self.subnet = subnet
        self.hosts = {}
        self._namespaces = []
        try:
            self._add_namespace(self.hub)
            self._ip(self.hub, 'link', 'add', 'br0', 'type', 'bridge', 'mcast_snooping', '0')
            for dev in ('lo', 'br0'):
                self._ip(self.hub, 'link', 'set', dev, 'up')
        except NetnsError:
            self.close()
            raise

    def _add_namespace(self, name):
        _run(['ip', 'netns', 'add', name])
        self._namespaces.append(name)

    @staticmethod
    def _ip(netns, *args):
        return _run(['ip', '-n', netns, *args])

    def add_host(self, name: str) -> Host:
        """Make host ``name`` (its namespace, veth pair and address) and return it."""
        k = len(self.hosts) + 1
        host = Host(name, f'{self.prefix}{name}', f'10.{self.subnet}.0.{k}', f'p{k}')
        self._add_namespace(host.netns)
        self._ip(self.hub, 'link', 'add', host.port, 'type', 'veth', 'peer', 'name', 'eth0',
                 'netns', host.netns)
        self._ip(self.hub, 'link', 'set', host.port, 'master', 'br0')
        self._ip(self.hub, 'link', 'set', host.port, 'up')
        self._ip(host.netns, 'addr', 'add', f'{host.address}/24', 'dev', 'eth0')
        for dev in ('lo', 'eth0'):
            self._ip(host.netns, 'link', 'set', dev, 'up')
        self.hosts[name] = host
        return host

    def set_link(self, host: Host, up: bool) -> None:
        """Bring ``host``'s bridge port up or down (down: the host is cut off, carrier lost)."""
        self._ip(self.hub, 'link', 'set', host.port, 'up' if up else 'down')

    def block_multicast(self, host: Host) -> None:
        """Stop ``host`` joining any multicast group (its own igmp_max_memberships = 0).

        Simple discovery then cannot work there: nothing receives 239.255.0.1.
        """
        _run(host.command(['sh', '-c', 'echo 0 > /proc/sys/net/ipv4/igmp_max_memberships']))

    def multicast_groups(self, host: Host) -> set[str]:
        """Return the groups (hex, as ``/proc/net/igmp`` prints them) ``host`` has joined."""
        text = _run(host.command(['cat', '/proc/net/igmp'])).stdout
        return {line.split()[0] for line in text.splitlines() if line.startswith('\t\t')}

    def close(self) -> None:
        """Delete every namespace made (hosts first; their veths and the bridge go with them)."""
        for name in reversed(self._namespaces):
            _run(['ip', 'netns', 'del', name], check=False)
        self._namespaces = []


class Processes:
    """Processes started inside hosts, each logging to ``<workdir>/<name>.log``."""

    def __init__(self, workdir):
        self.workdir = Path(workdir)
        self.procs = {}
        self.logs = {}

    def start(self, name: str, host: Host, argv, env) -> subprocess.Popen:
        assert name not in self.procs, name
        log = self.workdir / f'{name}.log'
        self.logs[name] = log
        with open(log, 'w') as out:
            proc = subprocess.Popen(host.command(argv), env=env, stdin=subprocess.DEVNULL,
                                    stdout=out, stderr=subprocess.STDOUT)
        self.procs[name] = proc
        return proc

    def start_python(self, name, host, args, env) -> subprocess.Popen:
        """Start ``python <args>`` (``-m module ...`` or a script) with this interpreter."""
        return self.start(name, host, [sys.executable, *args], env)

    def check_alive(self) -> None:
        dead = {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}
        assert not dead, f'processes exited: {dead}\n{self.tail()}'

    def tail(self, lines=15) -> str:
        return '\n'.join(f'--- {name}\n' + '\n'.join(
            log.read_text(errors='replace').splitlines()[-lines:])
            for name, log in self.logs.items() if log.exists())

    def stop(self) -> None:
        """Stop every process: SIGINT (a clean exit), then SIGKILL after 5 s."""
        stop_processes(self.procs.values())


class ProbeLog:
    """The probe's JSON lines, read as the file grows, as ``(time, value)`` timelines.

    :ivar status: task status lists; :ivar alloc: allocation lists; :ivar planner: the
        planner's diagnostics values (dicts); :ivar ready: the probe has its subscriptions.
    """

    def __init__(self, path):
        self.path = Path(path)
        self._offset = 0
        self._partial = b''
        self.ready = False
        self.status, self.alloc, self.planner = [], [], []

    def poll(self) -> None:
        """Read what was appended since the last call (a line being written waits for later)."""
        if not self.path.exists():
            return
        with open(self.path, 'rb') as f:
            f.seek(self._offset)
            data = f.read()
        self._offset += len(data)
        *lines, self._partial = (self._partial + data).split(b'\n')
        for line in lines:
            entry = json.loads(line)
            kind = entry['kind']
            if kind == 'ready':
                self.ready = True
            elif kind == 'diagnostics':
                if entry['name'].startswith('planner'):
                    self.planner.append((entry['t'], entry['values']))
            else:
                getattr(self, kind).append((entry['t'], entry['data']))

    @staticmethod
    def since(timeline, t):
        return [(at, v) for at, v in timeline if at >= t]

    @staticmethod
    def last(timeline):
        return timeline[-1][1] if timeline else None


def run_probe(out_path) -> None:
    """Watch the mission from inside a host: append each message to ``out_path`` (JSON lines).

    rclpy is imported here, in the probe process only: the test process that imports this
    module never loads ROS.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_msgs.msg import Int32MultiArray, UInt8MultiArray

    from mission_common import qos

    out = open(out_path, 'a', buffering=1)

    def write(kind, **fields):
        out.write(json.dumps({'t': time.monotonic(), 'kind': kind, **fields}) + '\n')

    def on_diagnostics(msg):
        for status in msg.status:
            write('diagnostics', name=status.name,
                  values={kv.key: kv.value for kv in status.values})

    rclpy.init()
    node = rclpy.create_node('multihost_probe')
    node.create_subscription(UInt8MultiArray, '/tasks/status',
                             lambda m: write('status', data=list(bytes(m.data))), qos.LATCHED)
    node.create_subscription(Int32MultiArray, '/allocations',
                             lambda m: write('alloc', data=list(m.data)), qos.LATCHED)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, qos.RELIABLE)
    write('ready')
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        out.close()


if __name__ == '__main__':
    if sys.argv[1:2] != ['probe'] or len(sys.argv) != 3:
        sys.exit(f'usage: {sys.argv[0]} probe OUT.jsonl')
    run_probe(sys.argv[2])
