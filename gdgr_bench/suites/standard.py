"""The standard gdgr_bench suites, as data built by small seeded recipes.

Each builder returns a frozen :class:`SuiteSpec`; the recipe's own RNG seed is
fixed, so the spec (and its content hash) never changes unless this file does.
A change that alters a suite's content must bump its ``-vN``.

Suites:
    * ``gdgr/minigrid-aura-v0`` — the paper's Table 2 protocol.
    * ``gdgr/pointmaze-aura-v0`` — the paper's Table 3 protocol, on the suites'
      Four-Rooms (doorways of the vertical wall at 3x5 and 7x5).
    * ``gdgr/pointmaze-aura-v1`` — the same protocol on the paper's authors' own
      Four-Rooms (GREnvs: doorways at 2x5 and 8x5).
    * ``gdgr/panda-reach-aura-v0`` — the paper's PandaReach protocol (noise sweep).
    * ``gdgr/minigrid-dynamic-v0`` / ``gdgr/pointmaze-dynamic-v0`` — real GDGR
      sequences: a prior over training domains, then a stream whose domain and
      goal set change, on held-out test domains.
    * ``gdgr/minigrid-tiny-v0`` — four problems, for tests and smoke runs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from gdgr_bench.core import goal_name
from gdgr_bench.domains.layouts import random_lava_layout, reachable_cells
from gdgr_bench.suites.base import ProblemSpec, SuiteSpec

__all__ = ["BUILDERS", "FOUR_ROOMS_GOALS", "MINIGRID_AURA_GOALS"]

#: Goals of the paper's MiniGrid experiments (7x1, 4x7, 7x7 appear in its
#: figures) plus a spread of further cells of the 7x7 interior.
MINIGRID_AURA_GOALS = ("7x1", "4x7", "7x7", "1x7", "7x4", "5x2", "2x5", "4x4")
#: Goals of the paper's PointMaze Four-Rooms experiments.
FOUR_ROOMS_GOALS = ("1x9", "1x6", "4x9", "9x1", "9x9")

_MINIGRID_EMPTY: dict[str, Any] = {"family": "minigrid"}
_FOUR_ROOMS: dict[str, Any] = {"family": "pointmaze", "maze": "four-rooms-11x11"}
_FOUR_ROOMS_GRENVS: dict[str, Any] = {"family": "pointmaze", "maze": "four-rooms-11x11-grenvs"}
_PANDA: dict[str, Any] = {"family": "panda-reach"}
# panda-gym's Reach goal range (goal_range=0.3 around the origin, z from 0).
_PANDA_LOW = np.array([-0.15, -0.15, 0.0])
_PANDA_HIGH = np.array([0.15, 0.15, 0.3])


def _goal_set_problems(
    domain: dict[str, Any],
    goal_pool: Sequence[str],
    goal_counts: Sequence[int],
    per_count: int,
    observabilities: Sequence[float],
    rng: np.random.Generator,
    noise: float = 0.0,
    episode_prefix: str = "",
) -> list[ProblemSpec]:
    """``per_count`` problems per goal count, each at every observability.

    Problems of one setting share the trajectory (tag ``episode``).
    """
    problems: list[ProblemSpec] = []
    for count in goal_counts:
        for i in range(per_count):
            picks = rng.choice(len(goal_pool), size=count, replace=False)
            goals = tuple(goal_pool[int(j)] for j in picks)
            true_goal = goals[int(rng.integers(count))]
            episode = f"{episode_prefix}{count}-{i}"
            for p in observabilities:
                problems.append(
                    ProblemSpec(
                        domain=domain,
                        goals=goals,
                        true_goal=true_goal,
                        observability=p,
                        noise=noise,
                        tags={"goal_count": str(count), "episode": episode},
                    )
                )
    return problems


def minigrid_aura_v0() -> SuiteSpec:
    """Table 2: Empty 9x9, 10 two-goal and 10 three-goal problems, 10% and 30%.

    Offer other levels with ``suite.sequence(observability=[0.5, 0.7, 1.0])``.
    """
    rng = np.random.default_rng(20240601)
    problems = _goal_set_problems(_MINIGRID_EMPTY, MINIGRID_AURA_GOALS, (2, 3), 10, (0.1, 0.3), rng)
    return SuiteSpec(
        suite_id="gdgr/minigrid-aura-v0",
        description=(
            "The AURA paper's MiniGrid protocol (Table 2): Empty 9x9, start 1x1 facing "
            "east, 10 two-goal and 10 three-goal problems over the paper's goals, "
            "observability 10% and 30% (non-consecutive), no action noise."
        ),
        family="minigrid",
        prior_domains=(_MINIGRID_EMPTY,),
        splits={"test": tuple(problems)},
    )


def minigrid_tiny_v0() -> SuiteSpec:
    """Four quick problems on Empty 9x9 for tests and smoke runs."""
    goal_sets = [("7x1", "1x7"), ("7x7", "4x7", "7x1"), ("4x4", "7x7"), ("1x7", "7x4", "5x2")]
    true_goals = ["7x1", "4x7", "7x7", "5x2"]
    problems = [
        ProblemSpec(
            domain=_MINIGRID_EMPTY,
            goals=goals,
            true_goal=true,
            observability=p,
            tags={"goal_count": str(len(goals)), "episode": str(i)},
        )
        for i, (goals, true, p) in enumerate(
            zip(goal_sets, true_goals, (0.3, 0.3, 1.0, 1.0), strict=True)
        )
    ]
    return SuiteSpec(
        suite_id="gdgr/minigrid-tiny-v0",
        description="Four MiniGrid Empty 9x9 problems (30% and 100% observability): smoke tests.",
        family="minigrid",
        prior_domains=(_MINIGRID_EMPTY,),
        splits={"test": tuple(problems)},
    )


def _pointmaze_aura(suite_id: str, four_rooms: dict[str, Any], description: str) -> SuiteSpec:
    """Table 3 on one Four-Rooms map: 2- and 3-goal problems, observability 1% and 3%.

    Both versions draw their problems from the same seed, so problem ``i`` of
    v0 and of v1 has the same goals, true goal and observability: only the map
    (and so the actor's trajectories) differs.
    """
    rng = np.random.default_rng(20240602)
    problems = _goal_set_problems(four_rooms, FOUR_ROOMS_GOALS, (2, 3), 10, (0.01, 0.03), rng)
    return SuiteSpec(
        suite_id=suite_id,
        description=description,
        family="pointmaze",
        prior_domains=(four_rooms,),
        splits={"test": tuple(problems)},
    )


def pointmaze_aura_v0() -> SuiteSpec:
    """Table 3 on the suites' Four-Rooms (vertical wall's doorways at 3x5 and 7x5)."""
    # The description is part of the content hash: v0's stays word for word.
    return _pointmaze_aura(
        "gdgr/pointmaze-aura-v0",
        _FOUR_ROOMS,
        "The AURA paper's PointMaze protocol (Table 3): Four-Rooms 11x11 (MuJoCo), "
        "start 1x1, goals among 1x9, 1x6, 4x9, 9x1, 9x9, 10 two-goal and 10 "
        "three-goal problems, observability 1% and 3%, no action noise.",
    )


def pointmaze_aura_v1() -> SuiteSpec:
    """Table 3 on the paper's authors' Four-Rooms (GREnvs; doorways at 2x5 and 8x5).

    The paper does not draw its map; its authors' environment package does, and
    v0's differs from it (docs/results.md, "Which Four-Rooms").
    """
    return _pointmaze_aura(
        "gdgr/pointmaze-aura-v1",
        _FOUR_ROOMS_GRENVS,
        "The AURA paper's PointMaze protocol (Table 3) on its authors' Four-Rooms 11x11 "
        "(GREnvs' map: the vertical wall's doorways at 2x5 and 8x5; MuJoCo), start 1x1, "
        "goals among 1x9, 1x6, 4x9, 9x1, 9x9, 10 two-goal and 10 three-goal problems, "
        "observability 1% and 3%, no action noise.",
    )


def _panda_goal_sets(rng: np.random.Generator, count: int, size: int) -> list[tuple[str, ...]]:
    """``count`` sets of ``size`` workspace goals at least 8 cm apart."""
    sets: list[tuple[str, ...]] = []
    while len(sets) < count:
        points = np.round(rng.uniform(_PANDA_LOW, _PANDA_HIGH, size=(size, 3)), 2)
        gaps = np.linalg.norm(points[:, None] - points[None], axis=-1)
        if np.min(gaps[~np.eye(size, dtype=bool)]) < 0.08:
            continue
        sets.append(tuple(goal_name(p, discrete=False) for p in points))
    return sets


def panda_reach_aura_v0() -> SuiteSpec:
    """20 four-goal problems, observability 10%, each at noise 0.0, 0.1, ..., 0.9."""
    rng = np.random.default_rng(20240603)
    noises = tuple(round(0.1 * i, 1) for i in range(10))
    problems = []
    for i, goals in enumerate(_panda_goal_sets(rng, 20, 4)):
        true_goal = goals[int(rng.integers(4))]
        for noise in noises:
            problems.append(
                ProblemSpec(
                    domain=_PANDA,
                    goals=goals,
                    true_goal=true_goal,
                    observability=0.1,
                    noise=noise,
                    tags={"goal_count": "4", "episode": str(i)},
                )
            )
    return SuiteSpec(
        suite_id="gdgr/panda-reach-aura-v0",
        description=(
            "The AURA paper's PandaReach protocol: 20 problems of 4 goals drawn in the "
            "reach workspace (at least 8 cm apart), observability 10%, action noise "
            "0.0 to 0.9 (each problem at every noise level)."
        ),
        family="panda-reach",
        prior_domains=(_PANDA,),
        splits={"test": tuple(problems)},
    )


# ------------------------------------------------------------------ dynamic
def _free_goals_minigrid(lava: list[list[int]], size: int = 9) -> list[str]:
    lava_set = {tuple(c) for c in lava}
    return [
        f"{x}x{y}"
        for y in range(1, size - 1)
        for x in range(1, size - 1)
        if (x, y) not in lava_set and (x, y) != (1, 1) and abs(x - 1) + abs(y - 1) >= 3
    ]


def _dynamic_stream(
    domains: Sequence[dict[str, Any]],
    goal_pools: Sequence[Sequence[str]],
    per_domain: int,
    observabilities: Sequence[float],
    rng: np.random.Generator,
    revisit: bool,
) -> list[ProblemSpec]:
    """Blocks of problems per domain; goal sets change within a block.

    With ``revisit``, the stream ends by returning to the first domain with a
    goal set it has already seen, so memory (goal recall) is exercised.
    """
    problems: list[ProblemSpec] = []
    first_block: list[ProblemSpec] = []
    for d, (domain, pool) in enumerate(zip(domains, goal_pools, strict=True)):
        block = _goal_set_problems(
            domain,
            pool,
            (2, 3),
            per_domain // 2 + per_domain % 2,
            observabilities,
            rng,
            episode_prefix=f"d{d}-",
        )
        problems += block
        if d == 0:
            first_block = block
    if revisit and first_block:
        problems += [
            ProblemSpec(
                domain=s.domain,
                goals=s.goals,
                true_goal=s.true_goal,
                observability=s.observability,
                tags={**s.tags, "episode": s.tags["episode"] + "-revisit"},
            )
            for s in first_block[: len(observabilities)]
        ]
    return problems


def minigrid_dynamic_v0() -> SuiteSpec:
    """A GDGR stream over MiniGrid 9x9 lava layouts; test layouts never in the prior."""
    rng = np.random.default_rng(20240604)
    layouts: list[list[list[int]]] = []
    while len(layouts) < 12:
        layout = random_lava_layout(rng)
        if layout not in layouts:
            layouts.append(layout)
    train = [{"family": "minigrid", "lava": lava} for lava in layouts[:8]]
    test = [{"family": "minigrid", "lava": lava} for lava in layouts[8:]]
    train_goals = [_free_goals_minigrid(lava) for lava in layouts[:8]]
    test_goals = [_free_goals_minigrid(lava) for lava in layouts[8:]]
    splits = {
        "test": tuple(_dynamic_stream(test, test_goals, 4, (0.1, 0.3), rng, True)),
        "train": tuple(_dynamic_stream(train, train_goals, 2, (0.1, 0.3), rng, False)),
    }
    return SuiteSpec(
        suite_id="gdgr/minigrid-dynamic-v0",
        description=(
            "A GDGR sequence on MiniGrid 9x9: the prior p_D is 8 layouts with 1-4 lava "
            "tiles; the test stream visits 4 held-out layouts (never in the prior) in "
            "blocks, the goal set changing within each block, then returns to the first "
            "layout with a goal set seen before. Observability 10% and 30%."
        ),
        family="minigrid",
        prior_domains=tuple(train),
        splits=splits,
    )


def _random_maze(rng: np.random.Generator, size: int, density: float) -> list[list[int]]:
    """A ``size`` x ``size`` 0/1 maze (1 = wall): border walls, connected interior."""
    while True:
        grid = np.ones((size, size), dtype=int)
        grid[1:-1, 1:-1] = (rng.random((size - 2, size - 2)) < density).astype(int)
        grid[1, 1] = 0
        open_cells = {(r, c) for r in range(size) for c in range(size) if grid[r, c] == 0}
        connected = reachable_cells(open_cells, (1, 1)) == open_cells
        if connected and len(open_cells) >= (size - 2) ** 2 // 2:
            return grid.tolist()


def _maze_goals(maze: list[list[int]]) -> list[str]:
    """Open cells at least 4 cells (Manhattan) from the start."""
    return [
        f"{r}x{c}"
        for r, row in enumerate(maze)
        for c, wall in enumerate(row)
        if wall == 0 and abs(r - 1) + abs(c - 1) >= 4
    ]


def pointmaze_dynamic_v0() -> SuiteSpec:
    """A GDGR stream over PointMaze maps; Four-Rooms and two mazes held out of the prior."""
    rng = np.random.default_rng(20240605)
    train_mazes = [_random_maze(rng, int(rng.integers(6, 10)), 0.2) for _ in range(8)]
    test_mazes = [_random_maze(rng, size, 0.2) for size in (8, 9)]
    train = [{"family": "pointmaze", "maze_map": m} for m in train_mazes]
    test = [_FOUR_ROOMS] + [{"family": "pointmaze", "maze_map": m} for m in test_mazes]
    test_pools = [list(FOUR_ROOMS_GOALS)] + [_maze_goals(m) for m in test_mazes]
    splits = {
        "test": tuple(_dynamic_stream(test, test_pools, 4, (0.03, 0.1), rng, True)),
        "train": tuple(
            _dynamic_stream(
                train, [_maze_goals(m) for m in train_mazes], 2, (0.03, 0.1), rng, False
            )
        ),
    }
    return SuiteSpec(
        suite_id="gdgr/pointmaze-dynamic-v0",
        description=(
            "A GDGR sequence on PointMaze: the prior p_D is 8 random 6x6-9x9 mazes with "
            "obstacles; the test stream visits Four-Rooms 11x11 and two held-out random "
            "mazes in blocks, the goal set changing within each block, then returns to "
            "Four-Rooms with a goal set seen before. Observability 3% and 10%."
        ),
        family="pointmaze",
        prior_domains=tuple(train),
        splits=splits,
    )


BUILDERS: dict[str, Callable[[], SuiteSpec]] = {
    "gdgr/minigrid-aura-v0": minigrid_aura_v0,
    "gdgr/minigrid-dynamic-v0": minigrid_dynamic_v0,
    "gdgr/minigrid-tiny-v0": minigrid_tiny_v0,
    "gdgr/panda-reach-aura-v0": panda_reach_aura_v0,
    "gdgr/pointmaze-aura-v0": pointmaze_aura_v0,
    "gdgr/pointmaze-aura-v1": pointmaze_aura_v1,
    "gdgr/pointmaze-dynamic-v0": pointmaze_dynamic_v0,
}
