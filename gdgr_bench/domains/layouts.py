"""Seeded grid layouts, kept free of simulator imports.

The suites draw their MiniGrid lava layouts here, and check their PointMaze
mazes with :func:`reachable_cells`, when :mod:`gdgr_bench` is imported, which
must not import minigrid or MuJoCo. :func:`gdgr_bench.domains.minigrid.random_lava_domains`
draws Meta-AURA's wider prior with the same recipe.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection

import numpy as np

__all__ = ["random_lava_layout", "reachable_cells"]

Cell = tuple[int, int]


def reachable_cells(open_cells: Collection[Cell], start: Cell) -> set[Cell]:
    """Cells reachable from ``start`` through ``open_cells`` (4-connected)."""
    seen = {start}
    queue = deque([start])
    while queue:
        a, b = queue.popleft()
        for cell in ((a + 1, b), (a - 1, b), (a, b + 1), (a, b - 1)):
            if cell in open_cells and cell not in seen:
                seen.add(cell)
                queue.append(cell)
    return seen


def random_lava_layout(
    rng: np.random.Generator, size: int = 9, lava_counts: tuple[int, int] = (1, 4)
) -> list[list[int]]:
    """Lava cells ``[x, y]`` for a MiniGrid ``size x size`` room with start ``(1, 1)``.

    The number of tiles is uniform over ``lava_counts`` (both ends included),
    their cells uniform over the interior except the start and its two exits;
    a draw that walls any free cell off from the start is redrawn.

    Raises:
        ValueError: Unless ``0 <= low <= high <=`` the number of cells lava may take.
    """
    low, high = (int(c) for c in lava_counts)
    interior = [(x, y) for x in range(1, size - 1) for y in range(1, size - 1)]
    protected = {(1, 1), (2, 1), (1, 2)}  # keep the start and its exits free
    candidates = [c for c in interior if c not in protected]
    if not 0 <= low <= high <= len(candidates):
        raise ValueError(
            f"lava_counts must satisfy 0 <= low <= high <= {len(candidates)}, got {lava_counts!r}"
        )
    while True:
        count = int(rng.integers(low, high + 1))
        picks = rng.choice(len(candidates), size=count, replace=False)
        lava = sorted(candidates[int(i)] for i in picks)
        free = set(interior) - set(lava)
        if reachable_cells(free, (1, 1)) == free:
            return [list(c) for c in lava]
