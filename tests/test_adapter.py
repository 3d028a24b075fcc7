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


def _nearest_goal(obs: dict) -> int:
    """An observer-env policy: the candidate goal nearest the actor's last position."""
    import numpy as np

    position = obs["state"][:2] if "state" in obs else obs["observation"][:2]
    slots = np.flatnonzero(obs["action_mask"])
    distances = [np.abs(obs["candidate_goals"][i] - position).sum() for i in slots]
    return int(slots[int(np.argmin(distances))])


def _env_policy_guesses(env_id: str, suite: str, policy, seed: int) -> list[list[int]]:
    env = gym.make(env_id, suite=suite)
    obs, info = env.reset(seed=seed)
    guesses = []
    for episode in range(env.unwrapped.num_problems):
        if episode:
            obs, info = env.reset()
        done = False
        while not done:
            obs, _, done, _, final = env.step(policy(obs))
        guesses.append(list(final["guesses"]))
    return guesses


@pytest.mark.parametrize(
    ("env_id", "suite"),
    [
        ("GDGR-MiniGrid-v0", "gdgr/minigrid-dynamic-v0"),
        ("GDGR-PointMaze-v0", "gdgr/pointmaze-aura-v0"),
    ],
)
def test_observations_rebuilt_from_steps_are_the_envs(env_id: str, suite: str) -> None:
    import numpy as np

    from gdgr_bench.envs.adapter import observation_from_step

    env = gym.make(env_id, suite=suite)
    obs, _ = env.reset(seed=0)
    observer = env.unwrapped
    for episode in range(observer.num_problems):
        if episode:
            obs, _ = env.reset()
        problem, done, k = observer.problem, False, 0
        while not done:
            mine = observation_from_step(problem.observations[k], problem.goals, observer.max_goals)
            assert mine.keys() == obs.keys()
            for key, value in obs.items():
                assert mine[key].dtype == value.dtype and np.array_equal(mine[key], value), key
            assert env.observation_space.contains(mine)
            obs, _, done, _, _ = env.step(0)
            k += 1


@pytest.mark.parametrize(
    ("env_id", "suite"),
    [
        ("GDGR-MiniGrid-v0", "gdgr/minigrid-aura-v0"),
        ("GDGR-PointMaze-v0", "gdgr/pointmaze-aura-v0"),
    ],
)
def test_a_policy_that_plays_the_env_is_scored_by_the_harness(env_id: str, suite: str) -> None:
    from gdgr_bench.envs.adapter import PolicyRecognizer

    played = _env_policy_guesses(env_id, suite, _nearest_goal, seed=0)
    scored = evaluate(PolicyRecognizer(_nearest_goal, suite, name="nearest"), suite, progress=False)
    assert scored.data["recognizer"]["name"] == "nearest"
    assert scored.data["recognizer"]["config"] == {"suite": suite, "action_mode": "index"}
    assert [r["guesses"][1:] for r in scored.records] == played
    assert scored.aggregates["n_failed"] == 0


def test_a_policy_giving_probabilities_or_bad_guesses() -> None:
    import numpy as np

    from gdgr_bench.envs.adapter import PolicyRecognizer

    suite = "gdgr/minigrid-tiny-v0"

    def spread(obs: dict) -> np.ndarray:
        mask = obs["action_mask"].astype(np.float64)
        return mask / mask.sum()

    uniform = evaluate(PolicyRecognizer(spread, suite, "probabilities"), suite, progress=False)
    assert all(len(set(r["final_posterior"])) == 1 for r in uniform.records)
    wrong = evaluate(PolicyRecognizer(lambda obs: 7, suite), suite, progress=False)
    assert wrong.aggregates["n_failed"] == len(wrong.records)
    assert "the policy guessed 7, not a goal index below" in wrong.records[0]["failure"]["message"]
    fraction = evaluate(PolicyRecognizer(lambda obs: 0.7, suite), suite, progress=False)
    assert fraction.aggregates["n_failed"] == len(fraction.records)  # as the env refuses it
    held = evaluate(PolicyRecognizer(lambda obs: np.array([1]), suite), suite, progress=False)
    assert held.aggregates["n_failed"] == 0  # a one-element array is a guess, as in the env
    with pytest.raises(ValueError, match="action_mode must be"):
        PolicyRecognizer(spread, suite, "argmax")  # type: ignore[arg-type]


def test_a_policy_with_a_reset_is_reset_at_every_problem() -> None:
    from gdgr_bench.envs.adapter import PolicyRecognizer

    suite = "gdgr/minigrid-tiny-v0"

    class Counting:
        """Guesses the number of observations it saw since its last reset, modulo 2."""

        def __init__(self) -> None:
            self.seen = 0

        def reset(self) -> None:
            self.seen = 0

        def __call__(self, obs: dict) -> int:
            self.seen += 1
            return (self.seen - 1) % 2

    scored = evaluate(PolicyRecognizer(Counting(), suite), suite, progress=False)
    # every problem's first guess after an observation is 0: a memory carried
    # over from the problem before would start elsewhere
    assert len(scored.records) > 1
    assert all(r["guesses"][1:3] == [0, 1][: len(r["guesses"]) - 1] for r in scored.records)


def test_a_torchrl_actor_is_scored_with_the_guesses_of_its_torchrl_rollouts() -> None:
    import torch
    from tensordict.nn import TensorDictModule
    from torch import nn
    from torchrl.envs import ActionMask, GymEnv, TransformedEnv
    from torchrl.envs.utils import ExplorationType, set_exploration_type
    from torchrl.modules import OneHotCategorical, ProbabilisticActor

    from gdgr_bench.envs.adapter import PolicyRecognizer, torchrl_policy

    class NearestLogits(nn.Module):  # stands for a trained observer network
        def forward(self, goals, state, mask):
            logits = -(goals - state[..., None, :2].float()).abs().sum(-1)
            return logits.masked_fill(mask == 0, -1e9)

    suite = "gdgr/minigrid-tiny-v0"
    env = TransformedEnv(GymEnv("GDGR-MiniGrid-v0", suite=suite), ActionMask())
    keys = ["candidate_goals", "state", "action_mask"]
    module = TensorDictModule(NearestLogits(), in_keys=keys, out_keys=["logits"])
    actor = ProbabilisticActor(
        module, in_keys=["logits"], distribution_class=OneHotCategorical, spec=env.action_spec
    )
    rolled = []  # the first reset with no seed starts seed 0's sequence
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        for _ in range(4):  # each rollout is one problem of seed 0's sequence
            rollout = env.rollout(1000, actor, break_when_any_done=True)
            rolled.append(rollout["action"].argmax(-1).tolist())
    recognizer = PolicyRecognizer(torchrl_policy(actor, env), suite, name="nearest-torchrl")
    scored = evaluate(recognizer, suite, seeds=(0,), progress=False)
    assert [r["guesses"][1:] for r in scored.records] == rolled
    env.close()
