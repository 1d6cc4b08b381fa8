"""Write docs/dashboard.png: the dashboard during a 5-robot mission, in headless Chromium.

The one-process stack (5 robots, 12 named tasks, two with deadlines the robots cannot meet) runs
with ``dashboard:=true``; the page gets a pin, a forbidden pair, a cancelled task and a
priority from its own buttons, robot1 is selected, and the page is shot once the planner has
warned about the late tasks. Run from the repository root (``make browser`` first)::

    .venv/bin/python tools/dashboard_screenshot.py [--out docs/dashboard.png]
"""

import argparse
from pathlib import Path
import sys
import tempfile

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'tests')] + [str(ROOT / 'src' / p) for p in (
    'mission_common', 'task_server', 'agent_sim', 'mission_planner', 'mission_dashboard')]

from mission_common.testing import set_test_environment  # noqa: E402

set_test_environment()

from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import Select  # noqa: E402

from dashboard_support import (  # noqa: E402
    answer,
    chromium,
    click,
    dashboard_of,
    live_stack,
    wait_page,
)

LATE = '#late li:not(.none)'
NAMES = ['dock A', 'shelf 3', 'charger', 'inspect pump', 'pallet 7', 'door check', 'shelf 9',
         'sample lab', 'dock B', 'valve 12', 'pallet 2', 'window survey']
POINTS = [(1.0, 8.5), (3.2, 6.8), (5.0, 5.0), (8.6, 8.8), (7.4, 2.2), (2.0, 2.5), (6.3, 7.6),
          (9.0, 5.5), (4.2, 1.0), (1.2, 5.6), (8.2, 0.8), (5.6, 9.2)]
MISSION = {
    'world_size': 10.0,
    'agents': [{'name': f'robot{i + 1}', 'x': x, 'y': y} for i, (x, y) in enumerate(
        [(0.5, 0.5), (9.5, 9.5), (0.5, 9.5), (9.5, 0.5), (5.0, 3.5)])],
    'tasks': [{'name': name, 'x': x, 'y': y, **({'window_close': 4.0} if k in (3, 7) else {})}
              for k, (name, (x, y)) in enumerate(zip(NAMES, POINTS))],
}


def command(driver, task: int, button: str, robot: str = ''):
    click(driver, f'#tasks tbody tr[data-task-index="{task}"]')
    if robot:
        wait_page(driver, lambda d: Select(d.find_element(By.ID, 'task-agent'))
                  .select_by_visible_text(robot) or True)
    click(driver, button)
    return answer(driver)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', default=str(ROOT / 'docs' / 'dashboard.png'))
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp, live_stack(
            Path(tmp), '-p', 'agents:=[robot1,robot2,robot3,robot4,robot5]',
            '-p', 'world_size:=10.0', '-p', 'speed:=0.25', '-p', 'agent_speed:=0.25',
            mission=MISSION) as (stack, probe):
        driver = chromium()
        try:
            driver.set_window_size(1500, 960)
            driver.get(dashboard_of(stack).url)
            wait_page(driver, lambda d: d.find_element(By.ID, 'connection').get_attribute(
                'data-connected') == 'true')
            print(command(driver, 0, '#pin', 'robot3'))
            print(command(driver, 6, '#forbid', 'robot2'))
            print(command(driver, 10, '#cancel-task'))
            print(command(driver, 2, '#set-priority'))
            click(driver, '#agents tbody tr[data-agent-index="0"]')
            wait_page(driver, lambda d: d.find_element(By.ID, 'planner').get_attribute(
                'data-level') == 'WARN' and d.find_elements(By.CSS_SELECTOR, LATE),
                timeout=60, message='the planner never warned about the late tasks')
            driver.save_screenshot(args.out)
            print(f'wrote {args.out}')
        finally:
            driver.quit()
    return 0


if __name__ == '__main__':
    sys.exit(main())
