"""The observer benchmark's ROS rows: seeded missions through the whole stack, correction off/on.

One process per run of :func:`ros_mission` (``mission_main.running_stack``: task server, one
agent node per robot, the planner): the agents are outside robots to the planner (goal_pose in,
odom out; it knows nothing else of them), with true speeds 3:1 around the planner's
``agent_speed`` (1.48 m/s), cycled over the fleet (1.5, 0.5, 1.5 x), set per namespace in a
params file (or other true speeds, and detour zones: every agent's ``detour_zones``). A probe
node beside them reads the planner's ``/diagnostics``: the ``predicted_completion_s`` of the
first status with at least half the tasks done is the forecast at half-way, compared with the
mission's actual time (first decision to the last task done,
:class:`~mission_planner.node.mission_main.MissionResult` ``seconds``: the same origin).
"""

from dataclasses import dataclass
import math
import tempfile
import time

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.node import Node

from mission_common import qos
from mission_common.node_main import spin_until_done
from mission_planner.node.mission_main import find_config, mission_result, running_stack

#: True speed over the modelled one, cycled over the fleet (3:1 apart).
TRUE_SPEEDS = (1.5, 0.5)
MODELLED_SPEED = 1.48
#: The mission file's world side (m): detour zones are given in unit-square units.
WORLD_SIZE = 4.0


@dataclass
class RosRun:
    """One mission: complete, its seconds, the forecast at half-way (nan: none seen)."""

    complete: bool
    seconds: float
    half_forecast: float


class HalfWayProbe(Node):
    """Keeps the planner's first ``predicted_completion_s`` with half the tasks done."""

    def __init__(self, **kwargs):
        super().__init__('observer_probe', **kwargs)
        self.half_forecast = math.nan
        self._sub = self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                                             qos.RELIABLE)

    def _on_diag(self, msg):
        for status in msg.status:
            if not status.name.startswith('planner') or math.isfinite(self.half_forecast):
                continue
            values = {kv.key: kv.value for kv in status.values}
            done, tasks = int(values.get('tasks_done', 0)), int(values.get('tasks', -1))
            if tasks > 0 and tasks > done and 2 * done >= tasks:
                self.half_forecast = float(values.get('predicted_completion_s', 'nan'))


def speeds_file(n_agents: int, speeds=TRUE_SPEEDS, zones=()) -> str:
    """Write the agents' true speeds and detour zones (per namespace) to a params file.

    :param zones: :class:`~mission_planner.experiments.mismatch.DetourZone` s in unit-square units.
    :returns: the file's path.
    """
    lines = []
    flat = [v for z in zones for v in (z.x0 * WORLD_SIZE, z.y0 * WORLD_SIZE, z.x1 * WORLD_SIZE,
                                       z.y1 * WORLD_SIZE, z.factor)]
    for i in range(n_agents):
        factor = speeds[i % len(speeds)]
        lines += [f'/robot{i + 1}/agent:', '  ros__parameters:',
                  f'    speed: {factor * MODELLED_SPEED}']
        if flat:
            lines.append(f'    detour_zones: [{", ".join(str(float(v)) for v in flat)}]')
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        f.write('\n'.join(lines) + '\n')
    return f.name


def ros_mission(seed: int, correction: bool, n_agents: int, n_tasks: int, policy: str,
                speeds: str, timeout: float = 120.0, model_file: str = '') -> RosRun:
    """Run one seeded mission; return what it took and the forecast at half-way.

    :param model_file: the planner's ``model_file`` (the observer's model from earlier runs).
    """
    agents = ','.join(f'robot{i + 1}' for i in range(n_agents))
    args = ['mission', '--ros-args', '--log-level', 'warn',
            '--params-file', str(find_config('mission.yaml')), '--params-file', speeds,
            '-p', f'seed:={seed}', '-p', f'agents:=[{agents}]', '-p', f'random_tasks:={n_tasks}',
            '-p', f'policy:={policy}', '-p', f'model_correction:={str(correction).lower()}']
    if model_file:
        args += ['-p', f'model_file:={model_file}']
    with running_stack(args) as (stack, spinner):
        probe = HalfWayProbe(context=stack.context)
        spinner.add_node(probe)
        try:
            spin_until_done(spinner, stack.finished, stack.context,
                            deadline=time.monotonic() + timeout)
            result = mission_result(stack)
            half = probe.half_forecast
        finally:
            spinner.remove_node(probe)
            probe.destroy_node()
    return RosRun(result.complete, result.seconds if result.complete else math.nan, half)


def ros_rows(missions: int, seed: int, n_agents: int = 2, n_tasks: int = 3,
             policy: str = 'learned', log=print, speeds=TRUE_SPEEDS, zones=(),
             warm: bool = False) -> dict:
    """Run ``missions`` seeded missions, correction off and on (interleaved); print a summary.

    :param warm: the on arm's planner keeps its observer from one mission to the next (its
        ``model_file``, in a temporary directory): a planner that restarts in the same world.

    :returns: ``{'off': seconds, 'on': seconds, 'forecast_error': (on arm) relative error of
        the forecast at half-way}``, arrays over the missions (nan: incomplete, no forecast).
    """
    world = f'speeds {":".join(f"{v:g}" for v in speeds)}' + (
        f', zones {";".join(f"{z.x0:g},{z.y0:g},{z.x1:g},{z.y1:g},{z.factor:g}" for z in zones)}'
        if zones else '')
    speeds = speeds_file(n_agents, speeds, zones)
    seconds = {'off': np.full(missions, math.nan), 'on': np.full(missions, math.nan)}
    forecast_error = np.full(missions, math.nan)
    with tempfile.TemporaryDirectory(prefix='observer-model-') as model_dir:
        model_file = f'{model_dir}/observer.json' if warm else ''
        for k in range(missions):
            for arm in ('off', 'on'):
                run = ros_mission(seed + k, arm == 'on', n_agents, n_tasks, policy, speeds,
                                  model_file=model_file if arm == 'on' else '')
                seconds[arm][k] = run.seconds
                if arm == 'on':
                    forecast_error[k] = (run.half_forecast - run.seconds) / run.seconds
            log(f'  ROS mission seed {seed + k}: off {seconds["off"][k]:.2f} s, on '
                f'{seconds["on"][k]:.2f} s, forecast at half-way '
                f'{100 * forecast_error[k]:+.1f}%', flush=True)
    off, on = seconds['off'], seconds['on']
    diff = on - off
    ok = np.isfinite(diff)
    half = 1.96 * diff[ok].std(ddof=1) / math.sqrt(ok.sum()) if ok.sum() > 1 else math.nan
    gain, gain_half = -100 * diff[ok].mean() / off[ok].mean(), 100 * half / off[ok].mean()
    error = forecast_error[np.isfinite(forecast_error)]
    print(f'ROS, {missions} missions (seeds {seed}..{seed + missions - 1}), {policy} '
          f'{n_agents}x{n_tasks}, {world}{", warm" if warm else ""}: off '
          f'{np.nanmean(off):.2f} s, on '
          f'{np.nanmean(on):.2f} s, on - off {diff[ok].mean():+.2f} +- {half:.2f} s '
          f'({gain:+.1f}% +- {gain_half:.1f}% shorter, 95%), incomplete {int((~ok).sum())}; '
          f'forecast at half-way: signed {100 * error.mean():+.1f}%, mean abs '
          f'{100 * np.abs(error).mean():.1f}%, within 15% in '
          f'{100 * (np.abs(error) <= 0.15).mean():.0f}% of {error.size}', flush=True)
    return {**seconds, 'forecast_error': forecast_error}
