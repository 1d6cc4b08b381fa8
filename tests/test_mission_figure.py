"""The shared mission figure: the PNG and the frame are one picture; write_png draws it."""

import warnings

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np

from mission_planner.mission_figure import (
    DPI,
    draw_mission,
    FIGSIZE,
    mission_rgb,
    mission_title,
    save_mission_png,
)
from mission_planner.node.mission_main import MissionResult, write_png

TRAJECTORIES = {'robot1': [(0.5, 0.5), (1.0, 0.8), (1.6, 1.4)],
                'robot2': [(3.5, 3.0), (3.0, 2.6)]}
TASK_XY = np.array([[1.6, 1.4], [2.5, 1.0], [0.4, 3.2]])


def read_rgb(path) -> np.ndarray:
    return np.round(mpimg.imread(path)[..., :3] * 255).astype(np.uint8)


def test_title_says_state_steps_and_seconds_when_known():
    assert mission_title(7, False) == 'mission incomplete: 7 decision steps'
    assert mission_title(12, True, 3.456) == 'mission complete: 12 decision steps, 3.46 s'


def test_png_and_frame_are_the_same_pixels(tmp_path):
    args = (TRAJECTORIES, TASK_XY, [True, False, False], mission_title(2, False, 1.5))
    frame = mission_rgb(*args)
    png = save_mission_png(tmp_path / 'sub' / 'mission.png', *args)
    assert frame.shape == (FIGSIZE[1] * DPI, FIGSIZE[0] * DPI, 3) and frame.dtype == np.uint8
    assert np.array_equal(read_rgb(png), frame)
    other = mission_rgb(TRAJECTORIES, TASK_XY, [True, True, False], args[-1])
    assert not np.array_equal(other, frame)


def test_write_png_draws_the_shared_figure_of_the_mission_result(tmp_path):
    result = MissionResult(0, complete=False, steps=9, seconds=4.25, agents=('robot1', 'robot2'),
                           task_xy=TASK_XY, completed=[(2, 'robot2', 3.0)],
                           trajectories=TRAJECTORIES)
    path = write_png(result, tmp_path / 'run.png')
    expected = mission_rgb(TRAJECTORIES, TASK_XY, [False, False, True],
                           'mission incomplete: 9 decision steps, 4.25 s',
                           completed=[(2, 'robot2')])
    assert np.array_equal(read_rgb(path), expected)


def test_drawing_uses_no_pyplot_figure_and_no_legend_without_paths():
    before = plt.get_fignums()
    with warnings.catch_warnings():
        warnings.simplefilter('error')        # an empty legend would warn
        frame = mission_rgb({'robot1': []}, TASK_XY, [False] * 3, 'empty', world_size=4.0)
    assert frame.shape[-1] == 3
    assert plt.get_fignums() == before


def test_at_8_robots_x_24_tasks_no_label_overlaps_and_the_legend_covers_nothing():
    rng = np.random.default_rng(2024)
    names = [f'robot{i + 1}' for i in range(8)]
    trajectories = {name: rng.uniform(0, 4, size=(6, 2)) for name in names}
    task_xy = rng.uniform(0.2, 3.8, size=(24, 2))
    completed = [(j, names[j % 8]) for j in range(0, 24, 3)]
    done = [j % 3 == 0 for j in range(24)]
    fig = draw_mission(trajectories, task_xy, done, 'mission', world_size=4.0,
                       completed=completed)
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    labels = [t for t in ax.texts if t.get_text().startswith('T')]
    assert sorted(t.get_text().split()[0] for t in labels) == sorted(f'T{j}' for j in range(24))
    assert {t.get_text() for t in labels} >= {'T0 #1', 'T3 #2', 'T21 #8'}
    boxes = [t.get_window_extent(renderer) for t in labels]
    overlapping = [(a, b) for k, a in enumerate(boxes) for b in boxes[k + 1:] if a.overlaps(b)]
    assert not overlapping
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == names
    assert not legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))
