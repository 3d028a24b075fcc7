"""MiniGrid Empty NxN with lava: the discrete GDGR domain of the AURA paper.

## Description
An ``size x size`` MiniGrid room (border walls, inner cells ``x, y`` in
``1..size-2``) with optional lava tiles. The actor starts at ``start`` facing
``start_dir`` and navigates to a goal cell. It is built on the real
``minigrid`` package (:class:`minigrid.minigrid_env.MiniGridEnv`): movement,
lava and step-limit semantics are minigrid's.

## Goal Space
Every free cell reachable from the start: not a wall, not lava, not the start
cell. Goals are named ``"XxY"`` like the paper (``"7x1"``, ``"4x7"``,
``"7x7"``). :meth:`MiniGridDomain.all_goals` lists them row by row (``y`` then
``x``). A free cell walled in by lava is not a goal (no actor could reach it).

## Action Space
``Discrete(3)``: ``0`` turn left, ``1`` turn right, ``2`` move forward
(minigrid's navigation actions; pick-up, drop, toggle and done are removed).

## Observation Space (observer view)
``view="observation"``: float32 ``(148,)``, minigrid's egocentric ``7x7x3``
image flattened in C order, followed by the direction. ``view="symbolic"``:
``MultiDiscrete([size, size, 4])``, the state ``(x, y, direction)``.
The goal is never drawn: no minigrid ``Goal`` object is placed, success is
``agent_pos == goal``. Two actors pursuing different goals from the same state
produce the same observation.

## Starting State
The ``start`` cell facing ``start_dir``. ``reset(options={"random_start": True})``
(exploring starts, for training recognizers) instead draws, with the env's
seeded ``np_random``, a cell uniformly from the start and the goal cells, the
current goal excluded, and a direction uniformly.

## Rewards
``1 - 0.9 * (step_count / max_steps)`` on reaching the goal, else ``0``.

## Episode End
Termination on reaching the goal or stepping into lava (reward 0);
truncation after ``max_steps`` steps (default ``4 * size**2``).

## Actor
The shipped TorchRL actor :class:`gdgr_bench.actors.minigrid.MiniGridActor`,
a near-optimal stochastic shortest-path policy. With probability ``noise`` an
action is uniformly random.

## Arguments
``size``, ``lava`` (list of ``[x, y]``), ``start`` (``[x, y]``), ``start_dir``
(0 right, 1 down, 2 left, 3 up), ``max_steps``.

## Version History
- v0: initial version.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
from minigrid.core.grid import Grid
from minigrid.core.mission import MissionSpace
from minigrid.core.world_object import Lava
from minigrid.minigrid_env import MiniGridEnv

from gdgr_bench.core import Goal, ObservationStep
from gdgr_bench.domains.base import Domain, Trajectory, View, check_noise
from gdgr_bench.domains.layouts import random_lava_layout
from gdgr_bench.observations import Sampling, length_evidence

__all__ = ["MiniGridDomain", "MiniGridGoalEnv", "DIR_TO_VEC", "random_lava_domains"]

#: minigrid's direction vectors: 0 right, 1 down, 2 left, 3 up.
DIR_TO_VEC: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (-1, 0), (0, -1))

_LEFT, _RIGHT, _FORWARD = 0, 1, 2
_IMAGE_SIZE = 7 * 7 * 3
_OBS_SHAPE = (_IMAGE_SIZE + 1,)


def _mission() -> str:
    # Module-level (not a lambda) so that the env pickles.
    return "reach the goal cell"


class MiniGridGoalEnv(MiniGridEnv):
    """MiniGrid Empty room with lava, an undrawn goal cell and 3 actions.

    Built by :meth:`MiniGridDomain.make_env` / ``make_goal_conditioned_env``;
    see the module docstring for the card.

    Args:
        size: Grid side, walls included.
        lava: Lava cells ``(x, y)``.
        start: Start cell ``(x, y)``.
        start_dir: Start direction (0 right, 1 down, 2 left, 3 up).
        max_steps: Step limit of an episode.
        goal: The goal cell, or ``None`` for a goal-conditioned env that draws
            one of ``goal_cells`` uniformly (with ``np_random``) at each reset.
        goal_cells: The goal space, used when ``goal`` is ``None``.
        view: ``"observation"`` (float32 ``(148,)``) or ``"symbolic"``
            (``(x, y, direction)``).
        render_mode: minigrid render mode (``None``, ``"rgb_array"``, ``"human"``).
        image_cache: The views already drawn, by ``(x, y, direction)``, shared
            with the other envs of the same room (the domain passes its own);
            ``None`` starts an empty one.
    """

    def __init__(
        self,
        size: int,
        lava: Sequence[tuple[int, int]],
        start: tuple[int, int],
        start_dir: int,
        max_steps: int,
        goal: tuple[int, int] | None,
        goal_cells: Sequence[tuple[int, int]],
        view: View = "observation",
        render_mode: str | None = None,
        image_cache: dict[tuple[int, int, int], np.ndarray] | None = None,
    ) -> None:
        self._lava_cells = tuple(tuple(c) for c in lava)
        self._start = (int(start[0]), int(start[1]))
        self._start_dir = int(start_dir)
        self._fixed_goal = None if goal is None else (int(goal[0]), int(goal[1]))
        self._goal_cells = tuple((int(c[0]), int(c[1])) for c in goal_cells)
        self._goal: tuple[int, int] | None = self._fixed_goal
        self._random_start = False
        self._view = view
        # The grid is static (no pick-up / drop / toggle) and the goal is not
        # drawn, so the egocentric image depends on (x, y, dir) only: cache it
        # to step at native speed. Drawing one costs ~0.2 ms, a cached step ~30 us.
        self._obs_cache = {} if image_cache is None else image_cache
        # Static too, so it is built at the first reset and kept: rebuilding
        # its walls cost Q-learning's short episodes a fifth of their time.
        self._static_grid: Grid | None = None
        super().__init__(
            mission_space=MissionSpace(mission_func=_mission),
            grid_size=size,
            max_steps=max_steps,
            see_through_walls=True,
            render_mode=render_mode,
        )
        self.action_space = gym.spaces.Discrete(3)
        if view == "observation":
            base: gym.Space = gym.spaces.Box(0.0, 255.0, shape=_OBS_SHAPE, dtype=np.float32)
        else:
            base = gym.spaces.MultiDiscrete([size, size, 4])
        if goal is None:
            self.observation_space = gym.spaces.Dict(
                {
                    "observation": base,
                    "desired_goal": gym.spaces.Box(
                        0.0, float(size - 1), shape=(2,), dtype=np.float32
                    ),
                }
            )
        else:
            self.observation_space = base

    @property
    def goal_cell(self) -> tuple[int, int] | None:
        """The current goal cell (``None`` before the first reset of a goal-conditioned env)."""
        return self._goal

    def _gen_grid(self, width: int, height: int) -> None:
        if self._static_grid is None:
            self._static_grid = Grid(width, height)
            self._static_grid.wall_rect(0, 0, width, height)
            for x, y in self._lava_cells:
                self._static_grid.set(x, y, Lava())
        self.grid = self._static_grid
        self.agent_pos = self._start
        self.agent_dir = self._start_dir
        if self._fixed_goal is None:
            self._goal = self._goal_cells[int(self.np_random.integers(len(self._goal_cells)))]
        if self._random_start:
            # Drawn after the goal, so the default reset's draws stay as they were.
            cells = [c for c in (self._start, *self._goal_cells) if c != self._goal]
            self.agent_pos = cells[int(self.np_random.integers(len(cells)))]
            self.agent_dir = int(self.np_random.integers(4))
        self.mission = _mission()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode; ``options["random_start"]`` draws the start state (see above)."""
        self._random_start = bool(options is not None and options.get("random_start"))
        return super().reset(seed=seed, options=options)

    def _view_obs(self) -> np.ndarray:
        x, y = int(self.agent_pos[0]), int(self.agent_pos[1])
        d = int(self.agent_dir)
        if self._view == "symbolic":
            return np.array([x, y, d], dtype=np.int64)
        key = (x, y, d)
        cached = self._obs_cache.get(key)
        if cached is None:
            image = super().gen_obs()["image"]
            cached = np.empty(_OBS_SHAPE, dtype=np.float32)
            cached[:_IMAGE_SIZE] = image.reshape(-1)
            cached[_IMAGE_SIZE] = d
            self._obs_cache[key] = cached
        return cached.copy()

    def gen_obs(self) -> Any:
        """The observation in this env's view (called by minigrid's reset and step)."""
        obs = self._view_obs()
        if self._fixed_goal is None:
            return {"observation": obs, "desired_goal": np.asarray(self._goal, dtype=np.float32)}
        return obs

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Take one of the 3 navigation actions.

        Raises:
            ValueError: If ``action`` is not 0, 1 or 2.
        """
        a = int(action)
        if a != action or not 0 <= a < 3:
            raise ValueError(f"action {action!r} is not in Discrete(3): 0 left, 1 right, 2 forward")
        obs, _, terminated, truncated, _ = super().step(a)
        success = (int(self.agent_pos[0]), int(self.agent_pos[1])) == self._goal
        reward = 0.0
        if success:
            terminated = True
            reward = float(self._reward())
        return obs, reward, bool(terminated), bool(truncated), {"is_success": success}

    def _set_goal(self, goal: tuple[int, int]) -> None:
        # Used by MiniGridDomain.generate_trajectory to reuse one env (and its
        # observation cache) for every goal.
        self._fixed_goal = goal
        self._goal = goal


class MiniGridDomain(Domain):
    """MiniGrid Empty ``size x size`` with lava cells (the paper's MiniGrid domain).

    Args:
        size: Grid side, walls included (the paper: 9).
        lava: Lava cells ``[x, y]`` (0-4 in the paper's meta-training layouts).
        start: Start cell ``[x, y]``.
        start_dir: Start direction (0 right, 1 down, 2 left, 3 up).
        max_steps: Step limit (default ``4 * size**2``, as minigrid).

    Raises:
        ValueError: Naming the problem, for a cell outside the room, lava on
            the start, duplicate lava, a bad direction or step limit, or a
            layout where no goal is reachable.
    """

    family = "minigrid"
    discrete_actions = True
    num_actions = 3
    goal_dim = 2
    discrete_goals = True
    has_symbolic_state = True
    state_size = 3
    supports_pddl = True
    supports_random_start = True
    online_sampling_evidence = True

    def __init__(
        self,
        size: int = 9,
        lava: Sequence[Sequence[int]] = (),
        start: Sequence[int] = (1, 1),
        start_dir: int = 0,
        max_steps: int | None = None,
    ) -> None:
        super().__init__()
        if not isinstance(size, int | np.integer) or isinstance(size, bool) or size < 3:
            raise ValueError(f"size must be an int >= 3, got {size!r}")
        self._size = int(size)
        self._start = self._parse_cell(start, "start")
        lava_cells = [self._parse_cell(c, "lava cell") for c in lava]
        if len(set(lava_cells)) != len(lava_cells):
            raise ValueError(f"lava {list(lava)!r} lists a cell twice")
        if self._start in lava_cells:
            raise ValueError(f"start {list(self._start)} is a lava cell")
        self._lava = tuple(sorted(lava_cells))
        if start_dir not in (0, 1, 2, 3) or isinstance(start_dir, bool):
            raise ValueError(f"start_dir must be 0, 1, 2 or 3, got {start_dir!r}")
        self._start_dir = int(start_dir)
        if max_steps is None:
            max_steps = 4 * self._size**2
        if not isinstance(max_steps, int | np.integer) or isinstance(max_steps, bool):
            raise ValueError(f"max_steps must be a positive int or None, got {max_steps!r}")
        if max_steps < 1:
            raise ValueError(f"max_steps must be a positive int or None, got {max_steps!r}")
        self._max_steps = int(max_steps)

        n = self._size
        self._wall_mask = np.zeros((n, n), dtype=bool)  # indexed [x, y]
        self._wall_mask[[0, -1], :] = True
        self._wall_mask[:, [0, -1]] = True
        self._lava_mask = np.zeros((n, n), dtype=bool)
        for x, y in self._lava:
            self._lava_mask[x, y] = True
        self._next = self._transition_table()
        reachable = self._reachable_cells()
        self._goal_cells = tuple(
            (x, y)
            for y in range(1, n - 1)
            for x in range(1, n - 1)
            if reachable[x, y] and (x, y) != self._start
        )
        if not self._goal_cells:
            raise ValueError(f"no goal cell is reachable from start {list(self._start)}")
        self._goals = tuple(Goal((x, y), discrete=True) for x, y in self._goal_cells)
        self._reachable = reachable
        self._init_caches()

    def _init_caches(self) -> None:
        self._dist_cache: dict[tuple[int, int], np.ndarray] = {}
        self._policy_cache: dict[tuple[int, int], np.ndarray] = {}
        # Every env this domain builds shares one image cache: a trainer's 20
        # env copies, and each goal's, would otherwise draw the same views.
        self._image_cache: dict[tuple[int, int, int], np.ndarray] = {}
        self._rollout_env: MiniGridGoalEnv | None = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        # Caches and the live rollout env are rebuilt lazily after unpickling.
        for key in ("_dist_cache", "_policy_cache", "_image_cache", "_rollout_env"):
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._init_caches()

    def _parse_cell(self, cell: Sequence[int], what: str) -> tuple[int, int]:
        try:
            values = [float(c) for c in cell]
            if len(values) != 2 or not all(v.is_integer() for v in values):
                raise ValueError  # 1.9 is no cell: int() would take it for 1
            x, y = (int(v) for v in values)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"{what} {cell!r} is not an [x, y] pair of ints") from None
        if not (1 <= x <= self._size - 2 and 1 <= y <= self._size - 2):
            raise ValueError(
                f"{what} {[x, y]} is outside the inner cells 1..{self._size - 2} "
                f"of the {self._size}x{self._size} grid"
            )
        return x, y

    # ----------------------------------------------------------------- identity
    @property
    def spec(self) -> dict[str, Any]:
        """JSON-able spec; ``make_domain(spec)`` rebuilds an equal domain."""
        return {
            "family": self.family,
            "size": self._size,
            "lava": [[x, y] for x, y in self._lava],
            "start": list(self._start),
            "start_dir": self._start_dir,
            "max_steps": self._max_steps,
        }

    @property
    def size(self) -> int:
        """Grid side, walls included."""
        return self._size

    @property
    def start(self) -> tuple[int, int]:
        """Start cell ``(x, y)``."""
        return self._start

    @property
    def start_dir(self) -> int:
        """Start direction (0 right, 1 down, 2 left, 3 up)."""
        return self._start_dir

    @property
    def start_state(self) -> tuple[int, int, int]:
        """Start state ``(x, y, direction)``."""
        return (*self._start, self._start_dir)

    @property
    def max_steps(self) -> int:
        """Episode step limit."""
        return self._max_steps

    @property
    def walls(self) -> list[tuple[int, int]]:
        """Wall cells ``(x, y)`` (the border), row by row."""
        n = self._size
        return [(x, y) for y in range(n) for x in range(n) if self._wall_mask[x, y]]

    @property
    def lava(self) -> list[tuple[int, int]]:
        """Lava cells ``(x, y)``, sorted."""
        return list(self._lava)

    @property
    def wall_mask(self) -> np.ndarray:
        """Bool ``(size, size)`` indexed ``[x, y]``: wall cells (a copy)."""
        return self._wall_mask.copy()

    @property
    def lava_mask(self) -> np.ndarray:
        """Bool ``(size, size)`` indexed ``[x, y]``: lava cells (a copy)."""
        return self._lava_mask.copy()

    # --------------------------------------------------------------- goal space
    def validate_goal(self, goal: Goal | str | Sequence[float]) -> Goal:
        """Return ``goal`` (a Goal, ``"7x1"`` or ``(7, 1)``) as a Goal of this domain.

        Raises:
            ValueError: Naming the goal, if it is malformed, outside the grid,
                a wall, lava, the start cell or unreachable.
        """
        if isinstance(goal, Goal):
            coords: Sequence[float] = goal.coords
        elif isinstance(goal, str):
            coords = Goal.from_name(goal).coords
        else:
            try:
                coords = [float(c) for c in np.asarray(goal, dtype=np.float64).reshape(-1)]
            except (TypeError, ValueError):
                raise ValueError(f"goal {goal!r} is not a cell name or an (x, y) pair") from None
        if len(coords) != 2:
            raise ValueError(f"goal {goal!r} has {len(coords)} coordinates, expected 2 (x, y)")
        if any(not float(c).is_integer() for c in coords):
            raise ValueError(f"goal {goal!r} is not a grid cell (coordinates must be integers)")
        x, y = int(coords[0]), int(coords[1])
        name = f"{x}x{y}"
        n = self._size
        if not (0 <= x < n and 0 <= y < n):
            raise ValueError(f"goal {name!r} is outside the {n}x{n} grid")
        if self._wall_mask[x, y]:
            raise ValueError(f"goal {name!r} is a wall cell")
        if self._lava_mask[x, y]:
            raise ValueError(f"goal {name!r} is a lava cell")
        if (x, y) == self._start:
            raise ValueError(f"goal {name!r} is the start cell")
        if not self._reachable[x, y]:
            raise ValueError(f"goal {name!r} is unreachable from the start (walled in by lava)")
        return Goal((x, y), discrete=True)

    def sample_goal(self, rng: np.random.Generator) -> Goal:
        """Draw a goal uniformly from :meth:`all_goals`."""
        return self._goals[int(rng.integers(len(self._goals)))]

    def all_goals(self) -> tuple[Goal, ...]:
        """Every goal cell, row by row (``y`` then ``x``)."""
        return self._goals

    # ------------------------------------------------------------- observation
    @property
    def observation_shape(self) -> tuple[int, ...]:
        """``(148,)``: the 7x7x3 egocentric image flattened, then the direction."""
        return _OBS_SHAPE

    @property
    def observation_space(self) -> gym.spaces.Box:
        """Box ``[0, 255]`` float32 ``(148,)`` of :attr:`ObservationStep.observation`."""
        return gym.spaces.Box(0.0, 255.0, shape=_OBS_SHAPE, dtype=np.float32)

    def state_position(self, step: ObservationStep) -> np.ndarray:
        """The step's cell ``(x, y)`` as float32 ``(2,)``.

        Raises:
            ValueError: If the step carries no state.
        """
        state = self.step_state(step)
        return np.asarray(state[:2], dtype=np.float32)

    def goal_distance(self, step: ObservationStep, goal: Goal) -> float:
        """Fewest actions (turns included) from the step's state to the goal cell.

        ``inf`` where the goal cannot be reached (the state is in lava).
        """
        x, y, d = self.step_state(step)
        return float(self.distance_table(goal)[x, y, d])

    def step_state(self, step: ObservationStep) -> tuple[int, int, int]:
        """The step's symbolic ``(x, y, direction)``, checked against this grid.

        Raises:
            ValueError: If the step has no such state, or it is outside the grid.
        """
        if step.state is None or len(step.state) != 3:
            raise ValueError(f"step t={step.t} has no (x, y, direction) state: {step.state!r}")
        x, y, d = (int(s) for s in step.state)
        if not (0 <= x < self._size and 0 <= y < self._size and 0 <= d < 4):
            raise ValueError(f"step t={step.t} state {step.state!r} is outside the grid")
        return x, y, d

    # ----------------------------------------------------------- shortest paths
    def _transition_table(self) -> np.ndarray:
        """Next state of every (x, y, dir) and action: int ``(size, size, 4, 3, 3)``."""
        n = self._size
        nxt = np.zeros((n, n, 4, 3, 3), dtype=np.int64)
        for x in range(n):
            for y in range(n):
                for d in range(4):
                    nxt[x, y, d, _LEFT] = (x, y, (d - 1) % 4)
                    nxt[x, y, d, _RIGHT] = (x, y, (d + 1) % 4)
                    dx, dy = DIR_TO_VEC[d]
                    fx, fy = x + dx, y + dy
                    # minigrid: forward into a wall is a no-op; into lava moves (and dies).
                    if 0 <= fx < n and 0 <= fy < n and not self._wall_mask[fx, fy]:
                        nxt[x, y, d, _FORWARD] = (fx, fy, d)
                    else:
                        nxt[x, y, d, _FORWARD] = (x, y, d)
        return nxt

    def _reachable_cells(self) -> np.ndarray:
        free = ~(self._wall_mask | self._lava_mask)
        seen = np.zeros_like(free)
        seen[self._start] = True
        stack = [self._start]
        while stack:
            x, y = stack.pop()
            for dx, dy in DIR_TO_VEC:
                fx, fy = x + dx, y + dy
                if free[fx, fy] and not seen[fx, fy]:
                    seen[fx, fy] = True
                    stack.append((fx, fy))
        return seen

    def all_states(self) -> np.ndarray:
        """Every ``(x, y, direction)`` of the grid, walls included: int ``(size * size * 4, 3)``.

        In the order of a C-order reshape of :meth:`distance_table`, so
        ``f(domain.all_states()).reshape(size, size, 4, ...)`` tabulates ``f``.
        """
        return np.indices((self._size, self._size, 4)).reshape(3, -1).T

    def next_states(self, states: np.ndarray) -> np.ndarray:
        """Next state of each state under each action.

        Args:
            states: Int array ``(N, 3)`` of ``(x, y, direction)``.

        Returns:
            Int array ``(N, 3, 3)``: ``[i, a]`` is the state after action ``a``
            (stepping into lava moves onto the lava cell; into a wall stays).
        """
        s = np.asarray(states, dtype=np.int64)
        return self._next[s[:, 0], s[:, 1], s[:, 2]]

    def distances_after(self, states: np.ndarray, goal: Goal | str | Sequence[float]) -> np.ndarray:
        """Shortest distance to ``goal`` from where each action leads.

        Args:
            states: Int array ``(N, 3)`` of ``(x, y, direction)``.
            goal: The goal cell.

        Returns:
            Float64 array ``(N, 3)``: ``[i, a]`` is :meth:`distance_table` at
            ``next_states(states)[i, a]`` (``inf`` into lava); action ``a`` is
            on a shortest path where it equals the row's minimum.
        """
        nxt = self.next_states(states)
        dist = self.distance_table(goal)
        return dist[nxt[..., 0], nxt[..., 1], nxt[..., 2]]

    def distance_table(self, goal: Goal | str | Sequence[float]) -> np.ndarray:
        """Shortest number of actions from every state to the goal cell (BFS).

        Respects walls and lava (entering lava ends the episode). Cached per goal.

        Returns:
            Float64 array ``(size, size, 4)`` indexed ``[x, y, direction]``;
            ``0`` on the goal cell, ``inf`` on walls, lava and unreachable states.
            Do not modify it (it is the cache).
        """
        goal = self.validate_goal(goal)
        key = (int(goal.coords[0]), int(goal.coords[1]))
        table = self._dist_cache.get(key)
        if table is None:
            table = self._bfs(key)
            table.setflags(write=False)
            self._dist_cache[key] = table
        return table

    def _bfs(self, goal: tuple[int, int]) -> np.ndarray:
        n = self._size
        num = n * n * 4
        flat_next = (self._next[..., 0] * n + self._next[..., 1]) * 4 + self._next[..., 2]
        flat_next = flat_next.reshape(num, 3)
        into_lava = self._lava_mask[self._next[..., 0], self._next[..., 1]].reshape(num, 3)
        flat_next = np.where(into_lava, num, flat_next)  # index ``num`` holds inf
        valid = np.repeat(~(self._wall_mask | self._lava_mask).reshape(-1), 4)
        goal_states = np.zeros((n, n, 4), dtype=bool)
        goal_states[goal] = True
        is_goal = goal_states.reshape(-1)
        dist = np.full(num + 1, np.inf)
        dist[:num][is_goal] = 0.0
        update = valid & ~is_goal
        # Synchronous relaxation = BFS by layers: iteration k fixes distance k.
        for _ in range(num):
            cand = 1.0 + dist[flat_next].min(axis=1)
            new = np.where(update, np.minimum(dist[:num], cand), dist[:num])
            if np.array_equal(new, dist[:num]):
                break
            dist[:num] = new
        return dist[:num].reshape(n, n, 4)

    # -------------------------------------------------------------- envs built
    def _build_env(self, goal: Goal | None, view: View) -> gym.Env:
        cell = None if goal is None else (int(goal.coords[0]), int(goal.coords[1]))
        return MiniGridGoalEnv(
            size=self._size,
            lava=self._lava,
            start=self._start,
            start_dir=self._start_dir,
            max_steps=self._max_steps,
            goal=cell,
            goal_cells=self._goal_cells,
            view=view,
            image_cache=self._image_cache,
        )

    def env_state(self, env: gym.Env) -> tuple[int, int, int]:
        """The ``(x, y, direction)`` of an env this domain built."""
        inner = cast(MiniGridGoalEnv, env.unwrapped)
        x, y = inner.agent_pos
        return (int(x), int(y), int(inner.agent_dir))

    # ------------------------------------------------------------------- actor
    def policy_table(self, goal: Goal | str | Sequence[float]) -> np.ndarray:
        """The shipped actor's action probabilities in every state (cached per goal).

        Returns:
            Float64 array ``(size, size, 4, 3)`` indexed ``[x, y, direction, action]``.
            Do not modify it (it is the cache).
        """
        goal = self.validate_goal(goal)
        key = (int(goal.coords[0]), int(goal.coords[1]))
        table = self._policy_cache.get(key)
        if table is None:
            from gdgr_bench.actors.minigrid import shipped_actor

            n = self._size
            grid = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(4), indexing="ij"))
            states = grid.reshape(3, -1).T
            # One fixed batch of every state, so the table is bit-identical every time.
            probs = shipped_actor().action_probs(self, states, goal)
            table = probs.astype(np.float64).reshape(n, n, 4, 3)
            table.setflags(write=False)
            self._policy_cache[key] = table
        return table

    def generate_trajectory(self, goal: Goal | str, noise: float, seed: int) -> Trajectory:
        """Roll out the shipped actor toward ``goal`` with action noise ``noise``.

        Deterministic in ``seed`` (see :meth:`rollout`). Does not count in
        :attr:`env_steps`.

        Raises:
            ValueError: For an invalid goal or a noise outside ``[0, 1]``.
        """
        goal = self.validate_goal(goal)
        return self.rollout(goal, noise, seed, self.policy_table(goal))

    def rollout(
        self, goal: Goal | str, noise: float, seed: int, policy_table: np.ndarray
    ) -> Trajectory:
        """Roll out a tabular policy toward ``goal`` in the real env.

        Each step draws two uniforms from ``np.random.default_rng(seed)``: the
        first picks noise (a uniformly random action, probability ``noise``)
        or the policy, the second picks the action. Stops on success, lava or
        ``max_steps``. Observations and states are recorded before each action.

        Args:
            goal: The goal cell.
            noise: Probability of a uniformly random action, in ``[0, 1]``.
            seed: Seed of the action draws.
            policy_table: Action probabilities ``(size, size, 4, 3)``, as
                :meth:`policy_table` returns for the shipped actor.

        Raises:
            ValueError: For an invalid goal, noise or table shape.
        """
        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        n = self._size
        if np.shape(policy_table) != (n, n, 4, 3):
            raise ValueError(
                f"policy_table has shape {np.shape(policy_table)}, expected {(n, n, 4, 3)}"
            )
        cell = (int(goal.coords[0]), int(goal.coords[1]))
        cum = np.cumsum(np.asarray(policy_table, dtype=np.float64), axis=-1)
        rng = np.random.default_rng(seed)
        env = self._rollout_env
        if env is None:
            env = self._rollout_env = cast(MiniGridGoalEnv, self._build_env(goal, "observation"))
        env._set_goal(cell)
        obs, _ = env.reset(seed=int(seed))
        steps: list[ObservationStep] = []
        success = False
        for t in range(self._max_steps):
            x, y, d = int(env.agent_pos[0]), int(env.agent_pos[1]), int(env.agent_dir)
            u, v = rng.random(2)
            if u < noise:
                action = min(int(v * 3), 2)
            else:
                c = cum[x, y, d]
                action = min(int(np.searchsorted(c, v * c[-1], side="right")), 2)
            steps.append(ObservationStep(t=t, observation=obs, action=action, state=(x, y, d)))
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                success = bool(info["is_success"])
                break
        return Trajectory(goal=goal, steps=tuple(steps), success=success)

    def actor_log_likelihood(
        self, steps: Sequence[ObservationStep], goal: Goal | str, noise: float
    ) -> np.ndarray:
        """``log((1 - noise) * pi(a | s, g) + noise / 3)`` per step, from ``step.state``.

        Returns:
            Float64 array ``(len(steps),)``.
        """
        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        table = self.policy_table(goal)
        out = np.empty(len(steps), dtype=np.float64)
        for i, step in enumerate(steps):
            x, y, d = self.step_state(step)
            a = int(step.action)  # type: ignore[arg-type]
            if not 0 <= a < 3:
                raise ValueError(f"step t={step.t} action {step.action!r} is not 0, 1 or 2")
            out[i] = (1.0 - noise) * table[x, y, d, a] + noise / 3.0
        with np.errstate(divide="ignore"):
            return np.log(out)

    def observation_log_likelihood(
        self,
        steps: Sequence[ObservationStep],
        goal: Goal | str,
        noise: float,
        sampling: Sampling | None = None,
    ) -> float:
        """Exact ``log P(O | goal)``: observed states *and* actions, at their times.

        The actor is a Markov chain over ``(x, y, direction)``: from the start
        state, each step draws an action from ``pi_eps = (1 - noise) * pi + noise / 3``
        and moves deterministically; reaching the goal or lava ends the episode.
        The forward algorithm propagates the state distribution through the
        unobserved steps (mass that ends the episode early can produce no later
        observation and is dropped) and, at each observed step ``t_i``,
        multiplies in ``P(s_{t_i} = s_i) * pi_eps(a_i | s_i)``.

        With ``sampling=(observability, consecutive)`` the steps are taken as
        the *complete* observed sequence of a suite problem, and the way they
        were chosen is evidence too: the trajectory length ``L`` is summed out,
        ``P(O, L = l) * P(indices | l)``, where ``P(indices | l)`` is
        ``1 / C(l, k)`` for a random subset (``1`` for the prefix) when
        ``k = max(1, round(p * l))`` steps are observed, else 0. With
        ``sampling=(observability, consecutive, count)`` the steps are the
        first of the problem's ``count`` (the online posterior after each).

        Returns:
            The log-likelihood (``-inf`` when the observations are impossible).
        """
        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        n = self._size
        num_states = n * n * 4
        policy = (1.0 - noise) * self.policy_table(goal).reshape(num_states, 3) + noise / 3.0
        nxt = self._next.reshape(num_states, 3, 3)
        next_index = (nxt[..., 0] * n + nxt[..., 1]) * 4 + nxt[..., 2]
        cell = (int(goal.coords[0]), int(goal.coords[1]))
        ends = self._lava_mask[nxt[..., 0], nxt[..., 1]] | (
            (nxt[..., 0] == cell[0]) & (nxt[..., 1] == cell[1])
        )
        keep = ~ends
        x, y, d = self.start_state
        belief = np.zeros(num_states)
        belief[(x * n + y) * 4 + d] = 1.0
        log_p, t = 0.0, 0
        for step in sorted(steps, key=lambda s: s.t):
            sx, sy, sd = self.step_state(step)
            while t < step.t:  # unobserved steps: propagate
                belief = _propagate(belief, policy, next_index, keep)
                t += 1
            index = (sx * n + sy) * 4 + sd
            p_state = belief[index]
            p_action = policy[index, int(step.action)]  # type: ignore[arg-type]
            if p_state <= 0.0 or p_action <= 0.0:
                return float("-inf")
            log_p += float(np.log(p_state) + np.log(p_action))
            a = int(step.action)  # type: ignore[arg-type]
            belief = np.zeros(num_states)
            if not ends[index, a]:
                belief[next_index[index, a]] = 1.0
            t += 1
        if sampling is None:
            return log_p
        return log_p + length_evidence(
            belief,
            t,
            lambda mass: _propagate(mass, policy, next_index, keep),
            self._max_steps,
            sorted(s.t for s in steps),
            *sampling,
        )

    def pddl_action(self, step: ObservationStep) -> str | None:
        """The grounded action of an observed step (:func:`~.minigrid_pddl.ground_observation`).

        Raises:
            ValueError: For a step without its state, or one that cannot be grounded.
        """
        from gdgr_bench.domains.minigrid_pddl import ground_observation

        if step.state is None:
            raise ValueError(f"R&G needs ObservationStep.state to ground step t={step.t}")
        action = int(np.asarray(step.action).reshape(-1)[0])
        return ground_observation(self.size, self.walls, self.lava, step.state, action)

    def draw_map(self, ax: Any) -> tuple[int, int, bool]:
        """Walls grey and lava orange, cell by cell: x across, y down as MiniGrid draws it."""
        from gdgr_bench.envs.picture import draw_cell_map

        draw_cell_map(ax, self._wall_mask.T, self._lava_mask.T)  # the masks are [x, y]
        return 0, 1, True

    # -------------------------------------------------------------------- PDDL
    def to_pddl(self, goal: Goal | str) -> tuple[str, str]:
        """PDDL ``(domain_text, problem_text)`` for reaching ``goal``."""
        from gdgr_bench.domains.minigrid_pddl import minigrid_pddl

        goal = self.validate_goal(goal)
        return minigrid_pddl(
            size=self._size,
            walls=self.walls,
            lava=self.lava,
            start=self._start,
            start_dir=self._start_dir,
            goal=(int(goal.coords[0]), int(goal.coords[1])),
        )


def random_lava_domains(
    count: int, seed: int, exclude: Collection[Sequence[Sequence[int]]] = ()
) -> tuple[MiniGridDomain, ...]:
    """``count`` random 9x9 rooms of the paper's meta-training kind, drawn from ``seed``.

    Each has 0-4 lava tiles (uniform; :func:`~gdgr_bench.domains.layouts.random_lava_layout`),
    start 1x1 facing right, every free cell reachable: a sample of the
    distribution of layouts that Meta-AURA's MiniGrid prior stands for ("9x9
    with random goal locations and 0-4 lava tiles"), of which a suite's prior
    holds a few. Draws are independent, so the empty room (0 tiles) comes up
    about one time in five. A draw equal to a layout of ``exclude`` (lists of
    ``[x, y]`` cells, in any order) is redrawn, so held-out layouts stay out.

    Raises:
        ValueError: For a negative ``count``.
    """
    if isinstance(count, bool) or int(count) != count or count < 0:
        raise ValueError(f"count must be an integer >= 0, got {count!r}")
    banned = {frozenset(tuple(int(v) for v in cell) for cell in layout) for layout in exclude}
    rng = np.random.default_rng([seed, 13])
    layouts: list[list[list[int]]] = []
    while len(layouts) < count:
        layout = random_lava_layout(rng, lava_counts=(0, 4))
        if frozenset(tuple(cell) for cell in layout) not in banned:
            layouts.append(layout)
    return tuple(MiniGridDomain(lava=layout) for layout in layouts)


def _propagate(
    belief: np.ndarray, policy: np.ndarray, next_index: np.ndarray, keep: np.ndarray
) -> np.ndarray:
    """One unobserved actor step of the state distribution.

    ``belief`` ``(S,)`` is the mass per state, ``policy`` ``(S, 3)`` the noisy
    actor, ``next_index`` ``(S, 3)`` the successor states and ``keep`` ``(S, 3)``
    the transitions that do not end the episode (the rest of the mass is dropped).
    """
    mass = belief[:, None] * policy
    return np.bincount(next_index[keep], weights=mass[keep], minlength=belief.size)
