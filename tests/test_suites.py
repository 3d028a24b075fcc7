from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

from gdgr_bench.suites import get_suite, list_suites
from gdgr_bench.suites.cache import cache_path


def test_standard_suites_registered() -> None:
    for suite_id in (
        "gdgr/minigrid-aura-v0",
        "gdgr/pointmaze-aura-v0",
        "gdgr/pointmaze-aura-v1",
        "gdgr/panda-reach-aura-v0",
        "gdgr/minigrid-dynamic-v0",
        "gdgr/pointmaze-dynamic-v0",
    ):
        assert suite_id in list_suites()


# The content hash names every cache file and every results file, so it must
# not move: these are the hashes the leaderboard's rows were made under.
STANDARD_HASHES = {
    "gdgr/minigrid-aura-v0": "1023fcf2d6243a91",
    "gdgr/minigrid-dynamic-v0": "0199b3c492c49e78",
    "gdgr/panda-reach-aura-v0": "fc9bb4264d3622c5",
    "gdgr/pointmaze-aura-v0": "59e73bcdd0426a53",
    "gdgr/pointmaze-dynamic-v0": "22e01cb4756699cc",
    "gdgr/pointmaze-aura-v1": "990cb993551f0054",
}


# What rolled out the trajectories of every row above: a suite's content hash
# does not cover the shipped actor weights, so new weights are a new suite
# version (-vN), not these suites with other observations.
SHIPPED_ACTOR = "51cdc9ef38dd6906"


def test_the_shipped_actors_are_the_ones_the_rows_observed() -> None:
    for suite_id in STANDARD_HASHES:
        assert get_suite(suite_id).actor_fingerprint == SHIPPED_ACTOR, suite_id


def test_content_hashes_are_stable() -> None:
    import hashlib
    import json
    from dataclasses import asdict

    from gdgr_bench.suites.base import SUITE_FORMAT_VERSION

    for suite_id, expected in STANDARD_HASHES.items():
        spec = get_suite(suite_id).spec
        assert spec.content_hash == expected, suite_id
    for suite_id in list_suites():  # the hash's JSON is asdict's, without its copies
        spec = get_suite(suite_id).spec
        payload = json.dumps({"format": SUITE_FORMAT_VERSION, "spec": asdict(spec)}, sort_keys=True)
        assert spec.content_hash == hashlib.sha256(payload.encode()).hexdigest()[:16], suite_id


def test_unknown_suite_lists_valid_ones() -> None:
    with pytest.raises(KeyError) as info:
        get_suite("gdgr/minigrid-aura-v9")
    message = str(info.value)
    assert "Did you mean" in message and "gdgr/pointmaze-aura-v0" in message


def test_paper_protocols() -> None:
    minigrid = get_suite("gdgr/minigrid-aura-v0").spec.splits["test"]
    assert sorted({p.observability for p in minigrid}) == [0.1, 0.3]
    assert sorted(len(p.goals) for p in minigrid).count(2) == 20  # 10 settings x 2 levels
    maze = get_suite("gdgr/pointmaze-aura-v0").spec.splits["test"]
    assert {g for p in maze for g in p.goals} <= {"1x9", "1x6", "4x9", "9x1", "9x9"}
    panda = get_suite("gdgr/panda-reach-aura-v0").spec.splits["test"]
    assert len({p.tags["episode"] for p in panda}) == 20
    assert sorted({p.noise for p in panda}) == [round(0.1 * i, 1) for i in range(10)]


def test_pointmaze_v1_is_v0s_problems_on_the_authors_map() -> None:
    v0 = get_suite("gdgr/pointmaze-aura-v0").spec
    v1 = get_suite("gdgr/pointmaze-aura-v1").spec
    assert [p.domain["maze"] for p in v1.splits["test"]] == ["four-rooms-11x11-grenvs"] * 40
    assert v1.prior_domains == ({"family": "pointmaze", "maze": "four-rooms-11x11-grenvs"},)

    def without_map(problem):
        return {**dataclasses.asdict(problem), "domain": None}

    assert [without_map(p) for p in v1.splits["test"]] == [
        without_map(p) for p in v0.splits["test"]
    ]


def test_dynamic_test_domains_are_held_out() -> None:
    for suite_id in ("gdgr/minigrid-dynamic-v0", "gdgr/pointmaze-dynamic-v0"):
        spec = get_suite(suite_id).spec
        prior = {str(d) for d in spec.prior_domains}
        test_domains = {str(p.domain) for p in spec.splits["test"]}
        assert len(test_domains) >= 3 and not prior & test_domains


def test_sequence_deterministic_and_cached() -> None:
    suite = get_suite("gdgr/minigrid-tiny-v0")
    fresh = suite.sequence(seed=5, use_cache=False)
    first = suite.sequence(seed=5)
    cached = suite.sequence(seed=5)
    for a, b, c in zip(fresh.problems, first.problems, cached.problems, strict=True):
        assert a.observations == b.observations == c.observations
    assert [k.true_goal for k in fresh.keys] == [k.true_goal for k in cached.keys]
    other = suite.sequence(seed=6, use_cache=False)
    pairs = zip(fresh.problems, other.problems, strict=True)
    assert any(a.observations != b.observations for a, b in pairs)
    assert suite.content_hash == get_suite("gdgr/minigrid-tiny-v0").content_hash


def test_the_domains_handed_out_did_not_roll_out_the_true_goals() -> None:
    # The rollouts cache each true goal's policy in the domain that made them: a
    # handle holding them would say the answer (and a cached sequence would not).
    for use_cache in (False, True):
        sequence = get_suite("gdgr/minigrid-tiny-v0").sequence(seed=5, use_cache=use_cache)
        for problem in sequence.problems:
            assert problem.domain._policy_cache == problem.domain._dist_cache == {}, use_cache
            assert problem.domain._rollout_env is None, use_cache


def test_a_seed_is_its_value_whatever_its_integer_type() -> None:
    suite = get_suite("gdgr/minigrid-tiny-v0")
    plain = suite.sequence(seed=5, use_cache=False)
    numpy = suite.sequence(seed=np.int64(5), use_cache=False)  # np.arange's seeds, say
    assert numpy.seed == 5 and type(numpy.seed) is int
    for a, b in zip(plain.problems, numpy.problems, strict=True):
        assert a.observations == b.observations
    for bad in (1.5, True, "5"):
        with pytest.raises(TypeError, match="seed must be an integer"):
            suite.sequence(seed=bad, use_cache=False)
    with pytest.raises(ValueError, match="seed must be a non-negative integer, got -1"):
        suite.sequence(seed=-1, use_cache=False)


def test_generation_progress_bar_shows_on_a_terminal_unless_hidden(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    suite = get_suite("gdgr/minigrid-tiny-v0")
    suite.sequence(seed=8, use_cache=False)  # stderr is not a terminal (a log): no bar
    assert "generating problems" not in capsys.readouterr().err
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    suite.sequence(seed=8, use_cache=False, progress=False)
    assert "generating problems" not in capsys.readouterr().err
    suite.sequence(seed=8, use_cache=False)
    assert "generating problems" in capsys.readouterr().err


def test_corrupt_cache_is_regenerated() -> None:
    suite = get_suite("gdgr/minigrid-tiny-v0")
    good = suite.sequence(seed=7)
    paths = list(cache_path(suite.suite_id, suite.content_hash, "x", 7).parent.glob("*seed7.npz"))
    assert paths
    paths[0].write_bytes(b"not a zip file")
    again = suite.sequence(seed=7)
    assert [p.observations for p in again.problems] == [p.observations for p in good.problems]


def test_observability_override_expands_problems() -> None:
    suite = get_suite("gdgr/minigrid-tiny-v0")
    seq = suite.sequence(seed=0, observability=[0.5, 1.0])
    assert len(seq) == 8
    full = [p for p in seq.problems if p.observability == 1.0]
    assert all(len(p.observations) == p.trajectory_length for p in full)


def test_problem_has_no_true_goal() -> None:
    seq = get_suite("gdgr/minigrid-tiny-v0").sequence(seed=0)
    problem = seq.problems[0]
    assert not hasattr(problem, "true_goal")
    assert "true" not in " ".join(vars(problem))
    assert np.isclose(problem.observability, 0.3)


def _sequence_fingerprint(suite_id: str, seed: int) -> str:
    import hashlib

    digest = hashlib.sha256()
    for problem, _, _ in get_suite(suite_id).sequence(seed=seed, use_cache=False, progress=False):
        digest.update(repr((problem.index, problem.goal_names, problem.trajectory_length)).encode())
        for step in problem.observations:
            digest.update(np.asarray(step.observation).tobytes())
            digest.update(np.asarray(step.action).tobytes())
            digest.update(repr((step.t, step.state)).encode())
    return digest.hexdigest()[:16]


@pytest.mark.parametrize(
    ("suite_id", "expected"),
    [
        ("gdgr/minigrid-aura-v0", "46c1a2e8b546fca0"),
        ("gdgr/pointmaze-aura-v0", "e2fdf84fb43d184a"),
        ("gdgr/pointmaze-aura-v1", "8d7f812b03f9191a"),
    ],
)
def test_the_generated_problems_are_the_ones_every_shipped_row_was_scored_on(suite_id, expected):
    # The content hash pins the spec, not what the actor and the sampling make
    # of it: a change there would leave every leaderboard row and shipped
    # memory scored on other observations, with every other test passing. A
    # change meant to make other problems takes a new SAMPLING_VERSION or
    # actor_version, and new rows.
    assert _sequence_fingerprint(suite_id, 0) == expected


def test_paired_problems_observe_one_trajectory():
    from gdgr_bench.suites import _trajectory_key

    groups: dict[str, list] = {}
    sequence = get_suite("gdgr/minigrid-aura-v0").sequence(seed=0, progress=False)
    for problem, _, spec in sequence:
        groups.setdefault(_trajectory_key(spec), []).append(problem)
    paired = [g for g in groups.values() if len(g) > 1]
    assert paired, "the suite pairs its observability levels on one rollout"
    for group in paired:
        assert len({p.trajectory_length for p in group}) == 1
        seen: dict[int, bytes] = {}
        for problem in group:
            for step in problem.observations:
                data = np.asarray(step.observation).tobytes() + repr(step.action).encode()
                assert seen.setdefault(step.t, data) == data  # one step, whichever problem
    assert len(groups) < len(sequence)
