"""benchmarks/minigrid_misses.py: GRAQL's one miss on the rows' seeds, explained."""

from __future__ import annotations

from pathlib import Path

from _loader import load_module

SUBMISSIONS = Path(__file__).resolve().parents[1] / "leaderboard" / "submissions"


def test_graqls_miss_at_30_percent_is_one_the_actions_cannot_decide():
    script = load_module("benchmarks/minigrid_misses.py")
    (row,) = SUBMISSIONS.glob("gdgr-minigrid-aura-v0__graql__*.json")
    (miss,) = script.explain_misses(row, observability=0.3)
    assert (miss["seed"], miss["index"], miss["true"], miss["guess"]) == (0, 15, "7x4", "4x4")
    assert miss["actions fit"] == (True, True)  # every observed action fits both goals
    assert miss["steps"][1] < miss["steps"][0]  # and GRAQL chose the nearer one
