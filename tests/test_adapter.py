"""One semantics, two views: a recognizer playing the env guesses what the harness records."""

from __future__ import annotations

import gymnasium as gym
import pytest

import gdgr_bench  # noqa: F401
from gdgr_bench.envs.adapter import play
from gdgr_bench.harness import evaluate
from gdgr_bench.recognizers import make_recognizer


@pytest.mark.parametrize("name", ["uniform", "proximity", "oracle"])
def test_env_play_matches_harness(name: str) -> None:
    env = gym.make("GDGR-MiniGrid-v0", suite="gdgr/minigrid-tiny-v0")
    played = play(env, make_recognizer(name, seed=0), seed=0)
    results = evaluate(name, "gdgr/minigrid-tiny-v0", seeds=(0,), progress=False)
    assert [p["guess"] for p in played] == [r["guess"] for r in results.records]
    # the harness also records the guess before the first observation
    assert [list(p["guesses"]) for p in played] == [r["guesses"][1:] for r in results.records]
