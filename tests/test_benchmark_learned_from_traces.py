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
    for name in ("a.json", "b.json"):
        out = tmp_path / name
        argv = ["x", "--train-seeds", "3", "--epochs", "2", "--test-seeds", "0", "--out", str(out)]
        monkeypatch.setattr(sys, "argv", argv)
        script.main()
        doc = json.loads(out.read_text())
        assert doc["recognizer"]["name"] == "gru-traces" and doc["aggregates"]["n_failed"] == 0
        posteriors.append([r["posteriors"] for r in doc["records"]])
    assert posteriors[0] == posteriors[1]  # same seeds, same figures
    out = capsys.readouterr().out
    assert "96 labelled traces written" in out
    assert "gru-traces   accuracy" in out and "oracle       accuracy" in out
