"""benchmarks/target_margins.py: each target read by its issue's rule, on real leaderboard rows."""

from __future__ import annotations

from pathlib import Path

import pytest
from _loader import load_module

from gdgr_bench.harness import Results
from gdgr_bench.harness.compare import compare_results

SUBMISSIONS = Path(__file__).resolve().parents[1] / "leaderboard" / "submissions"


def _row(suite: str, name: str) -> Path:
    (path,) = SUBMISSIONS.glob(f"gdgr-{suite}__{name}__*.json")
    return path


def test_each_cell_is_read_against_the_paper_or_the_oracle_as_its_issue_says():
    script = load_module("benchmarks/target_margins.py")
    oracle = _row("minigrid-aura-v0", "oracle")
    graql = script.verdict_rows(script.TARGETS["graql"], _row("minigrid-aura-v0", "graql"), oracle)
    groups = Results.load(_row("minigrid-aura-v0", "graql")).aggregates["groups"]
    accuracy = {
        f"{float(g['tags']['observability']):g} / {g['tags']['goal_count']}": g["accuracy"]["mean"]
        for g in groups.values()
    }
    assert [row[2] for row in graql] == ["0.1 / 2", "0.1 / 3", "0.3 / 2", "0.3 / 3"]
    for row in graql:
        assert float(row[3].split()[0]) == pytest.approx(accuracy[row[2]], abs=5e-4)
        # The oracle is at or above GRAQL's paper values in every cell: the paper's rule.
        assert row[7].startswith("paper ")
    assert graql[3][8] == "yes"  # 1.00 everywhere at 30% / 3 goals

    # DRACO's paper values (1.00 / 0.90 at 10%) are above the oracle: its margin rule.
    draco = _row("minigrid-aura-v0", "draco")
    rows = script.verdict_rows(script.TARGETS["draco-minigrid"], draco, oracle)
    for row, goals in zip(rows, ("2", "3"), strict=True):
        assert row[7] == "oracle - 0.05"
        where = ["obs=0.1", f"goals={goals}"]
        diff = compare_results(draco, oracle, where=where).rows[0].scores["accuracy"]
        assert row[8] == diff.verdict(0.05)

    # No paper value at all (GC-AURA on PointMaze): the oracle less 0.1.
    target = script.TARGETS["gc-aura-pointmaze"]
    rows = script.verdict_rows(
        target, _row("pointmaze-aura-v0", "gc-aura"), _row("pointmaze-aura-v0", "oracle")
    )
    assert [row[2] for row in rows] == ["all", "0.01", "0.03"]
    assert all(row[4] == "-" and row[7] == "oracle - 0.1" for row in rows)
