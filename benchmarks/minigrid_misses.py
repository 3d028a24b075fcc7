"""Why a MiniGrid recognizer missed: what the observed actions said of the true goal and the guess.

For every problem of a ``gdgr/minigrid-aura-v0`` results file whose guess is
wrong, prints whether every observed action is a shortest-path action for the
true goal and for the guessed one (the BFS distance table of
:func:`reproduce_minigrid.action_consistent`), and the steps from the first
observed state to each. A miss where the actions fit both goals is one that
only the observed *states*, or a bias, can decide: GRAQL's KL reads actions
alone, and its discounted softmax prefers the nearer goal (see
docs/results.md, "GRAQL and R&G").

``--exact`` (GRAQL results only) also runs GRAQL's own rule, with the file's
config, on the same problems with the exact values of its Q-learning in place
of the learned tables: ``Q*(s, a) = gamma^d``, ``d`` the shortest steps to the
goal after ``a`` (a reward of 1 on arrival; 0 into lava). Each miss is then
the rule's (the exact values miss it too) or the learning's (they do not),
and the exact values' own misses that the learned tables avoid are counted.

``--explain SEED INDEX`` learns GRAQL's tables for one problem as the file's run
did and prints, for every observed step and candidate goal, the probability
its learned and its exact policy give the observed action and the step's
divergence under each, with the sums that decide the guess.

    python benchmarks/minigrid_misses.py RESULTS.json [--observability 0.3] [--exact]
    python benchmarks/minigrid_misses.py RESULTS.json --explain 0 15
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from gdgr_bench.baselines.graql import GRAQLConfig, GRAQLRecognizer  # noqa: E402
from reproduce_minigrid import SUITE, action_consistent  # noqa: E402

from gdgr_bench.core import Budget, Goal  # noqa: E402
from gdgr_bench.domains.minigrid import MiniGridDomain  # noqa: E402
from gdgr_bench.harness import Results, evaluate  # noqa: E402
from gdgr_bench.suites import get_suite  # noqa: E402


def exact_q_table(domain: MiniGridDomain, goal: Goal, gamma: float) -> np.ndarray:
    """``Q*(s, a) = gamma^d(s, a)`` for every ``(x, y, dir)`` and action, ``(size, size, 4, 3)``.

    The fixed point of GRAQL's Q-learning for a reward of 1 on arrival (MiniGrid
    pays ``1 - 0.9 t / T``, slightly less, and it depends on the elapsed time
    ``t``, which the state does not hold); stepping into lava is worth 0.
    """
    shape = domain.distance_table(goal).shape
    return (gamma ** domain.distances_after(domain.all_states(), goal)).reshape(*shape, -1)


class ExactValueGRAQL(GRAQLRecognizer):
    """GRAQL's rule (softmax over ``Q``, the paper's KL) on :func:`exact_q_table`, 0 env steps."""

    name = "graql-exact-values"

    def learn_table(
        self, domain: MiniGridDomain, goal: Goal, steps: int, seconds: float | None
    ) -> np.ndarray:
        return exact_q_table(domain, goal, self.config.gamma)


def _graql_config(results: Results, path: Path) -> GRAQLConfig:
    recognizer = results.data["recognizer"]
    if recognizer["name"] != "graql":
        raise SystemExit(f"needs a GRAQL results file; {path} is of {recognizer['name']!r}")
    return GRAQLConfig(**recognizer["config"])


def explain_problem(path: Path, seed: int, index: int) -> list[dict[str, Any]]:
    """One dict per observed step and goal of one problem: learned against exact values.

    The learned tables are GRAQL's for the run's seed and config (each goal's
    table depends only on those and the domain, so it is the run's table).
    """
    results = Results.load(path)
    config = replace(_graql_config(results, path), seed=seed)
    sequence = get_suite(SUITE).sequence(seed=seed, split=results.data["suite"]["split"])
    problems = [problem for problem, _, _ in sequence]
    if not 0 <= index < len(problems):
        raise SystemExit(f"seed {seed} has problems 0..{len(problems) - 1}, not {index}")
    problem = problems[index]
    learned, exact = GRAQLRecognizer(config), ExactValueGRAQL(config)
    for recognizer in (learned, exact):
        recognizer.adapt_domain(problem.domain, Budget())
        recognizer.adapt_goals(problem.goals, Budget())
    rows = []
    for step in problem.observations:
        state, action = problem.domain.step_state(step), int(step.action)
        before = (learned.divergences(), exact.divergences())
        learned.observe(step)
        exact.observe(step)
        probs = (learned.action_probabilities(state), exact.action_probabilities(state))
        for k, goal in enumerate(problem.goals):
            rows.append(
                {
                    "t": step.t,
                    "state": state,
                    "action": action,
                    "goal": goal.name,
                    "p learned": float(probs[0][k, action]),
                    "p exact": float(probs[1][k, action]),
                    "kl learned": float(learned.divergences()[k] - before[0][k]),
                    "kl exact": float(exact.divergences()[k] - before[1][k]),
                }
            )
    return rows


def exact_value_outcomes(results: Results, path: Path) -> dict[tuple[int, int], bool]:
    """Whether GRAQL's rule on exact values guesses each problem of a GRAQL run.

    Runs :class:`ExactValueGRAQL` with the run's GRAQL config on its seeds and
    split, through the harness (so ties break as they do for the run).
    ``path`` names the results file in errors.

    Raises:
        SystemExit: If the file is not a GRAQL run.
    """
    exact = evaluate(
        partial(ExactValueGRAQL, _graql_config(results, path)),
        SUITE,
        seeds=results.data["seeds"],
        split=results.data["suite"]["split"],
        progress=False,
    )
    return {(r["seed"], r["index"]): r["guess"] == r["true_index"] for r in exact.records}


def explain_misses(
    path: Path, observability: float | None = None, results: Results | None = None
) -> list[dict[str, Any]]:
    """One dict per missed problem (optionally of one observability), in file order.

    ``results``: the file already loaded (read from ``path`` otherwise).
    """
    results = Results.load(path) if results is None else results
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
    parser.add_argument(
        "--exact",
        action="store_true",
        help="GRAQL: also score the problems with exact Q-values (see the module docstring)",
    )
    parser.add_argument(
        "--explain",
        nargs=2,
        type=int,
        metavar=("SEED", "INDEX"),
        help="GRAQL: one problem's steps, learned against exact values",
    )
    args = parser.parse_args()
    if args.explain is not None:
        print_explanation(explain_problem(args.results, *args.explain))
        return
    results = Results.load(args.results)
    levels = sorted({float(r["tags"]["observability"]) for r in results.records})
    if args.observability is not None and args.observability not in levels:
        parser.error(
            f"{args.results} has no problem at observability {args.observability:g} "
            f"(it has {', '.join(f'{v:g}' for v in levels)})"
        )
    rows = explain_misses(args.results, args.observability, results)
    exact = exact_value_outcomes(results, args.results) if args.exact else None
    header = (
        "| seed | problem | obs | true | guess | actions fit true / guess | steps to true / guess |"
    )
    print(header + (" exact values |" if exact is not None else ""))
    print("|---" * (8 if exact is not None else 7) + "|")
    for r in rows:
        fit = " / ".join("yes" if f else "no" for f in r["actions fit"])
        steps = " / ".join(str(s) for s in r["steps"])
        line = (
            f"| {r['seed']} | {r['index']} | {r['observability']} | {r['true']} | {r['guess']} "
            f"| {fit} | {steps} |"
        )
        if exact is not None:
            line += " right |" if exact[(r["seed"], r["index"])] else " miss too |"
        print(line)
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
    where = ", ".join(f"{n} where {k}" for k, n in kinds.items())
    print(f"\n{len(rows)} misses" + (f": {where}" if where else ""))
    print(f"{nearer} of them chose a goal nearer the first observed state than the true one")
    if exact is not None:
        print(exact_summary(results, exact, args.observability))


def print_explanation(rows: list[dict[str, Any]]) -> None:
    """:func:`explain_problem`'s rows as a table, then each goal's summed divergences."""
    print("| t | state | action | goal | p(action) learned / exact | KL learned / exact |")
    print("|---|---|---|---|---|---|")
    totals: dict[str, list[float]] = {}
    for r in rows:
        print(
            f"| {r['t']} | {r['state']} | {r['action']} | {r['goal']} "
            f"| {r['p learned']:.3f} / {r['p exact']:.3f} "
            f"| {r['kl learned']:.3f} / {r['kl exact']:.3f} |"
        )
        total = totals.setdefault(r["goal"], [0.0, 0.0])
        total[0] += r["kl learned"]
        total[1] += r["kl exact"]
    print("\nsummed KL (the lowest is guessed), learned / exact:")
    for goal, (learned, exact) in totals.items():
        print(f"  {goal}: {learned:.3f} / {exact:.3f}")


def exact_summary(
    results: Results, exact: dict[tuple[int, int], bool], observability: float | None = None
) -> str:
    """The learned tables' and the exact values' hits and misses side by side, one line."""
    records = [
        r
        for r in results.records
        if observability is None or float(r["tags"]["observability"]) == observability
    ]
    learned = {(r["seed"], r["index"]): r["guess"] == r["true_index"] for r in records}
    both = sum(not learned[k] and not exact[k] for k in learned)
    learning = sum(not learned[k] and exact[k] for k in learned)
    exact_only = sum(learned[k] and not exact[k] for k in learned)
    n = len(learned)
    return (
        f"of {n} problems: the learned tables miss {both + learning}, the exact values "
        f"{both + exact_only}; {both} misses are the rule's (the exact values miss them "
        f"too), {learning} the learning's, and the exact values miss {exact_only} that "
        "the learned tables get"
    )


if __name__ == "__main__":
    main()
