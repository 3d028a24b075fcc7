"""benchmarks/_reference.py: a reproduction script's row replaces its recognizer's earlier row."""

from __future__ import annotations

from pathlib import Path

import pytest
from _loader import load_module

from gdgr_bench.harness import evaluate
from gdgr_bench.leaderboard.checks import SubmissionError
from gdgr_bench.leaderboard.store import Store

TINY = "gdgr/minigrid-tiny-v0"


def test_a_reference_row_replaces_the_earlier_one_and_keeps_a_wider_one(tmp_path):
    reference = load_module("benchmarks/_reference.py")
    root = tmp_path / "leaderboard"
    (root / "submissions").mkdir(parents=True)
    store = Store(root)
    runs = {}
    for label, seeds in (("first", (0, 1)), ("again", (0, 1)), ("narrow", (0,))):
        runs[label] = tmp_path / f"{label}.json"
        evaluate("uniform", TINY, seeds=seeds, out=runs[label], progress=False)
    first = reference.submit_reference(runs["first"], root=root)
    (store.verifications_dir).mkdir()
    (store.verifications_dir / first.name).write_text("{}")
    # A rerun of the same row (other timings, so another content hash) replaces it.
    again = reference.submit_reference(runs["again"], root=root)
    assert store.submission_paths() == [again] and again != first
    assert not (store.verifications_dir / first.name).exists()
    # One over fewer seeds is refused, and the wider row stays.
    with pytest.raises(SubmissionError, match="the earlier reference row is kept"):
        reference.submit_reference(runs["narrow"], root=root)
    assert store.submission_paths() == [again]
    assert Path(again).read_bytes() == runs["again"].read_bytes()
