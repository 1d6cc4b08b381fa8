# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The picture of one mission: agents' paths so far, tasks open or done, steps in the title.

Who did which task in which order: a done task is drawn in its robot's colour, labelled
``T<j> #<k>`` (the k-th task done). Labels are placed where they overlap no other label and no
task (the first free one of a few spots around the task), and the legend (the robots' names)
sits right of the axes, so it never covers data.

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

#: Size of the picture: 6.4 x 5 inches at 100 dpi, a 640 x 500 pixel image (the legend right
#: of a square plot).
FIGSIZE = (6.4, 5.0)
DPI = 100
#: Fixed margins (figure fractions) that fit the labels and the legend of this size;
#: tight_layout would cost a frame twice the time, and fixed ones keep an episode's frames
#: aligned.
MARGINS = {'left': 0.1, 'right': 0.76, 'bottom': 0.11, 'top': 0.93}
#: Where a task's label may go, in points from the task: tried in this order.
LABEL_SPOTS = ((6, 6), (6, -14), (-30, 6), (-30, -14), (8, -4), (-34, -4), (-12, 10),
               (-12, -20), (18, 16), (-42, 16), (18, -26), (-42, -26))
#: Marker colours of a task: done and still open.
DONE_COLOR = 'green'
OPEN_COLOR = 'grey'


def mission_title(steps: int, complete: bool, seconds: float | None = None) -> str:
    """Return the title line: complete or not, decision steps and (if known) seconds."""
    state = 'complete' if complete else 'incomplete'
    text = f'mission {state}: {steps} decision steps'
    return text if seconds is None else f'{text}, {seconds:.2f} s'


def draw_mission(trajectories: dict, task_xy, done, title: str,
                 world_size: float | None = None, grid=None, completed=()) -> Figure:
    """Draw a mission on a new figure (with an Agg canvas) and return the figure.

    :param trajectories: ``{agent name: positions (k, 2)}``, oldest first; each path is a line
        with a dot at its start, in the agent's colour, named in the legend.
    :param task_xy: ``(m, 2)`` task positions, drawn as squares labelled ``T<index>``.
    :param done: ``(m,)`` bool, True for the tasks done (green, or the colour of the robot
        that did it; open ones grey).
    :param world_size: if given, the axes show exactly ``[0, world_size]^2`` (frames of an
        episode line up); else they fit the data.
    :param grid: a :class:`mission_common.maps.GridMap`: its walls (occupied cells black,
        unknown grey) under the paths, the axes its extent.
    :param completed: ``(task, agent name)`` in the order the tasks were done (the labels get
        ``#k``, the squares the robot's colour).
    """
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.subplots(gridspec_kw=MARGINS)
    if grid is not None:
        shade = np.where(grid.data < 0, 0.35, np.where(grid.blocked(), 1.0, 0.0))
        x0, y0, x1, y1 = grid.bounds
        ax.imshow(shade, origin='lower', extent=(x0, x1, y0, y1), cmap='Greys', vmin=0.0,
                  vmax=1.0, interpolation='nearest')
    colours = {}
    for agent, xy in trajectories.items():
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if len(xy):
            line, = ax.plot(xy[:, 0], xy[:, 1], '-', lw=1.5, label=agent)
            ax.plot(xy[0, 0], xy[0, 1], 'o', color=line.get_color())
            colours[agent] = line.get_color()
    done = np.asarray(done, dtype=bool).reshape(-1)
    order = {int(j): (k + 1, agent) for k, (j, agent) in enumerate(completed)}
    task_xy = np.asarray(task_xy, dtype=float).reshape(-1, 2)
    for j, (x, y) in enumerate(task_xy):
        colour = OPEN_COLOR
        if done[j]:
            colour = colours.get(order.get(j, (0, None))[1], DONE_COLOR)
        ax.plot(x, y, 's', color=colour, ms=9, mec='black' if done[j] else colour)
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
    _place_labels(fig, ax, task_xy, [f'T{j}' + (f' #{order[j][0]}' if j in order else '')
                                     for j in range(len(task_xy))])
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc='upper left', bbox_to_anchor=(1.02, 1.0), fontsize='small',
                  borderaxespad=0.0, title='robot', title_fontsize='small')
    return fig


def _place_labels(fig, ax, task_xy, texts) -> None:
    """Annotate each task at the first of :data:`LABEL_SPOTS` free of labels and tasks.

    Free: its box overlaps no label placed before and no task's square (in pixels); when no
    spot is free, the one overlapping least is kept.
    """
    renderer = fig.canvas.get_renderer()
    centres = ax.transData.transform(task_xy) if len(task_xy) else np.zeros((0, 2))
    half = 0.5 * 9 * DPI / 72 + 1        # half a square marker (ms 9 points), in pixels
    squares = [(cx - half, cy - half, cx + half, cy + half) for cx, cy in centres]
    placed = []
    for (x, y), text in zip(task_xy, texts):
        best = None
        for spot in LABEL_SPOTS:
            label = ax.annotate(text, (x, y), textcoords='offset points', xytext=spot,
                                fontsize='small')
            box = label.get_window_extent(renderer).extents
            overlap = sum(_overlap(box, other) for other in placed + squares)
            if best is None or overlap < best[0]:
                if best is not None:
                    best[1].remove()
                best = (overlap, label, box)
            else:
                label.remove()
            if overlap == 0:
                break
        placed.append(best[2])


def _overlap(a, b) -> float:
    """Area (pixels) shared by the boxes ``a`` and ``b`` (x0, y0, x1, y1)."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w * h if w > 0 and h > 0 else 0.0


def save_mission_png(path, trajectories: dict, task_xy, done, title: str,
                     world_size: float | None = None, grid=None, completed=()) -> Path:
    """Write :func:`draw_mission` of the arguments to ``path`` (parents made); return it."""
    path = Path(path)
    fig = draw_mission(trajectories, task_xy, done, title, world_size, grid, completed)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def mission_rgb(trajectories: dict, task_xy, done, title: str,
                world_size: float | None = None, completed=()) -> np.ndarray:
    """Return :func:`draw_mission` of the arguments as an ``(H, W, 3)`` uint8 RGB image."""
    fig = draw_mission(trajectories, task_xy, done, title, world_size, completed=completed)
    fig.canvas.draw()
    return np.ascontiguousarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
