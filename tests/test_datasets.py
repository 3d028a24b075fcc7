"""Suites written as files (traces, PDDL archives), and answers from outside scored back."""

from __future__ import annotations

import json
import tarfile

import numpy as np
import pytest
from typer.testing import CliRunner

from gdgr_bench.cli import app
from gdgr_bench.core import Budget
from gdgr_bench.datasets import (
    PredictionsError,
    load_predictions,
    score_predictions,
    write_pddl_dataset,
    write_traces,
)
from gdgr_bench.datasets.pddl import HYPOTHESIS, goal_atoms
from gdgr_bench.datasets.predictions import PREDICTIONS_FORMAT, PREDICTIONS_SCHEMA_PATH
from gdgr_bench.datasets.traces import TRACES_SCHEMA_PATH
from gdgr_bench.harness import evaluate, validate_results
from gdgr_bench.suites import get_suite

TINY = "gdgr/minigrid-tiny-v0"
runner = CliRunner()


def _read(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def _predictions(problems, suite=TINY, name="outside"):
    return {
        "format": PREDICTIONS_FORMAT,
        "suite": {"id": suite, "hash": get_suite(suite).content_hash},
        "actor": get_suite(suite).actor_fingerprint,
        "recognizer": {"name": name},
        "problems": problems,
    }


def _write(path, doc):
    assert _schema_errors(PREDICTIONS_SCHEMA_PATH, doc) == [] or "bad" in path.name
    path.write_text(json.dumps(doc))
    return path


def _schema_errors(schema_path, doc):
    import jsonschema

    schema = json.loads(schema_path.read_text())
    return [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(doc)]


# ---------------------------------------------------------------------- traces
def test_traces_hold_what_the_harness_streams(tmp_path):
    path = write_traces(TINY, [0, 1], tmp_path / "tiny.jsonl", progress=False)
    rows = _read(path)
    suite = get_suite(TINY)
    sequences = [suite.sequence(seed, progress=False) for seed in (0, 1)]
    assert [(r["seed"], r["index"]) for r in rows] == [
        (s.seed, p.index) for s in sequences for p in s.problems
    ]
    for row, (problem, key, _) in zip(rows, [item for s in sequences for item in s], strict=True):
        assert row["suite_hash"] == suite.content_hash
        assert row["actor"] == suite.actor_fingerprint == sequences[0].actor != ""
        assert row["goals"] == list(problem.goal_names)
        assert row["domain"]["id"] == problem.domain.domain_id
        assert row["true_goal"] == key.true_goal.name and row["true_index"] == key.true_index
        assert len(row["observations"]) == len(problem.observations)
        for written, step in zip(row["observations"], problem.observations, strict=True):
            # float32 written as JSON numbers reads back bit for bit
            assert np.array_equal(np.asarray(written["observation"], np.float32), step.observation)
            assert written["action"] == int(step.action) and tuple(written["state"]) == step.state
    assert rows[0]["domain_changed"] and rows[0]["goals_changed"]
    blind = _read(write_traces(TINY, [0], tmp_path / "blind.jsonl", labels=False, progress=False))
    assert not any(k in blind[0] for k in ("true_goal", "true_index", "actor_success"))
    assert all(_schema_errors(TRACES_SCHEMA_PATH, row) == [] for row in rows + blind)


def test_traces_adaptation_flags_are_the_observer_envs(tmp_path):
    # One meaning for the two flags, whether a recognizer reads the env's
    # reset info or a traces file: a stream where domains and goals change.
    import gymnasium as gym

    suite = "gdgr/minigrid-dynamic-v0"
    rows = _read(write_traces(suite, [0], tmp_path / "d.jsonl", progress=False))
    env = gym.make("GDGR-MiniGrid-v0", suite=suite)
    flags = []
    for i in range(len(rows)):
        _, info = env.reset(seed=0) if i == 0 else env.reset()
        flags.append((info["domain_changed"], info["goals_changed"]))
    env.close()
    assert flags == [(r["domain_changed"], r["goals_changed"]) for r in rows]
    assert any(d for d, _ in flags[1:]) and any(g and not d for d, g in flags[1:])


def test_traces_of_continuous_domains_follow_the_schema(tmp_path):
    for suite in ("gdgr/pointmaze-aura-v0", "gdgr/panda-reach-aura-v0"):
        rows = _read(write_traces(suite, [0], tmp_path / "c.jsonl", progress=False))
        assert _schema_errors(TRACES_SCHEMA_PATH, rows[0]) == []
        assert isinstance(rows[0]["observations"][0]["action"], list)  # a force, not an index
        # the float32 observations and forces read back bit for bit (MiniGrid's are whole)
        sequence = get_suite(suite).sequence(seed=0, progress=False)
        for row, (problem, _, _) in zip(rows, sequence, strict=True):
            for written, step in zip(row["observations"], problem.observations, strict=True):
                for name, value in (("observation", step.observation), ("action", step.action)):
                    original = np.asarray(value, dtype=np.float32)
                    back = np.asarray(written[name], dtype=np.float32)
                    assert back.tobytes() == original.tobytes(), (suite, name)


def test_traces_refuse_bad_arguments(tmp_path):
    with pytest.raises(KeyError, match="has no split 'nope'"):
        write_traces(TINY, [0], tmp_path / "x.jsonl", split="nope")
    with pytest.raises(ValueError, match="no seeds"):
        write_traces(TINY, [], tmp_path / "x.jsonl")
    with pytest.raises(ValueError, match=r"seeds must be integers, got \[1.5, True\]"):
        write_traces(TINY, [0, 1.5, True], tmp_path / "x.jsonl")  # not seeds 0, 1, 1
    with pytest.raises(ValueError, match=r"seeds must be integers, got \['2'\]"):
        evaluate("uniform", TINY, seeds=["2"], progress=False)
    with pytest.raises(ValueError, match=r"seeds must be distinct, got \[0, 0\]"):
        write_pddl_dataset(TINY, [0, 0], tmp_path / "x")
    with pytest.raises(ValueError, match="from 0 to 2\\*\\*32 - 1, got \\[-1\\]"):
        write_traces(TINY, [-1], tmp_path / "x.jsonl")
    assert not (tmp_path / "x.jsonl").exists() and not (tmp_path / "x").exists()


# ------------------------------------------------------------------------ PDDL
def test_goal_atoms_read_conjunctions_and_single_atoms():
    assert goal_atoms("(define (problem p) (:goal (at c1x1)))") == ["(at c1x1)"]
    text = "(define (problem p) (:goal (and (at c1x1)\n   (facing east))))"
    assert goal_atoms(text) == ["(at c1x1)", "(facing east)"]
    with pytest.raises(ValueError, match="no \\(:goal"):
        goal_atoms("(define (problem p))")


def test_pddl_archives_are_planning_problems(tmp_path):
    from gdgr_bench.baselines.planner import plan

    index_path = write_pddl_dataset(TINY, [0], tmp_path / "ds", progress=False)
    index = json.loads(index_path.read_text())
    sequence = get_suite(TINY).sequence(0, progress=False)
    assert index["actor"] == sequence.actor and index["package"]["name"] == "gdgr-bench"
    assert [e["index"] for e in index["problems"]] == [p.index for p in sequence.problems]
    for entry, (problem, key, _) in zip(index["problems"], sequence, strict=True):
        with tarfile.open(tmp_path / "ds" / entry["archive"]) as tar:
            files = {m.name: tar.extractfile(m).read().decode() for m in tar.getmembers()}
        assert sorted(files) == [
            "domain.pddl",
            "hyps.dat",
            "obs.dat",
            "real_hyp.dat",
            "template.pddl",
        ]
        hypotheses = files["hyps.dat"].splitlines()
        assert hypotheses == [f"(at c{g.name})" for g in problem.goals]
        assert files["real_hyp.dat"].strip() == hypotheses[key.true_index]
        observed = files["obs.dat"].splitlines()
        assert observed == [problem.domain.pddl_action(s) for s in problem.observations]
        assert {a.split()[0].lstrip("(") for a in observed} <= {
            "move-forward",
            "turn-left",
            "turn-right",
            "bump",
        }
        # What a planning-based recognizer does with the files: put a goal in the template.
        template = files["template.pddl"]
        assert template.count(HYPOTHESIS) == 1
        for hypothesis in hypotheses:
            goal = "\n".join(hypothesis.split(","))
            result = plan(files["domain.pddl"], template.replace(HYPOTHESIS, goal), time_limit=30)
            assert result.solvable
    again = write_pddl_dataset(TINY, [0], tmp_path / "again", progress=False)
    for entry in index["problems"]:  # the same bytes from run to run
        first = (tmp_path / "ds" / entry["archive"]).read_bytes()
        assert (again.parent / entry["archive"]).read_bytes() == first
    blind = json.loads(write_pddl_dataset(TINY, [0], tmp_path / "b", labels=False).read_text())
    with tarfile.open(tmp_path / "b" / blind["problems"][0]["archive"]) as tar:
        assert "real_hyp.dat" not in tar.getnames()
    assert "true_goal" not in blind["problems"][0]


def test_a_replaced_pddl_dataset_leaves_none_of_the_earlier_archives(tmp_path):
    folder = tmp_path / "ds"
    write_pddl_dataset(TINY, [0, 1], folder, progress=False)
    (folder / "notes.txt").write_text("mine")  # not an archive: kept
    blind = json.loads(write_pddl_dataset(TINY, [2], folder, labels=False).read_text())
    held = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.tar.bz2"))
    assert held == sorted(e["archive"] for e in blind["problems"])  # no labelled seed 0 or 1
    assert sorted(p.name for p in folder.iterdir()) == ["index.json", "notes.txt", "seed2"]


def test_pddl_refuses_a_domain_without_a_model_and_writes_nothing(tmp_path):
    with pytest.raises(ValueError, match=r"problem 0: domain pointmaze/.* has no PDDL model"):
        write_pddl_dataset("gdgr/pointmaze-aura-v0", [0], tmp_path / "pm", progress=False)
    assert not (tmp_path / "pm").exists()


# ----------------------------------------------------------------- predictions
def test_replayed_posteriors_score_as_the_run_that_made_them(tmp_path):
    run = evaluate("proximity", TINY, seeds=(0, 1), progress=False)
    problems = [
        {"seed": r["seed"], "index": r["index"], "posteriors": r["posteriors"]} for r in run.records
    ]
    path = _write(tmp_path / "p.json", _predictions(problems, name="proximity-outside"))
    scored = score_predictions(path, out=tmp_path / "scored.json", progress=False)
    assert validate_results(tmp_path / "scored.json") == []
    assert scored.data["recognizer"]["name"] == "proximity-outside"
    for mine, theirs in zip(scored.records, run.records, strict=True):
        assert mine["posteriors"] == theirs["posteriors"] and mine["guesses"] == theirs["guesses"]
    for score in ("accuracy", "f1", "online_accuracy", "log_loss"):
        assert scored.aggregates["overall"][score] == run.aggregates["overall"][score]
    sha = load_predictions(path).sha256
    assert scored.records[0]["artifacts"] == [{"name": "predictions:p.json", "sha256": sha}]
    assert all(
        r["phases"]["adapt_goals"]["env_steps"] == 0
        for r in scored.records
        if "adapt_goals" in r["phases"]
    )


def test_final_answers_replay_uniform_until_the_last_step(tmp_path):
    sequence = get_suite(TINY).sequence(0, progress=False)
    problems = []
    for problem, key, _ in sequence:
        if problem.index % 2:
            problems.append({"seed": 0, "index": problem.index, "goals": [key.true_goal.name]})
        else:
            answer = {g: 0.0 for g in problem.goal_names} | {key.true_goal.name: 1.0}
            problems.append({"seed": 0, "index": problem.index, "posterior": answer})
    scored = score_predictions(_write(tmp_path / "p.json", _predictions(problems)), progress=False)
    assert scored.aggregates["overall"]["accuracy"]["mean"] == 1.0
    for record in scored.records:
        k = len(record["goals"])
        assert record["posteriors"][:-1] == [[1.0 / k] * k] * record["n_observations"]
        assert record["final_posterior"][record["true_index"]] == 1.0


def test_predictions_that_cannot_be_scored_are_refused_with_every_reason(tmp_path):
    sequence = get_suite(TINY).sequence(0, progress=False)
    first, second = sequence.problems[0], sequence.problems[1]
    problems = [
        {"seed": 0, "index": 0, "posterior": [1.0]},  # too short
        {"seed": 0, "index": 1, "goals": ["0x0"]},  # not a candidate
        {"seed": 0, "index": 2},  # no answer
        {"seed": 0, "index": 9, "goals": [first.goal_names[0]]},  # no such problem
        {"seed": 0, "index": 1, "goals": [second.goal_names[0]]},  # answered twice
    ]
    path = _write(tmp_path / "bad.json", _predictions(problems))
    assert _schema_errors(PREDICTIONS_SCHEMA_PATH, _predictions(problems))  # problems[2]
    with pytest.raises(PredictionsError) as caught:
        load_predictions(path)
    assert caught.value.problems == ["problems[4]: seed 0, problem 1 is answered twice"]
    del problems[4]
    with pytest.raises(PredictionsError) as caught:
        load_predictions(_write(path, _predictions(problems)))
    found = "\n".join(caught.value.problems)
    missing = list(range(3, len(sequence)))
    listed = ", ".join(map(str, missing))
    assert (
        f"seed 0: no answer for {len(missing)} of its {len(sequence)} problems ({listed})" in found
    )
    assert f"problems[0].posterior: posterior has length 1, expected {len(first.goals)}" in found
    assert "problems[1].goals: ['0x0'] are not among the problem's" in found
    assert "problems[2]: give exactly one of posterior, goals, posteriors, got none" in found
    assert "problems[3]: seed 0 has no problem 9 in split 'test'" in found
    stale = _predictions(problems) | {"suite": {"id": TINY, "hash": "0" * 16}}
    with pytest.raises(PredictionsError, match="another version of the suite"):
        load_predictions(_write(path, stale))
    huge = _predictions([{"seed": 2**32, "index": 0, "goals": [first.goal_names[0]]}])
    with pytest.raises(PredictionsError, match=r"seed 4294967296 is not an integer from 0 to"):
        load_predictions(_write(path, huge))
    retrained = _predictions(problems) | {"actor": "0123456789abcdef"}
    with pytest.raises(PredictionsError, match="the answers are to other trajectories"):
        load_predictions(_write(path, retrained))
    spaced = _predictions(problems, name="my recognizer")
    with pytest.raises(PredictionsError, match="'my recognizer' is not a plain name"):
        load_predictions(_write(path, spaced))
    impostor = _predictions(problems, name="uniform")  # a floor of every board
    with pytest.raises(PredictionsError, match="'uniform' is a registered recognizer's"):
        load_predictions(_write(path, impostor))
    for split in (["test"], "", False):  # a split is a name; none given is the default
        with pytest.raises(PredictionsError, match=r"split: .* is not a split's name"):
            load_predictions(_write(path, _predictions(problems) | {"split": split}))
    n = len(first.goals)
    for odd in (["0.5"] * n, [True] + [False] * (n - 1), [10**400] + [0] * (n - 1)):
        strings = _predictions([{"seed": 0, "index": 0, "posterior": odd}])
        with pytest.raises(PredictionsError, match=r"problems\[0\]\.posterior: .*not a"):
            load_predictions(_write(path, strings))
    with pytest.raises(PredictionsError, match="not a readable JSON file"):
        load_predictions(tmp_path / "missing.json")
    text = json.dumps(_predictions(problems))  # two answers to one key: which one counts?
    path.write_text(text[:-1] + ', "problems": []}')
    with pytest.raises(PredictionsError, match="duplicate key 'problems'"):
        load_predictions(path)
    path.write_text(text[: len(text) // 2])
    with pytest.raises(PredictionsError, match="not a readable JSON file"):
        load_predictions(path)
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())  # a byte-order mark, as Windows writes
    with pytest.raises(PredictionsError, match="no answer for 1 of its 4") as read:
        load_predictions(path)  # read: what it says is the answers' own faults
    assert "not a readable JSON file" not in str(read.value)


def test_a_changed_or_misaligned_file_is_not_replayed(tmp_path):
    from gdgr_bench.datasets.predictions import PredictionsConfig, PredictionsReplay

    sequence = get_suite(TINY).sequence(0, progress=False)
    problems = [
        {"seed": 0, "index": p.index, "goals": [p.goal_names[0]]} for p in sequence.problems
    ]
    path = _write(tmp_path / "p.json", _predictions(problems))
    with pytest.raises(ValueError, match="has changed since it was scored"):
        PredictionsReplay(PredictionsConfig(file=str(path), sha256="0" * 64))
    replay = PredictionsReplay(PredictionsConfig(file=str(path)), seed=0)
    replay.adapt_goals(tuple(reversed(sequence.problems[0].goals)), Budget())
    with pytest.raises(ValueError, match="problem 0: the answer is over goals"):
        replay.reset_problem()  # answers taken in the wrong order are not replayed


# ------------------------------------------------------------------------- CLI
def test_cli_writes_a_dataset_and_scores_answers_to_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    made = runner.invoke(app, ["dataset", "--suite", TINY, "--seeds", "0", "1", "--out", "t.jsonl"])
    assert made.exit_code == 0, made.output
    assert "wrote t.jsonl" in made.output
    again = runner.invoke(app, ["dataset", "--suite", TINY, "--out", "t.jsonl"])
    assert again.exit_code == 2 and "exists; pass --force" in again.output
    rows = _read(tmp_path / "t.jsonl")
    answers = [{"seed": r["seed"], "index": r["index"], "goals": [r["goals"][-1]]} for r in rows]
    _write(tmp_path / "answers.json", _predictions(answers, name="last-goal"))
    scored = runner.invoke(app, ["score", "answers.json", "--no-progress"])
    assert scored.exit_code == 0, scored.output
    assert "wrote results/gdgr-minigrid-tiny-v0__last-goal.json" in scored.output
    pddl = runner.invoke(app, ["dataset", "--suite", TINY, "--format", "pddl", "--out", "ds"])
    assert pddl.exit_code == 0 and (tmp_path / "ds" / "index.json").exists(), pddl.output
    wrong = runner.invoke(app, ["dataset", "--suite", TINY, "--format", "csv", "--out", "x"])
    assert wrong.exit_code == 2 and "--format must be 'traces' or 'pddl'" in wrong.output
    bad = runner.invoke(app, ["score", "t.jsonl"])
    assert bad.exit_code == 2 and "cannot be scored" in bad.output
    # The reasons reach the terminal whole: rich read "[nan, 1.0]" as a markup tag.
    answers[0] = {"seed": 0, "index": 0, "posterior": [float("nan"), 1.0]}
    (tmp_path / "nan.json").write_text(json.dumps(_predictions(answers, name="nan")))
    said = " ".join(runner.invoke(app, ["score", "nan.json"]).output.split())
    assert "posterior holds NaN or inf: [nan, 1.0]" in said
