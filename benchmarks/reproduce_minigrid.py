"""Reproduce the AURA paper's Table 2 (MiniGrid) with GRAQL and R&G.

Runs graql, rg, oracle (ceiling), proximity and uniform (floors) on
``gdgr/minigrid-aura-v0`` for seeds 0 1 2 through the harness, prints the
paper's F-score beside ours (one score a problem, so top-1 accuracy; mean ±
sample std over problems) per observability and goal count, then the stricter
macro F1 over goals (per seed, mean ± std, with no paper column: the paper
has none), plus adaptation and inference times, writes the results files into
``leaderboard/submissions/`` and saves the figures (``gdgr-bench plot``).

It also prints the *action-optimality ceiling* of each cell: the expected
accuracy of a rule that sees only whether each observed action is a
shortest-path action for a goal and picks uniformly among the goals for which
all of them are (``1 / |consistent goals|`` per problem). GRAQL and DRACO score
actions only; where they beat this figure, the policies' preferences among
optimal actions (not the observed optimality) are what separates the goals.

    python benchmarks/reproduce_minigrid.py [--seeds 0 1 2] [--out out/minigrid]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import (  # noqa: E402
    f1_per_seed,
    mean_std,
    per_problem_f1,
    phase_seconds,
    phase_steps,
    submit_reference,
)

from gdgr_bench.domains.minigrid import MiniGridDomain  # noqa: E402
from gdgr_bench.harness import evaluate  # noqa: E402
from gdgr_bench.harness.report import plot_results  # noqa: E402
from gdgr_bench.suites import get_suite  # noqa: E402

torch.set_num_threads(1)
SUITE = "gdgr/minigrid-aura-v0"
RECOGNIZERS = ["graql", "rg", "oracle", "proximity", "uniform"]
#: Table 2 of the paper: (observability, goal count) -> F-score (top-1 accuracy's like).
PAPER = {
    "graql": {(0.1, 2): 0.75, (0.1, 3): 0.64, (0.3, 2): 1.00, (0.3, 3): 1.00},
    "rg": {(0.1, 2): 0.67, (0.1, 3): 0.52, (0.3, 2): 0.83, (0.3, 3): 0.77},
}


def action_consistent(problem: Any) -> list[bool]:
    """Per candidate goal: is every observed action a shortest-path action for it?

    Read from the domain's BFS distance table at each observed state; the
    states themselves are not asked whether they lie on a route to the goal.
    """
    domain = problem.domain
    assert isinstance(domain, MiniGridDomain), domain
    states = np.array([domain.step_state(o) for o in problem.observations])
    actions = np.array([int(o.action) for o in problem.observations])
    consistent = []
    for goal in problem.goals:
        cost = domain.distances_after(states, goal)
        chosen = cost[np.arange(len(actions)), actions]
        consistent.append(bool(np.all(chosen <= cost.min(axis=1))))
    return consistent


def action_optimality_ceiling(seeds: list[int]) -> dict[tuple[float, int], list[float]]:
    """Per (observability, goal count): ``1/|C|`` per problem if the true goal is in ``C``.

    (``1/|G|`` where ``C`` is empty: the rule then guesses among all goals.)

    ``C`` holds the candidate goals for which every observed action is on a
    shortest path (the domain's BFS distance table), so this is what an
    unbiased scorer of action optimality can reach.
    """
    ceiling: dict[tuple[float, int], list[float]] = {}
    for seed in seeds:
        for problem, key, _ in get_suite(SUITE).sequence(seed=seed):
            consistent = action_consistent(problem)
            if not any(consistent):  # noise fits no goal: the rule can only guess
                score = 1.0 / len(consistent)
            else:
                score = 1.0 / sum(consistent) if consistent[key.true_index] else 0.0
            cell = (problem.observability, len(problem.goals))
            ceiling.setdefault(cell, []).append(score)
    return ceiling


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", type=Path, default=Path("out/minigrid"))
    parser.add_argument("--no-submit", action="store_true", help="do not touch leaderboard/")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    runs = {}
    wall = {}
    for name in RECOGNIZERS:
        start = time.perf_counter()
        path = args.out / f"{name}.json"
        runs[name] = evaluate(
            name, SUITE, seeds=args.seeds, out=path, progress=True, overwrite=True
        )
        wall[name] = time.perf_counter() - start
        if not args.no_submit:
            print(f"submitted {submit_reference(path).name}")

    def key(record):
        return (float(record["tags"]["observability"]), int(record["tags"]["goal_count"]))

    def table(title: str, scores: dict[str, dict], paper: bool = True) -> None:
        """One row a cell; the paper's columns beside GRAQL's and R&G's if ``paper``."""
        beside = PAPER if paper else {}
        cells = sorted(next(iter(scores.values())))
        print(f"\n{title}")
        header = f"{'obs':>4s} {'goals':>5s} | " + " | ".join(
            f"{n + ' (paper)':>14s} {n:>12s}" if n in beside else f"{n:>12s}" for n in RECOGNIZERS
        )
        print(header)
        print("-" * len(header))
        for cell in cells:
            parts = []
            for name in RECOGNIZERS:
                ours = mean_std(scores[name][cell])
                parts.append(
                    f"{beside[name][cell]:>14.2f} {ours:>12s}" if name in beside else f"{ours:>12s}"
                )
            print(f"{cell[0]:4.0%} {cell[1]:5d} | " + " | ".join(parts))

    table(
        f"Table 2, {SUITE}, seeds {args.seeds}: the paper's F-score "
        "(per problem, mean ± std over problems; equals top-1 accuracy)",
        {name: per_problem_f1(results, key) for name, results in runs.items()},
    )
    ceiling = action_optimality_ceiling(args.seeds)
    print("\nAction-optimality ceiling (expected accuracy of an unbiased action-only rule):")
    for cell in sorted(ceiling):
        print(f"{cell[0]:4.0%} {cell[1]:5d} | {np.mean(ceiling[cell]):.2f}")
    table(
        "Stricter: macro F1 over goals per seed (mean ± std over seeds)",
        {name: f1_per_seed(results, key) for name, results in runs.items()},
        paper=False,
    )

    print("\nCost per recognizer (seeds averaged):")
    print(
        f"{'recognizer':12s} {'wall s':>8s} {'adapt_goals CPU s/problem':>26s} "
        f"{'adapt_goals env steps':>22s} {'inference s/problem':>20s}"
    )
    for name, results in runs.items():
        goals_learned = sum(
            1
            for r in results.records
            if (r["phases"].get("adapt_goals", {}).get("env_steps") or 0) > 0
        )
        print(
            f"{name:12s} {wall[name]:8.1f} {phase_seconds(results, 'adapt_goals'):26.3f} "
            f"{phase_steps(results, 'adapt_goals'):22,.0f} {phase_seconds(results, 'inference'):20.3f}"
            f"   (problems that trained: {goals_learned})"
        )

    figures = plot_results(list(runs.values()), args.out / "figures")
    print("\nfigures:", ", ".join(str(p) for p in figures))


if __name__ == "__main__":
    main()
