"""``gdgr-bench compare``: paired differences of two results files on their shared problems."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from gdgr_bench.cli import app
from gdgr_bench.harness import evaluate
from gdgr_bench.harness.compare import compare_results, parse_condition, render_comparison

TINY = "gdgr/minigrid-tiny-v0"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("compare")
    out = {}
    for name, seeds in (("proximity", (0, 1, 2)), ("oracle", (0, 1, 2)), ("uniform", (2, 3))):
        out[name] = folder / f"{name}.json"
        evaluate(name, TINY, seeds=seeds, out=out[name], progress=False)
    return out


def _accuracy(records, seeds=None):
    chosen = [r for r in records if seeds is None or r["seed"] in seeds]
    return np.mean([r["guess"] == r["true_index"] for r in chosen])


def test_the_difference_is_of_the_shared_problems_and_paired(files):
    comparison = compare_results(files["proximity"], files["oracle"])
    overall = comparison.rows[0]
    assert overall.cell == "all"
    prox = json.loads(files["proximity"].read_text())["records"]
    oracle = json.loads(files["oracle"].read_text())["records"]
    acc = overall.scores["accuracy"]
    assert acc.a == pytest.approx(_accuracy(prox)) and acc.b == pytest.approx(_accuracy(oracle))
    assert acc.mean == pytest.approx(acc.a - acc.b)
    assert acc.low <= acc.mean <= acc.high
    assert sum(row.n for row in comparison.rows[1:]) == overall.n == len(prox)
    assert "f1" in overall.scores  # a grid suite: its goals recur, so macro F1 is read too
    # Same inputs, same figures: the replicate RNG is seeded.
    assert compare_results(files["proximity"], files["oracle"]).rows == comparison.rows


def test_a_file_against_itself_differs_by_nothing(files):
    comparison = compare_results(files["proximity"], files["proximity"], resample="seeds")
    for row in comparison.rows:
        for d in row.scores.values():
            assert (d.mean, d.low, d.high) == (0.0, 0.0, 0.0)
            assert d.verdict(0.0) == "yes"


def test_only_the_problems_both_hold_and_meet_the_conditions_count(files):
    comparison = compare_results(files["proximity"], files["uniform"])
    assert [s.seed for s in comparison.seeds] == [2]
    prox = json.loads(files["proximity"].read_text())["records"]
    uniform = json.loads(files["uniform"].read_text())["records"]
    per_seed = sum(r["seed"] == 2 for r in prox)
    assert comparison.rows[0].n == per_seed
    assert comparison.left_out == {
        "only in A": len(prox) - per_seed,
        "only in B": len(uniform) - per_seed,
    }
    acc = comparison.rows[0].scores["accuracy"]
    assert acc.a == pytest.approx(_accuracy(prox, {2}))

    observabilities = sorted({float(r["tags"]["observability"]) for r in prox})
    low = observabilities[0]
    filtered = compare_results(files["proximity"], files["oracle"], where=[f"obs<={low}"])
    assert filtered.rows[0].n == sum(float(r["tags"]["observability"]) <= low for r in prox)
    assert filtered.left_out["not meeting the conditions"] == len(prox) - filtered.rows[0].n
    text = render_comparison(filtered, within=0.05, by_seed=True)
    assert f"where obs<={low}" in text and "accuracy per seed" in text and "[test]" in text


def test_whole_seeds_of_other_sizes_resample_as_one_replicate_at_a_time(files):
    from gdgr_bench.harness import metrics as M
    from gdgr_bench.harness.compare import _interval, _pair_records, _Pairs
    from gdgr_bench.harness.results import Results

    a, b = Results.of(files["proximity"]), Results.of(files["oracle"])
    first, second, _ = _pair_records(a, b)
    keep = [i for i, r in enumerate(first) if r["seed"] != 1 or r["index"] % 3]  # seed 1 smaller
    pairs = _Pairs([first[i] for i in keep], [second[i] for i in keep])
    rows = np.arange(len(keep))
    assert len({int(np.sum(pairs.seed == s)) for s in (0, 1, 2)}) == 2
    batched = _interval(pairs, rows, "seeds", n_boot=200, seed=4, confidence=0.9)
    blocks = [rows[pairs.seed == s] for s in np.unique(pairs.seed)]
    one_at_a_time = M.stratified_bootstrap_ci(
        lambda picked: pairs.scores(np.concatenate([blocks[j] for j in picked])),
        np.zeros(len(blocks), dtype=np.int64),
        n_boot=200,
        seed=4,
        confidence=0.9,
        method="basic",
    )
    for x, y in zip(batched, one_at_a_time, strict=True):
        assert np.array_equal(x, y)


def test_a_margin_is_read_against_the_whole_interval():
    from gdgr_bench.harness.compare import Difference

    assert Difference(0.9, 0.92, -0.02, -0.04, -0.01).verdict(0.05) == "yes"
    assert Difference(0.8, 0.9, -0.10, -0.14, -0.07).verdict(0.05) == "no"
    assert Difference(0.85, 0.9, -0.05, -0.06, -0.04).verdict(0.05) == "undecided"


def test_bad_input_is_named(files, tmp_path):
    with pytest.raises(ValueError, match="'speed'"):
        parse_condition("speed<1")
    with pytest.raises(ValueError, match="not 'tag OP value'"):
        parse_condition("noise")
    with pytest.raises(ValueError, match="not a number"):
        parse_condition("noise<high")
    with pytest.raises(ValueError, match="compares noise, a number, with 'O.5'"):
        parse_condition("noise!=O.5")  # a typo that kept every problem
    assert parse_condition("episode!=2-0")({"tags": {"episode": "1-0"}})  # text tags compare
    other = json.loads(files["uniform"].read_text())
    other["suite"]["id"] = "gdgr/minigrid-aura-v0"
    with pytest.raises(ValueError, match="other suites"):
        compare_results(files["uniform"], other)
    other_actor = json.loads(files["uniform"].read_text())
    other_actor["suite"]["actor"] = "another-actor"
    with pytest.raises(ValueError, match="observed other actors: '[0-9a-f]{16}' and 'another"):
        compare_results(files["uniform"], other_actor)
    del other_actor["suite"]["actor"]  # older files do not record it: compared as before
    assert compare_results(files["uniform"], other_actor) is not None
    disjoint = json.loads(files["uniform"].read_text())
    for record in disjoint["records"]:
        record["seed"] += 100
    disjoint["seeds"] = [seed + 100 for seed in disjoint["seeds"]]
    with pytest.raises(ValueError, match="share no problem"):
        compare_results(files["uniform"], disjoint)
    with pytest.raises(ValueError, match="no shared problem meets noise>5"):
        compare_results(files["proximity"], files["oracle"], where=["noise>5"])
    with pytest.raises(ValueError, match="resample"):
        compare_results(files["proximity"], files["oracle"], resample="goals")  # type: ignore[arg-type]


def test_the_cli_prints_the_table_and_names_a_bad_file(files, tmp_path):
    runner = CliRunner()
    args = ["compare", str(files["proximity"]), str(files["oracle"]), "--within", "0.1"]
    figure = tmp_path / "figs" / "gap.png"
    result = runner.invoke(app, [*args, "--where", "goals=2", "--by-seed", "--plot", str(figure)])
    assert result.exit_code == 0, result.output
    assert "A = proximity, B = oracle" in result.output and ">= -0.1?" in result.output
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    missing = tmp_path / "missing.json"
    result = runner.invoke(app, ["compare", str(files["proximity"]), str(missing)])
    assert result.exit_code != 0 and "missing.json" in result.output.replace("\n", "")
    pair = [str(files["proximity"]), str(files["oracle"])]
    for bad, message in (
        (["--within", "-0.05"], "the margin must be a finite number >= 0"),
        (["--within", "nan"], "the margin must be a finite number >= 0"),
        (["--plot", str(tmp_path / "gap.json")], "the forest plot is a PNG"),
    ):
        result = runner.invoke(app, ["compare", *pair, *bad])
        assert result.exit_code == 2 and message in " ".join(result.output.split()), bad
    bare = tmp_path / "noext"
    result = runner.invoke(app, ["compare", *pair, "--plot", str(bare)])
    assert result.exit_code == 0 and f"wrote {bare}.png" in result.output.replace("\n", "")
