# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The picture of one mission: agents' paths so far, tasks open or done, steps in the title.

One drawing serves the one-process mission's PNG (:func:`mission_main.write_png`) and the
gymnasium env's ``rgb_array`` frames (:meth:`~.env.MissionEnv.render`), so the
two show the same figure. Figures are made on an Agg canvas without pyplot: nothing is
registered in pyplot's figure list (nothing to close, nothing left open after many frames) and
the caller's interactive backend is left alone.
"""

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

#: Size of the picture: 5 x 5 inches at 100 dpi, a 500 x 500 pixel image.
FIGSIZE = (5.0, 5.0)
DPI = 100
#: Fixed margins (figure fractions) that fit the labels of this size; tight_layout would find
#: about the same at twice the cost of a frame, and fixed ones keep an episode's frames aligned.
MARGINS = {'left': 0.13, 'right': 0.95, 'bottom': 0.11, 'top': 0.93}
#: Marker colours of a task: done and still open.
DONE_COLOR = 'green'
OPEN_COLOR = 'grey'


def mission_title(steps: int, complete: bool, seconds: float | None = None) -> str:
    """Return the title line: complete or not, decision steps and (if known) seconds."""
    state = 'complete' if complete else 'incomplete'
    text = f'mission {state}: {steps} decision steps'
    return text if seconds is None else f'{text}, {seconds:.2f} s'


def draw_mission(trajectories: dict, task_xy, done, title: str,
                 world_size: float | None = None, grid=None) -> Figure:
    """Draw a mission on a new figure (with an Agg canvas) and return the figure.

    :param trajectories: ``{agent name: positions (k, 2)}``, oldest first; each path is a line
        with a dot at its start, in the agent's colour, labelled in the legend.
    :param task_xy: ``(m, 2)`` task positions, drawn as squares with their index.
    :param done: ``(m,)`` bool, True for the tasks done (green; open ones grey).
    :param world_size: if given, the axes show exactly ``[0, world_size]^2`` (frames of an
        episode line up); else they fit the data.
    :param grid: a :class:`mission_common.maps.GridMap`: its walls (occupied cells black,
        unknown grey) under the paths, the axes its extent.
    """
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.subplots(gridspec_kw=MARGINS)
    if grid is not None:
        shade = np.where(grid.data < 0, 0.35, np.where(grid.blocked(), 1.0, 0.0))
        x0, y0, x1, y1 = grid.bounds
        ax.imshow(shade, origin='lower', extent=(x0, x1, y0, y1), cmap='Greys', vmin=0.0,
                  vmax=1.0, interpolation='nearest')
    for agent, xy in trajectories.items():
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if len(xy):
            line, = ax.plot(xy[:, 0], xy[:, 1], '-', lw=1.5, label=agent)
            ax.plot(xy[0, 0], xy[0, 1], 'o', color=line.get_color())
    done = np.asarray(done, dtype=bool).reshape(-1)
    for j, (x, y) in enumerate(np.asarray(task_xy, dtype=float).reshape(-1, 2)):
        ax.plot(x, y, 's', color=DONE_COLOR if done[j] else OPEN_COLOR, ms=9)
        ax.annotate(f'task {j}', (x, y), textcoords='offset points', xytext=(6, 6))
    if grid is not None:
        ax.set_xlim(grid.bounds[0], grid.bounds[2])
        ax.set_ylim(grid.bounds[1], grid.bounds[3])
    elif world_size is not None:
        ax.set_xlim(0.0, world_size)
        ax.set_ylim(0.0, world_size)
    ax.set_aspect('equal')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_title(title)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc='best', fontsize='small')
    return fig


def save_mission_png(path, trajectories: dict, task_xy, done, title: str,
                     world_size: float | None = None, grid=None) -> Path:
    """Write :func:`draw_mission` of the arguments to ``path`` (parents made); return it."""
    path = Path(path)
    fig = draw_mission(trajectories, task_xy, done, title, world_size, grid)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def mission_rgb(trajectories: dict, task_xy, done, title: str,
                world_size: float | None = None) -> np.ndarray:
    """Return :func:`draw_mission` of the arguments as an ``(H, W, 3)`` uint8 RGB image."""
    fig = draw_mission(trajectories, task_xy, done, title, world_size)
    fig.canvas.draw()
    return np.ascontiguousarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
