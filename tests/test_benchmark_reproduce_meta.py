"""benchmarks/reproduce_meta.py: its paired Meta-AURA-against-DRACO line, on real rows."""

from __future__ import annotations

from pathlib import Path

from _loader import load_module

from gdgr_bench.harness.compare import compare_results

SUBMISSIONS = Path(__file__).resolve().parents[1] / "leaderboard" / "submissions"


def test_meta_aura_is_set_against_each_other_arm_on_the_same_problems():
    script = load_module("benchmarks/reproduce_meta.py")
    suite = "gdgr/minigrid-dynamic-v0"
    paths = {
        name: str(next(SUBMISSIONS.glob(f"gdgr-minigrid-dynamic-v0__{name}__*.json")))
        for name in ("meta-aura", "draco", "gc-aura")
    }
    rows = [{"suite": suite, "recognizer": name, "path": path} for name, path in paths.items()]
    lines = script.paired_lines(rows)
    assert [line.split(":")[1].split(",")[0].strip() for line in lines] == [
        "meta-aura - draco",
        "meta-aura - gc-aura",
    ]
    d = compare_results(paths["meta-aura"], paths["draco"]).rows[0].scores["f1"]
    assert f"{d.mean:+.3f} [{d.low:+.3f}, {d.high:+.3f}]" in lines[0]
    # Without a Meta-AURA arm there is nothing to set against.
    assert script.paired_lines([r for r in rows if r["recognizer"] != "meta-aura"]) == []
