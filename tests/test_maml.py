"""Tests of MAML-TRPO (baselines/maml.py) on real, tiny MiniGrid tasks."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest
import torch
from gdgr_bench.baselines.maml import MAMLTRPO, MAMLConfig, Replay, linear_baseline_advantages
from gdgr_bench.baselines.trpo import TRPO, TRPOConfig

from gdgr_bench.domains import make_domain

torch.set_num_threads(1)

LAYOUTS = ([], [[3, 2]], [[2, 3], [4, 4]])


def tiny_domains():
    return [make_domain({"family": "minigrid", "size": 6, "lava": lava}) for lava in LAYOUTS]


def task_fn_for(domains):
    def task_fn(rng):
        domain = domains[int(rng.integers(len(domains)))]
        goal = domain.sample_goal(rng)
        return lambda: domain.make_env(goal)

    return task_fn


def tiny_config(**kw):
    base = dict(
        adapt_bsz=4,
        adapt_steps=1,
        meta_bsz=2,
        adapt_lr=0.5,
        hidden=(16,),
        activation="tanh",
        num_envs=4,
        max_episode_steps=40,
        seed=3,
    )
    return MAMLConfig(**{**base, **kw})


def as_double(tasks):
    out = []
    for replays, old in tasks:
        dbl = [
            Replay(r.observation.double(), r.action, r.advantage.double(), r.mean_return)
            for r in replays
        ]
        out.append((dbl, {k: v.double() for k, v in old.items()}))
    return out


def test_meta_step_lowers_post_adaptation_loss():
    maml = MAMLTRPO(task_fn_for(tiny_domains()), tiny_config())
    tasks = maml.sample_tasks()
    before, kl0 = maml.meta_surrogate(maml.parameters_dict(), tasks, create_graph=False)
    # Re-adapting from the meta-parameters reproduces the collecting policy.
    assert float(kl0.detach()) == pytest.approx(0.0, abs=1e-6)
    stats = maml.meta_step(tasks)
    after, kl = maml.meta_surrogate(maml.parameters_dict(), tasks, create_graph=False)
    assert stats["accepted"] == 1.0
    assert float(after.detach()) < float(before.detach()) - 1e-4
    assert float(after.detach()) == pytest.approx(stats["loss_after"], abs=1e-6)
    assert 0.0 < float(kl.detach()) <= maml.config.max_kl


def test_second_order_gradient_matches_finite_differences():
    maml = MAMLTRPO(task_fn_for(tiny_domains()), tiny_config())
    tasks = as_double(maml.sample_tasks())
    live = maml.parameters_dict()
    params = {k: v.detach().double().requires_grad_(True) for k, v in live.items()}
    names = list(params)

    def grad(create_graph):
        loss, _ = maml.meta_surrogate(params, tasks, create_graph=create_graph)
        grads = torch.autograd.grad(loss, [params[k] for k in names])
        return torch.cat([g.reshape(-1) for g in grads])

    g2, g1 = grad(True), grad(False)
    gen = torch.Generator().manual_seed(0)
    v = torch.randn(g2.shape, generator=gen, dtype=torch.float64)
    v = v / v.norm()
    eps = 1e-5

    def loss_at(shift):
        offset, shifted = 0, {}
        for k in names:
            n = params[k].numel()
            chunk = v[offset : offset + n].view_as(params[k])
            shifted[k] = (params[k].detach() + shift * chunk).requires_grad_(True)
            offset += n
        return float(maml.meta_surrogate(shifted, tasks, create_graph=False)[0].detach())

    fd = (loss_at(eps) - loss_at(-eps)) / (2 * eps)
    err2, err1 = abs(float(g2 @ v) - fd), abs(float(g1 @ v) - fd)
    assert err2 < 1e-3 * max(abs(fd), 1e-3) + 1e-7
    assert err1 > 10 * err2  # the second-order terms matter at this step size


def test_same_seed_same_meta_iteration_bit_for_bit():
    runs = []
    for _ in range(2):
        maml = MAMLTRPO(task_fn_for(tiny_domains()), tiny_config())
        stats = maml.meta_iteration()
        stats.pop("seconds")
        runs.append((stats, maml.policy_state_dict()))
    assert runs[0][0] == runs[1][0]
    for key, value in runs[0][1].items():
        assert torch.equal(value, runs[1][1][key])


def test_meta_training_the_wall_clock_stopped_says_so(caplog):
    maml = MAMLTRPO(task_fn_for(tiny_domains()), tiny_config())
    with caplog.at_level(logging.WARNING, logger="gdgr_bench.baselines.maml"):
        assert maml.train(iterations=3, seconds=0.0) == []
    assert "MAML meta-training stopped by its 0 s wall-clock cap after 0 of 3" in caplog.text


def test_meta_policy_loads_into_trpo_policy():
    domains = tiny_domains()
    cfg = tiny_config(adapt_steps=0, meta_bsz=1)
    maml = MAMLTRPO(task_fn_for(domains), cfg)
    maml.meta_iteration()  # adapt_steps=0: plain TRPO on the validation batch
    goal = domains[0].sample_goal(np.random.default_rng(0))
    trainer = TRPO(
        lambda: domains[0].make_env(goal),
        TRPOConfig(batch_episodes=2, num_envs=2, hidden=cfg.hidden, activation="tanh"),
    )
    trainer.policy.load_state_dict(maml.policy_state_dict())
    obs = torch.rand(5, trainer.obs_dim)
    expected = maml.distribution(maml.parameters_dict(), obs).probs
    torch.testing.assert_close(trainer.action_distribution(obs).probs, expected)
    trainer.close()


def test_linear_baseline_advantages_are_finite_per_step():
    domains = tiny_domains()
    goal = domains[1].sample_goal(np.random.default_rng(1))
    trainer = TRPO(lambda: domains[1].make_env(goal), TRPOConfig(batch_episodes=3, num_envs=3))
    batch, _, lengths = trainer.collect()
    adv = linear_baseline_advantages(batch, gamma=0.99, tau=1.0)
    assert adv.shape == (sum(lengths),)
    assert np.all(np.isfinite(adv))
    trainer.close()


def test_config_presets_and_validation():
    grid, maze = MAMLConfig.minigrid(), MAMLConfig.pointmaze()
    assert (grid.adapt_bsz, grid.adapt_lr, grid.adapt_steps, grid.meta_bsz) == (5, 0.01, 3, 5)
    assert (grid.gamma, grid.max_kl, grid.backtrack_factor, grid.ls_max_steps) == (
        0.99,
        0.01,
        0.5,
        15,
    )
    assert (grid.meta_lr, grid.tau) == (1.0, 1.0)
    assert (maze.adapt_bsz, maze.adapt_lr, maze.gamma, maze.meta_bsz) == (10, 0.1, 0.95, 10)
    data = dataclasses.asdict(grid)
    data["hidden"] = list(data["hidden"])
    assert MAMLConfig.from_dict(data) == grid
    with pytest.raises(ValueError, match="adapt_bsz"):
        MAMLConfig(adapt_bsz=0)
    with pytest.raises(ValueError, match="max_kl"):
        MAMLConfig(max_kl=0.0)
    with pytest.raises(ValueError, match="unknown"):
        MAMLConfig.from_dict({"nope": 1})


def test_entropy_coeff_weights_the_entropy_in_reward_units_in_both_objectives():
    maml = MAMLTRPO(task_fn_for(tiny_domains()), tiny_config(entropy_coeff=0.3))
    plain = MAMLTRPO(task_fn_for(tiny_domains()), tiny_config())
    plain.load_policy_state_dict(maml.policy_state_dict())
    tasks = maml.sample_tasks()
    params = maml.parameters_dict()
    replay = tasks[0][0][0]
    assert replay.advantage_scale > 0
    with torch.no_grad():
        entropy = maml.distribution(params, replay.observation).entropy().mean()
    expected = plain.inner_loss(params, replay).detach() - 0.3 / replay.advantage_scale * entropy
    actual = maml.inner_loss(params, replay).detach()
    assert float(actual) == pytest.approx(float(expected), rel=1e-6)
    # The outer surrogate carries the bonus at the adapted policy on the validation batch.
    loss, _ = maml.meta_surrogate(params, tasks, create_graph=False)
    plain_loss, _ = plain.meta_surrogate(params, tasks, create_graph=False)
    assert float(loss.detach()) < float(plain_loss.detach())


def test_entropy_bonus_meta_step_raises_the_meta_policys_entropy():
    maml = MAMLTRPO(task_fn_for(tiny_domains()), tiny_config(entropy_coeff=5.0))
    tasks = maml.sample_tasks()
    obs = torch.cat([replays[-1].observation for replays, _ in tasks])

    def entropy() -> float:
        return float(maml.distribution(maml.parameters_dict(), obs).entropy().mean().detach())

    before = entropy()
    assert maml.meta_step(tasks)["accepted"] == 1.0
    assert entropy() > before


def test_constant_advantages_leave_the_entropy_weight_unscaled():
    """A batch that never reaches the goal has no advantage scale: c is used as is."""
    domain = make_domain({"family": "minigrid", "size": 6, "lava": []})
    far_goal = domain.validate_goal("4x4")  # 6 actions from the start: out of reach in 2
    maml = MAMLTRPO(
        lambda rng: lambda: domain.make_env(far_goal),
        tiny_config(entropy_coeff=0.5, max_episode_steps=2),
    )
    trainer = TRPO(lambda: domain.make_env(far_goal), maml._trpo_config(4, 4, 0))
    try:
        replay, _ = maml._collect(trainer, maml.parameters_dict())
    finally:
        trainer.close()
    assert replay.mean_return == 0.0 and torch.all(replay.advantage == 0)
    assert replay.advantage_scale == 1.0
    assert maml._entropy_weight(replay) == 0.5


def test_negative_entropy_coeff_is_refused():
    with pytest.raises(ValueError, match="entropy_coeff"):
        MAMLConfig(entropy_coeff=-0.1)
