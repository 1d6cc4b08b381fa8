"""The shipped RViz config parses and shows only topics the stack has, with matching QoS."""

from pathlib import Path

import yaml

from mission_common import topics
from mission_common.params_file import defaults
from mission_planner.node.params import PlannerParams

RVIZ = Path(__file__).resolve().parents[1] / 'src' / 'mission_planner' / 'rviz' / 'mission.rviz'
#: RViz's QoS words for each profile of mission_common.qos.
RVIZ_QOS = {'latched': ('Reliable', 'Transient Local'), 'reliable': ('Reliable', 'Volatile'),
            'sensor': ('Best Effort', 'Volatile')}


def topic_settings(node):
    """Every ``Topic:`` mapping in the config (displays and tools)."""
    if isinstance(node, dict):
        if isinstance(node.get('Topic'), dict):
            yield node['Class'], node['Topic']
        for value in node.values():
            yield from topic_settings(value)
    elif isinstance(node, list):
        for value in node:
            yield from topic_settings(value)


def known_topics():
    """Absolute name -> Topic for the default deployment (root namespace, default agents)."""
    agents = defaults(PlannerParams)['agents']
    known = {}
    for topic in topics.ALL:
        names = [topic.of(f'/{a}') for a in agents] if topic.per_agent else [topic.name]
        known.update({'/' + n.lstrip('/'): topic for n in names})
    return known


def test_rviz_config_parses_with_the_map_frame():
    config = yaml.safe_load(RVIZ.read_text())
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == defaults(PlannerParams)['frame_id']
    assert {d['Class'] for d in manager['Displays']} >= {
        'rviz_default_plugins/MarkerArray', 'rviz_default_plugins/PoseArray',
        'rviz_default_plugins/Odometry'}


def test_rviz_names_only_existing_topics_with_compatible_qos():
    known = known_topics()
    shown = list(topic_settings(yaml.safe_load(RVIZ.read_text())))
    assert len(shown) >= 4
    for plugin, setting in shown:
        name = setting['Value']
        assert name in known, f'{plugin} shows {name}, which the stack does not have'
        reliability, durability = RVIZ_QOS[known[name].qos_name]
        if plugin.endswith('SetGoal'):  # a publisher: tasks/add is reliable and volatile
            assert name == '/' + topics.TASK_ADD.name
        assert setting['Reliability Policy'] == reliability, name
        assert setting['Durability Policy'] == durability, name
