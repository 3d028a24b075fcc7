"""Which way round Four-Rooms the actor goes, and which way a recognizer's policy goes.

From the start cell 1x1 a goal in another room can often be reached through
either neighbouring room. Where the two routes are about as long, the shipped
actor's fixed planner takes one, and a policy trained to the goal may learn the
other. Its actions then point away from the actor's along the whole first half
of the path, and the paper's distances put the goal far from an actor that
pursues it. This prints, per goal of ``gdgr/pointmaze-aura-v0``
(``--maze four-rooms-11x11-grenvs``: ``-v1``'s map, the paper's authors'):

* the maze path length (cells) of the shortest route through each room
  neighbouring the start's, from the start cell's centre;
* the routes of 10 noise-free actor trajectories that no suite uses
  (``generate_trajectory`` seeds 10000-10009), each named by the rooms it
  visits in order (``TL`` top-left ... ``BR`` bottom-right; doorways belong
  to no room);
* the routes of the recognizer's policy for that goal rolled out from the same
  10 start states, always taking its mean action clipped to the action box
  (the simulator's clipping), and how many of them reach the goal.

    python benchmarks/route_choice.py --recognizer draco --maze four-rooms-11x11-grenvs
    python benchmarks/route_choice.py --recognizer gc-aura

The policies are the shipped memories (``--memory-dir`` for others, which must
hold every goal's policy: nothing is trained). About 25 s for the five goals.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _four_rooms import action_box, adapted_recognizer, add_policy_arguments, four_rooms  # noqa: E402

from gdgr_bench.core import Goal  # noqa: E402
from gdgr_bench.domains.pointmaze import PointMazeDomain  # noqa: E402
from gdgr_bench.suites.standard import FOUR_ROOMS_GOALS  # noqa: E402

SEEDS = range(10000, 10010)
#: Four-Rooms 11x11's inner walls run along row 5 and column 5.
WALL_LINE = 5


def room(cell: np.ndarray) -> str | None:
    """The room of a continuous ``(row, col)``, or None on the inner walls' line (a doorway)."""
    row, col = (int(round(float(v))) for v in cell)
    if WALL_LINE in (row, col):
        return None
    return ("T" if row < WALL_LINE else "B") + ("L" if col < WALL_LINE else "R")


def route(cells: Iterable[np.ndarray]) -> str:
    """The rooms a path visits, in order, each once per visit: ``"TL>BL>BR"``."""
    rooms: list[str] = []
    for cell in cells:
        name = room(cell)
        if name is not None and (not rooms or rooms[-1] != name):
            rooms.append(name)
    return ">".join(rooms)


def has_two_ways(domain: PointMazeDomain, goal: Goal) -> bool:
    """Whether ``goal`` is in a room other than the start's (not in it, not in a doorway)."""
    goal_room = room(np.asarray(goal.coords, float))
    return goal_room is not None and goal_room != room(np.asarray(domain.start, float))


def route_lengths(domain: PointMazeDomain, goal: Goal) -> dict[str, float]:
    """Shortest path (cells) from the start to ``goal`` through each room beside the start's.

    Only the two rooms next to the start's are listed, so ``goal`` must lie in
    another room than the start's (see :func:`has_two_ways`). Through room ``R``:
    the least start-to-cell plus cell-to-goal path over the cells of ``R`` (the
    maze's 8-connected metric); the direct path where the goal is in ``R``.
    """
    planner = domain.planner
    goal_cell = (int(goal.coords[0]), int(goal.coords[1]))
    from_start = planner.distance_field(domain.start)
    to_goal = planner.distance_field(goal_cell)
    start_room = room(np.asarray(domain.start, float))
    assert start_room is not None, domain.start
    lengths: dict[str, float] = {}
    for cell in planner.open_cells():
        name = room(np.asarray(cell, float))
        # A room beside the start's shares its top/bottom or its left/right half.
        if name is None or sum(a != b for a, b in zip(name, start_room, strict=True)) != 1:
            continue
        total = float(from_start[cell] + to_goal[cell])
        lengths[name] = min(lengths.get(name, np.inf), total)
    return dict(sorted(lengths.items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recognizer", choices=("draco", "gc-aura"), default="draco")
    add_policy_arguments(parser)
    parser.add_argument(
        "--goals",
        nargs="+",
        default=list(FOUR_ROOMS_GOALS),
        help="cells, as 9x9 (default: the suites')",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    domain = four_rooms(args.maze)
    try:
        goals = [domain.validate_goal(name) for name in args.goals]
    except ValueError as exc:
        parser.error(str(exc))
    for goal in goals:
        if not has_two_ways(domain, goal):
            parser.error(
                f"goal {goal.name} is in the start's room or a doorway: no route to choose"
            )
    recognizer = adapted_recognizer(args.recognizer, domain, goals, args.memory_dir)
    low, high = action_box(domain)

    print(f"{args.maze}, {args.recognizer}; routes as rooms visited, count of {len(SEEDS)}")
    for goal in goals:
        lengths = ", ".join(
            f"via {name} {cells:.1f}" for name, cells in route_lengths(domain, goal).items()
        )
        actor = Counter(
            route(
                domain.state_position(step)
                for step in domain.generate_trajectory(goal, 0.0, seed).steps
            )
            for seed in SEEDS
        )
        policy: Counter[str] = Counter()
        reached = 0
        env = domain.make_env(goal)
        for seed in SEEDS:
            observation, _ = env.reset(seed=seed)
            cells = [domain.planner.xy_to_cell(np.asarray(observation[:2], np.float64))]
            done = False
            while not done:
                view = np.asarray(observation, np.float32).reshape(1, -1)
                mean = recognizer.action_distribution(view, goal).mean.numpy()[0]
                observation, _, success, truncated, _ = env.step(np.clip(mean, low, high))
                cells.append(domain.planner.xy_to_cell(np.asarray(observation[:2], np.float64)))
                done = bool(success or truncated)
            reached += bool(success)
            policy[route(cells)] += 1
        env.close()
        print(f"{goal.name}: shortest {lengths}")
        print(f"  actor  {_counts(actor)}")
        print(f"  policy {_counts(policy)}; reaches the goal {reached}/{len(SEEDS)}")


def _counts(routes: Counter[str]) -> str:
    return ", ".join(f"{name} {count}" for name, count in routes.most_common())


if __name__ == "__main__":
    main()
