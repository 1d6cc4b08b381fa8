r"""The dashboard at 10 robots x 30 tasks: how far the page lags, and what it costs the planner.

Seeded random 10 x 30 missions (a 20 m world, so a mission outlasts the measurement) run through
the one-process stack (``mission``'s, the default planner: the ``fleet`` layer) three times
each, paired: **off** (no dashboard), **served** (``dashboard:=true``, no page open) and **on**
(``dashboard:=true`` and a headless Chromium page connected to it, drawing every update, on the
same cores); the order rotates from seed to seed. Per arm:

- **decision time**: the planner's own p50 / p99 of its regular decisions, in the deciding
  thread's CPU time (as the decision bar of 10 x 30, ``mission_planner.fleet.budget.
  decision_bar_s``, is kept) and the wall-clock p99 (where a busy process would show),
  from its ``/diagnostics`` (``decision_ms_p50``, ``decision_ms_p99``, ``decision_wall_ms_p99``)
  at the end of the arm.
- **page main thread** (on only): the share of wall time the page's main thread was busy
  (Chrome's ``Performance.getMetrics`` ``TaskDuration``).
- **page lag** (on only): from the decision's start to the page drawing it (the page marks the
  decision time it drew on ``<body data-decision-time>``; a MutationObserver in the page takes
  the wall clock when it changes, set against the monotonic clock by the offset between the
  two); compared with one decision period.

Run (about 3 minutes; ``make browser`` first)::

    ROS_DOMAIN_ID=73 .venv/bin/python bench/bench_dashboard.py [--seeds 3] [--decisions 40]
"""

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import time

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
import numpy as np
from selenium.webdriver.common.by import By

from dashboard_support import chromium, dashboard_of, live_stack, wait_page
from mission_common.mission import mission_to_dict, random_mission
from mission_planner.fleet.budget import decision_bar_s

AGENTS, TASKS, WORLD = 10, 30, 20.0
DECISION_RATE = 2.0
ARMS = ('off', 'served', 'on')
#: Collects, in the page, the wall clock at which each new decision is drawn.
OBSERVER = """
window.benchLags = [];
let last = null;
new MutationObserver(() => {
  const t = parseFloat(document.body.dataset.decisionTime);
  if (t && t !== last) { last = t; window.benchLags.push([Date.now() / 1000, t]); }
}).observe(document.body, {attributes: true, attributeFilter: ['data-decision-time']});
"""


def mission(seed: int) -> dict:
    names = [f'robot{i + 1}' for i in range(AGENTS)]
    return mission_to_dict(random_mission(np.random.default_rng(seed), AGENTS, TASKS,
                                          world_size=WORLD, radius=0.05, agent_names=names))


def run_arm(seed: int, dashboard: bool, page: bool, decisions: int) -> dict:
    """Run one mission for ``decisions`` decisions; return the planner's times, the page's lag."""
    names = ','.join(f'robot{i + 1}' for i in range(AGENTS))
    with tempfile.TemporaryDirectory() as tmp, live_stack(
            Path(tmp), '-p', f'agents:=[{names}]', '-p', f'world_size:={WORLD}',
            '-p', f'decision_rate:={DECISION_RATE}', mission=mission(seed),
            dashboard=dashboard, speed=1.48) as (stack, probe):
        driver = None
        try:
            if page:
                driver = chromium()
                driver.get(dashboard_of(stack).url)
                wait_page(driver, lambda d: len(d.find_elements(
                    By.CSS_SELECTOR, '#tasks tbody tr')) == TASKS, timeout=30)
                driver.execute_script(OBSERVER)
                driver.execute_cdp_cmd('Performance.enable', {})
                busy_before, began = page_busy_s(driver), time.monotonic()
            start = len(probe.explanations)
            done = probe.when(lambda p: len(p.explanations) >= start + decisions)
            done.result(timeout=decisions / DECISION_RATE * 3 + 30)
            drawn = list(driver.execute_script('return window.benchLags;')) if driver else []
            # The decision times are this process's time.monotonic(); the page's clock is the
            # wall clock (one machine): the offset between the two, taken now.
            offset = time.time() - time.monotonic()
            lags = [wall - (t + offset) for wall, t in drawn]
            page_cpu = ((page_busy_s(driver) - busy_before) / (time.monotonic() - began)
                        if driver else None)
        finally:
            if driver is not None:
                driver.quit()
        planner = next(v for k, v in probe.diagnostics.items() if k.endswith(': allocation'))
    return {'decision': {k: float(planner[k]) for k in (
        'decision_ms_p50', 'decision_ms_p99', 'decision_wall_ms_p99')}, 'page_lag_s': lags[1:],
        'page_main_thread_share': page_cpu}


def page_busy_s(driver) -> float:
    """Seconds the page's main thread has spent on tasks (Chrome's Performance metrics)."""
    metrics = driver.execute_cdp_cmd('Performance.getMetrics', {})['metrics']
    return next(m['value'] for m in metrics if m['name'] == 'TaskDuration')


def percentiles(values) -> dict:
    a = np.asarray(values, dtype=float)
    if not len(a):
        return {'n': 0}
    return {'n': int(len(a)), 'p50_ms': float(np.percentile(a, 50) * 1e3),
            'p99_ms': float(np.percentile(a, 99) * 1e3), 'max_ms': float(a.max() * 1e3)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--seed', type=int, default=7300, help='first mission seed')
    parser.add_argument('--decisions', type=int, default=40, help='decisions measured per arm')
    parser.add_argument('--json', default='', help='also write the results here')
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    started = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())
    decisions = {arm: [] for arm in ARMS}
    page_lags, page_shares = [], []
    for k in range(args.seeds):
        seed = args.seed + k
        for arm in ARMS[k % 3:] + ARMS[:k % 3]:
            out = run_arm(seed, arm != 'off', arm == 'on', args.decisions)
            decisions[arm].append({'seed': seed, **out['decision']})
            page_lags += out['page_lag_s']
            if arm == 'on':
                page_shares.append(out['page_main_thread_share'])
            print(f'seed {seed} {arm}: decision {out["decision"]}'
                  + (f', page lag {percentiles(out["page_lag_s"])}, page main thread busy '
                     f'{out["page_main_thread_share"]:.1%}' if arm == 'on' else ''), flush=True)
    bar_ms = decision_bar_s(TASKS) * 1e3
    period_ms = 1e3 / DECISION_RATE
    summary = {
        'date': started, 'load_1min': [load_before, os.getloadavg()[0]],
        'fleet': f'{AGENTS}x{TASKS}', 'seeds': [args.seed, args.seed + args.seeds - 1],
        'decisions_per_arm': args.decisions, 'bar_ms': bar_ms, 'period_ms': period_ms,
        **{f'decision_{arm}': decisions[arm] for arm in ARMS},
        'page_lag': percentiles(page_lags), 'page_main_thread_share': page_shares,
    }
    worst = max(d['decision_ms_p99'] for d in decisions['on'])
    summary['decision_p99_within_bar'] = worst <= bar_ms
    summary['page_within_period'] = summary['page_lag'].get('max_ms', 1e9) <= period_ms
    print(json.dumps(summary, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
