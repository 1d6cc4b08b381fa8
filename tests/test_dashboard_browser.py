"""The dashboard in headless Chromium against a live one-process stack.

The stack (task server, two crawling agents, planner, dashboard) runs in this process for the
module; the page is driven with Selenium and every effect is checked on the stack's topics
(:class:`dashboard_support.TopicProbe` Futures), never by sleeping. Every operator command is
sent from the page at least once.
"""

import pytest
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import Select

from dashboard_support import (
    answer,
    chromium,
    click,
    dashboard_of,
    live_stack,
    MARKUP_NAME,
    MISSION,
    page_state,
    texts,
    WAIT,
    wait_page,
)

pytestmark = [pytest.mark.slow]


@pytest.fixture(scope='module')
def stack(tmp_path_factory):
    with live_stack(tmp_path_factory.mktemp('dashboard')) as (live, probe):
        assert probe.when(lambda p: p.names is not None and p.alloc is not None
                          and p.operator is not None).result(WAIT)
        yield live, probe


@pytest.fixture(scope='module')
def page(stack):
    driver = chromium()
    try:
        driver.get(dashboard_of(stack[0]).url)
        wait_page(driver, lambda d: d.find_element(By.ID, 'connection').get_attribute(
            'data-connected') == 'true', message='the page never connected')
        yield driver
    finally:
        driver.quit()


def select_task(driver, j):
    click(driver, f'#tasks tbody tr[data-task-index="{j}"]')
    wait_page(driver, lambda d: d.find_element(By.ID, 'selection-title').text.startswith(
        f'Task {j}:'))


def choose_robot(driver, select_id, name):
    wait_page(driver, lambda d: Select(d.find_element(By.ID, select_id))
              .select_by_visible_text(name) or True)


def test_the_page_shows_the_robots_and_tasks_the_topics_carry(stack, page):
    live, probe = stack

    def shown(d):
        names = texts(d, '#tasks tbody .task-name')
        status = [int(s) for s in texts(d, '#tasks tbody .status', 'data-status')]
        robots = texts(d, '#agents tbody .agent-name')
        doing = texts(d, '#agents tbody .agent-task')
        want = [probe.names[j] if j >= 0 else 'none' for j in probe.alloc]
        return (names == probe.names and status == probe.status
                and robots == list(probe.operator['agents']) and doing == want)

    wait_page(page, shown, message='the page never matched the topics')
    assert probe.names == [t['name'] for t in MISSION['tasks']]
    # One marker per robot and task on the map, at the positions the topics give.
    state = page_state(page)
    assert len(page.find_elements(By.CSS_SELECTOR, '#map g.task')) == len(probe.poses)
    assert len(page.find_elements(By.CSS_SELECTOR, '#map g.agent')) == 2
    for row, (x, y) in zip(state['tasks'], probe.poses):
        assert (row['x'], row['y']) == pytest.approx((x, y))
    starts = [(a['x'], a['y']) for a in MISSION['agents']]
    for row, (x, y) in zip(state['agents'], starts):
        assert (row['x'], row['y']) == pytest.approx((x, y), abs=0.3)


def test_a_task_name_with_markup_is_shown_as_text(stack, page):
    j = [t['name'] for t in MISSION['tasks']].index(MARKUP_NAME)
    css = f'#tasks tbody tr[data-task-index="{j}"] .task-name'
    wait_page(page, lambda d: texts(d, css) == [MARKUP_NAME])
    assert texts(page, f'#map g.task[data-task-index="{j}"] text') == [MARKUP_NAME]
    assert not page.find_elements(By.ID, 'bold')
    assert not page.find_elements(By.CSS_SELECTOR, 'main img')
    assert page.execute_script('return window.pwned === undefined')


def test_cancel_from_the_page_makes_the_status_3(stack, page):
    _, probe = stack
    select_task(page, 4)
    click(page, '#cancel-task')
    assert answer(page) == 'cancel epsilon: accepted'
    assert probe.when(lambda p: p.status[4] == 3).result(WAIT)
    wait_page(page, lambda d: texts(
        d, '#tasks tbody tr[data-task-index="4"] .status') == ['cancelled'])
    # The task server's refusal, in its words.
    click(page, '#cancel-task')
    assert answer(page) == 'cancel epsilon: refused (200) task 4 (epsilon) is cancelled'


def test_a_pin_made_on_the_page_holds_in_allocations(stack, page):
    _, probe = stack
    # robot2 (index 1) to alpha (0), far from the task the planner gave it.
    select_task(page, 0)
    choose_robot(page, 'task-agent', 'robot2')
    click(page, '#pin')
    assert answer(page) == 'pin robot2 / alpha: accepted'
    assert probe.when(lambda p: [1, 0] in p.operator['pins']).result(WAIT)
    assert probe.when(lambda p: p.alloc[1] == 0).result(WAIT)
    # It holds: the next three decisions keep robot2 on alpha, as pinned.
    seen = len(probe.explanations)
    assert probe.when(lambda p: len(p.explanations) >= seen + 3).result(WAIT)
    assert all(e['agents'][1]['task'] == 0 and e['agents'][1]['why'] == 'pinned'
               for e in probe.explanations[seen:])
    assert probe.alloc[1] == 0
    wait_page(page, lambda d: 'robot2 (pinned)' in texts(
        d, '#tasks tbody tr[data-task-index="0"]')[0])
    # Released from the robot's panel.
    click(page, '#agents tbody tr[data-agent-index="1"]')
    click(page, '#release')
    assert answer(page) == 'release robot2: accepted'
    assert probe.when(lambda p: not p.operator['pins']).result(WAIT)


def test_pin_from_the_robot_panel(stack, page):
    _, probe = stack
    click(page, '#agents tbody tr[data-agent-index="0"]')
    wait_page(page, lambda d: Select(d.find_element(By.ID, 'agent-task'))
              .select_by_visible_text('3: delta') or True)
    click(page, '#pin-agent')
    assert answer(page) == 'pin robot1 / delta: accepted'
    assert probe.when(lambda p: [0, 3] in p.operator['pins']).result(WAIT)
    click(page, '#release')
    assert answer(page) == 'release robot1: accepted'
    assert probe.when(lambda p: [0, 3] not in p.operator['pins']).result(WAIT)


def test_forbid_allow_and_priority_from_the_page(stack, page):
    _, probe = stack
    select_task(page, 2)
    choose_robot(page, 'task-agent', 'robot1')
    click(page, '#forbid')
    assert answer(page) == 'forbid robot1 / gamma: accepted'
    assert probe.when(lambda p: [0, 2] in p.operator['forbidden']).result(WAIT)
    assert probe.when(lambda p: p.alloc[0] != 2).result(WAIT)
    click(page, '#allow')
    assert answer(page) == 'allow robot1 / gamma: accepted'
    assert probe.when(lambda p: [0, 2] not in p.operator['forbidden']).result(WAIT)

    field = page.find_element(By.ID, 'priority-value')
    field.send_keys(Keys.CONTROL, 'a')
    field.send_keys('4')
    click(page, '#set-priority')
    assert answer(page) == 'priority 4 for gamma: accepted'
    assert probe.when(lambda p: [2, 4.0] in p.operator['priorities']).result(WAIT)
    wait_page(page, lambda d: texts(
        d, '#tasks tbody tr[data-task-index="2"] td')[4] == '4')


def test_a_click_on_the_map_adds_a_task_there(stack, page):
    _, probe = stack
    before = len(probe.poses)
    click(page, '#add-mode')
    svg = page.find_element(By.ID, 'map')
    # The map's centre is the world's; its shorter side is the world's 4 m and a 5% margin
    # on each side: a tenth of it right of the centre is 0.44 m.
    page.execute_script(
        'const r = arguments[0].getBoundingClientRect();'
        'const side = Math.min(r.width, r.height);'
        'arguments[0].dispatchEvent(new MouseEvent("click", {bubbles: true, '
        'clientX: r.left + r.width / 2 + side * 0.1, clientY: r.top + r.height / 2}));', svg)
    assert answer(page).startswith('add a task at (2.4')
    assert page.find_element(By.ID, 'answer').text.endswith(f'accepted (task {before})')
    assert probe.when(lambda p: len(p.poses) == before + 1).result(WAIT)
    x, y = probe.poses[before]
    assert (x, y) == pytest.approx((2.44, 2.0), abs=0.02)
    wait_page(page, lambda d: len(texts(d, '#tasks tbody tr')) == before + 1)


def test_dragging_a_robot_onto_a_task_pins_it(stack, page):
    _, probe = stack
    robot = page.find_element(By.CSS_SELECTOR, '#map g.agent[data-agent-index="1"] circle')
    task = page.find_element(By.CSS_SELECTOR, '#map g.task[data-task-index="3"] circle')
    ActionChains(page).drag_and_drop(robot, task).perform()
    assert answer(page) == 'pin robot2 / delta (dragged): accepted'
    assert probe.when(lambda p: [1, 3] in p.operator['pins']).result(WAIT)
    assert probe.when(lambda p: p.alloc[1] == 3).result(WAIT)
    click(page, '#agents tbody tr[data-agent-index="1"]')
    click(page, '#release')
    assert answer(page) == 'release robot2: accepted'
    assert probe.when(lambda p: [1, 3] not in p.operator['pins']).result(WAIT)
