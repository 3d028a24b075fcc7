"""benchmarks/policy_force.py: how the PointMaze policies push beside the actor."""

from __future__ import annotations

import sys

import pytest
from _loader import load_module

from gdgr_bench.suites.standard import FOUR_ROOMS_GOALS


def test_prints_each_goals_force_spread_and_direction(monkeypatch, capsys):
    script = load_module("benchmarks/policy_force.py")
    monkeypatch.setattr(sys, "argv", ["policy_force.py", "--recognizer", "gc-aura"])
    script.main()
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].split() == ["goal", "force", "actor", "std", "cos"]
    rows = {line.split()[0]: [float(v) for v in line.split()[1:]] for line in lines[1:]}
    assert list(rows) == [*FOUR_ROOMS_GOALS, "mean"]
    for force, actor, std, cosine in rows.values():
        assert 0 <= force <= 2**0.5 and 0 < actor <= 2**0.5  # clipped to the [-1, 1] box
        assert std > 0 and -1 <= cosine <= 1


def test_config_items_must_be_key_equals_value(monkeypatch):
    script = load_module("benchmarks/policy_force.py")
    monkeypatch.setattr(sys, "argv", ["policy_force.py", "--config", "action_cost"])
    with pytest.raises(SystemExit):
        script.main()
