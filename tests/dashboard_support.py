"""The dashboard's browser tests: a live one-process stack, a probe of its topics, Chromium.

:func:`live_stack` runs ``mission``'s stack with ``dashboard:=true`` in this process (a private
context, the executor spinning in a thread) on :data:`MISSION`, whose robots crawl so that no
task finishes while a test runs. :class:`TopicProbe` records what the topics carry and gives
``concurrent.futures`` Futures for conditions on them. :func:`chromium` starts the
distribution's headless Chromium through its chromedriver (``make browser`` installs both).
"""

from concurrent.futures import Future
from contextlib import contextmanager
import json
import shutil
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from rclpy.node import Node
from selenium import webdriver
from selenium.common.exceptions import StaleElementReferenceException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait
from std_msgs.msg import Int32MultiArray, String, UInt8MultiArray

from mission_common import qos
from mission_common.mission import mission_from_dict, save_mission
from mission_dashboard.dashboard_node import Dashboard
from mission_planner.node.mission_main import find_config, running_stack

#: A task name that is markup: the page must show it as text.
MARKUP_NAME = '<b id="bold">bold</b> & <img src=x onerror="window.pwned=1">'
#: Two robots far from four tasks; the agents crawl (``speed``), so no task is done in a test.
MISSION = {
    'world_size': 4.0,
    'agents': [{'name': 'robot1', 'x': 0.3, 'y': 0.3}, {'name': 'robot2', 'x': 3.7, 'y': 3.7}],
    'tasks': [{'name': 'alpha', 'x': 1.0, 'y': 3.0}, {'name': MARKUP_NAME, 'x': 3.0, 'y': 1.0},
              {'name': 'gamma', 'x': 2.0, 'y': 2.0}, {'name': 'delta', 'x': 0.5, 'y': 3.5},
              {'name': 'epsilon', 'x': 3.5, 'y': 0.5}],
}
#: Seconds a test waits for the page or a topic.
WAIT = 15.0


class TopicProbe(Node):
    """The latest task poses, names, status, allocations, operator state and diagnostics.

    :meth:`when` returns a Future completed (on the executor's thread) as soon as a condition
    on the probe holds, checked at every message.
    """

    def __init__(self, **kwargs):
        super().__init__('dashboard_test_probe', **kwargs)
        self.poses = self.names = self.status = self.alloc = self.operator = None
        self.explanation = None
        self.allocations = []
        self.explanations = []
        #: ``(explanation, time.monotonic() when it arrived)``, in arrival order (the
        #: planner's decision times are that clock's, in this process).
        self.received = []
        self.diagnostics = {}
        self._waits = []
        self._lock = threading.Lock()
        for msg_type, name, profile, field in (
                (PoseArray, 'tasks/poses', qos.LATCHED, 'poses'),
                (String, 'tasks/names', qos.LATCHED, 'names'),
                (UInt8MultiArray, 'tasks/status', qos.LATCHED, 'status'),
                (Int32MultiArray, 'allocations', qos.LATCHED, 'alloc'),
                (String, 'operator/state', qos.LATCHED, 'operator'),
                (String, 'mission/explanation', qos.LATCHED, 'explanation'),
                (DiagnosticArray, '/diagnostics', qos.RELIABLE, 'diagnostics')):
            self.create_subscription(msg_type, name, lambda msg, f=field: self._on(f, msg),
                                     profile)

    def _on(self, field, msg):
        arrived = time.monotonic()
        if field == 'poses':
            value = [(p.position.x, p.position.y) for p in msg.poses]
        elif field in ('names', 'operator'):
            value = json.loads(msg.data)
        elif field == 'explanation':
            value = json.loads(msg.data)
            self.explanations.append(value)
            self.received.append((value, arrived))
        elif field == 'status':
            value = list(bytes(msg.data))
        elif field == 'alloc':
            value = list(msg.data)
            self.allocations.append(value)
        else:
            value = dict(self.diagnostics)
            for status in msg.status:
                value[status.name] = {kv.key: kv.value for kv in status.values}
        setattr(self, field, value)
        with self._lock:
            waits = list(self._waits)
        for condition, future in waits:
            if not future.done() and condition(self):
                future.set_result(True)

    def when(self, condition) -> Future:
        """Return a Future done once ``condition(probe)`` holds (maybe already)."""
        future = Future()
        with self._lock:
            self._waits.append((condition, future))
        if condition(self):
            future.set_result(True)
        return future


def dashboard_of(stack) -> Dashboard:
    """Return the stack's dashboard node."""
    return next(node for node in stack.nodes if isinstance(node, Dashboard))


def write_mission(path, mission=None):
    save_mission(mission_from_dict(mission or MISSION), path)
    return path


@contextmanager
def live_stack(tmp_path, *ros_args, mission=None, dashboard=True, speed=0.01):
    """Yield ``(stack, probe)``: the stack with its dashboard, the executor in a thread.

    :param mission: the mission (a :func:`mission_from_dict` dict; default :data:`MISSION`).
    :param dashboard: start the dashboard (on any free port); :param speed: the agents' (m/s).
    """
    mission = write_mission(tmp_path / 'dashboard_mission.yaml', mission)
    args = ['mission', '--ros-args', '--log-level', 'warn', '--params-file',
            str(find_config('mission.yaml')), '-p', f'mission_file:={mission}',
            '-p', f'speed:={float(speed)}', '-p', f'dashboard:={str(dashboard).lower()}',
            '-p', 'port:=0', *ros_args]
    with running_stack(args) as (stack, executor):
        probe = TopicProbe(context=stack.context)
        executor.add_node(probe)
        spinner = threading.Thread(target=executor.spin, name='test-executor', daemon=True)
        spinner.start()
        try:
            yield stack, probe
        finally:
            executor.shutdown()
            spinner.join(timeout=10)
            probe.destroy_node()


def chromium():
    """Start headless Chromium (the distribution's, with its chromedriver)."""
    browser, driver = shutil.which('chromium'), shutil.which('chromedriver')
    assert browser and driver, 'chromium / chromedriver missing: run `make browser`'
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for arg in ('--headless=new', '--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage',
                '--window-size=1500,1000', '--no-first-run', '--disable-extensions'):
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(executable_path=driver), options=options)


def wait_page(driver, condition, timeout=WAIT, message=''):
    """WebDriverWait for ``condition(driver)``, through elements the page re-draws."""
    return WebDriverWait(driver, timeout, ignored_exceptions=(
        StaleElementReferenceException,)).until(condition, message)


def click(driver, css: str):
    """Click the element ``css`` (found afresh: the page re-draws its tables and map)."""
    wait_page(driver, lambda d: d.find_element(By.CSS_SELECTOR, css).click() or True,
              message=f'cannot click {css}')


def answer(driver, timeout=WAIT) -> str:
    """Wait for the page's answer to the last command; return its text."""
    wait_page(driver, lambda d: d.find_element(By.ID, 'answer').get_attribute(
        'data-accepted') in ('true', 'false'), timeout, 'no answer shown')
    return driver.find_element(By.ID, 'answer').text


def texts(driver, css: str, attribute: str = '') -> list:
    """Return the text (or ``attribute``) of every element ``css``, read in one go.

    One script run: the page cannot re-draw in between.
    """
    return driver.execute_script(
        'return Array.from(document.querySelectorAll(arguments[0])).map((e) => '
        'arguments[1] ? e.getAttribute(arguments[1]) : e.textContent);', css, attribute)


def page_state(driver) -> dict:
    """Return the mission JSON the page's server gives (``/api/state``)."""
    return driver.execute_script(
        "return fetch('/api/state').then((r) => r.json());")
