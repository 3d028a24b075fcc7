"""Merging per-seed results files gives the file of one run over all the seeds."""

from __future__ import annotations

import copy

import pytest
from typer.testing import CliRunner

from gdgr_bench.cli import app
from gdgr_bench.harness import evaluate, load_results, validate_results
from gdgr_bench.harness.merge import merge_results

TINY = "gdgr/minigrid-tiny-v0"
runner = CliRunner()


def _without_provenance(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k not in ("package", "merged_from")}


@pytest.fixture(scope="module")
def per_seed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("merge")
    paths = []
    for seed in (0, 1, 2):
        path = folder / f"s{seed}.json"
        evaluate("proximity", TINY, seeds=(seed,), out=path, progress=False)
        paths.append(path)
    return paths


def test_merge_equals_the_joint_run(per_seed):
    joint = evaluate("proximity", TINY, seeds=(0, 1, 2), progress=False)
    merged = merge_results([per_seed[2], per_seed[0], per_seed[1]])  # any order
    assert validate_results(merged) == []
    assert _without_provenance(merged.comparable()) == _without_provenance(joint.comparable())
    assert merged.data["package"]["git_revision"] == joint.data["package"]["git_revision"]
    assert [p["seeds"] for p in merged.data["merged_from"]] == [[0], [1], [2]]


def test_merge_takes_the_parts_of_a_recognizer_that_seeds_itself_from_the_run(tmp_path):
    # GRAQL copies the run seed into config.seed: each part records its own.
    overrides = {"env_steps": 2000}
    parts = [
        evaluate("graql", TINY, seeds=(s,), config_overrides=overrides, progress=False)
        for s in (1, 0)
    ]
    assert [p.data["recognizer"]["config"]["seed"] for p in parts] == [1, 0]
    joint = evaluate("graql", TINY, seeds=(0, 1), config_overrides=overrides, progress=False)
    merged = merge_results(parts)
    assert merged.data["recognizer"]["config"]["seed"] == 0  # as the joint run records it
    assert _without_provenance(merged.comparable()) == _without_provenance(joint.comparable())
    other = copy.deepcopy(parts[0].data)
    other["recognizer"]["config"]["seed"] = 5  # not its run seed: another config
    with pytest.raises(ValueError, match=r"^recognizer: part 1 differs from"):
        merge_results([parts[1], other])


def test_a_part_from_before_the_actor_was_recorded_merges(per_seed):
    old = load_results(per_seed[1])
    del old["suite"]["actor"]
    merged = merge_results([load_results(per_seed[0]), old])
    assert merged.data["suite"]["actor"] == load_results(per_seed[0])["suite"]["actor"]
    other = load_results(per_seed[1])
    other["suite"]["actor"] = "another-actor"
    with pytest.raises(ValueError, match="suite.actor: the parts observed other actors"):
        merge_results([load_results(per_seed[0]), other], check_suite=False)


def test_merge_refuses_what_is_not_one_run(per_seed, tmp_path):
    with pytest.raises(ValueError, match=r"seed 0 is in both"):
        merge_results([per_seed[0], per_seed[0]])
    other = evaluate("uniform", TINY, seeds=(1,), progress=False)
    with pytest.raises(ValueError, match=r"^recognizer: part 1 differs from"):
        merge_results([load_results(per_seed[0]), other])
    tampered = load_results(per_seed[1])
    tampered["aggregates"]["overall"]["accuracy"]["mean"] = 0.123
    with pytest.raises(ValueError, match=r"part 1: not a valid results file: aggregates\."):
        merge_results([load_results(per_seed[0]), tampered])
    threads = load_results(per_seed[1])
    threads["hardware"]["torch_threads"] = 7
    with pytest.raises(ValueError, match=r"^hardware: .*thread count"):
        merge_results([load_results(per_seed[0]), threads])
    with pytest.raises(ValueError, match="at least one"):
        merge_results([])


def test_mixed_revisions_keep_each_part(per_seed):
    a, b = load_results(per_seed[0]), load_results(per_seed[1])
    b = copy.deepcopy(b)
    b["package"]["git_revision"] = "f" * 40
    b["package"]["git_dirty"] = True
    merged = merge_results([a, b]).data
    assert merged["package"]["git_revision"] is None
    assert merged["package"]["git_dirty"] is True
    assert merged["merged_from"][1]["package"]["git_revision"] == "f" * 40
    assert validate_results(merged) == []
    merged["merged_from"][1]["seeds"] = [5]
    assert any(e.startswith("merged_from:") for e in validate_results(merged))


def test_cli_merge(per_seed, tmp_path):
    out = tmp_path / "all.json"
    result = runner.invoke(app, ["merge", *map(str, per_seed), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "seeds 0, 1, 2" in result.output
    assert validate_results(out) == []
    again = runner.invoke(app, ["merge", *map(str, per_seed), "--out", str(out)])
    assert again.exit_code == 2 and "--force" in again.output
    dup = runner.invoke(app, ["merge", str(per_seed[0]), str(per_seed[0]), "--out", "x.json"])
    assert dup.exit_code == 2 and "seed 0 is in both" in dup.output
