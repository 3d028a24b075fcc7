"""benchmarks/resume_check.py: a killed GC-AURA training resumes to the straight run's weights."""

from __future__ import annotations

import sys

from _loader import load_module
from gdgr_bench.baselines.checkpoint import TrainingCheckpoint


def test_a_killed_child_resumes_to_the_straight_weights(monkeypatch, capsys):
    script = load_module("benchmarks/resume_check.py")
    save = TrainingCheckpoint.save
    argv = ["resume_check.py", "--iterations", "12", "--every", "2", "--kill-at", "4"]
    monkeypatch.setattr(sys, "argv", argv)
    script.main()  # exits 1 if the weights or the billed steps differ
    out = capsys.readouterr().out
    assert "weights and billed env steps equal the straight run's: True" in out
    rows = {line[:18].strip(): line.split() for line in out.splitlines()[3:6]}
    assert set(rows) == {"straight", "checkpointed", "killed + resumed"}
    assert len({row[-4] for row in rows.values()}) == 1  # one SHA-256 prefix
    assert int(rows["killed + resumed"][-2]) >= 4 and int(rows["straight"][-2]) == 0
    assert "checkpoint saves: 6," in out
    assert TrainingCheckpoint.save is save  # the timing wrapper is gone
