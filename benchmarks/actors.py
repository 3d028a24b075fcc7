"""Quality of the shipped actors, measured on the real simulators.

Targets (issue: foundation): MiniGrid success >= 99% over all free-cell goals
with mean path length <= 1.2x the shortest path; PointMaze Four-Rooms success
>= 95% over all open cells within the episode limit; PandaReach success >= 95%.

    python benchmarks/actors.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import torch

from gdgr_bench.domains import make_domain
from gdgr_bench.domains.minigrid import MiniGridDomain
from gdgr_bench.domains.pointmaze import PointMazeDomain

torch.set_num_threads(1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer seeds / goals")
    args = parser.parse_args()
    seeds = range(2 if args.quick else 5)
    rows = []

    from gdgr_bench.actors.minigrid import evaluate_actor as minigrid_eval

    for label, grid in [
        ("MiniGrid Empty 9x9", MiniGridDomain()),
        ("MiniGrid 9x9, 3 lava", MiniGridDomain(lava=[[3, 3], [4, 5], [6, 2]])),
    ]:
        start = time.perf_counter()
        stats = minigrid_eval(grid, seeds=seeds)
        ok = stats["success_rate"] >= 0.99 and stats["mean_path_ratio"] <= 1.2
        rows.append(
            (
                label,
                stats["episodes"],
                stats["success_rate"],
                f"path ratio {stats['mean_path_ratio']:.3f} (<= 1.2)",
                ">= 99%",
                ok,
                time.perf_counter() - start,
            )
        )

    from gdgr_bench.actors.pointmaze import evaluate_actor as maze_eval

    start = time.perf_counter()
    maze = PointMazeDomain(maze="four-rooms-11x11")
    stats = maze_eval(maze, seeds=seeds)
    rows.append(
        (
            "PointMaze Four-Rooms 11x11",
            stats["episodes"],
            stats["success_rate"],
            f"mean length {stats['mean_length']:.0f}",
            ">= 95%",
            stats["success_rate"] >= 0.95,
            time.perf_counter() - start,
        )
    )

    from gdgr_bench.actors.panda import evaluate_actor as panda_eval

    start = time.perf_counter()
    stats = panda_eval(make_domain({"family": "panda-reach"}), n_goals=40 if args.quick else 200)
    rows.append(
        (
            "PandaReach",
            int(stats["n_goals"]),
            stats["success_rate"],
            f"mean length {stats['mean_length']:.1f}",
            ">= 95%",
            stats["success_rate"] >= 0.95,
            time.perf_counter() - start,
        )
    )

    print(
        f"{'domain':28s} {'episodes':>8s} {'success':>8s} {'target':>7s}  {'detail':32s} {'s':>6s}"
    )
    for label, episodes, success, detail, target, ok, seconds in rows:
        verdict = "PASS" if ok else "FAIL"
        print(
            f"{label:28s} {int(episodes):8d} {success:8.1%} {target:>7s}  {detail:32s} {seconds:6.1f} {verdict}"
        )


if __name__ == "__main__":
    main()
