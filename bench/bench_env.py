"""Import first in a benchmark: the packages from the source tree, DDS kept on this machine.

``make bench`` sets the environment already; this makes ``python bench/<name>.py`` safe too.
"""

import os
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
for _path in [ROOT / 'tests'] + [ROOT / 'src' / p for p in ('mission_common', 'task_server',
                                                           'agent_sim', 'mission_planner')]:
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
