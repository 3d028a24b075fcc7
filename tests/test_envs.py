"""Every registered GDGR observer env through the standard checks (Gymnasium's habit)."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gdgr_bench
from gdgr_bench.envs.observer import ObserverEnv

ENV_IDS = [spec.id for spec in gym.registry.values() if spec.id.startswith("GDGR-")]


def _rollout(env: gym.Env, seed: int, episodes: int = 3) -> list:
    env.action_space.seed(seed)
    trace = []
    obs, info = env.reset(seed=seed)
    for _ in range(episodes):
        done = False
        trace.append((obs, info["goal_names"]))
        while not done:
            obs, reward, done, truncated, info = env.step(env.action_space.sample())
            trace.append((obs, reward))
        obs, info = env.reset()
    return trace


def _equal(a: object, b: object) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)  # type: ignore[union-attr]
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=False))  # type: ignore[arg-type]
    return bool(np.array_equal(a, b))  # type: ignore[arg-type]


def test_ids_registered() -> None:
    assert set(gdgr_bench.OBSERVER_ENV_IDS) <= set(ENV_IDS)
    assert {"GDGR-MiniGrid-v0", "GDGR-PointMaze-v0", "GDGR-PandaReach-v0"} <= set(ENV_IDS)
    assert "GDGR-PointMaze-GREnvs-v0" in ENV_IDS
    # The authors' map is another env name, not a v1: Gymnasium would call v0 out of date.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym.make("GDGR-PointMaze-v0").close()


@pytest.mark.parametrize("action_mode", ["index", "probabilities"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env(env_id: str, action_mode: str) -> None:
    env = gym.make(env_id, action_mode=action_mode)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", sorted(gdgr_bench.OBSERVER_ENV_IDS))
def test_rgb_array_frames_star_the_true_goal_only_once_the_episode_ends(env_id: str) -> None:
    from gymnasium.utils.passive_env_checker import env_render_passive_checker

    env = gym.wrappers.RenderCollection(gym.make(env_id, render_mode="rgb_array"))
    env.reset(seed=0)
    env_render_passive_checker(env.unwrapped)
    done = False
    while not done:
        _, _, done, _, _ = env.step(0)
    frames = env.render()  # the episode's, one at reset and one a step
    env.close()
    assert all(f.shape == (400, 400, 3) and f.dtype == np.uint8 for f in frames)
    starred = [bool(np.all(f == (44, 160, 44), axis=-1).any()) for f in frames]  # the star's green
    assert starred == [False] * (len(frames) - 1) + [True]
    assert not np.array_equal(frames[0], frames[1])  # the guess is ringed after a step
    again = gym.make(env_id, render_mode="rgb_array")
    again.reset(seed=0)
    assert np.array_equal(again.render(), frames[0])  # the same problem, the same pixels
    again.close()
    with pytest.raises(ValueError, match="render_mode must be None, 'ansi' or 'rgb_array'"):
        ObserverEnv(render_mode="video")  # (gym.make wraps "human" around rgb_array)


def test_ansi_counts_the_observations_shown_and_their_total_at_the_end() -> None:
    env = gym.make("GDGR-MiniGrid-v0", render_mode="ansi")
    env.reset(seed=0)
    lines = [env.render()]
    done = False
    while not done:
        _, _, done, _, final = env.step(0)
        lines.append(env.render())
    env.close()
    n = final["num_observations"]
    counts = [line.split(" obs ", 1)[1].split(" ", 1)[0] for line in lines]
    shown = [min(k, n - 1) + 1 for k in range(len(lines))]  # the last stays shown at the end
    # The total only once the problem ended: how many steps are left hints at the goal.
    assert counts == [str(k) for k in shown[:-1]] + [f"{n}/{n}"]


def test_an_id_refuses_a_suite_of_another_family() -> None:
    with pytest.raises(ValueError, match="make GDGR-PointMaze-v0 instead"):
        gym.make("GDGR-MiniGrid-v0", suite="gdgr/pointmaze-aura-v0")
    gym.make("GDGR-MiniGrid-v0", suite="gdgr/minigrid-dynamic-v0").close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_env_with_masked_sampling(mode: str) -> None:
    envs = gym.make_vec("GDGR-MiniGrid-v0", num_envs=2, vectorization_mode=mode)
    obs, _ = envs.reset(seed=0)
    envs.action_space.seed(0)
    for _ in range(30):  # the README's recipe: never an illegal guess
        obs, *_ = envs.step(envs.action_space.sample(mask=tuple(obs["action_mask"])))
    envs.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_rollouts_identical(env_id: str) -> None:
    assert _equal(_rollout(gym.make(env_id), 0), _rollout(gym.make(env_id), 0))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_round_trip(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(0)
    b = clone.step(0)
    assert _equal(a[0], b[0]) and a[1] == b[1]


def _one_pass(env: gym.Env, seed: int | None) -> list[dict]:
    """Every observation of one walk over the sequence, from reset(seed) on."""
    obs, _ = env.reset(seed=seed)
    shown = [obs]
    for problem in range(env.unwrapped.num_problems):
        if problem:
            obs, _ = env.reset()
            shown.append(obs)
        done = False
        while not done:
            obs, _, done, _, _ = env.step(0)
            shown.append(obs)
    return shown


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observations_are_the_users_alone(env_id: str) -> None:
    # The env hands out views into one copy of its rows per pass over the
    # sequence (for speed): no two observations may share memory, and writing
    # into them must change nothing the env shows later.
    env = gym.make(env_id)
    shown = _one_pass(env, seed=0)
    snapshot = [{k: np.copy(v) for k, v in obs.items()} for obs in shown]
    spans = sorted(
        (v.__array_interface__["data"][0], v.nbytes)
        for obs in shown
        for v in obs.values()
        if isinstance(v, np.ndarray)
    )
    assert len(spans) > 4 * len(shown)
    assert all(
        start + size <= nxt for (start, size), (nxt, _) in zip(spans, spans[1:], strict=False)
    )
    for obs in shown:
        for value in obs.values():
            if isinstance(value, np.ndarray):
                value[...] = 7  # a user scribbling on what they were given
        obs.clear()
    assert _equal(_one_pass(env, seed=None), snapshot)  # the restarted sequence
    assert _equal(_one_pass(env, seed=0), snapshot)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_torchrl_wrapper_specs(env_id: str) -> None:
    from torchrl.envs import ActionMask, GymEnv, TransformedEnv
    from torchrl.envs.utils import check_env_specs

    # The padded guess space is masked per problem; TorchRL's ActionMask reads
    # obs["action_mask"] so random rollouts make legal guesses.
    env = TransformedEnv(GymEnv(env_id), ActionMask())
    check_env_specs(env, seed=0)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_episode_is_one_problem_and_info_walks_sequence(env_id: str) -> None:
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    assert info["problem_index"] == 0 and info["domain_changed"] and info["goals_changed"]
    assert "true_goal" not in info and "prior_domains" in info
    # How many steps will be shown hints at the goal's distance, as the length does.
    assert "num_observations" not in info and "trajectory_length" not in info
    steps = 0
    done = False
    while not done:
        obs, reward, done, _, step_info = env.step(0)
        steps += 1
        assert reward in (0.0, 1.0)
        if not done:
            assert "true_goal" not in step_info
    assert steps == step_info["num_observations"]
    assert step_info["true_goal"] in info["goal_names"]
    _, info2 = env.reset()
    assert info2["problem_index"] == 1 and not info2["domain_changed"]


def test_without_feedback_an_episode_says_nothing_of_its_answer() -> None:
    from gdgr_bench.envs.adapter import play
    from gdgr_bench.recognizers import make_recognizer

    env = gym.make("GDGR-MiniGrid-v0", feedback=False, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=True)
    for seed in (0, 1):
        env.reset(seed=seed)
        rewards, done = [], False
        while not done:
            _, reward, done, _, final = env.step(0)
            rewards.append(reward)
        assert set(rewards) == {0.0}
        assert not {"true_goal", "true_index", "correct", "actor_success"} & set(final)
        assert final["num_observations"] == len(rewards)
    starred = np.all(env.render() == (44, 160, 44), axis=-1).any()  # the true goal's star
    assert not starred
    with pytest.raises(ValueError, match="make the env with feedback=True"):
        play(env, make_recognizer("proximity"))
    with pytest.raises(ValueError, match="feedback must be True or False, got 'no'"):
        gym.make("GDGR-MiniGrid-v0", feedback="no")


def test_bad_conditions_are_refused_at_make_naming_them() -> None:
    for kwargs, message in [
        ({"observability": 1.5}, r"observability must be in \(0, 1\], got 1.5"),
        ({"noise": -0.1}, r"noise must be in \[0, 1\], got -0.1"),
        ({"noise": "x"}, r"noise must be a number or a non-empty sequence of numbers, got 'x'"),
        ({"observability": []}, r"observability must be a number or a non-empty sequence"),
        ({"consecutive": "false"}, r"consecutive must be True, False or None, got 'false'"),
    ]:
        with pytest.raises(ValueError, match=message):
            gym.make("GDGR-MiniGrid-v0", **kwargs)  # not at the first reset


def test_problem_and_num_problems_need_a_reset() -> None:
    observer = gym.make("GDGR-MiniGrid-v0").unwrapped
    with pytest.raises(RuntimeError, match="call reset"):
        _ = observer.num_problems
    with pytest.raises(RuntimeError, match="call reset"):
        _ = observer.problem
    observer.reset(seed=0)
    assert observer.num_problems == len(observer.suite.sequence(seed=0, progress=False))
    assert observer.problem.index == 0


def test_invalid_guess_raises() -> None:
    env = gym.make("GDGR-MiniGrid-v0")
    _, info = env.reset(seed=0)
    count = len(info["goal_names"])
    with pytest.raises(ValueError, match="not a goal index"):
        env.step(count)
    with pytest.raises(ValueError, match="not a goal index"):
        env.step(-1)
    for bad in (np.inf, float("-inf"), 1.0, True):  # int() takes 1.0 and True
        with pytest.raises(ValueError, match="must be a goal index"):
            env.step(bad)


def test_sample_is_always_a_legal_guess() -> None:
    env = gym.make("GDGR-MiniGrid-v0")
    for seed in range(5):
        _, info = env.reset(seed=seed)
        assert all(env.action_space.sample() < len(info["goal_names"]) for _ in range(50))


def test_probability_mode() -> None:
    env = gym.make("GDGR-MiniGrid-v0", action_mode="probabilities")
    _, info = env.reset(seed=0)
    count = len(info["goal_names"])
    bad = np.ones(env.unwrapped.max_goals, dtype=np.float32)
    if count < env.unwrapped.max_goals:
        with pytest.raises(ValueError, match="past the"):
            env.step(bad)
    with pytest.raises(ValueError, match="probabilities"):
        env.step(np.full(env.unwrapped.max_goals, np.nan, dtype=np.float32))
    for not_a_posterior in (np.zeros(count), np.full(count, 5.0), np.full(count, 0.4)):
        padded = np.zeros(env.unwrapped.max_goals, dtype=np.float32)
        padded[:count] = not_a_posterior
        with pytest.raises(ValueError, match="not a posterior"):
            env.step(padded)
    assert all(env.action_space.contains(env.action_space.sample()) for _ in range(20))
    import torch

    with pytest.raises(ValueError, match="must be a vector of"):  # a tensor with grad
        env.step(torch.full((env.unwrapped.max_goals,), 0.5, requires_grad=True))
    probs = np.zeros(env.unwrapped.max_goals, dtype=np.float32)
    probs[count - 1] = 1.0
    _, reward, _, _, info = env.step(probs)
    assert info["guess"] == count - 1


def _observed_times(env: gym.Env, seed: int) -> tuple[list[int], dict]:
    """The times of a problem's observed steps (the reset shows the first), and the last info."""
    obs, info = env.reset(seed=seed)
    assert "trajectory_length" not in info  # it would hint at the goal's distance
    done, t = False, [int(obs["t"][0])]
    while True:
        obs, _, done, _, final = env.step(0)
        if done:  # the last guess's step shows the last observation again
            return t, final
        t.append(int(obs["t"][0]))


def test_kwargs_select_conditions() -> None:
    t, final = _observed_times(gym.make("GDGR-MiniGrid-v0", observability=1.0), 0)
    assert final["num_observations"] == final["trajectory_length"] == len(t)
    # consecutive: the first 30% of the steps, where the default draws them anywhere
    prefix = gym.make("GDGR-MiniGrid-v0", observability=0.3, consecutive=True)
    spread = gym.make("GDGR-MiniGrid-v0", observability=0.3)
    drawn = []
    for seed in range(3):
        t, final = _observed_times(prefix, seed)
        assert t == list(range(final["num_observations"]))
        drawn.append(_observed_times(spread, seed)[0])
    assert any(t != list(range(len(t))) for t in drawn)
    with pytest.raises(KeyError, match="Valid suites"):
        ObserverEnv(suite="gdgr/nope-v0")
    with pytest.raises(KeyError, match="valid splits"):
        ObserverEnv(split="validation")


def test_observation_never_holds_the_goal() -> None:
    env = gym.make("GDGR-PointMaze-v0")
    obs, _ = env.reset(seed=0)
    assert "desired_goal" not in obs and obs["observation"].shape == (4,)
