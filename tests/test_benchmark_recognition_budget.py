"""benchmarks/recognition_budget.py: its table and figure from results records."""

from __future__ import annotations

from pathlib import Path

import pytest
from _loader import load_module
from gdgr_bench.baselines.deep_common import training_preset
from gdgr_bench.baselines.meta_aura import MetaAuraConfig

from gdgr_bench.harness import Results

REPO = Path(__file__).resolve().parents[1]


def _script():
    return load_module("benchmarks/recognition_budget.py")


def test_cell_accuracies_agree_with_the_harness_groups():
    # A real results file: the leaderboard's Meta-AURA row on the paper's MiniGrid suite.
    script = _script()
    (path,) = (REPO / "leaderboard" / "submissions").glob(
        "gdgr-minigrid-aura-v0__meta-aura__*.json"
    )
    row = script.summarize({"path": str(path)})
    groups = Results.load(path).aggregates["groups"]
    expected = {
        (float(g["tags"]["observability"]), int(g["tags"]["goal_count"])): g["accuracy"]["mean"]
        for g in groups.values()
    }
    assert len(row["cells"]) == 4 and row["cells"] == pytest.approx(expected)
    assert row["accuracy"] == pytest.approx(sum(expected.values()) / 4)


@pytest.mark.parametrize("family", ["minigrid", "pointmaze"])
def test_the_arms_differ_from_the_preset_in_the_start_only(family):
    script = _script()
    preset = training_preset("meta-aura", family)
    meta = MetaAuraConfig(**{**preset, **script.ARMS["meta"]})
    fresh = MetaAuraConfig(**{**preset, **script.ARMS["fresh"]})
    assert meta.memory == "shipped" and fresh.memory == "cold"
    assert fresh.meta_iterations == 0 and fresh.finetune_init_temperature == 1.0
    same = ("finetune_iterations", "finetune_batch_episodes", "reward_shaping", "kl_smoothing")
    assert all(getattr(meta, name) == getattr(fresh, name) for name in same)


def test_table_and_figure(tmp_path, capsys):
    script = _script()
    cells = {(0.1, 2): 0.5, (0.3, 2): 1.0}
    rows = [
        {
            "arm": arm,
            "iterations": k,
            "cells": cells,
            "accuracy": 0.75,
            "f1": {0.1: 0.4, 0.3: 1.0},
            "env_steps": 1000.0 * k,
        }
        for arm in ("meta", "fresh")
        for k in (3, 10)
    ]
    oracle = {
        "arm": "oracle",
        "cells": cells,
        "accuracy": 0.75,
        "f1": {0.1: 0.4, 0.3: 1.0},
        "env_steps": 0.0,
    }
    script.print_table(rows, oracle)
    printed = capsys.readouterr().out
    assert "10%/2" in printed and "F1 30%" in printed and "oracle" in printed
    figure = tmp_path / "figure.png"
    script.plot(rows, oracle, "test", figure)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
