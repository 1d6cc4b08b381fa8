"""Task deadlines end to end: the task server's tasks/windows, the planner's WARN and reason.

The whole stack in one process (``mission_main.running_stack``) on a mission file whose task 0
must be done 0.2 s after the mission start, well before any robot can reach it, while task 1
has a loose deadline and task 2 none: the planner's ``/diagnostics`` turns WARN naming task 0
only, and the decision explanation carries the reason (``late``). A ``tasks/windows`` from
anyone but the task server is rejected with a counter (``foreign_publisher``: while it is in
the graph, malformed or not) and the last good windows kept.
"""

import json

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String
import yaml

from mission_common import qos
from mission_planner.node.mission_main import find_config, running_stack
from ros_helpers import send_until_counted, spin_until

MISSION = {
    'world_size': 4.0,
    'agents': [{'name': 'robot1', 'x': 0.5, 'y': 0.5}, {'name': 'robot2', 'x': 0.5, 'y': 3.5}],
    'tasks': [{'x': 3.5, 'y': 0.5, 'radius': 0.05, 'window_close': 0.2},
              {'x': 3.5, 'y': 3.5, 'radius': 0.05, 'window_close': 1000.0},
              {'x': 2.0, 'y': 2.0, 'radius': 0.05}],
}


class Probe(Node):
    """Records the planner's diagnostics and the explanations."""

    def __init__(self, **kwargs):
        super().__init__('deadline_probe', **kwargs)
        self.diags, self.explanations = [], []
        self.subs = [
            self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                                     qos.RELIABLE),
            self.create_subscription(String, 'mission/explanation',
                                     lambda m: self.explanations.append(json.loads(m.data)),
                                     qos.LATCHED)]

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.startswith('planner'):
                self.diags.append((status.level, status.message,
                                   {kv.key: kv.value for kv in status.values}))

    def warned(self):
        return [d for d in self.diags if d[0] == b'\x01' and 'predicted late' in d[1]]


def test_a_task_predicted_past_its_deadline_is_a_warn_with_the_reason(tmp_path):
    path = tmp_path / 'deadline.yaml'
    path.write_text(yaml.safe_dump(MISSION))
    args = ['mission', '--ros-args', '--log-level', 'error', '--params-file',
            str(find_config('mission.yaml')), '-p', f'mission_file:={path}',
            '-p', 'policy:=greedy']
    with running_stack(args) as (stack, spinner):
        probe = Probe(context=stack.context)
        spinner.add_node(probe)
        try:
            assert spin_until(spinner, probe.warned, 10.0), probe.diags[-3:]
            level, message, values = probe.warned()[-1]
            assert 'task 0 done at' in message and 'deadline 0.2 s' in message
            assert 'task 1' not in message and 'task 2' not in message
            assert values['late_tasks'] == '0'
            assert float(values['mission_time_s']) > 0.0
            assert spin_until(spinner, lambda: any(e.get('late') for e in probe.explanations),
                              5.0)
            late = next(e['late'] for e in probe.explanations if e.get('late'))
            assert [d['task'] for d in late] == [0]
            assert late[0]['deadline_s'] == 0.2 and late[0]['predicted_s'] > 0.2
            assert all('late' in e for e in probe.explanations)

            # A malformed windows message of a second publisher: counted, the last good
            # windows kept (WARN again once that publisher is gone).
            bad = Float64MultiArray(data=[1.0, 2.0])
            pub = probe.create_publisher(Float64MultiArray, 'tasks/windows', qos.LATCHED)
            send_until_counted(spinner, stack.planner, 'tasks/windows:foreign_publisher',
                               lambda: pub.publish(bad))
            probe.destroy_publisher(pub)
            seen = len(probe.diags)
            assert spin_until(spinner, lambda: len(probe.warned()) and len(probe.diags) > seen
                              and probe.diags[-1][0] == b'\x01', 10.0), probe.diags[-1]
        finally:
            spinner.remove_node(probe)
            probe.destroy_node()
