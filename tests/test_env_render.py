"""MissionEnv's rgb_array frames: shape, agents' paths, done tasks in green, no leak."""

import gc
import tracemalloc
import warnings

import gymnasium as gym
from matplotlib.figure import Figure
import matplotlib.image as mpimg
import numpy as np
import pytest

from mission_planner.learning.env import ENV_ID, MissionEnv
from mission_planner.learning.qlearning import QLearningConfig
from mission_planner.mission_figure import draw_mission, mission_title, save_mission_png

#: Matplotlib's first line colour (agent 0) and the task marker colours, as RGB bytes.
AGENT0_RGB = (31, 119, 180)
GREEN_RGB = (0, 128, 0)
GREY_RGB = (128, 128, 128)


def frame_env(**fields):
    return MissionEnv(QLearningConfig(**fields), render_mode='rgb_array')


def pixel_of(xy):
    """``(row, col)`` of world point ``xy`` in a frame (the axes are fixed to the unit world)."""
    fig = draw_mission({}, np.zeros((0, 2)), [], '', world_size=1.0)
    fig.canvas.draw()
    x, y = fig.axes[0].transData.transform(np.asarray(xy, dtype=float))
    return int(round(fig.canvas.get_width_height()[1] - y)), int(round(x))


def near(frame, rc, radius=2):
    """Return the pixels of ``frame`` within ``radius`` of ``rc``, as ``(k, 3)`` ints."""
    r, c = rc
    return frame[r - radius:r + radius + 1, c - radius:c + radius + 1].reshape(-1, 3).astype(int)


def count_close(frame, rgb, tol=40):
    return int((np.abs(frame.astype(int) - rgb).sum(-1) <= tol).sum())


def test_frame_is_an_rgb_image():
    env = frame_env(n_tasks=3)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.shape == (500, 640, 3)
    assert tuple(frame[0, 0]) == (255, 255, 255)


def test_frame_grows_the_path_where_the_agent_moved():
    env = frame_env(n_tasks=2)
    env.reset(seed=3)
    before = env.render()
    idle = env.actions.allocs.index((-1, -1))
    env.step(idle)
    after = env.render()
    end = pixel_of(env.sim.xy[0, 0])
    assert not (np.abs(near(before, end) - AGENT0_RGB).sum(-1) <= 40).any()
    assert (np.abs(near(after, end) - AGENT0_RGB).sum(-1) <= 40).any()
    assert count_close(after, AGENT0_RGB) > count_close(before, AGENT0_RGB) + 30


def test_a_done_task_turns_from_grey_to_green():
    env = frame_env(n_tasks=2, mask_idle=True)
    _, info = env.reset(seed=5)
    centres = [pixel_of(xy) for xy in env.sim.task_xy[0]]
    frame = env.render()
    assert count_close(frame, GREEN_RGB, tol=0) == 0
    assert all(tuple(frame[rc]) == GREY_RGB for rc in centres)
    while not info['done'].any():
        _, _, _, truncated, info = env.step(int(np.flatnonzero(info['action_mask'])[0]))
        assert not truncated
    frame = env.render()
    for rc, done in zip(centres, info['done']):
        assert tuple(frame[rc]) == (GREEN_RGB if done else GREY_RGB)
    assert count_close(frame, GREEN_RGB, tol=0) > 50


def test_frame_is_the_mission_png_of_the_same_episode(tmp_path):
    env = frame_env(n_tasks=3, mask_idle=True)
    _, info = env.reset(seed=1)
    for _ in range(4):
        _, _, terminated, _, info = env.step(int(np.flatnonzero(info['action_mask'])[0]))
        assert not terminated
    path = env.trajectory
    assert path.shape == (5, 2, 2)
    trajectories = {name: path[:, i] for i, name in enumerate(env.sim.mission.agent_names)}
    png = save_mission_png(tmp_path / 'mission.png', trajectories, env.sim.task_xy[0],
                           info['done'], mission_title(4, False), world_size=1.0)
    rgb = np.round(mpimg.imread(png)[..., :3] * 255).astype(np.uint8)
    assert np.array_equal(env.render(), rgb)


def test_made_env_renders_frames_and_frame_lists():
    env = gym.make(ENV_ID, render_mode='rgb_array')
    env.reset(seed=0)
    assert env.render().shape == (500, 640, 3)
    frames_env = gym.make(ENV_ID, render_mode='rgb_array_list')
    frames_env.reset(seed=0)
    frames_env.step(0)
    assert [f.shape for f in frames_env.render()] == [(500, 640, 3)] * 2


def test_render_without_a_mode_warns_and_before_reset_raises():
    env = MissionEnv()
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        assert env.render() is None
    assert caught
    with pytest.raises(gym.error.ResetNeeded):
        frame_env().render()


def live_figures():
    gc.collect()
    return sum(isinstance(o, Figure) for o in gc.get_objects())


@pytest.mark.slow
def test_frames_leave_no_figure_or_memory_behind():
    # A frame keeps nothing: a leaked figure would add one live Figure and ~0.6 MB per frame.
    env = frame_env(n_tasks=3)
    env.reset(seed=0)
    for _ in range(3):
        env.render()
    figures = live_figures()
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        for _ in range(10):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
            env.render()
        assert live_figures() == figures
        assert tracemalloc.get_traced_memory()[0] - start < 2_000_000
    finally:
        tracemalloc.stop()
