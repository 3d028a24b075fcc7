"""Top-down pictures of a GR problem: the domain's map, the candidate goals, what was seen.

The frames of the observer env's ``render_mode="rgb_array"``
(:class:`~gdgr_bench.envs.observer.ObserverEnv`), one per observed step, so
that ``gymnasium.wrappers.RecordVideo`` or a paper's figure shows a problem
as the observer had it (the PettingZoo actor + observer env draws the same
picture as a view of everything, the actor's whole path and its goal
included):

* the map: MiniGrid's walls (grey) and lava (orange), cell by cell, x to the
  right and y down as MiniGrid draws it; PointMaze's walls, column to the
  right and row down; PandaReach's goal workspace seen from above (x, y), each
  goal's name giving its height too; a family of one's own, its
  :meth:`~gdgr_bench.domains.base.Domain.draw_map` (:func:`draw_cell_map`
  and :func:`draw_box` help), else plain axes of two goal coordinates;
* every candidate goal, by name, and the observer's current guess ringed;
* the observed positions so far (the steps between them were not seen), the
  last one larger;
* the true goal, starred, only once the episode has ended: before that the
  picture holds nothing the observer may not know.

Drawn with matplotlib's Agg canvas (no pyplot state, no display); the same
inputs give the same pixels.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from gdgr_bench.core import Goal

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from gdgr_bench.domains.base import Domain

__all__ = ["draw_box", "draw_cell_map", "problem_picture"]


_WALL = (0.55, 0.55, 0.55)
_LAVA = (0.95, 0.55, 0.15)
_FLOOR = (0.97, 0.97, 0.97)
_GOAL = "#4c72b0"
_GUESS = "#dd8452"
_TRUE = "#2ca02c"
_PATH = "#222222"


def _plane(points: Any, dim: int) -> np.ndarray:
    """``points`` of ``dim`` coordinates as float ``(n, max(dim, 2))`` (``n`` may be 0).

    A 1-D goal space is drawn on a line: its points get a zero second column.
    """
    flat = np.asarray(points, dtype=np.float64).reshape(-1, dim)
    if dim >= 2:
        return flat
    return np.hstack([flat, np.zeros((len(flat), 2 - dim))])


def _cell_map(blocked: np.ndarray, hazard: np.ndarray | None = None) -> np.ndarray:
    """An RGB image of a grid, ``[vertical, horizontal]``: floor, walls, hazards."""
    image = np.empty((*blocked.shape, 3))
    image[:] = _FLOOR
    image[blocked] = _WALL
    if hazard is not None:
        image[hazard] = _LAVA
    return image


def draw_cell_map(
    ax: Axes,
    blocked: np.ndarray,
    hazard: np.ndarray | None = None,
) -> None:
    """Draw a grid map ``[row, column]`` across the picture, row 0 at the top.

    For a domain's :meth:`~gdgr_bench.domains.base.Domain.draw_map`: floor,
    ``blocked`` cells (walls) grey, ``hazard`` cells (lava, holes) orange,
    each cell centred on its integer coordinates.
    """
    rows, cols = blocked.shape
    ax.imshow(_cell_map(blocked, hazard), extent=(-0.5, cols - 0.5, rows - 0.5, -0.5))


def draw_box(
    ax: Axes, low: Sequence[float] | np.ndarray, high: Sequence[float] | np.ndarray, units: str
) -> None:
    """Draw a dashed box from ``low`` to ``high`` (x, y) on a blank floor, axes in ``units``."""
    from matplotlib.patches import Rectangle

    ax.set_facecolor(_FLOOR)
    ax.add_patch(
        Rectangle(
            (low[0], low[1]), high[0] - low[0], high[1] - low[1], fill=False, ls="--", ec=_WALL
        )
    )
    ax.set_xlabel(f"x ({units})", fontsize=7)
    ax.set_ylabel(f"y ({units})", fontsize=7)


def _draw_map(ax: Axes, domain: Domain) -> tuple[int, int, bool]:
    """The domain's :meth:`~Domain.draw_map`, or plain axes of its goal coordinates."""
    drawn = domain.draw_map(ax)
    if drawn is not None:
        return drawn
    ax.set_facecolor(_FLOOR)
    ax.set_xlabel("goal coordinate 0", fontsize=7)
    ax.set_ylabel("goal coordinate 1", fontsize=7)
    return 0, 1, False


def problem_picture(
    domain: Domain,
    goals: Sequence[Goal],
    positions: np.ndarray,
    *,
    guess: int | None = None,
    true_index: int | None = None,
    trail: np.ndarray | None = None,
    title: str = "",
    pixels: int = 400,
) -> np.ndarray:
    """An RGB picture of one GR problem as far as it was observed.

    Args:
        domain: The problem's domain (its family decides the map).
        goals: The candidate goals, in the problem's order.
        positions: The observed positions so far, ``(k, d)`` in goal
            coordinates (:meth:`~gdgr_bench.domains.base.Domain.state_position`);
            ``k`` may be 0.
        guess: Index of the goal to ring (the observer's current guess).
        true_index: Index of the true goal, starred; ``None`` while it is hidden.
        trail: Every position of the actor so far, ``(n, d)``, drawn faint:
            the whole path, for a view of everything (the PettingZoo env's),
            not the observer's.
        title: A line above the map.
        pixels: Width and height of the picture.

    Returns:
        ``uint8`` array of shape ``(pixels, pixels, 3)``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(pixels / dpi, pixels / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.12, 0.1, 0.83, 0.8))
    h, v, y_down = _draw_map(ax, domain)
    dim = len(goals[0].coords)
    coords = _plane([g.coords for g in goals], dim)
    ax.scatter(coords[:, h], coords[:, v], s=120, marker="s", c=_GOAL, alpha=0.8, zorder=3)
    for i, goal in enumerate(goals):
        ax.annotate(
            goal.name,
            (coords[i, h], coords[i, v]),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=7,
            zorder=5,
        )
    if guess is not None:
        ax.scatter(
            coords[guess, h],
            coords[guess, v],
            s=420,
            facecolors="none",
            edgecolors=_GUESS,
            linewidths=2.5,
            zorder=4,
        )
    if true_index is not None:
        ax.scatter(
            coords[true_index, h], coords[true_index, v], s=260, marker="*", c=_TRUE, zorder=6
        )
    if trail is not None and len(trail):
        path = _plane(trail, dim)
        ax.plot(path[:, h], path[:, v], color=_PATH, lw=1.2, ls=":", alpha=0.5, zorder=4)
    seen = _plane(positions, dim)
    if len(seen):
        ax.plot(seen[:, h], seen[:, v], color=_PATH, lw=0.8, alpha=0.4, zorder=4)
        ax.scatter(seen[:, h], seen[:, v], s=12, c=_PATH, zorder=5)
        ax.scatter(seen[-1, h], seen[-1, v], s=70, c=_PATH, zorder=5)
    if not ax.images:  # no map image to frame the picture (Panda's box): fit what is drawn
        ax.autoscale()
        ax.margins(0.08)
    if y_down and not ax.yaxis_inverted():
        ax.invert_yaxis()
    if dim >= 2:
        ax.set_aspect("equal")
    else:  # a line: no second coordinate to keep in proportion
        ax.set_ylim(-1.0, 1.0)
        ax.set_yticks([])
        ax.set_ylabel("")
    ax.set_title(title, fontsize=8)
    ax.tick_params(labelsize=7)
    canvas.draw()
    rgba: Any = np.asarray(canvas.buffer_rgba())
    return np.ascontiguousarray(rgba[..., :3], dtype=np.uint8)
