"""A user's own suites: registered in process or by an installed package's entry point."""

from __future__ import annotations

import dataclasses
import json

import gymnasium as gym
import pytest
from _plugin import install_plugin, run_cli

from gdgr_bench.harness import evaluate, validate_results
from gdgr_bench.leaderboard.checks import check_document
from gdgr_bench.suites import (
    ProblemSpec,
    SuiteSpec,
    check_suite_spec,
    get_suite,
    list_suites,
    register_suite,
)

LAVA_ROOM = {"family": "minigrid", "lava": [[4, 4]]}


def _one(goals: tuple[str, ...], domain: dict | None = None) -> dict:
    """``splits`` of one problem."""
    return {"test": (ProblemSpec(domain or LAVA_ROOM, goals, goals[0], 0.5),)}


def _spec(suite_id: str = "tester/lava-room-v0", **changes: object) -> SuiteSpec:
    problems = (
        ProblemSpec(LAVA_ROOM, ("7x1", "1x7"), "7x1", 0.5, tags={"goal_count": "2"}),
        ProblemSpec(LAVA_ROOM, ("7x7", "7x1", "1x7"), "7x7", 0.5, tags={"goal_count": "3"}),
    )
    spec = SuiteSpec(
        suite_id=suite_id,
        description="A 9x9 room with one lava cell: a user's suite in the tests.",
        family="minigrid",
        prior_domains=(LAVA_ROOM,),
        splits={"test": problems},
    )
    return dataclasses.replace(spec, **changes)  # type: ignore[arg-type]


def test_the_packages_own_suites_pass_the_checks_a_users_must():
    for suite_id in list_suites():
        if suite_id.startswith("gdgr/"):
            check_suite_spec(get_suite(suite_id).spec)


def test_a_registered_suite_runs_in_the_harness_and_the_env_but_not_the_leaderboard():
    suite = register_suite(_spec)  # a builder, as an entry point names
    assert get_suite("tester/lava-room-v0") is suite
    assert register_suite(_spec()) is suite  # the same content again: a notebook rerun
    with pytest.raises(ValueError, match="already registered with other content"):
        register_suite(_spec(description="changed"))
    # Spawned workers, which never ran register_suite, get the suite with their task.
    results = evaluate("proximity", "tester/lava-room-v0", seeds=(0, 1), workers=2, progress=False)
    assert results.data["suite"]["id"] == "tester/lava-room-v0"
    assert len(results.records) == 4 and validate_results(results) == []
    env = gym.make("GDGR-MiniGrid-v0", suite="tester/lava-room-v0")
    _, info = env.reset(seed=0)
    assert info["goal_names"] == ("7x1", "1x7")
    env.close()
    doc = json.loads(json.dumps(results.data))
    assert any("is not a released gdgr_bench suite" in e for e in check_document(doc))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"suite_id": "Tester/Lava"}, "not of the form 'namespace/name-vN'"),
        ({"suite_id": "gdgr/mine-v0"}, "holds the package's own suites"),
        ({"family": "atari"}, "'atari' is not a domain family"),
        ({"default_split": "train"}, "default split 'train' is not one of its splits"),
        ({"splits": {"test": ()}}, "split 'test' has no problems"),
        (
            {"splits": {"te st": _one(("7x1", "1x7"))["test"]}, "default_split": "te st"},
            "split name 'te st'",
        ),
        ({"splits": _one(("7x1", "4x4"))}, "split 'test', problem 0: .*4x4"),
        ({"splits": _one(("7x1", "7x1"))}, "at least two distinct goals"),
        (
            {"splits": _one(("1x1", "1x2"), {"family": "pointmaze"})},
            "a pointmaze domain in a minigrid suite",
        ),
        ({"prior_domains": ({"family": "minigrid", "size": 2},)}, "prior_domains\\[0\\]: size"),
    ],
)
def test_a_faulty_suite_is_refused_naming_its_fault(changes: dict, message: str) -> None:
    suite_id = str(changes.pop("suite_id", "tester/faulty-v0"))
    with pytest.raises(ValueError, match=message):
        register_suite(_spec(suite_id, **changes))
    assert suite_id not in list_suites()


def test_a_suite_whose_domains_change_shape_is_refused() -> None:
    # FrozenLake observes one entry per cell: a 4x4 and an 8x8 lake cannot share
    # the observer env's spaces or the trajectory cache's arrays.
    import gdgr_bench.examples.frozen_lake  # noqa: F401  (registers the family)

    small = {"family": "frozen-lake", "map_name": "4x4"}
    large = {"family": "frozen-lake", "map_name": "8x8"}
    spec = SuiteSpec(
        suite_id="tester/two-lakes-v0",
        description="A 4x4 lake, then an 8x8 one.",
        family="frozen-lake",
        prior_domains=(small,),
        splits={
            "test": (
                ProblemSpec(small, ("3x0", "2x3"), "2x3", 1.0),
                ProblemSpec(large, ("7x0", "3x3"), "3x3", 1.0),
            )
        },
    )
    with pytest.raises(
        ValueError,
        match=r"problem 1: its domain has observation shape \(64,\), prior_domains\[0\]'s "
        r"\(16,\): a suite's domains must share",
    ):
        register_suite(spec)
    assert "tester/two-lakes-v0" not in list_suites()


def test_an_installed_packages_suite_reaches_the_cli(tmp_path):
    env = install_plugin(
        tmp_path,
        "plugin_suites",
        f"""
        from gdgr_bench.suites import ProblemSpec, SuiteSpec

        def lava_room():
            room = {LAVA_ROOM!r}
            return SuiteSpec(
                suite_id="plugin/lava-room-v0",
                description="A suite an installed package ships.",
                family="minigrid",
                prior_domains=(room,),
                splits={{"test": (ProblemSpec(room, ("7x1", "1x7"), "1x7", 0.5),)}},
            )
        """,
        """
        [gdgr_bench.suites]
        plugin/lava-room-v0 = plugin_suites:lava_room
        plugin/broken-v0 = plugin_suites:missing
        gdgr/lava-room-v0 = plugin_suites:lava_room
        """,  # the last is in the package's namespace: refused
    )

    def cli(*args: str) -> str:
        return run_cli(tmp_path, env, *args).stdout

    listed = cli("list")
    assert "plugin/lava-room-v0  (test: 1 problems)" in listed
    assert "plugin/broken-v0  (cannot be loaded:" in listed  # the others still list
    assert "gdgr/lava-room-v0" not in listed
    out = tmp_path / "r.json"
    cli("run", "--suite", "plugin/lava-room-v0", "--recognizer", "uniform", "--out", str(out))
    cli("validate", str(out))
    assert json.loads(out.read_text())["suite"]["id"] == "plugin/lava-room-v0"
