"""PointMaze: a force-actuated ball in a MuJoCo maze (gymnasium-robotics).

Description:
    The real gymnasium-robotics ``PointMazeEnv`` (MuJoCo, 100 Hz control) with an
    episodic task (``continuing_task=False``, ``reset_target=False``). The default map
    is a Four-Rooms 11x11 (``"four-rooms-11x11"``, the suites'); the paper's authors'
    own generator makes another (``"four-rooms-11x11-grenvs"``, see
    :data:`FOUR_ROOMS_11X11_GRENVS`). Any 0/1 grid with border walls works, e.g. the
    random 6x6-9x9 obstacle mazes of :func:`random_maze` that the paper meta-trains on.

Goal Space:
    Every open cell except the start cell, as ``Goal(coords=(row, col), discrete=True)``
    named ``"RxC"`` (``"1x9"``). Goal coordinates are maze ``(row, col)``; the goal
    position is the cell centre (gymnasium-robotics' random goal offset is removed, so
    a goal cell means one point).

Action Space:
    ``Box(-1, 1, (2,), float32)``: the x/y force on the ball.

Observation Space (observer view):
    ``Box(-inf, inf, (4,), float32)``: ``(x, y, vx, vy)`` in MuJoCo metres, i.e. the
    actor's own observation with ``desired_goal`` (and the ``achieved_goal`` copy of
    ``x, y``) removed. The goal-conditioned env adds ``"desired_goal"``: the goal cell
    ``(row, col)`` as float32, equal to ``Goal.as_array()``.

Rewards:
    The paper's sparse reward: ``-1`` per step until the goal is reached, ``0`` on the
    step that reaches it.

Episode End:
    Terminated when the ball centre is within :data:`SUCCESS_RADIUS` (0.45 m, the
    distance gymnasium-robotics' own ``compute_terminated`` uses) of the goal cell
    centre; truncated after ``max_episode_steps`` steps.

Starting State:
    The centre of the ``start`` cell plus gymnasium-robotics' uniform +-0.25 m offset,
    drawn from the env's seeded ``np_random``; zero velocity.
    ``reset(options={"random_start": True})`` (exploring starts, for training
    recognizers) instead centres it on an open cell drawn uniformly, the goal
    cell excluded.

Arguments:
    ``maze`` (a name in :data:`MAZES`), or ``maze_map`` (explicit grid, 1 = wall),
    ``start`` (``[row, col]``), ``max_episode_steps`` (default
    :data:`DEFAULT_MAX_EPISODE_STEPS`).

Actor:
    :class:`gdgr_bench.actors.pointmaze.PointMazeActor`: a TorchRL ``ProbabilisticActor``
    (TanhNormal) fed by the maze planner of :class:`MazePlanner`.

Version History:
    * v0: initial version (gymnasium-robotics 1.4 PointMaze).
"""

from __future__ import annotations

import contextlib
import functools
import heapq
import io
import math
import sys
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from gdgr_bench.core import Goal, ObservationStep
from gdgr_bench.domains.base import Domain, Trajectory, View, check_noise, noisy_actor_action

__all__ = [
    "DEFAULT_MAX_EPISODE_STEPS",
    "FOUR_ROOMS_11X11",
    "FOUR_ROOMS_11X11_GRENVS",
    "MAZES",
    "SUCCESS_RADIUS",
    "MazePlanner",
    "PointMazeDomain",
    "PointMazeTaskEnv",
    "format_maze",
    "random_maze",
    "random_maze_domains",
]

#: Distance (m) from the goal cell centre that counts as reaching it (gymnasium-robotics).
SUCCESS_RADIUS = 0.45

#: Default step limit: the shipped actor's longest Four-Rooms episode is far shorter.
DEFAULT_MAX_EPISODE_STEPS = 600

# Four rooms of 4x4 cells split by a wall cross at row 5 / column 5, joined by the
# doorways 3x5, 7x5 (vertical wall) and 5x2, 5x8 (horizontal wall). The paper's goals
# 1x9, 1x6, 4x9 lie in the top-right room, 9x1 and 9x9 in the bottom corners.
FOUR_ROOMS_11X11: tuple[tuple[int, ...], ...] = (
    (1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1),
    (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1),
    (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1),
    (1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1),
    (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1),
    (1, 1, 0, 1, 1, 1, 1, 1, 0, 1, 1),
    (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1),
    (1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1),
    (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1),
    (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1),
    (1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1),
)

# The paper does not draw its Four-Rooms map. Its authors' environment package
# (GREnvs, gen_four_rooms_env) builds the 11x11 one with the doorways at a quarter and
# three quarters of each wall: 2x5 and 8x5 in the vertical wall where the map above
# has 3x5 and 7x5 (the horizontal wall's, 5x2 and 5x8, agree). So that map is the
# same under transposition, and its top-right room is nearer the start: path lengths
# from 1x1 to 1x9 / 1x6 are 8.8 / 6.4 cells against 9.7 / 7.8 above (4x9, 9x1 and
# 9x9 are as far in both). The suites of v0 keep the map above, which every shipped
# PointMaze memory and row was made on; a suite on this one takes a new version.
FOUR_ROOMS_11X11_GRENVS: tuple[tuple[int, ...], ...] = tuple(
    tuple(
        0 if (r, c) in ((2, 5), (8, 5)) else 1 if (r, c) in ((3, 5), (7, 5)) else v
        for c, v in enumerate(row)
    )
    for r, row in enumerate(FOUR_ROOMS_11X11)
)

#: Named maps accepted by ``PointMazeDomain(maze=...)``.
MAZES: dict[str, tuple[tuple[int, ...], ...]] = {
    "four-rooms-11x11": FOUR_ROOMS_11X11,
    "four-rooms-11x11-grenvs": FOUR_ROOMS_11X11_GRENVS,
}

_NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))


# ----------------------------------------------------------------------- maps
def _check_maze_map(maze_map: Sequence[Sequence[int]]) -> np.ndarray:
    """Return ``maze_map`` as an int8 array, or raise ValueError saying what is wrong."""
    try:
        grid = np.asarray(maze_map, dtype=np.int64)
    except (TypeError, ValueError):
        raise ValueError("maze_map must be a rectangular list of lists of 0/1") from None
    if grid.ndim != 2 or min(grid.shape) < 3:
        raise ValueError(f"maze_map must be a 2-D grid of at least 3x3, got shape {grid.shape}")
    if not np.isin(grid, (0, 1)).all():
        raise ValueError("maze_map entries must be 0 (open) or 1 (wall)")
    border = np.concatenate([grid[0], grid[-1], grid[:, 0], grid[:, -1]])
    if not (border == 1).all():
        raise ValueError("maze_map must be surrounded by walls (1) on every border cell")
    return grid.astype(np.int8)


def _reachable(grid: np.ndarray, start: tuple[int, int]) -> set[tuple[int, int]]:
    """Open cells 4-connected to ``start`` (the ball cannot squeeze between diagonal walls)."""
    seen = {start}
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in _NEIGHBOURS[:4]:
            nxt = (r + dr, c + dc)
            if nxt not in seen and grid[nxt] == 0:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def random_maze(
    size: int, rng: np.random.Generator, obstacle_density: float = 0.2
) -> list[list[int]]:
    """A connected ``size x size`` maze with border walls and random inner obstacles.

    These are the paper's meta-training mazes (6x6 to 9x9, sizes counting the border
    walls like gymnasium-robotics' maps). Obstacles are placed one cell at a time in a
    random order, skipping any that would disconnect the open cells; cell ``1x1`` (the
    default start) stays open.

    Args:
        size: Side of the grid including the border, at least 4.
        rng: Source of randomness (the result is a function of its state).
        obstacle_density: Target fraction of inner cells that become walls, in [0, 0.6].

    Returns:
        The grid as ``size`` rows of ``size`` ints (1 = wall).

    Raises:
        ValueError: For a size below 4 or a density outside [0, 0.6].
    """
    if int(size) != size or size < 4:
        raise ValueError(f"maze size must be an integer >= 4, got {size!r}")
    if not 0.0 <= obstacle_density <= 0.6:
        raise ValueError(f"obstacle_density must be in [0, 0.6], got {obstacle_density!r}")
    size = int(size)
    grid = np.ones((size, size), dtype=np.int8)
    grid[1:-1, 1:-1] = 0
    inner = [(r, c) for r in range(1, size - 1) for c in range(1, size - 1) if (r, c) != (1, 1)]
    target = int(round(obstacle_density * (size - 2) ** 2))
    placed = 0
    for index in rng.permutation(len(inner)):
        if placed >= target:
            break
        cell = inner[int(index)]
        grid[cell] = 1
        if len(_reachable(grid, (1, 1))) == int((grid == 0).sum()):
            placed += 1
        else:
            grid[cell] = 0
    return grid.astype(int).tolist()


def format_maze(
    maze_map: Sequence[Sequence[int]],
    start: Sequence[int] | None = None,
    goals: Sequence[Goal | Sequence[int]] = (),
) -> str:
    """Text picture of a maze: ``#`` wall, ``.`` open, ``S`` start, ``G`` goal.

    Rows are labelled with their index and columns with their index modulo 10.
    """
    grid = np.asarray(maze_map)
    marks: dict[tuple[int, int], str] = {}
    for goal in goals:
        coords = goal.coords if isinstance(goal, Goal) else goal
        marks[(int(coords[0]), int(coords[1]))] = "G"
    if start is not None:
        marks[(int(start[0]), int(start[1]))] = "S"
    lines = ["    " + " ".join(str(c % 10) for c in range(grid.shape[1]))]
    for r in range(grid.shape[0]):
        cells = [marks.get((r, c), "#" if grid[r, c] else ".") for c in range(grid.shape[1])]
        lines.append(f"{r:>3} " + " ".join(cells))
    return "\n".join(lines)


# -------------------------------------------------------------------- planner
class MazePlanner:
    """Geometry and shortest paths of one maze (pure numpy; cheap to pickle).

    Cell ``(row, col)`` has its centre at MuJoCo ``x = col + 0.5 - W/2``,
    ``y = H/2 - row - 0.5`` (gymnasium-robotics' ``cell_rowcol_to_xy`` with scale 1).
    Paths are 8-connected (a diagonal step only where both side cells are open), with
    step costs 1 and sqrt(2), so that paths in open rooms run straight to the goal.

    Args:
        maze_map: The grid, 1 = wall.
    """

    def __init__(self, maze_map: Sequence[Sequence[int]]) -> None:
        self.grid = _check_maze_map(maze_map)
        self.rows, self.cols = self.grid.shape
        self._tables: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------- geometry
    def cell_to_xy(self, cells: np.ndarray) -> np.ndarray:
        """Centres (``(..., 2)`` xy metres) of cells or continuous ``(row, col)`` ``(..., 2)``."""
        cells = np.asarray(cells, dtype=np.float64)
        x = cells[..., 1] + 0.5 - self.cols / 2
        y = self.rows / 2 - cells[..., 0] - 0.5
        return np.stack([x, y], axis=-1)

    def xy_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """Continuous ``(row, col)`` ``(..., 2)`` of MuJoCo positions ``(..., 2)``."""
        xy = np.asarray(xy, dtype=np.float64)
        row = self.rows / 2 - xy[..., 1] - 0.5
        col = xy[..., 0] + self.cols / 2 - 0.5
        return np.stack([row, col], axis=-1)

    def open_cells(self) -> list[tuple[int, int]]:
        """Open cells in row-major order."""
        return [(int(r), int(c)) for r, c in zip(*np.nonzero(self.grid == 0), strict=True)]

    # ---------------------------------------------------------------- paths
    def distance_field(self, goal: tuple[int, int]) -> np.ndarray:
        """Shortest 8-connected path length from every cell to ``goal``; inf on walls."""
        dist = np.full(self.grid.shape, np.inf)
        dist[goal] = 0.0
        heap = [(0.0, goal)]
        while heap:
            d, (r, c) = heapq.heappop(heap)
            if d > dist[r, c]:
                continue
            for dr, dc in _NEIGHBOURS:
                nr, nc = r + dr, c + dc
                if not (0 <= nr < self.rows and 0 <= nc < self.cols) or self.grid[nr, nc]:
                    continue
                if dr and dc and (self.grid[r + dr, c] or self.grid[r, c + dc]):
                    continue
                nd = d + (math.sqrt(2.0) if dr and dc else 1.0)
                if nd < dist[nr, nc] - 1e-12:
                    dist[nr, nc] = nd
                    heapq.heappush(heap, (nd, (nr, nc)))
        return dist

    def _next_cells(self, goal: tuple[int, int], dist: np.ndarray) -> np.ndarray:
        """``(rows, cols, 2)`` next cell on the shortest path toward ``goal``."""
        nxt = np.zeros((self.rows, self.cols, 2), dtype=np.int64)
        for r in range(self.rows):
            for c in range(self.cols):
                best, best_cell = np.inf, (r, c)
                if (r, c) != goal and np.isfinite(dist[r, c]):
                    for dr, dc in _NEIGHBOURS:
                        nr, nc = r + dr, c + dc
                        if not np.isfinite(dist[nr, nc]):
                            continue
                        if dr and dc and (self.grid[r + dr, c] or self.grid[r, c + dc]):
                            continue
                        cost = (math.sqrt(2.0) if dr and dc else 1.0) + dist[nr, nc]
                        if cost < best - 1e-9:  # first of equals wins: a fixed tie-break
                            best, best_cell = cost, (nr, nc)
                nxt[r, c] = best_cell
        # A ball centre never sits in a wall cell, but rounding can put it on one:
        # give such cells the plan of an open neighbour.
        for r, c in zip(*np.nonzero(~np.isfinite(dist)), strict=True):
            for dr, dc in _NEIGHBOURS[:4]:
                nr, nc = r + dr, c + dc
                if 0 <= nr < self.rows and 0 <= nc < self.cols and np.isfinite(dist[nr, nc]):
                    nxt[r, c] = (nr, nc)
                    break
            else:
                nxt[r, c] = goal
        return nxt

    def waypoint_tables(self, goal: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Centres (xy) of the next and the second-next path cells, per current cell.

        Returns:
            Two float64 arrays of shape ``(rows, cols, 2)``; both equal the goal centre
            at the goal cell.
        """
        goal = (int(goal[0]), int(goal[1]))
        if goal not in self._tables:
            dist = self.distance_field(goal)
            nxt = self._next_cells(goal, dist)
            nxt2 = nxt[nxt[..., 0], nxt[..., 1]]
            self._tables[goal] = (self.cell_to_xy(nxt), self.cell_to_xy(nxt2))
        return self._tables[goal]

    def features(self, observations: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
        """Actor input computed from observer-view observations, the goal and the map.

        Args:
            observations: ``(N, 4)`` rows ``(x, y, vx, vy)``.
            goal: The goal cell ``(row, col)``.

        Returns:
            ``(N, 8)`` float64: next waypoint minus position (2), second waypoint minus
            position (2), velocity / 2 (2), goal minus position clipped to norm 1 (2).
        """
        obs = np.asarray(observations, dtype=np.float64).reshape(-1, 4)
        pos = obs[:, :2]
        # Inline xy -> (row, col) rounding: this runs once per actor step.
        r = np.rint(self.rows / 2 - obs[:, 1] - 0.5).astype(np.int64)
        c = np.rint(obs[:, 0] + self.cols / 2 - 0.5).astype(np.int64)
        np.clip(r, 0, self.rows - 1, out=r)
        np.clip(c, 0, self.cols - 1, out=c)
        first, second = self.waypoint_tables(goal)
        out = np.empty((obs.shape[0], 8))
        out[:, 0:2] = first[r, c] - pos
        out[:, 2:4] = second[r, c] - pos
        out[:, 4:6] = obs[:, 2:] / 2.0
        to_goal = first[int(goal[0]), int(goal[1])] - pos  # the goal cell's entry is its centre
        norm = np.sqrt(to_goal[:, 0] ** 2 + to_goal[:, 1] ** 2)
        out[:, 6:8] = to_goal / np.maximum(norm, 1.0)[:, None]
        return out

    def path_distance(self, position_xy: np.ndarray, goal: tuple[int, int]) -> float:
        """Distance to ``goal`` along the plan: to the next waypoint, then cell to cell."""
        pos = np.asarray(position_xy, dtype=np.float64).reshape(2)
        cell = np.rint(self.xy_to_cell(pos)).astype(np.int64)
        r = int(np.clip(cell[0], 0, self.rows - 1))
        c = int(np.clip(cell[1], 0, self.cols - 1))
        first, _ = self.waypoint_tables(goal)
        nxt = np.rint(self.xy_to_cell(first[r, c])).astype(np.int64)
        dist = self.distance_field((int(goal[0]), int(goal[1])))
        return float(np.linalg.norm(first[r, c] - pos) + dist[nxt[0], nxt[1]])


# ------------------------------------------------------------------------ env


def _point_maze_env_class() -> Any:
    """gymnasium-robotics' ``PointMazeEnv``, imported without its Adroit notice.

    Imported here, not at the top, so that importing the domain module does
    not load MuJoCo. gymnasium-robotics 1.4.2 prints a farama-notifications
    notice on import, about the reward functions of three Adroit hand envs
    that this package never builds, and every worker process of a PointMaze
    run printed it again. Anything else the import writes to stderr passes.
    """
    if "gymnasium_robotics" in sys.modules:
        from gymnasium_robotics.envs.maze.point_maze import PointMazeEnv

        return PointMazeEnv
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            from gymnasium_robotics.envs.maze.point_maze import PointMazeEnv
    finally:
        text = captured.getvalue()
        with contextlib.suppress(Exception):  # the notices are a courtesy; never fail on them
            from farama_notifications import notifications

            for notice in set(notifications.get("gymnasium_robotics", {}).values()):
                text = text.replace(f"{notice}\n", "")
        sys.stderr.write(text)
    return PointMazeEnv


class PointMazeTaskEnv(gym.Env):
    """Episodic PointMaze task over a gymnasium-robotics ``PointMazeEnv``.

    With ``goal`` set it is goal-directed and observes ``(x, y, vx, vy)``; with
    ``goal=None`` it is goal-conditioned: each reset draws a goal uniformly from
    ``goals`` with ``np_random`` (or takes ``options["goal_cell"]``) and the observation
    is a Dict ``{"observation": (4,), "desired_goal": (2,) (row, col)}``.

    Args:
        maze_map: The grid, 1 = wall.
        start: Start cell ``(row, col)``.
        goal: Fixed goal cell, or None for a goal-conditioned env.
        goals: Goal cells a goal-conditioned env draws from.
        max_episode_steps: Truncation limit.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        maze_map: Sequence[Sequence[int]],
        start: Sequence[int],
        goal: Sequence[float] | None = None,
        goals: Sequence[Sequence[float]] = (),
        max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
    ) -> None:
        PointMazeEnv = _point_maze_env_class()
        self._init_kwargs = {
            "maze_map": [list(map(int, row)) for row in maze_map],
            "start": [int(v) for v in start],
            "goal": None if goal is None else [int(v) for v in goal],
            "goals": [[int(v) for v in g] for g in goals],
            "max_episode_steps": int(max_episode_steps),
        }
        self.planner = MazePlanner(maze_map)
        self.start = (int(start[0]), int(start[1]))
        self.fixed_goal = None if goal is None else (int(goal[0]), int(goal[1]))
        self.goals = [(int(g[0]), int(g[1])) for g in goals]
        if self.fixed_goal is None and not self.goals:
            raise ValueError("a goal-conditioned PointMaze env needs a non-empty goal list")
        self.max_episode_steps = int(max_episode_steps)
        self._maze = PointMazeEnv(
            maze_map=self._init_kwargs["maze_map"],
            reward_type="sparse",
            continuing_task=False,
            reset_target=False,
        )
        # gymnasium-robotics writes the maze's MJCF to <tmpdir>/ant_maze<time>.xml and
        # never removes it: one file per env built, thousands in one training run.
        # MuJoCo has compiled the model by now, so the file goes.
        Path(self._maze.tmp_xml_file_path).unlink(missing_ok=True)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        obs_box = gym.spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
        if self.fixed_goal is None:
            high = np.array([self.planner.rows - 1, self.planner.cols - 1], dtype=np.float32)
            self.observation_space: gym.spaces.Space = gym.spaces.Dict(
                {
                    "observation": obs_box,
                    "desired_goal": gym.spaces.Box(np.zeros(2, np.float32), high, dtype=np.float32),
                }
            )
        else:
            self.observation_space = obs_box
        self.goal: tuple[int, int] = self.fixed_goal or self.goals[0]
        self._goal_xy = self.planner.cell_to_xy(np.asarray(self.goal))
        self._elapsed = 0

    def __getstate__(self) -> dict[str, Any]:
        # The MuJoCo model is rebuilt on unpickling; the episode in progress is not kept.
        return dict(self._init_kwargs)

    def __setstate__(self, state: dict[str, Any]) -> None:
        type(self).__init__(self, **state)

    def _obs(self, raw: dict[str, np.ndarray]) -> np.ndarray | dict[str, np.ndarray]:
        obs = np.asarray(raw["observation"], dtype=np.float32)
        if self.fixed_goal is not None:
            return obs
        return {"observation": obs, "desired_goal": np.asarray(self.goal, dtype=np.float32)}

    def _goal_cell(self, cell: Any, random_start: bool) -> tuple[int, int]:
        """``options["goal_cell"]`` as a cell of the maze an episode can head for.

        Raises:
            ValueError: For a cell that is not two integers, lies outside the
                maze (a negative index would wrap), is a wall, or is the fixed
                start (the episode would succeed at reset).
        """
        try:
            values = [float(v) for v in cell]
        except (TypeError, ValueError):
            raise ValueError(f"goal_cell {cell!r} is not a cell (row, col)") from None
        if len(values) != 2 or not all(math.isfinite(v) and v.is_integer() for v in values):
            raise ValueError(f"goal_cell {cell!r} is not an integer cell (row, col)")
        goal = (int(values[0]), int(values[1]))
        rows, cols = self.planner.grid.shape
        if not (0 <= goal[0] < rows and 0 <= goal[1] < cols):
            raise ValueError(f"goal_cell {goal} is outside the {rows}x{cols} maze")
        if self.planner.grid[goal] != 0:
            raise ValueError(f"goal_cell {goal} is a wall")
        if goal == tuple(self.start) and not random_start:
            raise ValueError(f"goal_cell {goal} is the start cell")
        return goal

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray | dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode.

        ``options["goal_cell"]`` picks a goal-conditioned env's goal;
        ``options["random_start"]`` starts from a random open cell other than
        the goal instead of ``start``.

        Raises:
            ValueError: For a ``goal_cell`` given to an env of one fixed goal
                (it would be ignored: the episode would pursue another goal
                than the caller's), or one that is no open cell.
        """
        if options is not None and options.get("goal_cell") is not None:
            if self.fixed_goal is not None:
                raise ValueError(
                    "options['goal_cell'] is only for the goal-conditioned env: this env's "
                    f"goal is fixed at {self.fixed_goal}"
                )
        super().reset(seed=seed)
        # Both draws happen whatever the goal, so that the start state depends on the
        # seed alone: trajectories toward different goals share their first state.
        index = int(self.np_random.integers(len(self.goals))) if self.goals else 0
        inner_seed = int(self.np_random.integers(2**31 - 1))
        if self.fixed_goal is not None:
            self.goal = self.fixed_goal
        elif options is not None and options.get("goal_cell") is not None:
            self.goal = self._goal_cell(options["goal_cell"], bool(options.get("random_start")))
        else:
            self.goal = self.goals[index]
        start = self.start
        if options is not None and options.get("random_start"):
            # Drawn last, so the default reset's draws stay as they were.
            cells = [c for c in self.planner.open_cells() if c != self.goal]
            start = cells[int(self.np_random.integers(len(cells)))]
        raw, _ = self._maze.reset(
            seed=inner_seed,
            options={"goal_cell": np.array(self.goal), "reset_cell": np.array(start)},
        )
        # gymnasium-robotics jitters the goal by +-0.25 m; pin it to the cell centre.
        self._goal_xy = self.planner.cell_to_xy(np.asarray(self.goal))
        self._maze.goal = self._goal_xy.copy()
        self._maze.update_target_site_pos()
        self._elapsed = 0
        success = bool(np.linalg.norm(raw["achieved_goal"] - self._goal_xy) <= SUCCESS_RADIUS)
        return self._obs(raw), {"success": success}

    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray | dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply a force in ``[-1, 1]^2``; reward -1 until the goal is reached, then 0."""
        raw, _, _, _, _ = self._maze.step(np.asarray(action, dtype=np.float64).reshape(2))
        self._elapsed += 1
        success = bool(np.linalg.norm(raw["achieved_goal"] - self._goal_xy) <= SUCCESS_RADIUS)
        truncated = not success and self._elapsed >= self.max_episode_steps
        return self._obs(raw), 0.0 if success else -1.0, success, truncated, {"success": success}

    def close(self) -> None:
        """Release the MuJoCo model."""
        self._maze.close()


# --------------------------------------------------------------------- domain
class PointMazeDomain(Domain):
    """A PointMaze map with a fixed start; goals are the other open cells.

    Args:
        maze: Name of a map in :data:`MAZES`; ignored when ``maze_map`` is given.
        maze_map: Explicit grid (1 = wall) with border walls, all open cells connected.
        start: Start cell ``[row, col]``; must be open.
        max_episode_steps: Step limit of every episode (default
            :data:`DEFAULT_MAX_EPISODE_STEPS` = 600, twice the shipped actor's
            longest noise-free Four-Rooms episode, 1x1 to 9x9, of about 300 steps).

    Raises:
        ValueError: For an unknown map name, a malformed or disconnected map, a bad
            start cell or a non-positive step limit.
    """

    family = "pointmaze"
    discrete_actions = False
    num_actions = 0
    action_dim = 2
    goal_dim = 2
    discrete_goals = True
    has_symbolic_state = False
    supports_pddl = False
    supports_random_start = True

    def __init__(
        self,
        maze: str | None = "four-rooms-11x11",
        maze_map: list[list[int]] | None = None,
        start: Sequence[int] = (1, 1),
        max_episode_steps: int | None = None,
    ) -> None:
        super().__init__()
        if maze_map is None:
            if maze not in MAZES:
                raise ValueError(f"unknown maze {maze!r}; named mazes: {', '.join(sorted(MAZES))}")
            grid: Sequence[Sequence[int]] = MAZES[maze]
            self._maze_name: str | None = maze
        else:
            grid = maze_map
            self._maze_name = None
        self.planner = MazePlanner(grid)
        self.maze_map: list[list[int]] = self.planner.grid.astype(int).tolist()
        if self._maze_name is None:
            # A named map spelt out as its grid is that map: one spec, one
            # domain id, so its shipped memories are found.
            spelt = [name for name, rows in MAZES.items() if [*map(list, rows)] == self.maze_map]
            self._maze_name = spelt[0] if spelt else None
        if len(start) != 2 or any(int(v) != v for v in start):
            raise ValueError(f"start must be a cell [row, col], got {start!r}")
        self.start = (int(start[0]), int(start[1]))
        if not (0 <= self.start[0] < self.planner.rows and 0 <= self.start[1] < self.planner.cols):
            raise ValueError(f"start cell {list(self.start)} is outside the maze")
        if self.planner.grid[self.start]:
            raise ValueError(f"start cell {list(self.start)} is a wall")
        reachable = _reachable(self.planner.grid, self.start)
        unreachable = sorted(set(self.planner.open_cells()) - reachable)
        if unreachable:
            names = ", ".join(f"{r}x{c}" for r, c in unreachable[:5])
            raise ValueError(f"open cells unreachable from the start: {names}")
        if max_episode_steps is None:
            max_episode_steps = DEFAULT_MAX_EPISODE_STEPS
        if int(max_episode_steps) != max_episode_steps or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be a positive int, got {max_episode_steps!r}")
        self.max_episode_steps = int(max_episode_steps)
        self._goals = tuple(
            Goal(cell, discrete=True) for cell in self.planner.open_cells() if cell != self.start
        )
        if not self._goals:
            raise ValueError("the maze has no open cell besides the start")
        self._rollout_env: PointMazeTaskEnv | None = None

    # ------------------------------------------------------------- identity
    @property
    def spec(self) -> dict[str, Any]:
        """``{"family", "maze", "maze_map", "start", "max_episode_steps"}`` (JSON-able)."""
        return {
            "family": self.family,
            "maze": self._maze_name,
            "maze_map": None if self._maze_name is not None else self.maze_map,
            "start": list(self.start),
            "max_episode_steps": self.max_episode_steps,
        }

    def __getstate__(self) -> dict[str, Any]:
        # The rollout env holds a live MuJoCo model; it is rebuilt lazily after unpickling.
        state = self.__dict__.copy()
        state["_rollout_env"] = None
        return state

    def layout(self) -> str:
        """Text picture of the map with the start (``S``)."""
        return format_maze(self.maze_map, self.start)

    # ------------------------------------------------------------ goal space
    def validate_goal(self, goal: Goal | str | Sequence[float]) -> Goal:
        """Return ``goal`` (a Goal, ``"1x9"`` or ``(1, 9)``) as an open non-start cell.

        Raises:
            ValueError: Naming the goal, if it is malformed, outside the maze, a wall
                or the start cell.
        """
        if isinstance(goal, str):
            parsed = Goal.from_name(goal)
            coords: Sequence[float] = parsed.coords
        elif isinstance(goal, Goal):
            coords = goal.coords
        else:
            try:
                coords = tuple(float(v) for v in goal)
            except (TypeError, ValueError):
                raise ValueError(f"goal {goal!r} is not a cell (row, col)") from None
        if len(coords) != 2 or not all(
            math.isfinite(float(v)) and float(v).is_integer() for v in coords
        ):
            raise ValueError(f"goal {goal!r} is not an integer cell (row, col)")
        cell = (int(coords[0]), int(coords[1]))
        name = f"{cell[0]}x{cell[1]}"
        if not (0 <= cell[0] < self.planner.rows and 0 <= cell[1] < self.planner.cols):
            raise ValueError(
                f"goal {name} is outside the {self.planner.rows}x{self.planner.cols} maze"
            )
        if self.planner.grid[cell]:
            raise ValueError(f"goal {name} is a wall cell")
        if cell == self.start:
            raise ValueError(f"goal {name} is the start cell")
        return Goal(cell, discrete=True)

    def sample_goal(self, rng: np.random.Generator) -> Goal:
        """Draw a goal uniformly from :meth:`all_goals`."""
        return self._goals[int(rng.integers(len(self._goals)))]

    def all_goals(self) -> tuple[Goal, ...]:
        """Every open cell except the start, in row-major order."""
        return self._goals

    # ----------------------------------------------------------- observation
    @property
    def observation_shape(self) -> tuple[int, ...]:
        """``(4,)``: ``(x, y, vx, vy)``."""
        return (4,)

    def state_position(self, step: ObservationStep) -> np.ndarray:
        """Continuous ``(row, col)`` of the ball, float64 ``(2,)``, in goal coordinates."""
        return self.planner.xy_to_cell(np.asarray(step.observation[:2], dtype=np.float64))

    def goal_distance(self, step: ObservationStep, goal: Goal) -> float:
        """Path length (in cells) from the ball to ``goal`` around the walls."""
        cell = (int(goal.coords[0]), int(goal.coords[1]))
        return self.planner.path_distance(step.observation[:2], cell)

    def draw_map(self, ax: Any) -> tuple[int, int, bool]:
        """The maze's walls grey: column across, row down (goals are ``(row, col)``)."""
        from gdgr_bench.envs.picture import draw_cell_map

        draw_cell_map(ax, np.asarray(self.maze_map) == 1)
        return 1, 0, True

    # -------------------------------------------------------------- envs built
    def _task_env(self, goal: Goal | None) -> PointMazeTaskEnv:
        return PointMazeTaskEnv(
            self.maze_map,
            self.start,
            goal=None if goal is None else goal.coords,
            goals=[g.coords for g in self._goals],
            max_episode_steps=self.max_episode_steps,
        )

    def _build_env(self, goal: Goal | None, view: View) -> gym.Env:
        return self._task_env(goal)

    # ------------------------------------------------------------------ actor
    def _rollout(self) -> PointMazeTaskEnv:
        if self._rollout_env is None:
            self._rollout_env = self._task_env(None)
        return self._rollout_env

    def generate_trajectory(self, goal: Goal, noise: float, seed: int) -> Trajectory:
        """Roll out the shipped actor toward ``goal``.

        Each step draws a coin, a uniform action in ``[-1, 1]^2`` and a TanhNormal
        sample from the actor, whatever the branch, so that the random stream does not
        depend on the goal; with probability ``noise`` the uniform action is taken.
        The recorded action is the one applied (float32, strictly inside ``(-1, 1)``
        for actor actions). The start state depends on ``seed`` only.
        """
        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        env = self._rollout()
        cell = (int(goal.coords[0]), int(goal.coords[1]))
        rng = np.random.default_rng(seed)
        obs, info = env.reset(seed=int(seed), options={"goal_cell": cell})
        observation = obs["observation"]
        steps: list[ObservationStep] = []
        success = bool(info["success"])
        for t in range(self.max_episode_steps):
            if success:
                break
            sample = functools.partial(self._actor_sample, observation, goal)
            action = noisy_actor_action(rng, noise, 2, sample)
            steps.append(ObservationStep(t, observation, action, None))
            obs, _, terminated, _, info = env.step(action)
            observation = obs["observation"]
            success = bool(terminated)
        return Trajectory(goal=goal, steps=tuple(steps), success=success)

    def _actor_sample(self, observation: np.ndarray, goal: Goal, z: np.ndarray) -> np.ndarray:
        """``tanh(mean + std * z)`` from the shipped actor's TanhNormal, float32 ``(2,)``."""
        from gdgr_bench.actors.pointmaze import PointMazeActor

        actor = PointMazeActor.shipped()
        mean, std = actor.action_distribution(self, observation[None], goal)
        return actor.squash(mean[0] + std[0] * z)

    def actor_log_likelihood(
        self, steps: Sequence[ObservationStep], goal: Goal, noise: float
    ) -> np.ndarray:
        """``log((1 - noise) * TanhNormal(a) + noise / 4)`` per observed step, ``(len(steps),)``.

        ``1/4`` is the uniform density on ``[-1, 1]^2``; the TanhNormal density is the
        actor's (see :meth:`PointMazeActor.log_prob`).
        """
        from gdgr_bench.actors.pointmaze import PointMazeActor

        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        if len(steps) == 0:
            return np.zeros(0)
        obs = np.stack([np.asarray(s.observation, dtype=np.float64) for s in steps])
        actions = np.stack([np.asarray(s.action, dtype=np.float64).reshape(2) for s in steps])
        actor_lp = PointMazeActor.shipped().log_prob(self, obs, goal, actions)
        inside = np.all(np.abs(actions) <= 1.0, axis=1)
        uniform_lp = np.where(inside, math.log(0.25), -np.inf)
        with np.errstate(divide="ignore"):
            parts = [
                actor_lp + (math.log1p(-noise) if noise < 1 else -np.inf),
                uniform_lp + (math.log(noise) if noise > 0 else -np.inf),
            ]
        return np.logaddexp(parts[0], parts[1])


def random_maze_domains(count: int, seed: int) -> tuple[PointMazeDomain, ...]:
    """``count`` random mazes of the paper's meta-training kind, drawn from ``seed``.

    Sizes 6x6 to 9x9 (walls included, uniform), obstacle density 0.2
    (:func:`random_maze`), start 1x1: a sample of the distribution of mazes
    that Meta-AURA's prior stands for, of which a suite's prior holds a few.

    Raises:
        ValueError: For a negative ``count``.
    """
    if isinstance(count, bool) or int(count) != count or count < 0:
        raise ValueError(f"count must be an integer >= 0, got {count!r}")
    rng = np.random.default_rng([seed, 11])
    return tuple(
        PointMazeDomain(
            maze=None, maze_map=random_maze(int(rng.integers(6, 10)), rng, 0.2), start=(1, 1)
        )
        for _ in range(int(count))
    )
