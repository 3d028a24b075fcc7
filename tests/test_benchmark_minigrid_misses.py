"""benchmarks/minigrid_misses.py: GRAQL's one miss on the rows' seeds, explained."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _loader import load_module

SUBMISSIONS = Path(__file__).resolve().parents[1] / "leaderboard" / "submissions"


def test_graqls_miss_at_30_percent_is_one_the_actions_cannot_decide():
    script = load_module("benchmarks/minigrid_misses.py")
    (row,) = SUBMISSIONS.glob("gdgr-minigrid-aura-v0__graql__*.json")
    (miss,) = script.explain_misses(row, observability=0.3)
    assert (miss["seed"], miss["index"], miss["true"], miss["guess"]) == (0, 15, "7x4", "4x4")
    assert miss["actions fit"] == (True, True)  # every observed action fits both goals
    assert miss["steps"][1] < miss["steps"][0]  # and GRAQL chose the nearer one


def test_exact_q_table_is_the_discounted_shortest_path_value():
    script = load_module("benchmarks/minigrid_misses.py")
    from gdgr_bench.suites import get_suite

    problem, _, _ = next(iter(get_suite("gdgr/minigrid-aura-v0").sequence(seed=0)))
    domain, goal = problem.domain, problem.goals[0]
    table = script.exact_q_table(domain, goal, gamma=0.9)
    dist = domain.distance_table(goal)
    assert table.shape == (*dist.shape, domain.num_actions)
    # V*(s) = gamma^(d(s) - 1): the best action leaves d(s) - 1 steps to go.
    away = np.isfinite(dist) & (dist > 0)
    assert np.allclose(table.max(axis=-1)[away], 0.9 ** (dist[away] - 1))


def test_graqls_one_miss_at_30_percent_is_the_learnings_not_the_rules():
    script = load_module("benchmarks/minigrid_misses.py")
    (row,) = SUBMISSIONS.glob("gdgr-minigrid-aura-v0__graql__*.json")
    results = script.Results.load(row)
    exact = script.exact_value_outcomes(results, row)
    assert len(exact) == 120 and exact[(0, 15)]  # exact Q-values guess it
    summary = script.exact_summary(results, exact, observability=0.3)
    assert "the learned tables miss 1, the exact values 0" in summary


def test_explain_shows_where_the_learned_table_parts_from_the_exact_values():
    script = load_module("benchmarks/minigrid_misses.py")
    (row,) = SUBMISSIONS.glob("gdgr-minigrid-aura-v0__graql__*.json")
    rows = script.explain_problem(row, seed=0, index=15)
    sums = {}
    for r in rows:
        learned, exact = sums.get(r["goal"], (0.0, 0.0))
        sums[r["goal"]] = (learned + r["kl learned"], exact + r["kl exact"])
    assert sums["4x4"][0] < sums["7x4"][0]  # the learned tables guess 4x4, as the row did
    assert sums["7x4"][1] < sums["4x4"][1]  # the exact values guess the true 7x4
    # They part at (7, 1), off 4x4's routes, where 4x4's table is sharper than exact.
    (part,) = [r for r in rows if r["goal"] == "4x4" and abs(r["p learned"] - r["p exact"]) > 0.1]
    assert part["state"] == (7, 1, 1)
