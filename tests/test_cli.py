from __future__ import annotations

import json
import os
import sys

import pytest
from typer.testing import CliRunner

from gdgr_bench.cli import app
from gdgr_bench.harness.results import Results

TINY = "gdgr/minigrid-tiny-v0"
runner = CliRunner()


def test_version():
    import gdgr_bench

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output == f"gdgr-bench {gdgr_bench.__version__}\n"


def test_list():
    result = runner.invoke(app, ["list"])
    assert result.exit_code == 0, result.output
    assert TINY in result.output and "proximity" in result.output and "minigrid" in result.output


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    files = {}
    for name, extra in (
        ("uniform", []),
        ("proximity", ["--config", "temperature=0.5"]),
        ("oracle", []),
    ):
        out = d / f"{name}.json"
        result = runner.invoke(
            app,
            [
                "run",
                "--suite",
                TINY,
                "--recognizer",
                name,
                "--seeds",
                "0",
                "1",
                "--out",
                str(out),
                "--no-progress",
                *extra,
            ],
        )
        assert result.exit_code == 0, result.output
        files[name] = out
    return files


def test_run_writes_results_and_report(runs):
    data = json.loads(runs["proximity"].read_text())
    assert data["seeds"] == [0, 1]
    assert data["recognizer"]["config"] == {"temperature": 0.5}
    result = runner.invoke(app, ["report", *map(str, runs.values())])
    assert result.exit_code == 0, result.output
    assert "uniform (floor)" in result.output and "oracle (ceiling" in result.output
    assert "obs" in result.output or "observability" in result.output
    # each score as mean [low, high], the interval's own bounds (a basic
    # bootstrap's are not symmetric about the mean)
    overall = json.loads(runs["oracle"].read_text())["aggregates"]["overall"]["accuracy"]
    bounds = f"[{overall['low']:.2f}, {overall['high']:.2f}]"
    assert f"Acc {overall['mean']:.2f} {bounds}" in result.output.replace("\n", " ")


def test_validate_ok_and_tampered(runs, tmp_path):
    assert runner.invoke(app, ["validate", str(runs["uniform"])]).exit_code == 0
    data = json.loads(runs["uniform"].read_text())
    data["aggregates"]["overall"]["accuracy"]["mean"] = 1.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    result = runner.invoke(app, ["validate", str(bad)])
    assert result.exit_code == 1
    assert "aggregates.overall.accuracy.mean" in result.output


def test_plot(runs, tmp_path):
    result = runner.invoke(app, ["plot", *map(str, runs.values()), "--out", str(tmp_path / "fig")])
    assert result.exit_code == 0, result.output
    pngs = sorted(p.name for p in (tmp_path / "fig").glob("*.png"))
    assert pngs == ["f1_vs_adaptation_cost.png", "f1_vs_observability.png", "online_accuracy.png"]


def test_an_output_that_cannot_be_written_is_named_before_any_work(runs, tmp_path):
    # A file where a folder must go: each command says so at once, without a
    # traceback, and writes nothing.
    blocker = tmp_path / "taken"
    blocker.write_text("not a folder\n")
    files = [str(runs["uniform"])]
    for args, what in [
        (["plot", *files, "--out", str(blocker)], "the figures"),
        (["merge", *files, "--out", str(blocker / "m.json")], "the merged file"),
        (["compare", *files, *files, "--plot", str(blocker / "f.png")], "the forest plot"),
        (
            ["run", "--suite", TINY, "--recognizer", "uniform", "--no-progress"]
            + ["--out", str(blocker / "sub" / "r.json")],
            "the results file",
        ),
    ]:
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        said = " ".join(result.output.split())  # rich wraps the line
        assert f"{blocker} is a file, not a folder for {what}" in said
        assert "Traceback" not in said
    assert blocker.read_text() == "not a folder\n"


def test_a_command_that_fails_leaves_no_folder_it_made(runs, tmp_path):
    # The output folder is made before the work (so a bad path fails at
    # once); a failure after that takes back the folders it made, and only those.
    kept = tmp_path / "kept"
    kept.mkdir()
    for args in [
        ["run", "--suite", "gdgr/nope-v0", "--recognizer", "uniform", "--no-progress"]
        + ["--out", str(kept / "a" / "b" / "r.json")],
        ["dataset", "--suite", "gdgr/pointmaze-aura-v0", "--format", "pddl", "--no-progress"]
        + ["--out", str(kept / "pm")],
        ["merge", str(runs["uniform"]), str(runs["uniform"]), "--out", str(kept / "m" / "m.json")],
    ]:
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        assert list(kept.iterdir()) == [], args


def test_a_folder_given_as_a_results_file_is_named(runs, tmp_path):
    from gdgr_bench.leaderboard.checks import SubmissionError
    from gdgr_bench.leaderboard.store import read_submission

    for args in (["report", str(tmp_path)], ["compare", str(tmp_path), str(runs["uniform"])]):
        result = runner.invoke(app, args)
        said = " ".join(result.output.split())  # rich wraps the line
        assert result.exit_code == 2, said
        assert f"cannot read results file {tmp_path}: Is a directory" in said
    result = runner.invoke(app, ["validate", str(tmp_path)])
    assert result.exit_code == 1 and "Is a directory" in " ".join(result.output.split())
    with pytest.raises(SubmissionError, match="cannot read file: Is a directory"):
        read_submission(tmp_path)


def test_show_prints_a_suites_problems_and_the_answers_only_on_request():
    from gdgr_bench.suites import get_suite

    problems = get_suite(TINY).spec.splits["test"]
    result = runner.invoke(app, ["show", TINY], terminal_width=200)
    assert result.exit_code == 0, result.output
    assert get_suite(TINY).content_hash in result.output
    for problem in problems:
        assert " ".join(problem.goals) in result.output
    assert "true goal" not in result.output
    answers = runner.invoke(app, ["show", TINY, "--answers"], terminal_width=200)
    assert "true goal" in answers.output
    refused = runner.invoke(app, ["show", TINY, "--split", "train"])
    assert refused.exit_code == 2 and "has no split 'train'" in refused.output


def test_a_run_resumed_from_other_code_warns_in_the_clis_own_words(runs, tmp_path):
    from gdgr_bench.harness import journal_path
    from gdgr_bench.harness.evaluate import run_key_of
    from gdgr_bench.harness.results import Results

    finished = Results.load(runs["uniform"])
    out = tmp_path / "r.json"
    package = {**finished.data["package"], "git_revision": "1" * 40}
    header = {"type": "header", "run_key": run_key_of(finished), "package": package}
    journal_path(out).write_text(json.dumps(header) + "\n")
    args = ["run", "--suite", TINY, "--recognizer", "uniform", "--seeds", "0", "1"]
    result = runner.invoke(app, [*args, "--out", str(out), "--resume", "--no-progress"])
    assert result.exit_code == 0, result.output
    said = " ".join(result.output.split())
    assert "warning: the checkout changed since this run started (from 111111111111" in said
    assert "CheckoutChangedWarning" not in said  # not Python's file-and-line display


def test_demo_refuses_a_bad_recognizer_or_seed_before_any_env_starts():
    result = runner.invoke(app, ["demo", "--recognizer", "nope"])
    assert result.exit_code == 2 and "unknown recognizer 'nope'" in result.output
    result = runner.invoke(app, ["demo", "--seed", "-1"])
    assert result.exit_code == 2 and "--seed must be an integer from 0" in result.output


def test_export_writes_one_row_a_problem_that_the_aggregates_agree_with(runs, tmp_path):
    import csv

    out = tmp_path / "problems.csv"
    files = [str(runs["uniform"]), str(runs["oracle"])]
    result = runner.invoke(app, ["export", *files, "--out", str(out)])
    assert result.exit_code == 0, result.output
    with out.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    docs = [json.loads(runs[name].read_text()) for name in ("uniform", "oracle")]
    assert len(rows) == sum(len(d["records"]) for d in docs) and "wrote" in result.output
    for doc in docs:
        mine = [r for r in rows if r["recognizer"] == doc["recognizer"]["name"]]
        accuracy = sum(int(r["correct"]) for r in mine) / len(mine)
        assert accuracy == pytest.approx(doc["aggregates"]["overall"]["accuracy"]["mean"])
        assert {r["tag_observability"] for r in mine} == {"0.3", "1"}  # tags as recorded
        assert all(r["suite"] == TINY and r["adapt_goals_env_steps"] != "" for r in mine)
    for row in rows:  # right at the end, and from converged_at on
        assert (row["converged_at"] == "") == (row["correct"] == "0")
        # the guess is one of the goals ranked first; uniform ties them all
        assert row["true_in_top"] == "1" or row["correct"] == "0"
    assert all(
        r["top_goals"] == str(len(r["goals"].split("|")))
        for r in rows
        if r["recognizer"] == "uniform"
    )
    refused = runner.invoke(app, ["export", *files, "--out", str(out)])
    assert refused.exit_code == 2 and "--force" in refused.output


def test_top_goals_are_the_goals_ranked_first_ties_included():
    from gdgr_bench.harness.export import top_goals

    assert top_goals([0.2, 0.5, 0.3]) == [1]
    assert top_goals([0.4, 0.2, 0.4]) == [0, 2]


def test_converged_at_is_the_share_seen_when_the_guess_turned_right_for_good():
    from gdgr_bench.harness.export import converged_at

    # guesses[j] is the guess after j of the observations
    assert converged_at([0, 1, 1, 0, 1, 1], true_index=1) == pytest.approx(4 / 5)
    assert converged_at([1, 1, 1], true_index=1) == 0.0  # right before the first
    assert converged_at([0, 0, 1], true_index=1) == 1.0  # right after the last only
    assert converged_at([1], true_index=1) == 0.0  # no observation
    assert converged_at([1, 0], true_index=1) is None
    assert converged_at([], true_index=0) is None


def test_export_scores_a_failed_problem_as_the_aggregates_do(runs):
    from gdgr_bench.harness.export import table_rows

    doc = json.loads(runs["oracle"].read_text())
    record = next(r for r in doc["records"] if r["guesses"][0] == r["true_index"])
    # It failed after its first guess, which was right: not right at the end.
    record.update(
        status="failed",
        guess=None,
        final_posterior=None,
        failure={"phase": "inference", "kind": "exception", "message": "boom"},
    )
    record["guesses"], record["posteriors"] = record["guesses"][:1], record["posteriors"][:1]
    _, rows = table_rows([doc])
    (row,) = [r for r in rows if (r["seed"], r["index"]) == (record["seed"], record["index"])]
    assert (row["correct"], row["converged_at"], row["status"]) == (0, "", "failed")
    assert row["online_accuracy"] == 0.0  # its right first guess earns a crash nothing


def test_continuous_goal_suite_reports_and_plots_accuracy(tmp_path):
    """PandaReach's headline score is accuracy (as on the leaderboard); noise gets a figure."""
    from pathlib import Path

    shipped = sorted(
        (Path(__file__).parent.parent / "leaderboard" / "submissions").glob(
            "gdgr-panda-reach-aura-v0__*.json"
        )
    )
    assert shipped, "the reference PandaReach submissions are missing"
    files = [str(p) for p in shipped[:2]]
    result = runner.invoke(app, ["report", *files], terminal_width=200)
    assert result.exit_code == 0, result.output
    assert "accuracy and macro F1" in result.output
    cells = [line for line in result.output.splitlines() if "Acc " in line or "F1 " in line]
    assert "Acc " in cells[0] and "F1 " not in cells[0]  # accuracy leads each cell
    result = runner.invoke(app, ["plot", *files, "--out", str(tmp_path / "fig")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "fig" / "f1_vs_noise.png").is_file()


def test_bad_inputs(tmp_path):
    result = runner.invoke(
        app,
        [
            "run",
            "--suite",
            TINY,
            "--recognizer",
            "proximty",
            "--out",
            str(tmp_path / "x.json"),
            "--no-progress",
        ],
    )
    assert result.exit_code == 2 and "Did you mean 'proximity'" in result.output
    result = runner.invoke(
        app,
        [
            "run",
            "--suite",
            "gdgr/minigrid-tiny",
            "--recognizer",
            "uniform",
            "--out",
            str(tmp_path / "x.json"),
            "--no-progress",
        ],
    )
    assert result.exit_code == 2 and "gdgr/minigrid-tiny-v0" in result.output
    result = runner.invoke(
        app,
        [
            "run",
            "--suite",
            TINY,
            "--recognizer",
            "uniform",
            "--out",
            str(tmp_path / "x.json"),
            "--no-progress",
            "stray",
        ],
    )
    assert result.exit_code == 2 and "stray" in result.output
    result = runner.invoke(app, ["report", str(tmp_path / "missing.json")])
    assert result.exit_code == 2


def test_leaderboard_subapp_is_registered():
    result = runner.invoke(app, ["leaderboard", "--help"])
    assert result.exit_code == 0


def test_demo_streams_one_problem_per_domain(tmp_path):
    result = runner.invoke(app, ["demo", "--pictures", str(tmp_path / "pics")])
    assert result.exit_code == 0, result.output
    for env_id in ("GDGR-MiniGrid-v0", "GDGR-PointMaze-v0", "GDGR-PandaReach-v0"):
        assert env_id in result.output
        # One picture at the reset and one after each guess.
        guesses = result.output.split(env_id, 1)[1].split("true goal", 1)[0].count(" guesses ")
        assert len(list((tmp_path / "pics").glob(f"{env_id}_*.png"))) == guesses + 1
    assert result.output.count("true goal") == 3 and "proximity guesses" in result.output


def test_evaluate_takes_the_training_preset_on_request(tmp_path):
    from gdgr_bench.harness import PresetWarning, evaluate
    from gdgr_bench.recognizers import training_preset

    preset = training_preset("draco", "minigrid")
    assert preset["exploring_starts"] == 1.0
    results = evaluate(
        "draco", TINY, preset=True, config_overrides={"memory": "shipped"}, progress=False
    )
    config = results.data["recognizer"]["config"]
    assert config["exploring_starts"] == 1.0 and config["memory"] == "shipped"
    assert config["iterations"] == preset["iterations"]
    # Without it, a recognizer that has a preset and no overrides is warned about.
    with pytest.warns(PresetWarning, match="preset=True"), pytest.raises(ValueError, match="seeds"):
        evaluate("draco", TINY, seeds=())
    with pytest.raises(ValueError, match="registry name"):
        evaluate(lambda: None, TINY, preset=True)
    assert training_preset("graql", "minigrid") == {}


def test_run_starts_from_the_family_training_preset():
    from gdgr_bench.baselines.deep_common import training_preset

    from gdgr_bench.cli import preset_overrides

    pointmaze = preset_overrides("draco", "gdgr/pointmaze-aura-v0")
    assert pointmaze == training_preset("draco", "pointmaze")
    assert pointmaze["reward_shaping"] > 0  # a cold PointMaze run learns nothing without it
    assert preset_overrides("draco", "gdgr/pointmaze-dynamic-v0") == pointmaze
    assert preset_overrides("proximity", TINY) == {}
    with pytest.raises(KeyError):
        preset_overrides("draco", "gdgr/no-such-suite-v0")


def test_run_starts_from_the_preset_and_no_preset_from_the_config_defaults(tmp_path):
    from gdgr_bench.baselines.draco import DracoConfig

    from gdgr_bench.recognizers import training_preset

    preset = training_preset("draco", "minigrid")
    assert preset["exploring_starts"] != DracoConfig().exploring_starts
    configs = {}
    for flag in ("--preset", "--no-preset"):
        out = tmp_path / f"{flag}.json"
        command = ["run", "--recognizer", "draco", "--suite", TINY, "--memory", "shipped"]
        result = runner.invoke(app, [*command, flag, "--out", str(out), "--no-progress"])
        assert result.exit_code == 0, result.output
        configs[flag] = json.loads(out.read_text())["recognizer"]["config"]
    assert configs["--preset"]["exploring_starts"] == preset["exploring_starts"]
    assert configs["--preset"]["iterations"] == preset["iterations"]
    assert configs["--no-preset"]["exploring_starts"] == DracoConfig().exploring_starts
    assert configs["--no-preset"]["iterations"] == DracoConfig().iterations


def test_report_by_domain_splits_a_stream_by_domain():
    """``report --by-domain``: a row per (domain, observability), labelled, scored from records."""
    from pathlib import Path

    from gdgr_bench.harness.aggregates import domain_scores
    from gdgr_bench.harness.results import Results

    submissions = Path(__file__).parent.parent / "leaderboard" / "submissions"
    shipped = sorted(submissions.glob("gdgr-pointmaze-dynamic-v0__oracle__*.json"))
    assert shipped, "the reference PointMaze GDGR submissions are missing"
    path = shipped[0]
    result = runner.invoke(app, ["report", "--by-domain", str(path)], terminal_width=220)
    assert result.exit_code == 0, result.output
    assert "gdgr/pointmaze-dynamic-v0 [test] per domain" in result.output
    for label in ("four-rooms-11x11 (pointmaze/c60491ae57)", "8x8 maze", "9x9 maze"):
        assert label in result.output
    records = Results(json.loads(path.read_text())).records
    parts = domain_scores(records)
    assert sum(block["n"] for block in parts.values()) == len(records)
    assert [k[0] for k in parts][0] == records[0]["domain_id"]  # stream order
    for (domain_id, obs), block in parts.items():
        rows = [
            r
            for r in records
            if r["domain_id"] == domain_id and str(r["tags"]["observability"]) == obs
        ]
        hits = [r["guess"] == r["true_index"] for r in rows]
        assert block["n"] == len(rows)
        assert block["accuracy"]["mean"] == pytest.approx(sum(hits) / len(hits))


def test_domain_labels_read_the_suite_and_fall_back_to_ids():
    from gdgr_bench.harness.report import domain_labels

    labels = domain_labels("gdgr/minigrid-dynamic-v0")
    assert "9x9, lava 3x5 6x1 6x3 7x4" in labels.values()
    assert all(key.startswith("minigrid/") for key in labels)
    assert domain_labels("gdgr/no-such-suite-v0") == {}  # a user's own suite: ids shown


def test_repeated_seeds_all_count_and_the_checker_counts_what_it_played(tmp_path):
    out = tmp_path / "r.json"
    args = ["run", "--suite", TINY, "--recognizer", "uniform", "--no-progress"]
    result = runner.invoke(app, [*args, "--seeds", "0", "--seeds", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["seeds"] == [0, 1]
    result = runner.invoke(app, ["check-recognizer", "uniform", "--problems", "100"])
    assert result.exit_code == 0 and f"on 4 problems of {TINY}" in result.output


def test_runs_of_one_name_are_told_apart(runs, tmp_path):
    from gdgr_bench.harness import load_results
    from gdgr_bench.harness.report import run_labels

    base = load_results(runs["uniform"])
    other = json.loads(json.dumps(base))
    other["recognizer"]["config_overrides"] = {"x": "1"}
    labels = run_labels([Results(base), Results(other), Results(base)])
    assert labels == ["uniform (floor) #1", "uniform (floor) [x=1]", "uniform (floor) #2"]
    out = tmp_path / "t.csv"
    assert runner.invoke(app, ["export", str(runs["proximity"]), "--out", str(out)]).exit_code == 0
    header, first = out.read_text().splitlines()[:2]
    assert header.startswith("recognizer,config_overrides,privileged,")
    assert first.startswith('proximity,"{""temperature"": ""0.5""}",0,')


def test_run_says_why_problems_failed(tmp_path):
    out = tmp_path / "faulty.json"
    result = runner.invoke(
        app,
        ["run", "--suite", TINY, "--recognizer", "test_harness:FaultyRecognizer"]
        + ["--config", "faults=ok,raise", "--out", str(out), "--no-progress"],
    )
    assert result.exit_code == 0, result.output
    records = json.loads(out.read_text())["records"]
    failed = sum(bool(r["failure"]) for r in records)
    assert 0 < failed < len(records)
    assert f"warning: {failed} of {len(records)} problems failed" in result.output
    assert f"{failed} x inference (exception)" in result.output
    assert "RuntimeError: boom in observe" in result.output
    # Every problem failed: the file is written, and the exit code says so.
    every = ["--config", "faults=raise", "--out", str(out), "--no-progress", "--force"]
    result = runner.invoke(
        app, ["run", "--suite", TINY, "--recognizer", "test_harness:FaultyRecognizer", *every]
    )
    assert result.exit_code == 1 and "error: every problem failed" in result.output
    assert all(r["failure"] for r in json.loads(out.read_text())["records"])


def test_a_nested_override_changes_only_the_preset_fields_it_names():
    from gdgr_bench.baselines.trpo import TRPOConfig

    from gdgr_bench.recognizers import over_preset, training_preset

    preset = training_preset("draco", "minigrid")
    for value in ('{"batch_episodes": 20}', {"batch_episodes": 20}):
        merged = over_preset(preset, {"trpo": value, "iterations": "5"})
        trpo = merged["trpo"]
        assert trpo.batch_episodes == 20
        assert (trpo.gamma, trpo.entropy_coeff) == (preset["trpo"].gamma, 0.2)
        assert merged["iterations"] == "5" and merged["exploring_starts"] == 1.0
    assert over_preset(preset, {"trpo": TRPOConfig()})["trpo"] == TRPOConfig()
    assert preset["trpo"].batch_episodes == 40  # the preset itself is untouched
    with pytest.raises(ValueError, match="'trpo' expects a JSON object"):
        over_preset(preset, {"trpo": "batch_episodes=20"})


#: The README's Protocol class, filled in: class attributes and no ``__init__``.
_MINIMAL_RECOGNIZER = """
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MyConfig:
    first_weight: float = 1.0


class MyRecognizer:
    name = "mine"
    view = "observation"
    config = MyConfig()

    def adapt_domain(self, domain, budget): ...
    def adapt_goals(self, goals, budget):
        self.n = len(goals)
    def reset_problem(self): ...
    def observe(self, step): ...
    def posterior(self):
        return np.full(self.n, 1.0 / self.n)
    def update_memory(self, outcome): ...


SEEDS = []


class Seeded(MyRecognizer):
    def __init__(self, seed=0):
        SEEDS.append(seed)
"""


def test_the_readme_minimal_recognizer_runs_everywhere(tmp_path, monkeypatch):
    # The checker, evaluate() and the CLI build a user's class the same way
    # (recognizers.construct): one with no __init__ used to pass the first two
    # and crash the third (TypeError: MyRecognizer() takes no arguments).
    # A module name of its own, dropped afterwards: a cached "my_recognizer"
    # would shadow the one another test writes.
    (tmp_path / "readme_recognizer.py").write_text(_MINIMAL_RECOGNIZER, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        _run_the_readme_recognizer(tmp_path)
    finally:
        sys.modules.pop("readme_recognizer", None)


def _run_the_readme_recognizer(tmp_path):
    from gdgr_bench.harness import evaluate
    from gdgr_bench.recognizers import check_recognizer
    from gdgr_bench.registry import load_target

    minimal = load_target("readme_recognizer:MyRecognizer")
    check_recognizer(minimal, TINY, max_problems=1)
    out = tmp_path / "mine.json"
    args = ["run", "--suite", TINY, "--recognizer", "readme_recognizer:MyRecognizer"]
    result = runner.invoke(app, [*args, "--out", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["recognizer"]["name"] == "mine"
    # Without a config parameter, --config cannot reach the class: say so.
    bad = ["--out", str(tmp_path / "x.json"), "--no-progress", "--config", "first_weight=3"]
    result = runner.invoke(app, [*args, *bad])
    assert result.exit_code == 2, result.output
    assert "takes no 'config' argument" in result.output
    # A class that takes a seed gets each sequence's seed, as registry ones do.
    seeded = load_target("readme_recognizer:Seeded")
    evaluate(seeded, TINY, seeds=(0, 3), progress=False)
    assert sorted(set(load_target("readme_recognizer:SEEDS"))) == [0, 3]


def test_training_preset_refuses_misspelt_names():
    from gdgr_bench.recognizers import training_preset

    with pytest.raises(KeyError, match="Did you mean 'pointmaze'"):
        training_preset("gc-aura", "pointmaz")
    with pytest.raises(KeyError, match="Did you mean 'gc-aura'"):
        training_preset("gcaura", "pointmaze")
    assert training_preset("mypkg.mod:Mine", "pointmaze") == {}


def test_bad_seeds_and_non_results_files_get_clear_errors(tmp_path):
    base = ["run", "--suite", TINY, "--recognizer", "uniform", "--no-progress"]
    base += ["--out", str(tmp_path / "x.json")]
    for seeds, message in (
        (["--seeds="], "--seeds was given no seed"),
        (["--seeds=-1"], "seeds must be integers from 0 to 2**32 - 1, got [-1]"),
        (["--seeds", str(2**70)], "seeds must be integers from 0 to 2**32 - 1"),
        (["--seeds", "0", "a"], "--seeds takes integers, got 'a'"),
    ):
        result = runner.invoke(app, [*base, *seeds])
        assert result.exit_code == 2 and message in result.output, (seeds, result.output)
    assert not (tmp_path / "x.json").exists()
    stray = tmp_path / "stray.json"
    stray.write_text('{"a": 1}')
    for command in (["plot", str(stray), "--out", str(tmp_path / "fig")], ["report", str(stray)]):
        result = runner.invoke(app, command)
        assert result.exit_code == 2, result.output
        output = " ".join(result.output.split())
        assert "is not a valid results file: (file): lacks format" in output
        assert "gdgr-bench validate" in output


def test_read_only_commands_refuse_a_file_its_records_contradict(runs, tmp_path):
    data = json.loads(runs["uniform"].read_text())
    data["records"][0]["guess"] = len(data["records"][0]["goals"]) + 3  # was an IndexError
    bad_guess = tmp_path / "guess.json"
    bad_guess.write_text(json.dumps(data))
    data = json.loads(runs["uniform"].read_text())
    data["aggregates"]["overall"]["accuracy"]["mean"] /= 2  # was shown as is
    halved = tmp_path / "halved.json"
    halved.write_text(json.dumps(data))
    for path, fault in ((bad_guess, "records[0].guess"), (halved, "accuracy.mean")):
        for command in (
            ["report", str(path)],
            ["plot", str(path), "--out", str(tmp_path / "fig")],
            ["compare", str(runs["proximity"]), str(path)],
        ):
            result = runner.invoke(app, command)
            assert result.exit_code == 2, (command, result.output)
            assert fault in " ".join(result.output.split()), (command, result.output)
    journal = tmp_path / "r.json.journal.jsonl"
    journal.write_text('{"type": "header"}\n')
    result = runner.invoke(app, ["report", str(journal)])
    assert result.exit_code == 2 and "--resume" in result.output


def test_run_replaces_another_runs_file_only_with_force(runs, tmp_path):
    out = tmp_path / "u.json"
    out.write_bytes(runs["uniform"].read_bytes())
    args = ["run", "--suite", TINY, "--recognizer", "proximity", "--out", str(out)]
    result = runner.invoke(app, [*args, "--seeds", "0", "1", "--no-progress"])
    assert result.exit_code == 2 and "--force" in result.output, result.output
    assert out.read_bytes() == runs["uniform"].read_bytes()
    result = runner.invoke(app, [*args, "--seeds", "0", "1", "--no-progress", "--force"])
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["recognizer"]["name"] == "proximity"


def test_check_recognizer_passes_a_floor_and_fails_a_broken_one_naming_why(tmp_path, monkeypatch):
    result = runner.invoke(app, ["check-recognizer", "proximity", "--problems", "2"])
    assert result.exit_code == 0 and "passes check_recognizer" in result.output
    (tmp_path / "lopsided.py").write_text(
        "import numpy as np\n"
        "from gdgr_bench.recognizers.floors import UniformRecognizer\n"
        "class Lopsided(UniformRecognizer):\n"
        "    def posterior(self):\n"
        "        return np.full(len(self._posterior), 0.9)\n"
    )
    monkeypatch.chdir(tmp_path)  # a file of the working directory, as the README says
    result = runner.invoke(app, ["check-recognizer", "lopsided:Lopsided", "--problems", "1"])
    assert result.exit_code == 1 and "sums to" in " ".join(result.output.split())
    result = runner.invoke(app, ["check-recognizer", "nope"])
    assert result.exit_code == 2 and "unknown recognizer 'nope'" in result.output
    for args, why in (
        (["./lopsided.py:Lopsided"], "('lopsided:Lopsided' for ./lopsided.py)"),
        (["proximity", "--problems", "0"], "max_problems must be an integer of at least 1"),
        (["proximity", "--seed", "-1"], "seeds must be integers from 0"),
    ):
        result = runner.invoke(app, ["check-recognizer", *args])
        assert result.exit_code == 2 and why in " ".join(result.output.split()), result.output
    result = runner.invoke(app, ["check-domain", "minigrid", "--seed", "-1"])
    assert result.exit_code == 2 and "seeds must be integers from 0" in result.output


def test_a_results_file_is_readable_as_the_files_beside_it(tmp_path):
    out = tmp_path / "r.json"
    result = runner.invoke(
        app, ["run", "--recognizer", "uniform", "--suite", TINY, "--out", str(out), "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~mask  # mkstemp alone made it 0600


def test_report_tables_a_split_apart_and_plot_refuses_several_suites(runs, tmp_path):
    from gdgr_bench.harness import evaluate

    stream = "gdgr/minigrid-dynamic-v0"
    files = []
    for split in ("test", "train"):
        files.append(tmp_path / f"{split}.json")
        evaluate("uniform", stream, split=split, out=files[-1], progress=False)
    said = " ".join(runner.invoke(app, ["report", *map(str, files)]).output.split())
    assert f"{stream} [test]:" in said and f"{stream} [train]:" in said
    result = runner.invoke(
        app, ["plot", str(files[0]), str(runs["uniform"]), "--out", str(tmp_path / "fig")]
    )
    assert result.exit_code == 2 and "plot each suite's files" in " ".join(result.output.split())
    assert not (tmp_path / "fig").exists()
