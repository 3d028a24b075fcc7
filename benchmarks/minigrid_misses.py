"""Why a MiniGrid recognizer missed: what the observed actions said of the true goal and the guess.

For every problem of a ``gdgr/minigrid-aura-v0`` results file whose guess is
wrong, prints whether every observed action is a shortest-path action for the
true goal and for the guessed one (the BFS distance table of
:func:`reproduce_minigrid.action_consistent`), and the steps from the first
observed state to each. A miss where the actions fit both goals is one that
only the observed *states*, or a bias, can decide: GRAQL's KL reads actions
alone, and its discounted softmax prefers the nearer goal (see
docs/results.md, "GRAQL and R&G").

    python benchmarks/minigrid_misses.py RESULTS.json [--observability 0.3]
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from reproduce_minigrid import SUITE, action_consistent  # noqa: E402

from gdgr_bench.harness import Results  # noqa: E402
from gdgr_bench.suites import get_suite  # noqa: E402


def explain_misses(path: Path, observability: float | None = None) -> list[dict[str, Any]]:
    """One dict per missed problem (optionally of one observability), in file order."""
    results = Results.load(path)
    if results.data["suite"]["id"] != SUITE:
        raise SystemExit(f"{path} is of {results.data['suite']['id']}, not {SUITE}")
    missed = {
        (r["seed"], r["index"]): r
        for r in results.records
        if r["guess"] != r["true_index"]
        and (observability is None or float(r["tags"]["observability"]) == observability)
    }
    rows = []
    for seed in sorted({seed for seed, _ in missed}):
        sequence = get_suite(SUITE).sequence(seed=seed, split=results.data["suite"]["split"])
        for index, (problem, key, _) in enumerate(sequence):
            record = missed.get((seed, index))
            if record is None:
                continue
            fits = action_consistent(problem)
            domain = problem.domain
            first = np.array([domain.step_state(problem.observations[0])])
            steps = [int(domain.distances_after(first, g)[0].min()) for g in problem.goals]
            true, guess = key.true_index, record["guess"]
            rows.append(
                {
                    "seed": seed,
                    "index": index,
                    "observability": record["tags"]["observability"],
                    "true": record["goals"][true],
                    "guess": None if guess is None else record["goals"][guess],
                    "actions fit": (fits[true], None if guess is None else fits[guess]),
                    "steps": (steps[true], None if guess is None else steps[guess]),
                }
            )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--observability", type=float, default=None)
    args = parser.parse_args()
    rows = explain_misses(args.results, args.observability)
    print(
        "| seed | problem | obs | true | guess | actions fit true / guess | steps to true / guess |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        fit = " / ".join("yes" if f else "no" for f in r["actions fit"])
        steps = " / ".join(str(s) for s in r["steps"])
        print(
            f"| {r['seed']} | {r['index']} | {r['observability']} | {r['true']} | {r['guess']} "
            f"| {fit} | {steps} |"
        )
    kinds = Counter(
        "the actions fit both"
        if all(r["actions fit"])
        else "they fit the guess only"
        if r["actions fit"][1]
        else "they fit the true goal only"
        if r["actions fit"][0]
        else "they fit neither"
        for r in rows
    )
    nearer = sum(all(r["actions fit"]) and r["steps"][1] < r["steps"][0] for r in rows)
    print(f"\n{len(rows)} misses: " + ", ".join(f"{n} where {k}" for k, n in kinds.items()))
    print(f"{nearer} of them chose a goal nearer the first observed state than the true one")


if __name__ == "__main__":
    main()
