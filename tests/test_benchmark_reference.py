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
    for label, seeds in (("first", (0, 1)), ("again", (0, 1)), ("narrow", (0,)), ("other", (5,))):
        runs[label] = tmp_path / f"{label}.json"
        evaluate("uniform", TINY, seeds=seeds, out=runs[label], progress=False)
    first = reference.submit_reference(runs["first"], root=root)
    (store.verifications_dir).mkdir()
    (store.verifications_dir / first.name).write_text("{}")
    # A rerun of the same row (other timings, so another content hash) replaces it.
    again = reference.submit_reference(runs["again"], root=root)
    assert store.submission_paths() == [again] and again != first
    assert not (store.verifications_dir / first.name).exists()
    # One that lacks a seed of the row is refused, fewer or others, and the row stays.
    for label in ("narrow", "other"):
        with pytest.raises(SubmissionError, match="the earlier reference row is kept"):
            reference.submit_reference(runs[label], root=root)
    assert store.submission_paths() == [again]
    assert Path(again).read_bytes() == runs["again"].read_bytes()


def test_mean_std_is_the_papers_sample_std():
    reference = load_module("benchmarks/_reference.py")
    # The paper's Table 3: 4 of 10 problems right is 0.40 ± 0.52 (population: 0.49).
    assert reference.mean_std([1.0] * 4 + [0.0] * 6) == "0.40 ± 0.52"
    assert reference.mean_std([1.0] * 9 + [0.0]) == "0.90 ± 0.32"
    assert reference.mean_std([1.0]) == "1.00 ± 0.00" and reference.mean_std([]) == "-"
