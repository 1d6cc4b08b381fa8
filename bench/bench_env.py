"""Import first in a benchmark: the packages from the source tree, DDS kept on this machine.

``make bench`` sets the environment already; this makes ``python bench/<name>.py`` safe too. A
benchmark's nodes write under a ROS_HOME of its own (a temporary folder unless one is set), not
the user's ``~/.ros``: the planner saves guided policies there.
"""

import os
from pathlib import Path
import sys
import tempfile

ROOT = Path(__file__).resolve().parents[1]
for _path in [ROOT / 'tests'] + [ROOT / 'src' / p for p in ('mission_common', 'task_server',
                                                           'agent_sim', 'mission_planner',
                                                           'mission_dashboard')]:
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if not os.environ.get('ROS_HOME'):
    os.environ['ROS_HOME'] = tempfile.mkdtemp(prefix='mission-bench-ros-home-')
