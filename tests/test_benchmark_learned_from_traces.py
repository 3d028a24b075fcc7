"""benchmarks/learned_from_traces.py: a GRU learned from exported traces, scored by the harness."""

from __future__ import annotations

import json
import sys

from _loader import load_module


def test_a_network_learned_from_traces_is_scored_and_reruns_bit_for_bit(
    tmp_path, monkeypatch, capsys
):
    script = load_module("benchmarks/learned_from_traces.py")
    posteriors = []
    for name in ("a", "b"):
        argv = ["x", "--train-seeds", "3", "--epochs", "2", "--seeds", "0", "1"]
        monkeypatch.setattr(
            sys, "argv", [*argv, "--test-seeds", "0", "--out", str(tmp_path / name)]
        )
        script.main()
        for seed in (0, 1):
            doc = json.loads((tmp_path / name / f"gru-traces-seed{seed}.json").read_text())
            assert doc["recognizer"]["name"] == "gru-traces" and doc["aggregates"]["n_failed"] == 0
            posteriors.append([r["posteriors"] for r in doc["records"]])
    assert posteriors[:2] == posteriors[2:]  # same seeds, same figures
    assert posteriors[0] != posteriors[1]  # two training seeds, two networks
    out = capsys.readouterr().out
    assert "96 labelled traces written" in out and "gru-traces, mean of 2: accuracy" in out
    assert "gru-traces, training seed 1: accuracy" in out and "oracle       accuracy" in out
