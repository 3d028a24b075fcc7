"""benchmarks/maml_inner_loop.py: MAML's own adaptation measured in the domain's reward."""

from __future__ import annotations

import numpy as np
import torch
from _loader import load_module
from gdgr_bench.baselines.maml import MAMLConfig

from gdgr_bench.domains import make_domain

torch.set_num_threads(1)


def _script():
    return load_module("benchmarks/maml_inner_loop.py")


def _config(**overrides) -> MAMLConfig:
    base = dict(adapt_bsz=3, adapt_steps=2, meta_bsz=1, hidden=(16,), num_envs=2)
    return MAMLConfig(**{**base, **overrides})


def test_inner_loop_logs_every_batch_with_success_and_is_deterministic():
    script = _script()
    domain = make_domain({"family": "minigrid", "size": 6})
    goal = domain.validate_goal("2x1")  # next to the start: some episodes get there
    config = _config()
    first = script.adapt_once(domain, goal, "scratch", 5, config, {}, 0.0)
    again = script.adapt_once(domain, goal, "scratch", 5, config, {}, 0.0)
    for got, same in zip(first, again, strict=True):
        assert got.shape == (config.adapt_steps + 1,)
        np.testing.assert_array_equal(got, same)
    success, returns = first
    assert ((success >= 0) & (success <= 1)).all() and success.max() > 0
    # MiniGrid pays 1 - 0.9 t / T at the goal and 0 elsewhere.
    assert (returns > 0).any() and (returns <= 1).all()


def test_episodes_cut_by_the_trainer_count_as_failures():
    script = _script()
    domain = make_domain({"family": "minigrid", "size": 6})
    goal = domain.validate_goal("4x4")  # at least 6 steps away
    success, returns = script.adapt_once(
        domain, goal, "scratch", 0, _config(max_episode_steps=2), {}, 0.0
    )
    np.testing.assert_array_equal(success, 0.0)
    np.testing.assert_array_equal(returns, 0.0)
