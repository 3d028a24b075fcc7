"""benchmarks/trpo.py: collection against the raw env, and a trainer against a revision's."""

from __future__ import annotations

import subprocess
import sys

import pytest
from _loader import ROOT, load_module


def test_the_table_says_what_a_frame_pays_for(monkeypatch, capsys):
    script = load_module("benchmarks/trpo.py")
    argv = ["trpo.py", "--envs", "CartPole-v1", "--iterations", "1", "--raw-steps", "500"]
    monkeypatch.setattr(sys, "argv", argv)
    script.main()
    lines = capsys.readouterr().out.strip().splitlines()
    assert "f/call" in lines[1] and "call us" in lines[1]
    row = lines[3].split()
    assert row[0] == "CartPole-v1"
    share, frames_per_call, call_us = float(row[6]), float(row[7]), float(row[8])
    assert 0 < share < 1 and 1 <= frames_per_call <= 20 and call_us > 0
    assert row[-5] in {"PASS", "FAIL"}
    # The free policy's column is there and measured. Which of the two is faster
    # is the script's figure to print, not a test's: with one iteration of 500
    # steps, a busy core reversed them once.
    assert "free x raw" in lines[1] and float(row[-6]) > 0 and float(row[3]) > 0


def test_against_head_trains_the_same_weights(capsys):
    committed = subprocess.run(
        ["git", "-C", str(ROOT), "diff", "--quiet", "HEAD", "--", "baselines/trpo.py"],
        capture_output=True,
    )
    if committed.returncode != 0:
        pytest.skip("baselines/trpo.py differs from HEAD's in this checkout")
    script = load_module("benchmarks/trpo.py")
    script.compare_with_revision("HEAD", ["CartPole-v1"], iterations=1, rounds=2, num_envs=4)
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("TRPO of this checkout against HEAD")
    assert lines[3].split()[0] == "CartPole-v1" and lines[3].endswith("the same")


def test_against_an_unknown_revision_says_so():
    script = load_module("benchmarks/trpo.py")
    with pytest.raises(SystemExit, match="--against no-such-rev: git show found no"):
        script.trainer_at_revision("no-such-rev")
