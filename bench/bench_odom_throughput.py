r"""Odometry throughput of the planner: many agents, several sender processes, decisions kept.

The real planner (``python -m mission_planner.node.planner_node --executor E``) runs in its own
process for ``--agents`` agents ``r1 .. rN`` and one probe agent, deciding greedy: no learned
policy is shipped for more than 2 agents, so the planner gets ``policy:=greedy`` (``--fallback``:
``fallback:=greedy`` instead, the same greedy decisions reported as "no policy covers").
This process plays the task server (the latched task topics) and the probe agent;
``--senders`` processes (this script with ``--sender``) publish nav_msgs/Odometry for their
share of the N agents (sensor QoS, ``--rate`` messages/s per agent, 0 = as fast as they can)
for ``--seconds``, starting together. A sender publishes a few pre-serialised messages per agent
in turn (positions a millimetre apart), so what is measured is the planner, not the senders.

From the planner's ``/diagnostics`` (one status at every regular decision, stamped when it is
published), between the last status before the flood and the first after it:

- **processed/s**: growth of ``odom_received`` (odometry accepted into the planner core) over
  the flood's duration; **% processed** against what the senders report sent (the best-effort
  sensor QoS drops what a slow reader does not take in time);
- **decisions kept**: regular decisions (``timer_decisions``) against the decision periods
  spanned. The timer keeps its grid and skips a period whose decision would be more than one
  period late, so all kept means no decision was late by more than a period; **late** is the
  worst status stamp behind that grid (a skipped period counts as a period late). Starting the
  senders (DDS discovery of new participants) has stalled even a do-nothing node here for
  200-500 ms: that is reported apart, and ``--lead`` keeps it before the flood;
- **probe**: every ``--probe-every`` s the probe agent's odometry resumes after a dropout
  (``odom_timeout``), an urgent decision that gives it the task it stands on: from that
  odometry leaving this process to the allocations leaving the planner (DDS source timestamps,
  as in ``bench_ros.py``).

``--floor`` adds, per executor, the same flood against a node that only counts the odometry
(raw, an empty callback) and reports like the planner: the most an rclpy node on that executor
takes in on this machine. The machine's load and CPU pressure (PSI: the share of time a
runnable task waited for a CPU) are reported beside every run: on 2 shared cores they decide
much of the result. ``--planner-src`` runs the planner from another ``src`` tree (a patched
copy) against the same benchmark.

Run (about 2 minutes, 4 with ``--floor``; a table of medians over ``--repeats`` runs)::

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=64 .venv/bin/python \
        bench/bench_odom_throughput.py --repeats 3 --floor
"""

import argparse
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import time

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.serialization import serialize_message
from ros_probe import planner_command, probe, Session, spin_node, summarize

from mission_common import messages, qos
from mission_common.input_guard import diagnostic_array, diagnostic_status
from mission_common.topics import ODOM
from ros_helpers import child_env

TASKS = np.array([[0.5, 0.5], [3.5, 0.5], [0.5, 3.5], [3.5, 3.5]])
PROBE = 'probe'
#: The probe agent stands on task 0: when it rejoins, greedy gives it that task.
PROBE_XY = tuple(TASKS[0])
#: Throughput target (odometry messages/s processed) and the agents it is asked for.
TARGET_PER_S = 5000.0
TARGET_AGENTS = 8


def agent_names(n):
    return [f'r{i + 1}' for i in range(n)]


def agent_xy(i):
    """Return where agent ``i`` (0-based) stands: a ring around the middle of the world."""
    a = 2.0 * math.pi * i / 8 + 0.3 * (i // 8)
    return (2.0 + 1.2 * math.cos(a), 2.0 + 1.2 * math.sin(a))


# -- a sender process --------------------------------------------------------------------------

def sender(agents, rate, seconds, start_at):
    """Publish odometry for ``agents`` (global indices); print what was sent as JSON."""
    rclpy.init()
    node = Node(f'odom_sender_{os.getpid()}')
    names = agent_names(max(agents) + 1)
    pubs = [node.create_publisher(Odometry, ODOM.of(names[i]), qos.SENSOR) for i in agents]
    # A few pre-serialised messages per agent, a millimetre apart: published as raw bytes.
    frames = [[serialize_message(messages.odometry_msg(x + 0.001 * k, y, 0.0, 0.0, 'map',
                                                       'base_link', Time())) for k in range(4)]
              for x, y in (agent_xy(i) for i in agents)]
    while (time.time() < start_at + 10.0
           and not all(p.get_subscription_count() > 0 for p in pubs)):
        time.sleep(0.01)
    matched = all(p.get_subscription_count() > 0 for p in pubs)
    time.sleep(max(0.0, start_at - time.time()))
    rounds, k = 0, 0
    cpu0, t0, start = time.process_time(), time.perf_counter(), time.time()
    pairs = list(zip(pubs, frames))
    while (elapsed := time.perf_counter() - t0) < seconds:
        due = rounds + 50 if rate <= 0 else min(int(elapsed * rate) + 1, rounds + 50)
        while rounds < due:
            k = (k + 1) % 4
            for pub, frame in pairs:
                pub.publish(frame[k])
            rounds += 1
        if rate > 0:
            time.sleep(max(0.0, rounds / rate - (time.perf_counter() - t0)))
    end, wall = time.time(), time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    print(json.dumps({'agents': list(agents), 'sent': rounds * len(pubs), 'start': start,
                      'end': end, 'cpu_pct': 100.0 * cpu / wall, 'matched': matched}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def start_senders(n_senders, n_agents, rate, seconds, start_at, workdir):
    procs = []
    for s in range(n_senders):
        agents = ','.join(str(i) for i in range(s, n_agents, n_senders))
        err = open(workdir / f'sender_{s}.log', 'w')
        procs.append((subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), '--sender', agents, '--rate',
             str(rate), '--seconds', str(seconds), '--start-at', repr(start_at)],
            env=child_env(), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=err,
            text=True), err))
    return procs


def floor_node(executor_kind, n_agents, decision_rate):
    """Count odometry (raw, an empty callback) and report it like the planner: the floor.

    The most an rclpy node on this executor takes in on this machine, whatever it does.
    """
    rclpy.init()
    node = Node('planner')
    names = agent_names(n_agents) + [PROBE]
    count, ticks = [0], [0]

    def on_odom(msg):
        count[0] += 1

    def tick():
        ticks[0] += 1
        values = {'odom_received': count[0], 'timer_decisions': ticks[0], 'event_decisions': 0,
                  'allocation': ' '.join(['-1'] * len(names))}
        pub.publish(diagnostic_array(node.get_clock().now().to_msg(), diagnostic_status(
            'planner: floor', node.get_fully_qualified_name(), values)))

    for a in names:
        node.create_subscription(Odometry, ODOM.of(a), on_odom, qos.SENSOR, raw=True)
    pub = node.create_publisher(DiagnosticArray, '/diagnostics', qos.RELIABLE)
    node.create_timer(1.0 / decision_rate, tick)
    return spin_node(node, executor_kind)


# -- one run ---------------------------------------------------------------------------------

def cpu_seconds(pid):
    """Return the user + system CPU seconds of process ``pid`` so far."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def cpu_pressure():
    """Return the share of the last 10 s some runnable task waited for a CPU (PSI), or nan."""
    try:
        line = Path('/proc/pressure/cpu').read_text().splitlines()[0]
    except OSError:
        return math.nan
    return float(line.split()[1].split('=')[1])


def grid_lateness(during, before, period):
    """Return how late each status of ``during`` is behind the decision timer's grid.

    A status is ``(stamp, timer_decisions)``: the k-th regular decision is due at ``ref + k *
    period``, ``ref`` phased by the earliest of the statuses ``before``. A period the timer
    skipped (its decision more than a period late) shifts every later one by a period.
    """
    ref = min(t - k * period for t, k in before)
    return [t - k * period - ref for t, k in during]


def run(executor_kind, n_senders, n_agents, rate, seconds, opts, workdir, floor=False):
    """Flood the planner (or with ``floor`` the floor node) once; return the measured figures."""
    names = agent_names(n_agents) + [PROBE]
    xy = [agent_xy(i) for i in range(n_agents)] + [PROBE_XY]
    period = 1.0 / opts.decision_rate
    params = {'agents': '[' + ','.join(names) + ']', 'decision_rate': opts.decision_rate,
              'event_decisions': opts.event_decisions, 'livelock_steps': 0,
              'odom_timeout': opts.odom_timeout, 'max_input_rate': opts.max_input_rate}
    params.update({'fallback': 'greedy'} if opts.fallback else {'policy': 'greedy'})
    command = planner_command(executor_kind, params)
    if floor:
        command = [sys.executable, str(Path(__file__).resolve()), '--floor-node', executor_kind,
                   '--agents', str(n_agents), '--decision-rate', str(opts.decision_rate)]
    name = f'{"floor" if floor else "planner"}_{executor_kind}_{n_senders}x{n_agents}@{rate}'
    session = Session(command, workdir / f'{name}.log',
                      names, TASKS, own_odom=(PROBE,), src=opts.planner_src)
    player = session.player
    p = names.index(PROBE)
    load = os.getloadavg()[0]
    try:
        player.publish_tasks(xy)
        if not session.wait(lambda: int(player.diag.get('timer_decisions', 0)) >= 3, 30.0,
                            step=0.02):
            raise RuntimeError(f'planner ({executor_kind}) made no regular decisions; see '
                               f'{workdir}')
        t_launch, start_at = time.time(), time.time() + opts.lead
        senders = start_senders(n_senders, n_agents, rate, seconds, start_at, workdir)
        session.wait(lambda: time.time() >= start_at, opts.lead + 1.0, step=0.02)
        cpu0, t0 = cpu_seconds(session.proc.pid), time.perf_counter()
        own0 = time.process_time()
        samples, missed, probes = [], 0, 0
        while not floor and time.time() < start_at + seconds - 0.5:
            # Wait until the planner took the silent probe agent out, then bring it back.
            if not session.wait(lambda: player.alloc is not None and player.alloc[p] == -1,
                                2.0, step=0.02):
                missed += 1
                continue
            session.spin_for(0.05)
            probes += 1
            sample = probe(session, lambda: player.odom(p, PROBE_XY), lambda a: a[p] == 0)
            if sample is None:
                missed += 1
            else:
                samples.append(sample)
            session.spin_for(opts.probe_every)
        session.wait(lambda: all(s.poll() is not None for s, _ in senders), seconds + 30.0,
                     step=0.02)
        cpu = cpu_seconds(session.proc.pid) - cpu0
        busy = time.perf_counter() - t0
        own = time.process_time() - own0
        sent_by = []
        for proc, err in senders:
            out, _ = proc.communicate(timeout=30)
            err.close()
            sent_by.append(json.loads(out.strip().splitlines()[-1]))
        t_start = min(s['start'] for s in sent_by)
        t_end = max(s['end'] for s in sent_by)
        pressure = cpu_pressure()
        session.spin_for(2.5 * period)
    finally:
        session.close()
    log = player.diag_log
    before = [(t, d) for t, d in log if t < t_start]
    after = [(t, d) for t, d in log if t > t_end]
    if not before or not after:
        raise RuntimeError('no planner status before or after the flood')
    (ta, da), (tb, db) = before[-1], after[0]
    during = [(t, int(d['timer_decisions'])) for t, d in log if ta < t <= tb]
    periods = round((tb - ta) / period)
    duration = t_end - t_start
    sent = sum(s['sent'] for s in sent_by) + probes
    processed = int(db['odom_received']) - int(da['odom_received'])
    # The grid phased by the earliest of the last status before the flood and those during it
    # (the timer is phased to the first decision: statuses from the first regular one on): a
    # period skipped during the flood shows as a period late. Those while the senders started
    # (new DDS participants to discover) are measured against the grid from before that.
    grid = [(t, int(d['timer_decisions'])) for t, d in before if int(d['timer_decisions'])]
    late = grid_lateness(during, grid[-1:] + during, period)
    quiet = [g for g in grid if g[0] < t_launch]
    lead_late = grid_lateness([g for g in grid if g[0] >= t_launch], quiet[-10:] or grid[:1],
                              period)
    flood = sum(int(v) for k, v in db.items() if k.endswith(':flood'))
    out = {
        'executor': f'{executor_kind} (floor)' if floor else executor_kind,
        'senders': n_senders, 'agents': n_agents, 'rate': rate,
        'seconds': duration, 'sent': sent, 'sent_per_s': sent / duration,
        'processed': processed, 'processed_per_s': processed / duration,
        'processed_pct': 100.0 * processed / max(sent, 1), 'rejected_flood': flood,
        'timer_decisions': int(db['timer_decisions']) - int(da['timer_decisions']),
        'periods': periods, 'max_late_ms': 1e3 * max(late, default=0.0),
        'event_decisions': int(db['event_decisions']) - int(da['event_decisions']),
        'planner_cpu_pct': 100.0 * cpu / busy, 'bench_cpu_pct': 100.0 * own / busy,
        'sender_cpu_pct': [round(s['cpu_pct'], 1) for s in sent_by],
        'senders_matched': all(s['matched'] for s in sent_by), 'load_1min': load,
        'cpu_pressure_pct': pressure,
        'probe': {**summarize(samples), 'missed': missed},
        'late_ms': [round(1e3 * v, 2) for v in late], 'decision_rate': opts.decision_rate,
        'lead_max_late_ms': 1e3 * max(lead_late, default=0.0)}
    print(f'  {out["executor"]}, {n_senders} senders x {n_agents} agents @ {rate:.0f}/s: sent '
          f'{out["sent_per_s"]:,.0f}/s, processed {out["processed_per_s"]:,.0f}/s '
          f'({out["processed_pct"]:.1f}%), decisions {out["timer_decisions"]}/{periods}, late '
          f'{out["max_late_ms"]:.1f} ms (while the senders started: '
          f'{out["lead_max_late_ms"]:.1f} ms), probe median '
          f'{out["probe"].get("median_ms", math.nan):.2f} ms (n={out["probe"].get("n", 0)}, '
          f'missed {missed}), CPU: planner '
          f'{out["planner_cpu_pct"]:.0f}%, senders {out["sender_cpu_pct"]}, this process '
          f'{out["bench_cpu_pct"]:.0f}%; load {load:.2f}, CPU pressure {pressure:.0f}%',
          flush=True)
    return out


# -- the table -------------------------------------------------------------------------------

def kept(r):
    return r['timer_decisions'] >= r['periods'] and r['max_late_ms'] < 1e3 / r['decision_rate']


def median_row(runs):
    """Median of the numbers of ``runs`` (one configuration), plus worst-case decisions."""
    first = runs[0]
    keys = ('sent_per_s', 'processed_per_s', 'processed_pct', 'max_late_ms', 'planner_cpu_pct',
            'load_1min', 'cpu_pressure_pct')
    row = {k: first[k] for k in ('executor', 'senders', 'agents', 'rate')}
    row.update({k: float(np.median([r[k] for r in runs])) for k in keys})
    row['decisions'] = ' '.join(f'{r["timer_decisions"]}/{r["periods"]}' for r in runs)
    row['all_kept'] = all(kept(r) for r in runs)
    row['probe_median_ms'] = float(np.median([r['probe'].get('median_ms', math.nan)
                                              for r in runs]))
    row['probe_p99_ms'] = float(np.max([r['probe'].get('p99_ms', math.nan) for r in runs]))
    row['probe_missed'] = sum(r['probe']['missed'] for r in runs)
    row['runs'] = len(runs)
    return row


def table(rows):
    head = ('| executor | senders | agents | rate/agent | sent/s | processed/s | % processed '
            '| decisions kept (per run) | worst late | probe median / p99 | planner CPU '
            '| load, CPU pressure |')
    lines = [head, '|' + '---|' * head.count(' | ') + '---|']
    for r in rows:
        rate = 'max' if r['rate'] <= 0 else f'{r["rate"]:.0f}/s'
        missed = f' ({r["probe_missed"]} missed)' if r['probe_missed'] else ''
        probe_text = ('-' if math.isnan(r['probe_median_ms']) else
                      f'{r["probe_median_ms"]:.2f} / {r["probe_p99_ms"]:.2f} ms{missed}')
        lines.append(
            f'| {r["executor"]} | {r["senders"]} | {r["agents"]} | {rate} '
            f'| {r["sent_per_s"]:,.0f} | {r["processed_per_s"]:,.0f} '
            f'| {r["processed_pct"]:.1f}% | {r["decisions"]} '
            f'{"(all kept)" if r["all_kept"] else "(MISSED)"} | {r["max_late_ms"]:.1f} ms '
            f'| {probe_text} '
            f'| {r["planner_cpu_pct"]:.0f}% '
            f'| {r["load_1min"]:.2f}, {r["cpu_pressure_pct"]:.0f}% |')
    return '\n'.join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--executors', nargs='+', default=['events', 'single'],
                        choices=('events', 'single'))
    parser.add_argument('--senders', nargs='+', type=int, default=[2])
    parser.add_argument('--agents', type=int, default=TARGET_AGENTS)
    parser.add_argument('--rates', nargs='+', type=float, default=[700.0],
                        help='odometry messages/s per agent (0 = as fast as the senders can)')
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--decision-rate', type=float, default=10.0)
    parser.add_argument('--event-decisions', default='urgent',
                        choices=('urgent', 'all', 'none'))
    parser.add_argument('--odom-timeout', type=float, default=0.2,
                        help='the planner odom_timeout: how long the probe agent is silent')
    parser.add_argument('--max-input-rate', type=float, default=2000.0,
                        help='the planner max_input_rate (its default)')
    parser.add_argument('--probe-every', type=float, default=0.2)
    parser.add_argument('--lead', type=float, default=5.0,
                        help='seconds for the senders to start and match before the flood')
    parser.add_argument('--fallback', action='store_true',
                        help='fallback:=greedy instead of policy:=greedy')
    parser.add_argument('--floor', action='store_true',
                        help='also run the floor node (empty raw callbacks) per executor')
    parser.add_argument('--planner-src', default='',
                        help="the planner's packages from this src directory (a patched copy)")
    parser.add_argument('--json', default='')
    parser.add_argument('--workdir', default='/tmp/bench_odom_throughput')
    parser.add_argument('--sender', help=argparse.SUPPRESS)
    parser.add_argument('--floor-node', choices=('events', 'single'), help=argparse.SUPPRESS)
    parser.add_argument('--rate', type=float, default=0.0, help=argparse.SUPPRESS)
    parser.add_argument('--start-at', type=float, default=0.0, help=argparse.SUPPRESS)
    opts = parser.parse_args(argv)
    if opts.sender:
        return sender([int(i) for i in opts.sender.split(',')], opts.rate, opts.seconds,
                      opts.start_at)
    if opts.floor_node:
        return floor_node(opts.floor_node, opts.agents, opts.decision_rate)
    workdir = Path(opts.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    print(f'load average at start: {os.getloadavg()}; {os.cpu_count()} cores', flush=True)
    runs, rows = [], []
    for kind in opts.executors:
        for floor in (False, True) if opts.floor else (False,):
            for n_senders in opts.senders:
                for rate in opts.rates:
                    these = [run(kind, n_senders, opts.agents, rate, opts.seconds, opts,
                                 workdir, floor) for _ in range(opts.repeats)]
                    runs += these
                    rows.append(median_row(these))
    print(f'load average at end: {os.getloadavg()}')
    print(f'\nmedians of {opts.repeats} runs of {opts.seconds:.0f} s; event_decisions:='
          f'{opts.event_decisions}, decision_rate {opts.decision_rate:g} Hz, '
          f'{"fallback" if opts.fallback else "policy"}:=greedy, +1 probe agent\n')
    print(table(rows))
    judged = [r for r in rows if r['agents'] >= TARGET_AGENTS and r['executor'] == 'events']
    ok = bool(judged) and all(r['processed_per_s'] >= TARGET_PER_S and r['all_kept']
                              for r in judged)
    print(f'\ntarget (events executor, >= {TARGET_AGENTS} agents): >= {TARGET_PER_S:,.0f}/s '
          f'processed, every regular decision kept -> {"PASS" if ok else "FAIL"}')
    if opts.json:
        Path(opts.json).write_text(json.dumps({'runs': runs, 'rows': rows}, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
