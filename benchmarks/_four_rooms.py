"""Shared setup of the Four-Rooms policy scripts (``policy_force.py``, ``route_choice.py``).

Both ask a recognizer's per-goal policies, read from memories (nothing is
trained, except Meta-AURA's fine-tunes), for their actions on one of the two
Four-Rooms maps, at the suites' five goals by default.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from gdgr_bench.core import Budget, Goal
from gdgr_bench.domains import make_domain
from gdgr_bench.domains.pointmaze import MAZES, PointMazeDomain
from gdgr_bench.recognizers import make_recognizer, training_preset

#: The maps of the suites' Four-Rooms goals: v0's and the authors' (v1's).
FOUR_ROOMS_MAZES = sorted(m for m in MAZES if m.startswith("four-rooms"))


def add_policy_arguments(parser: argparse.ArgumentParser) -> None:
    """``--memory-dir`` and ``--maze``, as both scripts take them."""
    parser.add_argument("--memory-dir", default=None)
    parser.add_argument(
        "--maze",
        choices=FOUR_ROOMS_MAZES,
        default="four-rooms-11x11",
        help="the suites' Four-Rooms (pointmaze-aura-v0) or the authors' (-v1)",
    )


def four_rooms(maze: str) -> PointMazeDomain:
    """The PointMaze domain of a Four-Rooms map."""
    domain = make_domain({"family": "pointmaze", "maze": maze})
    assert isinstance(domain, PointMazeDomain), domain
    return domain


def adapted_recognizer(
    name: str,
    domain: PointMazeDomain,
    goals: Sequence[Goal],
    memory_dir: str | None,
    overrides: Mapping[str, Any] | None = None,
) -> Any:
    """``name`` with its PointMaze preset, adapted to ``domain`` and ``goals`` from memory.

    The shipped memories, or those in ``memory_dir``; ``overrides`` replace preset
    fields. Meta-AURA's preset names its meta-training prior, which replaces the
    empty one given here.
    """
    fields = training_preset(name, "pointmaze")
    fields["memory"] = "shipped"
    if memory_dir is not None:
        fields["memory_dir"] = memory_dir
    recognizer = make_recognizer(name, {**fields, **(overrides or {})}, seed=0)
    recognizer.init_memory((), Budget())
    recognizer.adapt_domain(domain, Budget())
    recognizer.adapt_goals(list(goals), Budget())
    return recognizer


def action_box(domain: PointMazeDomain) -> tuple[np.ndarray, np.ndarray]:
    """The bounds (float32) the simulator clips a force to."""
    space = domain.action_space
    assert isinstance(space, gym.spaces.Box), space
    return np.asarray(space.low, np.float32), np.asarray(space.high, np.float32)
