"""Leaderboard: submit, validate, verify, build — on a temporary leaderboard root.

Real results come from the harness (``evaluate`` on ``gdgr/minigrid-tiny-v0``
with the registered floors and the oracle); the bad-input corpus is generated
at test time from ``tests/data/leaderboard/corpus.py``.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import re
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from gdgr_bench.harness import compute_aggregates, evaluate, validate_results
from gdgr_bench.leaderboard.builder import build, work_steps
from gdgr_bench.leaderboard.checks import SubmissionError, check_document, content_hash
from gdgr_bench.leaderboard.cli import app
from gdgr_bench.leaderboard.scoring import score_submission
from gdgr_bench.leaderboard.store import Store, atomic_write, find_root
from gdgr_bench.leaderboard.verify import verify_submission

sys.path.insert(0, str(Path(__file__).parent / "data" / "leaderboard"))
import lb_corpus as corpus  # noqa: E402

TINY = "gdgr/minigrid-tiny-v0"
runner = CliRunner()


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under a folder (hidden temp files included) -> bytes."""
    if not folder.exists():
        return {}
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    return {str(p.relative_to(folder)): p.read_bytes() for p in files}


@pytest.fixture(scope="module")
def real(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Results files from real harness runs (2 seeds each)."""
    out = tmp_path_factory.mktemp("runs")
    paths = {}
    for name in ("uniform", "proximity", "oracle"):
        paths[name] = out / f"{name}.json"
        evaluate(name, TINY, seeds=(0, 1), out=paths[name], progress=False)
    return paths


@pytest.fixture(scope="module")
def synthetic() -> dict:
    return corpus.make_results("graql", 0.75, suite_id=TINY, adapt_steps=1000, adapt_seconds=0.5)


@pytest.fixture()
def store(tmp_path: Path) -> Store:
    root = tmp_path / "leaderboard"
    (root / "submissions").mkdir(parents=True)
    return Store(root)


def test_real_results_are_accepted_and_named_stably(real, store):
    sub = store.submit(real["uniform"])
    assert re.fullmatch(r"gdgr-minigrid-tiny-v0__uniform__[0-9a-f]{12}", sub.name)
    assert sub.path.read_bytes() == real["uniform"].read_bytes()  # stored verbatim
    assert sub.content_hash.startswith(sub.name.rsplit("__", 1)[1])
    before = snapshot(store.root)
    # the same content, reformatted, is still a duplicate
    doc = json.loads(real["uniform"].read_text())
    again = store.root.parent / "reformatted.json"
    again.write_text(json.dumps(doc, indent=4, sort_keys=True))
    with pytest.raises(SubmissionError, match="duplicate of submissions/"):
        store.submit(again)
    assert snapshot(store.root) == before


def test_a_rerun_of_a_stored_row_is_refused(real, store, tmp_path):
    # The same recognizer on the same suite and seeds, run again: other timings,
    # so another content hash, but the same row of the board.
    store.submit(real["uniform"])
    before = snapshot(store.root)
    rerun = tmp_path / "rerun.json"
    evaluate("uniform", TINY, seeds=(0, 1), out=rerun, progress=False)
    with pytest.raises(SubmissionError, match="one row per recognizer and suite") as info:
        store.submit(rerun)
    assert "already holds 'uniform' on gdgr/minigrid-tiny-v0" in str(info.value)
    assert snapshot(store.root) == before
    # Copied in by hand, past submit: the board's build refuses one of the two
    # (the later by name) and names both.
    (store.submissions_dir / "by-hand.json").write_bytes(rerun.read_bytes())
    good, bad = store.load_all()
    assert len(good) == 1 and len(bad) == 1
    message = str(bad[0])
    assert "by-hand.json" in message and good[0].path.name in message
    assert "one row per recognizer" in message
    # --replace stores the rerun in place of the row it repeats.
    (store.submissions_dir / "by-hand.json").unlink()
    (stored,) = store.submission_paths()
    args = ["submit", str(rerun), "--root", str(store.root), "--replace"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert f"replaced: {stored}" in result.output
    (now,) = store.submission_paths()
    assert now != stored and now.read_bytes() == rerun.read_bytes()


@pytest.mark.parametrize("case", sorted(corpus.BAD))
def test_bad_corpus_is_rejected_and_nothing_changes(case, real, synthetic, store, tmp_path):
    store.submit(real["proximity"])
    before = snapshot(store.root)
    forge, fragment = corpus.BAD[case]
    bad = forge(synthetic, tmp_path / f"{case}.json")
    with pytest.raises(SubmissionError) as info:
        store.submit(bad)
    message = str(info.value)
    assert fragment in message, message
    assert str(bad) in message  # says which file
    assert all(": " in e for e in info.value.errors)  # every error names a field path
    assert snapshot(store.root) == before  # nothing written, nothing lost, no temp files


def test_cli_rejection_names_the_field(synthetic, store, tmp_path):
    forge, _ = corpus.BAD["wrong-suite-hash"]
    bad = forge(synthetic, tmp_path / "bad.json")
    result = runner.invoke(app, ["submit", str(bad), "--root", str(store.root)])
    assert result.exit_code == 1
    assert "suite.content_hash:" in result.output
    assert snapshot(store.submissions_dir) == {}
    result = runner.invoke(app, ["validate", str(bad), "--root", str(store.root)])
    assert result.exit_code == 1


def test_missing_provenance_is_named(synthetic):
    doc = copy.deepcopy(synthetic)
    doc["package"]["version"] = ""
    doc["hardware"]["cpu_model"] = ""
    errors = check_document(doc)
    assert "package.version: empty (required provenance)" in errors
    assert "hardware.cpu_model: empty (required provenance)" in errors


def test_scores_are_the_harness_aggregates_recomputed(real):
    doc = json.loads(real["proximity"].read_text())
    row = score_submission("p", doc, content_hash(doc))
    overall = doc["aggregates"]["overall"]["f1"]
    assert (row.score.point, row.score.low, row.score.high) == (
        overall["mean"],
        overall["low"],
        overall["high"],
    )
    assert row.num_problems == len(doc["records"]) == 8
    assert row.metric == "f1"  # grid goals


def test_continuous_goal_suites_are_ranked_by_accuracy():
    from gdgr_bench.leaderboard.scoring import ranking_metric

    assert ranking_metric("gdgr/panda-reach-aura-v0") == "accuracy"
    assert ranking_metric("gdgr/pointmaze-aura-v0") == ranking_metric(TINY) == "f1"
    assert ranking_metric("someone/unknown-v0") == "f1"
    # On a reference Panda row, nearly every goal label is a class of its own:
    # macro F1 is low whatever the guesses; the board's score is the accuracy.
    root = Path(__file__).resolve().parents[1] / "leaderboard" / "submissions"
    path = next(root.glob("gdgr-panda-reach-aura-v0__oracle__*.json"))
    doc = json.loads(path.read_text())
    row = score_submission("oracle", doc, content_hash(doc))
    assert row.metric == "accuracy" and row.score.point == row.accuracy
    assert row.score.low <= row.score.point <= row.score.high
    assert row.score.point > 0.5 > doc["aggregates"]["overall"]["f1"]["mean"]


def test_build_ranks_shows_references_and_is_deterministic(real, synthetic, store, tmp_path):
    for name in ("uniform", "proximity", "oracle"):
        store.submit(real[name])
    store.submit(corpus.write(tmp_path / "graql.json", synthetic))
    result = build(store)
    assert result.rejected == []
    assert {p.name for p in result.written} == {"LEADERBOARD.md", "index.html"}
    (board,) = result.boards
    kinds = {r.provenance.recognizer: (r.kind, r.rank) for r in board.rows}
    assert kinds["oracle"] == ("ceiling", None)  # privileged: shown, never ranked
    assert kinds["uniform"][0] == kinds["proximity"][0] == "floor"
    ranked = [r for r in board.rows if r.rank is not None]
    assert [r.rank for r in ranked] == sorted(r.rank for r in ranked)
    assert [r.score.point for r in ranked] == sorted((r.score.point for r in ranked), reverse=True)
    assert board.observabilities == (0.3, 1.0)
    graql = next(r for r in board.rows if r.provenance.recognizer == "graql")
    assert graql.adapt_env_steps == 5 * 1000  # adapt_domain once + adapt_goals x4, per seed

    md = (store.root / "LEADERBOARD.md").read_text()
    assert "| – | oracle (ceiling: privileged, not ranked) |" in md
    assert "F1 p=0.3" in md and "F1 p=1" in md
    page = (store.root / "site" / "index.html").read_text()
    assert page.count('<tr class="') == 4
    assert "<svg" in page and "F1 against adaptation cost" in page
    assert not re.search(r"<(link|img|iframe)\b|\bsrc=|https?://(?!www\.w3\.org/2000/svg)", page)
    for r in board.rows:
        assert f'id="d-{r.name}"' in page  # a detail view per submission
    # rebuilding from the same submissions changes nothing
    assert build(store).written == []
    assert runner.invoke(app, ["build", "--check", "--root", str(store.root)]).exit_code == 0
    # scores are never stored by hand: a stale page is caught
    (store.root / "LEADERBOARD.md").write_text("edited by hand")
    check = runner.invoke(app, ["build", "--check", "--root", str(store.root)])
    assert check.exit_code == 1 and "out of date" in check.output


def test_each_row_shows_its_paired_gap_to_the_ceiling(real):
    from gdgr_bench.harness.compare import compare_results
    from gdgr_bench.leaderboard.scoring import build_boards

    docs = {name: json.loads(real[name].read_text()) for name in real}
    rows = [score_submission(name, doc, content_hash(doc)) for name, doc in docs.items()]
    (board,) = build_boards(rows)
    by_name = {r.name: r for r in board.rows}
    assert by_name["oracle"].gap_to_ceiling is None  # the ceiling itself
    for name in ("uniform", "proximity"):
        gap = by_name[name].gap_to_ceiling
        assert gap is not None and gap.low <= gap.point <= gap.high
        # The point is the difference of the two rows' scores (same problems),
        # and the interval is the one `gdgr-bench compare` gives over all problems.
        assert gap.point == pytest.approx(by_name[name].score.point - by_name["oracle"].score.point)
        overall = compare_results(docs[name], docs["oracle"]).rows[0].scores["f1"]
        assert (gap.point, gap.low, gap.high) == pytest.approx(
            (overall.mean, overall.low, overall.high)
        )
    # A row that shares no problem with the ceiling gets no gap, not a wrong one.
    apart = json.loads(real["uniform"].read_text())
    for record in apart["records"]:
        record["seed"] += 100
    lone = score_submission("apart", apart, content_hash(apart))
    (board,) = build_boards([*rows, lone])
    gap = next(r for r in board.rows if r.name == "apart").gap_to_ceiling
    assert gap is not None and math.isnan(gap.point) and gap.fmt(signed=True) == "–"


def test_a_row_without_every_problem_of_the_ceiling_is_shown_unranked(real):
    from gdgr_bench.leaderboard.render import render_markdown
    from gdgr_bench.leaderboard.scoring import build_boards

    docs = {name: json.loads(real[name].read_text()) for name in real}
    lucky = copy.deepcopy(docs["proximity"])  # one seed of the ceiling's two
    lucky["records"] = [r for r in lucky["records"] if r["seed"] == 0]
    lucky["seeds"] = [0]
    lucky["recognizer"]["name"] = "lucky"
    lucky["aggregates"] = compute_aggregates(lucky["records"])
    rows = [score_submission(name, doc, content_hash(doc)) for name, doc in docs.items()]
    (board,) = build_boards([*rows, score_submission("lucky", lucky, content_hash(lucky))])
    by_name = {r.name: r for r in board.rows}
    n = len(docs["oracle"]["records"])
    assert by_name["lucky"].rank is None
    assert by_name["lucky"].unranked == (
        f"unranked: holds {n // 2} of the ceiling's {n} problems (seeds 0; the ceiling's 0 1)"
    )
    assert board.rows[-1].name == "lucky"  # below every ranked row, whatever its score
    assert {by_name[k].rank for k in ("uniform", "proximity")} == {1, 2}
    assert all(by_name[k].unranked is None for k in ("uniform", "proximity", "oracle"))
    md = render_markdown([board])
    assert "| – | lucky (unranked: holds " in md
    # Without the ceiling nothing says which problems a ranked row must hold.
    (alone,) = build_boards([r for r in board.rows if r.kind != "ceiling"])
    assert {r.rank for r in alone.rows} == {None}
    assert all(r.unranked.startswith("unranked: the suite has no ceiling row") for r in alone.rows)


def test_a_row_says_which_stored_memories_it_read(synthetic, store, tmp_path):
    doc = copy.deepcopy(synthetic)
    files = [{"name": f"shipped:graql/g{i}", "sha256": f"{i + 10:064x}"} for i in range(2)]
    for r in doc["records"]:  # both read once, then recalled
        r["artifacts"] = files if r is doc["records"][0] else []
    store.submit(corpus.write(tmp_path / "stored.json", doc))
    (board,) = build(store).boards
    (row,) = board.rows
    assert row.provenance.stored_files == tuple((f["name"], f["sha256"]) for f in files)
    # Alone on the board, with no ceiling row: shown, not ranked.
    assert (
        "| – | graql (unranked: the suite has no ceiling row (oracle) yet, whose "
        in (store.root / "LEADERBOARD.md").read_text()
    )
    assert "· 2 stored memories read |" in (store.root / "LEADERBOARD.md").read_text()
    page = (store.root / "site" / "index.html").read_text()
    assert '<span class="tag">2 stored memories read</span>' in page
    assert f"shipped:graql/g1 (SHA-256 {11:064x})" in page


def test_a_row_replayed_from_predictions_has_no_measured_cost(real, store, tmp_path):
    # gdgr-bench score replays answers computed elsewhere: the harness measured
    # none of their cost, so the board must not show them as free.
    from gdgr_bench.datasets import score_predictions
    from gdgr_bench.harness.report import render_report
    from gdgr_bench.harness.results import Results, load_results
    from gdgr_bench.suites import get_suite

    ran = Results(load_results(real["proximity"]))
    assert "replayed" not in ran.data["recognizer"] and not ran.replayed
    suite = get_suite(TINY)
    answers = {
        "format": "gdgr-bench-predictions/1",
        "suite": {"id": TINY, "hash": suite.content_hash},
        "recognizer": {"name": "elsewhere"},
        "problems": [
            {"seed": r["seed"], "index": r["index"], "posterior": r["posteriors"][-1]}
            for r in ran.records
        ],
    }
    (tmp_path / "answers.json").write_text(json.dumps(answers))
    scored = score_predictions(tmp_path / "answers.json", out=tmp_path / "s.json", progress=False)
    assert scored.replayed and scored.data["recognizer"]["replayed"] is True
    assert validate_results(tmp_path / "s.json") == []
    assert "not measured" in render_report([scored])
    for name in ("proximity", "oracle"):
        store.submit(real[name])
    store.submit(tmp_path / "s.json")
    (board,) = build(store).boards
    row = next(r for r in board.rows if r.provenance.recognizer == "elsewhere")
    assert row.provenance.replayed and math.isnan(row.adapt_env_steps)
    assert (
        row.score.point
        == next(r for r in board.rows if r.provenance.recognizer == "proximity").score.point
    )
    md = (store.root / "LEADERBOARD.md").read_text()
    line = next(x for x in md.splitlines() if "elsewhere" in x)
    assert "answers from a predictions file" in line and line.count("not measured") == 2
    page = (store.root / "site" / "index.html").read_text()
    assert f'data-row="{row.name}"' not in page  # not on the score-vs-cost plot
    assert "not measured: answers computed outside the harness" in page
    from gdgr_bench.harness.export import table_rows

    _, rows = table_rows([tmp_path / "s.json", real["proximity"]])
    assert all(
        r["adapt_goals_wall_s"] == r["mean_latency_s"] == "" for r in rows[: len(ran.records)]
    )
    assert all(r["mean_latency_s"] != "" for r in rows[len(ran.records) :])


def test_hostile_strings_are_escaped(synthetic, store, tmp_path):
    doc = copy.deepcopy(synthetic)
    doc["recognizer"]["config"] = {"note": "<script>alert(1)</script>", "x": "a|b`c`"}
    doc["hardware"]["cpu_model"] = '<img src=x onerror="alert(2)">'
    # provenance strings are free text, so this is a valid submission...
    store.submit(corpus.write(tmp_path / "hostile.json", doc))
    build(store)
    page = (store.root / "site" / "index.html").read_text()
    # ...but nothing of it reaches the page as markup
    assert "<script>alert" not in page and "<img" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert page.count("<script>") == 1  # the page's own sorter only


def test_corrupted_stored_file_is_left_out_and_reported(real, store):
    sub = store.submit(real["uniform"])
    store.submit(real["proximity"])
    doc = json.loads(sub.path.read_text())
    doc["aggregates"]["overall"]["f1"]["mean"] = 1.0  # a hand edit after submission
    sub.path.write_text(json.dumps(doc))
    result = runner.invoke(app, ["validate", "--root", str(store.root)])
    assert result.exit_code == 1 and "1 valid, 1 invalid" in result.output
    assert "aggregates.overall.f1.mean" in result.output
    counted: list[int] = []  # what a build's progress bar is told
    built = build(store, advance=counted.append)
    assert len(built.rejected) == 1 and [len(b.rows) for b in built.boards] == [1]
    assert sum(counted) == work_steps(store) == 4  # the left-out file's steps count too
    # Named from the root, so the page is the same wherever the root is.
    assert built.rejected[0].startswith(f"submissions/{sub.path.name}: rejected")
    assert str(store.root) not in (store.root / "site" / "index.html").read_text()


def test_atomic_write_never_clobbers(tmp_path):
    target = tmp_path / "a.json"
    atomic_write(target, b"first", overwrite=False)
    with pytest.raises(FileExistsError):
        atomic_write(target, b"second", overwrite=False)
    assert target.read_bytes() == b"first"
    atomic_write(target, b"third")
    assert target.read_bytes() == b"third"
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def _forge_right(record: dict) -> None:
    """Make a record's every online step name its true goal, consistently (a forgery)."""
    sure = [float(i == record["true_index"]) for i in range(len(record["goals"]))]
    record["guess"] = record["true_index"]
    record["guesses"] = [record["true_index"]] * len(record["guesses"])
    record["posteriors"] = [sure] * len(record["posteriors"])
    record["final_posterior"] = sure


def test_verify_agrees_with_honest_and_catches_forged(real, store, tmp_path):
    sub = store.submit(real["uniform"])
    args = ["verify", str(sub.path), "--root", str(store.root), "--sample", "3"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    n = len(json.loads(sub.path.read_text())["records"])
    assert f"3/3 sampled problems (of {n}) agree" in result.output
    assert "-> verified" in result.output
    assert "verify uniform on gdgr/" in result.output  # the bar of problems replayed
    record = json.loads((store.verifications_dir / f"{sub.name}.json").read_text())
    assert record["verified"] and record["content_hash"] == sub.content_hash
    # It says what reran it, where and when: reruns can differ between CPUs.
    from gdgr_bench.harness.results import hardware_info, package_info

    assert record["rerun_git_revision"] == package_info()["git_revision"]
    assert record["rerun_hardware"]["cpu_model"] == hardware_info()["cpu_model"]
    assert record["recorded_at"].endswith("+00:00")
    # --all replays each seed's whole sequence and compares every record.
    result = runner.invoke(app, [*args, "--all", "--no-record"])
    assert result.exit_code == 0, result.output
    assert f"{n}/{n} problems (all of them) agree" in result.output
    assert f"rerun by gdgr-bench {record['rerun_package_version']}" in result.output
    with pytest.raises(ValueError, match="sample must be at least 1"):
        verify_submission(json.loads(sub.path.read_text()), sample=0)

    # A forged but self-consistent file: better guesses, aggregates recomputed.
    doc = json.loads(real["proximity"].read_text())
    for r in doc["records"]:  # forged: every guess right, every posterior sure of it
        _forge_right(r)
    doc["aggregates"] = json.loads(json.dumps(compute_aggregates(doc["records"])))
    assert validate_results(doc) == []
    report = verify_submission(doc, sample=8)
    assert not report["verified"] and report["agreement"] < 1.0 and report["mismatches"]
    # No agreement needed is not no agreement at all: a row none reproduces fails.
    lax = verify_submission(doc, sample=8, min_agreement=0.0)
    assert lax["agreed"] == 0 and not lax["verified"]

    board = build(store).boards[0]
    assert {r.provenance.recognizer: r.status for r in board.rows} == {"uniform": "verified"}
    # The page says how much of the row the stored verification reran.
    (row,) = board.rows
    assert row.status_label == f"verified (3 of {n} rerun)"
    assert f"| verified (3 of {n} rerun) |" in (store.root / "LEADERBOARD.md").read_text()
    # Verified on every problem, the row says so, and its detail view does not
    # list every index.
    assert runner.invoke(app, [*args, "--all"]).exit_code == 0
    build(store)
    assert f"| verified ({n} of {n} rerun) |" in (store.root / "LEADERBOARD.md").read_text()
    page = (store.root / "site" / "index.html").read_text()
    assert f"&quot;records&quot;: &quot;all {n}&quot;" in page


def test_a_failing_rerun_names_the_cpu_and_floating_point_paths_that_differ(real, store, tmp_path):
    doc = json.loads(real["proximity"].read_text())
    for r in doc["records"]:  # forged: every guess right, every posterior sure of it
        _forge_right(r)
    doc["aggregates"] = json.loads(json.dumps(compute_aggregates(doc["records"])))
    numerics = doc["hardware"]["numerics"]
    doc["hardware"]["cpu_model"] = "Another CPU"
    doc["hardware"]["numerics"] = {
        **numerics,
        "cpu_vendor": "OtherVendor",
        "torch_cpu_capability": "OTHER",
        "env": {**numerics["env"], "MKL_CBWR": "AVX512"},
    }
    path = tmp_path / "forged.json"
    path.write_text(json.dumps(doc))
    args = ["verify", str(path), "--root", str(store.root), "--sample", "8", "--no-record"]
    result = runner.invoke(app, args)
    assert result.exit_code == 1, result.output
    assert "note: the submission ran on Another CPU" in result.output
    assert f"cpu_vendor: OtherVendor -> {numerics['cpu_vendor']}" in result.output
    assert f"torch_cpu_capability: OTHER -> {numerics['torch_cpu_capability']}" in result.output
    # The settings it can match, it matches: the replay ran with the submission's.
    assert "started with the submission's MKL_CBWR=AVX512" in result.output
    assert "MKL_CBWR: AVX512 ->" not in result.output
    assert "MKL_CBWR=COMPATIBLE ATEN_CPU_CAPABILITY=avx2" in result.output


def test_verify_replays_under_the_submissions_floating_point_settings(
    real, store, tmp_path, monkeypatch
):
    # oneMKL and torch read them once per process: the replay runs in a fresh
    # process started with them, and this process's environment is left as it was.
    monkeypatch.delenv("MKL_CBWR", raising=False)
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    doc = json.loads(real["uniform"].read_text())
    # A submission made without it, whatever the machine running the tests sets.
    doc["hardware"]["numerics"]["env"]["OPENBLAS_CORETYPE"] = None
    doc["hardware"]["numerics"]["env"]["MKL_CBWR"] = "COMPATIBLE"
    report = verify_submission(doc, sample=2)
    assert report["verified"]
    assert report["rerun_matched_settings"] == {"MKL_CBWR": "COMPATIBLE", "OPENBLAS_CORETYPE": None}
    env = report["rerun_hardware"]["numerics"]["env"]
    assert env["MKL_CBWR"] == "COMPATIBLE" and env["OPENBLAS_CORETYPE"] is None
    assert "MKL_CBWR" not in os.environ and os.environ["OPENBLAS_CORETYPE"] == "Haswell"
    path = tmp_path / "compatible.json"
    path.write_text(json.dumps(doc))
    args = ["verify", str(path), "--root", str(store.root), "--sample", "2", "--no-record"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (
        "replayed in fresh processes started with the submission's MKL_CBWR=COMPATIBLE, "
        "OPENBLAS_CORETYPE unset" in result.output
    )
    # Settings as the submission's: replayed here, as before.
    monkeypatch.setenv("MKL_CBWR", "COMPATIBLE")
    monkeypatch.delenv("OPENBLAS_CORETYPE")
    assert verify_submission(doc, sample=2)["rerun_matched_settings"] == {}


def test_a_report_no_rerun_could_write_is_refused_and_the_row_self_reported(real, store):
    sub = store.submit(real["uniform"])
    n = len(sub.doc["records"])
    report = store.verifications_dir / f"{sub.name}.json"
    report.parent.mkdir(exist_ok=True)
    for forged, error in (
        ({"verified": "false"}, "verified: 'false' is not true or false"),
        ({"verified": True, "sampled": "12"}, "sampled: '12' is not a whole number"),
        ({"verified": True, "sampled": n + 1}, f"sampled: {n + 1} problems of a submission"),
        ({"verified": True, "sampled": 4, "agreed": 5}, "agreed: 5 of 4 sampled"),
        ({"verified": True, "sampled": 4, "agreed": 0}, "none of the problems rerun agrees"),
        ({"verified": True, "record_count": n - 1}, f"the submission holds {n}"),
    ):
        report.write_text(json.dumps({"content_hash": sub.content_hash, **forged}))
        result = build(store)
        assert any(error in message for message in result.rejected), result.rejected
        assert [r.status for r in result.boards[0].rows] == ["self-reported"]
    # A real report is recorded over the forged one.
    assert store.record_verification(sub, verify_submission(sub.doc, sample=2)) is not None
    assert build(store).rejected == []


def test_a_registered_name_or_the_replayed_flag_is_only_its_own(real, store):
    doc = json.loads(real["uniform"].read_text())
    doc["recognizer"]["target"] = "mypkg.fake:Perfect"  # would stand as the board's floor
    assert check_document(doc) == [
        "recognizer.name: 'uniform' is a registered recognizer's name, but this file ran "
        "'mypkg.fake:Perfect'; give your recognizer a name of its own"
    ]
    doc = json.loads(real["oracle"].read_text())
    doc["recognizer"]["replayed"] = True  # its cost would read "not measured"
    (error,) = check_document(doc)
    assert error.startswith("recognizer.replayed: true, but this file ran 'oracle', not the")


def test_validate_checks_a_stored_file_in_place_and_a_replacement(real, store, tmp_path):
    sub = store.submit(real["uniform"])
    assert store.check(sub.path)[2] == sub.content_hash  # not its own duplicate
    rerun = tmp_path / "rerun.json"
    evaluate("uniform", TINY, seeds=(0, 1), out=rerun, progress=False)
    with pytest.raises(SubmissionError, match="one row per recognizer and suite"):
        store.check(rerun)
    args = ["validate", str(sub.path), str(rerun), "--root", str(store.root), "--replace"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert result.output.count(": valid (uniform on gdgr/minigrid-tiny-v0") == 2


def test_a_mistyped_root_is_an_error_not_an_empty_board(tmp_path):
    result = runner.invoke(app, ["validate", "--root", str(tmp_path / "leaderbaord")])
    assert result.exit_code == 2 and "no such directory" in result.output


def test_a_file_no_check_can_read_is_refused_alone(real, store):
    doc = json.loads(real["proximity"].read_text())
    doc["hardware"]["cpu_model"] = "\ud800"  # a lone surrogate: no UTF-8 text
    bad = store.submissions_dir / "gdgr-minigrid-tiny-v0__proximity__000000000000.json"
    bad.write_text(json.dumps(doc))  # escaped as \ud800, as JSON allows
    with pytest.raises(SubmissionError, match="lone UTF-16 surrogate"):
        store.check(bad)
    store.submit(real["uniform"])
    good, refused = store.load_all()  # the other files are still checked
    assert [s.doc["recognizer"]["name"] for s in good] == ["uniform"]
    assert len(refused) == 1 and "lone UTF-16 surrogate" in str(refused[0])


def test_a_report_that_fails_is_not_written_over_one_that_verified(real, store):
    # Another CPU can rerun a trained recognizer otherwise: the report that
    # verified the row on the submitter's machine is kept unless replaced.
    sub = store.submit(real["uniform"])
    passed = verify_submission(sub.doc, sample=2)
    assert passed["verified"] and store.record_verification(sub, passed) is not None
    failed = {**passed, "verified": False, "agreement": 0.5}
    assert store.record_verification(sub, failed) is None
    assert store.verification(sub)["verified"]
    assert store.record_verification(sub, failed, replace=True) is not None
    assert store.verification(sub)["verified"] is False
    # A report that verifies is always recorded.
    assert store.record_verification(sub, passed) is not None
    assert store.verification(sub)["verified"]


def test_verify_in_parallel_gives_the_same_report(real):
    """Seeds replayed in spawned workers: the same report as one process."""
    doc = json.loads(real["proximity"].read_text())
    one = verify_submission(doc, sample=6)
    two = verify_submission(doc, sample=6, workers=2)
    assert {int(doc["records"][i]["seed"]) for i in one["records"]} == {0, 1}
    assert one == two and one["verified"]


def test_verify_accepts_a_config_field_added_later_at_its_default():
    from gdgr_bench.baselines.graql import GRAQLConfig

    from gdgr_bench.leaderboard.verify import _comparable_config

    built = GRAQLConfig()
    older = json.loads(json.dumps(dataclasses.asdict(built)))
    del older["policy_scale"]  # a submission made before the field existed
    assert _comparable_config(built, older) == older
    changed = GRAQLConfig(policy_scale="log")  # not the default: a real difference
    assert _comparable_config(changed, older) != older


def test_verify_accepts_a_nested_config_field_added_later_at_its_default():
    # The minigrid-dynamic DRACO row was made before TRPOConfig.entropy_coeff.
    from gdgr_bench.baselines.draco import DracoConfig
    from gdgr_bench.baselines.trpo import TRPOConfig

    from gdgr_bench.leaderboard.verify import _comparable_config

    built = DracoConfig()
    older = json.loads(json.dumps(dataclasses.asdict(built)))
    del older["trpo"]["entropy_coeff"]
    assert _comparable_config(built, older) == older
    changed = DracoConfig(trpo=TRPOConfig(entropy_coeff=0.2))
    assert _comparable_config(changed, older) != older
    # A whole nested config added later, at its default, is dropped too.
    del older["trpo"]
    assert _comparable_config(built, older) == older


def test_verify_unregistered_recognizer_stays_self_reported(synthetic, store, tmp_path):
    doc = copy.deepcopy(synthetic)
    doc["recognizer"]["name"] = doc["recognizer"]["target"] = "my-recognizer"
    path = corpus.write(tmp_path / "mine.json", doc)
    result = runner.invoke(app, ["verify", str(path), "--root", str(store.root)])
    assert result.exit_code == 1 and "self-reported" in result.output


def test_find_root(tmp_path, monkeypatch):
    (tmp_path / "leaderboard").mkdir()
    (tmp_path / "pyproject.toml").write_text("")
    (tmp_path / "a" / "b").mkdir(parents=True)
    assert find_root(tmp_path / "a" / "b") == tmp_path / "leaderboard"
    monkeypatch.chdir(tmp_path / "a")
    assert find_root() == tmp_path / "leaderboard"
    with pytest.raises(ValueError, match="--root"):
        find_root(Path("/"))


def test_one_board_per_suite(synthetic, store, tmp_path):
    other = corpus.make_results("graql", 0.6, suite_id="gdgr/minigrid-aura-v0", seeds=(0, 1))
    store.submit(corpus.write(tmp_path / "a.json", synthetic))
    store.submit(corpus.write(tmp_path / "b.json", other))
    result = build(store)
    assert [b.suite_id for b in result.boards] == ["gdgr/minigrid-aura-v0", TINY]
    assert [b.observabilities for b in result.boards] == [(0.1, 0.3), (0.3, 1.0)]
    assert 'id="board-0"' in result.html and 'id="board-1"' in result.html
    assert result.markdown.count("## gdgr/") == 2
    assert "no floor or ceiling submitted" in result.markdown


def test_the_repositorys_leaderboard_is_valid_and_up_to_date() -> None:
    """Every shipped submission still validates against the registered suites, and the
    committed LEADERBOARD.md and site page are what a build renders from them.

    A change to a suite (its content hash), to the scoring or to the renderer
    that is not followed by regenerated rows and a rebuild fails here, not on
    a contributor's first submission.
    """
    root = Path(__file__).resolve().parents[1] / "leaderboard"
    result = runner.invoke(app, ["build", "--check", "--root", str(root)])
    assert result.exit_code == 0, result.output
    submissions = sorted((root / "submissions").glob("*.json"))
    assert submissions, "the reference submissions are missing"
    # one row per submission: none left out
    assert f", {len(submissions)} row(s)" in result.output, result.output


def test_verify_compares_the_scored_guess_and_the_problem(real):
    from gdgr_bench.leaderboard.verify import _compare

    record = json.loads(real["proximity"].read_text())["records"][0]
    assert _compare(record, record)[0]
    edited = {**record, "guess": (record["guess"] + 1) % len(record["goals"])}
    ok, _, why = _compare(edited, record)
    assert not ok and why.startswith("guess "), why
    elsewhere = {**record, "tags": {**record["tags"], "observability": "1"}}
    ok, _, why = _compare(elsewhere, record)
    assert not ok and why == "the problem itself differs (tags)", why


def test_a_verified_ceiling_sets_the_reference_problems_before_a_self_reported_one(real):
    from gdgr_bench.leaderboard.scoring import build_boards

    honest = json.loads(real["oracle"].read_text())
    more = copy.deepcopy(honest)  # more seeds, all right: it scores at least as high
    for record in copy.deepcopy(honest["records"]):
        record["seed"] += 10
        _forge_right(record)
        more["records"].append(record)
    more["seeds"] = [*honest["seeds"], *(s + 10 for s in honest["seeds"])]
    verified = score_submission("oracle", honest, content_hash(honest), {"verified": True})
    claimed = score_submission("a-claimed-oracle", more, content_hash(more))  # first by name
    (board,) = build_boards([claimed, verified])
    assert board.ceiling is not None and board.ceiling.status == "verified"
    (board,) = build_boards([claimed])
    assert board.ceiling is not None and board.ceiling.status == "self-reported"


def test_a_verification_passed_below_full_agreement_says_how_many_differed(real):
    doc = json.loads(real["uniform"].read_text())
    n = len(doc["records"])
    report = {"verified": True, "sampled": 8, "agreed": 7, "min_agreement": 0.8}
    row = score_submission("uniform", doc, content_hash(doc), report)
    assert row.status_label == f"verified (8 of {n} rerun, 1 differing)"
    row = score_submission("uniform", doc, content_hash(doc), {**report, "agreed": 8})
    assert row.status_label == f"verified (8 of {n} rerun)"


def test_adaptation_cost_is_every_phase_but_inference():
    # A recognizer that trains in reset_problem pays for it on the board, as in
    # `gdgr-bench report`; what observe spends is inference's.
    from gdgr_bench.leaderboard.fields import records

    cost = {"env_steps": 10, "wall_s": 0.5, "cpu_s": 0.5}
    phases = {
        name: dict(cost)
        for name in ("init_memory", "adapt_domain", "adapt_goals", "reset_problem", "update_memory")
    }
    phases["inference"] = {"env_steps": 1000, "wall_s": 9.0, "cpu_s": 9.0}
    record = {
        "seed": 0,
        "index": 0,
        "tags": {"observability": 0.5},
        "status": "ok",
        "guess": 0,
        "true_index": 0,
        "goals": ["1x1", "2x2"],
        "final_posterior": [1.0, 0.0],
        "phases": phases,
    }
    (row,) = records({"records": [record]})
    assert (row.adapt_env_steps, row.adapt_seconds) == (50, 2.5)
