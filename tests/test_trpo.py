"""Tests of the TorchRL-based TRPO trainer (baselines/trpo.py), on real Gymnasium envs."""

from __future__ import annotations

import copy
import io
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.objectives.value import GAE

try:
    from gdgr_bench.baselines.trpo import TRPO, TRPOConfig, conjugate_gradient
except ModuleNotFoundError:  # not pip-installed: run with PYTHONPATH=<repo root>
    from baselines.trpo import TRPO, TRPOConfig, conjugate_gradient

torch.set_num_threads(1)

TIMING = {"collect_seconds", "update_seconds", "seconds"}


def cartpole():
    return gym.make("CartPole-v1")


def pendulum():
    return gym.make("Pendulum-v1")


#: Rewards of the three arms of :class:`Bandit`.
BANDIT_REWARDS = np.array([1.0, 0.9, 0.0])


class Bandit(gym.Env):
    """One step, three actions, rewards :data:`BANDIT_REWARDS`: advantages known exactly."""

    observation_space = gym.spaces.Box(0.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Discrete(3)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        return np.zeros(1, np.float32), float(BANDIT_REWARDS[int(action)]), True, False, {}


def test_conjugate_gradient_solves_spd_system():
    g = torch.Generator().manual_seed(0)
    m = torch.randn(8, 8, generator=g, dtype=torch.float64)
    a = m @ m.T + 0.5 * torch.eye(8, dtype=torch.float64)
    b = torch.randn(8, generator=g, dtype=torch.float64)
    x = conjugate_gradient(lambda v: a @ v, b, iterations=30)
    torch.testing.assert_close(a @ x, b, atol=1e-8, rtol=0)
    torch.testing.assert_close(x, torch.linalg.solve(a, b), atol=1e-8, rtol=0)


@pytest.mark.parametrize("env_fn", [cartpole, pendulum], ids=["categorical", "gaussian"])
def test_accepted_step_respects_kl_bound(env_fn):
    cfg = TRPOConfig(seed=3, batch_episodes=4, num_envs=4, max_kl=0.01)
    trainer = TRPO(env_fn, cfg)
    td, _, _ = trainer.collect()
    trainer._estimate_advantages(td)
    adv = td["advantage"].squeeze(-1)
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    old_policy = copy.deepcopy(trainer.policy)
    obs, actions = td["observation"], td["action"]
    with torch.no_grad():
        old_logp = trainer.action_log_prob(obs, actions)
    stats = trainer.trpo_step(td, adv)
    assert stats["accepted"] == 1.0
    assert stats["surrogate_improvement"] > 0
    with torch.no_grad():
        old = old_policy.get_dist(td.select("observation"))
        new = trainer.action_distribution(obs)
        kl = torch.distributions.kl_divergence(old, new).mean().item()
        new_logp = trainer.action_log_prob(obs, actions)
    assert 0 < kl <= cfg.max_kl * 1.5
    assert kl == pytest.approx(stats["kl"], rel=1e-4)
    assert not torch.allclose(old_logp, new_logp)
    # The surrogate it reports is the real one.
    surr_new = (torch.exp(new_logp - old_logp) * adv).mean().item()
    assert surr_new - adv.mean().item() == pytest.approx(stats["surrogate_improvement"], abs=1e-5)


@pytest.mark.parametrize("env_fn", [cartpole, pendulum], ids=["categorical", "gaussian"])
def test_advantages_equal_torchrl_gae_on_the_flat_batch_bit_for_bit(env_fn):
    # Episodes of unequal lengths, ended by termination or truncation, with a
    # critic moved off its init: the side-by-side recursion must give what
    # TorchRL's GAE gives on the episodes back to back, to the last bit.
    trainer = TRPO(env_fn, TRPOConfig(seed=4, batch_episodes=6, num_envs=3, max_episode_steps=20))
    trainer.train(2)
    td, _, lengths = trainer.collect()
    assert bool(td["next", "truncated"].any())
    if env_fn is cartpole:  # Pendulum's episodes all run to the limit
        assert len(set(lengths)) > 1 and bool(td["next", "terminated"].any())
    flat = td.clone()
    with torch.no_grad():
        GAE(
            gamma=trainer.config.gamma,
            lmbda=trainer.config.gae_lambda,
            value_network=trainer.critic,
            average_gae=False,
        )(flat)
    trainer._estimate_advantages(td)
    for key in ("state_value", ("next", "state_value"), "advantage", "value_target"):
        assert torch.equal(td[key], flat[key]), key


def test_advantages_refuse_a_batch_whose_last_episode_runs_on():
    trainer = TRPO(cartpole, TRPOConfig(seed=0, batch_episodes=2, num_envs=2))
    td, _, _ = trainer.collect()
    with pytest.raises(ValueError, match="done flag"):
        trainer._estimate_advantages(td[:-1])


@pytest.mark.parametrize("env_fn", [cartpole, pendulum], ids=["categorical", "gaussian"])
def test_collection_fast_forward_equals_policy_module(env_fn):
    trainer = TRPO(env_fn, TRPOConfig(seed=1, batch_episodes=2, activation="tanh"))
    x = torch.randn(7, trainer.obs_dim, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        fast = trainer._fast_forward(x)
        slow = trainer._policy_net(x)
    for a, b in zip(
        fast if isinstance(fast, tuple) else (fast,),
        slow if isinstance(slow, tuple) else (slow,),
        strict=True,
    ):
        assert torch.equal(a, b)


@pytest.mark.parametrize("env_fn", [cartpole, pendulum], ids=["categorical", "gaussian"])
def test_soften_policy_widens_the_distribution_and_keeps_its_mode(env_fn):
    trainer = TRPO(env_fn, TRPOConfig(seed=2, batch_episodes=2))
    x = torch.randn(9, trainer.obs_dim, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        before = trainer.action_distribution(x)
        trainer.soften_policy(4.0)
        after = trainer.action_distribution(x)
        fast = trainer._fast_forward(x)
    if trainer.discrete:
        torch.testing.assert_close(after.logits.softmax(-1), (before.logits / 4).softmax(-1))
        assert torch.equal(after.probs.argmax(-1), before.probs.argmax(-1))
        torch.testing.assert_close(fast.softmax(-1), after.probs)
    else:
        torch.testing.assert_close(after.mean, before.mean)
        torch.testing.assert_close(after.stddev, 4 * before.stddev)
        torch.testing.assert_close(fast[1], after.stddev)
    assert bool((after.entropy() > before.entropy()).all())
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="temperature must be positive"):
            trainer.soften_policy(bad)


def test_few_iterations_raise_cartpole_return():
    trainer = TRPO(cartpole, TRPOConfig(seed=0))
    history = trainer.train(8)
    returns = [h["mean_return"] for h in history]
    assert all(h["episodes"] == 20 for h in history)
    assert all(h["kl"] <= 0.01 for h in history)
    assert np.mean(returns[-2:]) > returns[0] + 30, returns
    assert trainer.total_frames == sum(h["frames"] for h in history)


def test_same_seed_same_stats():
    def run():
        trainer = TRPO(cartpole, TRPOConfig(seed=11, batch_episodes=6, num_envs=3))
        stats = trainer.train(3)
        return [{k: v for k, v in s.items() if k not in TIMING} for s in stats], trainer

    torch.manual_seed(123)  # the global RNG state must not matter
    first, t1 = run()
    torch.rand(5)
    np.random.seed(7)
    second, t2 = run()
    assert first == second
    for p, q in zip(t1.policy.parameters(), t2.policy.parameters(), strict=True):
        assert torch.equal(p, q)
    other = TRPO(cartpole, TRPOConfig(seed=12, batch_episodes=6, num_envs=3)).train(1)[0]
    assert other["mean_return"] != first[0]["mean_return"]


def test_goal_conditioned_dict_observation_and_state_dict_roundtrip():
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)

    def maze():
        env = gym.make("PointMaze_UMaze-v3", max_episode_steps=20)
        # gymnasium-robotics leaves its maze's MJCF in the temp folder; compiled, it can go.
        Path(env.unwrapped.tmp_xml_file_path).unlink(missing_ok=True)
        return env

    cfg = TRPOConfig(seed=5, batch_episodes=2, num_envs=2)
    trainer = TRPO(maze, cfg)
    assert trainer.obs_dim == 4 + 2  # observation then desired_goal; achieved_goal ignored
    obs, _ = trainer._envs[0].reset(seed=0)
    flat = trainer.flatten(obs)
    np.testing.assert_allclose(
        flat, np.concatenate([obs["observation"], obs["desired_goal"]]), rtol=1e-6
    )
    trainer.train(1)
    x = torch.from_numpy(np.stack([flat, flat + 0.1]))
    actions = torch.tensor([[0.2, -0.3], [1.0, 0.5]])
    logp = trainer.action_log_prob(x, actions)
    assert logp.shape == (2,)
    dist = trainer.action_distribution(x)
    assert dist.base_dist.loc.shape == (2, 2)
    np.testing.assert_array_equal(trainer.action_low, [-1, -1])

    buffer = io.BytesIO()
    torch.save(trainer.state_dict(), buffer)
    buffer.seek(0)
    state = torch.load(buffer, weights_only=True)
    fresh = TRPO(maze, TRPOConfig(seed=99, batch_episodes=2, num_envs=2))
    assert not torch.allclose(fresh.action_log_prob(x, actions), logp)
    fresh.load_state_dict(state)
    torch.testing.assert_close(fresh.action_log_prob(x, actions), logp)
    # Resumed RNG state: both continue identically.
    a = trainer.train(1)[0]
    b = fresh.train(1)[0]
    assert a["mean_return"] == b["mean_return"] and a["kl"] == b["kl"]
    with pytest.raises(ValueError, match="obs_dim"):
        TRPO(cartpole, TRPOConfig(batch_episodes=1)).load_state_dict(state)
    with pytest.raises(ValueError, match=r"shape \(N, 6\)"):
        trainer.action_log_prob(torch.zeros(3, 5), torch.zeros(3, 2))


@pytest.mark.parametrize("normalize", [True, False])
def test_entropy_bonus_converges_to_the_boltzmann_policy(normalize):
    # entropy_coeff c is a temperature in reward units whether or not advantages
    # are normalised: the fixed point is softmax(r / c), not the greedy arm.
    c = 0.1
    cfg = TRPOConfig(seed=0, batch_episodes=100, num_envs=20, max_kl=0.05)

    def probs(trainer: TRPO) -> np.ndarray:
        with torch.no_grad():
            return torch.softmax(trainer.action_distribution(torch.zeros(1, 1)).logits, -1)[
                0
            ].numpy()

    greedy = TRPO(Bandit, cfg)
    greedy.train(60)
    assert probs(greedy)[0] > 0.99
    trainer = TRPO(Bandit, replace(cfg, entropy_coeff=c, normalize_advantage=normalize))
    trainer.train(60)
    boltzmann = np.exp(BANDIT_REWARDS / c) / np.exp(BANDIT_REWARDS / c).sum()
    np.testing.assert_allclose(probs(trainer), boltzmann, atol=0.04)


def test_ppo_option_runs_and_learns_a_little():
    trainer = TRPO(cartpole, TRPOConfig(seed=0, algorithm="ppo", ppo_epochs=4))
    history = trainer.train(5)
    assert history[-1]["mean_return"] > history[0]["mean_return"]


def test_bad_config_raises():
    with pytest.raises(ValueError, match="max_kl"):
        TRPO(cartpole, TRPOConfig(max_kl=0.0))
    with pytest.raises(ValueError, match="algorithm"):
        TRPOConfig(algorithm="sac").validate()  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="entropy_coeff"):
        TRPOConfig(entropy_coeff=-0.1).validate()
    with pytest.raises(ValueError, match="entropy_coeff"):  # PPO's is ppo_entropy_coeff
        TRPOConfig(entropy_coeff=0.1, algorithm="ppo").validate()
