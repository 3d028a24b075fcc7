"""Tests of the Meta-AURA recognizer (baselines/meta_aura.py) on real, tiny domains.

The MiniGrid prior is two 9x9 rooms whose lava leaves only the top corridor
reachable: every task's goal lies east of the start, so even a few MAML-TRPO
iterations teach the goal-blind meta-policy to walk east without turning into
the lava -- a behaviour a fresh policy must still find.
"""

from __future__ import annotations

import json
import logging
import warnings
from dataclasses import replace

import numpy as np
import pytest
import torch
from gdgr_bench.baselines.deep_common import (
    ExploringStarts,
    MemoryMismatchWarning,
    PotentialShaping,
    shaped_env_factory,
    training_preset,
)
from gdgr_bench.baselines.distances import kl_divergence
from gdgr_bench.baselines.maml import MAMLConfig
from gdgr_bench.baselines.meta_aura import (
    HELD_OUT_SUITE,
    MEMORY_DIR,
    META_TRAINING_AIDS,
    CandidateGoalEnv,
    MetaAuraConfig,
    MetaAuraRecognizer,
    finetune_config,
    load_memory,
    maml_config_for,
    memory_config_differences,
    meta_training_aids,
    prior_hash,
    random_prior,
)
from gdgr_bench.baselines.trpo import TRPO

from gdgr_bench.core import Budget, ObservationStep, validate_posterior
from gdgr_bench.domains import make_domain
from gdgr_bench.domains.minigrid import random_lava_domains
from gdgr_bench.domains.pointmaze import random_maze_domains
from gdgr_bench.suites import get_suite

torch.set_num_threads(1)

FORWARD = 2


def corridor(extra_lava=()):
    lava = [[x, 2] for x in range(1, 8)] + [list(c) for c in extra_lava]
    return make_domain({"family": "minigrid", "size": 9, "lava": lava})


PRIOR = (corridor(), corridor([(6, 1)]))
HELD_OUT = corridor([(x, 3) for x in range(1, 8)])

CONFIG = MetaAuraConfig(
    meta_iterations=5,
    meta_overrides=dict(
        adapt_bsz=4, meta_bsz=3, adapt_steps=1, max_kl=0.05, hidden=(32,), num_envs=4
    ),
    finetune_iterations=2,
    finetune_batch_episodes=10,
    finetune_num_envs=10,
)


@pytest.fixture(scope="module")
def trained():
    rec = MetaAuraRecognizer(CONFIG)
    rec.init_memory(PRIOR, Budget())
    # for the count test: the module's later tests fine-tune this instance
    rec.grad_updates_of_init = rec.grad_updates
    return rec


def forward_steps(domain, goal, n):
    """Observation steps of an actor walking east (the observer view of a real env)."""
    env = domain.make_env(goal)
    obs, _ = env.reset(seed=0)
    steps = []
    for t in range(n):
        steps.append(ObservationStep(t, np.asarray(obs, dtype=np.float32), FORWARD))
        obs, _, terminated, truncated, _ = env.step(FORWARD)
        if terminated or truncated:
            break
    env.close()
    return steps


def test_init_memory_counts_meta_training(trained):
    assert trained.stats["meta_iterations"] == 5
    assert trained.grad_updates_of_init == 5
    assert trained.stats["meta_env_steps"] > 0
    assert len(trained.meta_history) == 5


def test_finetune_from_meta_policy_beats_scratch(trained):
    returns = {"meta": [], "scratch": []}
    for goal in ("7x1", "5x1"):
        for seed in (0, 1):
            for arm in returns:
                cfg = finetune_config(trained.config, trained._maml_config, seed)
                trainer = TRPO(lambda g=goal: HELD_OUT.make_env(g), cfg)
                if arm == "meta":
                    trainer.policy.load_state_dict(trained.meta_policy_state)
                returns[arm] += [h["mean_return"] for h in trainer.train(2)]
                trainer.close()
    meta, scratch = np.mean(returns["meta"]), np.mean(returns["scratch"])
    assert meta > scratch + 0.15, (meta, scratch)


def test_posterior_valid_and_recall_spends_no_env_steps(trained):
    rec = trained
    goals = HELD_OUT.validate_goal("7x1"), HELD_OUT.validate_goal("3x1")
    rec.adapt_domain(HELD_OUT, Budget())
    before = HELD_OUT.env_steps
    learned = rec.stats["goals_learned"]
    rec.adapt_goals(goals, Budget())
    spent = HELD_OUT.env_steps - before
    assert spent == rec.stats["finetune_env_steps"] > 0
    assert rec.stats["goals_learned"] == learned + 2
    assert rec.grad_updates == 5 + 2 * CONFIG.finetune_iterations
    np.testing.assert_allclose(rec.posterior(), [0.5, 0.5])
    for step in forward_steps(HELD_OUT, goals[0], 4):
        rec.observe(step)
        validate_posterior(rec.posterior(), 2)
    assert np.all(np.isfinite(rec.distances()))
    # The same (domain, goal) pairs again, in another order: recalled, no env step.
    recalled = rec.stats["goals_recalled"]
    before = HELD_OUT.env_steps
    rec.adapt_goals(goals[::-1], Budget())
    assert HELD_OUT.env_steps == before
    assert rec.stats["goals_recalled"] == recalled + 2
    assert (HELD_OUT.domain_id, "7x1") in rec.memory_keys()


def test_action_distribution_is_the_policy_recognition_scores(trained, tmp_path):
    trained.save_meta_policy(tmp_path)
    rec = MetaAuraRecognizer(replace(CONFIG, memory="shipped", memory_dir=str(tmp_path)))
    with pytest.raises(RuntimeError, match="adapt_domain"):
        rec.action_distribution(np.zeros((1, 1)), "7x1")
    rec.adapt_domain(HELD_OUT, Budget())
    rec.adapt_goals((HELD_OUT.validate_goal("7x1"),), Budget())
    steps = forward_steps(HELD_OUT, HELD_OUT.validate_goal("7x1"), 3)
    probs = rec.action_distribution(np.stack([s.observation for s in steps]), "7x1").probs
    assert probs.shape == (3, 3) and torch.allclose(probs.sum(dim=1), torch.ones(3))
    # The first step's KL from those probabilities is the distance scored.
    rec.observe(steps[0])
    expected = kl_divergence(probs[:1].double().numpy(), [FORWARD], rec.config.kl_smoothing)
    np.testing.assert_allclose(rec.distances(), [expected], atol=1e-6)
    with pytest.raises(KeyError, match="no fine-tuned Meta-AURA policy for goal '3x1'"):
        rec.action_distribution(np.stack([s.observation for s in steps]), "3x1")


def test_memory_round_trip_with_weights_only(trained, tmp_path):
    weights, sidecar = trained.save_meta_policy(tmp_path, extra={"note": "test"})
    raw = torch.load(weights, weights_only=True)
    for key, value in trained.meta_policy_state.items():
        assert torch.equal(raw[key], value)
    meta = json.loads(sidecar.read_text())
    assert meta["prior_hash"] == prior_hash(PRIOR) and meta["seed"] == 0
    assert meta["maml_config"]["hidden"] == [32]
    state, _ = load_memory(tmp_path, "minigrid")
    assert state.keys() == trained.meta_policy_state.keys()

    shipped = MetaAuraRecognizer(
        MetaAuraConfig(memory="shipped", memory_dir=str(tmp_path), strict_prior=True)
    )
    shipped.init_memory(PRIOR[::-1], Budget())  # the prior hash ignores order
    assert shipped.grad_updates == 0 and shipped.stats["memory_prior_match"] == 1.0
    for key, value in trained.meta_policy_state.items():
        assert torch.equal(shipped.meta_policy_state[key], value)
    with pytest.raises(ValueError, match="strict_prior"):
        shipped.init_memory((HELD_OUT,), Budget())
    lax = MetaAuraRecognizer(MetaAuraConfig(memory="shipped", memory_dir=str(tmp_path)))
    lax.init_memory((HELD_OUT,), Budget())
    assert lax.stats["memory_prior_match"] == 0.0
    with pytest.raises(ValueError, match="no shipped Meta-AURA memory"):
        load_memory(tmp_path, "pointmaze")


def test_a_shipped_memory_warns_of_meta_settings_it_was_not_trained_with(trained, tmp_path):
    """meta_* settings shape a cold InitMemory; a shipped run says when it cannot honour them."""
    trained.save_meta_policy(tmp_path)
    as_trained = replace(CONFIG, memory="shipped", memory_dir=str(tmp_path))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the memory's own settings: no warning
        same = MetaAuraRecognizer(as_trained)
        same.init_memory(PRIOR, Budget())
    assert same.stats["memory_config_match"] == 1.0
    asked = replace(
        as_trained,
        meta_overrides={**CONFIG.meta_overrides, "entropy_coeff": 0.5},
        meta_iterations=7,
    )
    other = MetaAuraRecognizer(asked)
    mismatch = r"meta_overrides.entropy_coeff: 0.0 there, 0.5 here"
    with pytest.warns(MemoryMismatchWarning, match=mismatch):
        other.init_memory(PRIOR, Budget())
    assert other.stats["memory_config_match"] == 0.0
    # It still runs on the shipped meta-policy, as trained.
    for key, value in trained.meta_policy_state.items():
        assert torch.equal(other.meta_policy_state[key], value)
    sidecar = json.loads((tmp_path / "minigrid.json").read_text())
    assert memory_config_differences(asked, "minigrid", sidecar) == {
        "meta_overrides.entropy_coeff": (0.0, 0.5),
        "meta_iterations": (5, 7),
    }
    # The sidecar records the meta-training's aids, so other ones are noticed.
    assert {k: sidecar[k] for k in META_TRAINING_AIDS} == dict.fromkeys(META_TRAINING_AIDS, 0.0)
    starts = replace(as_trained, meta_exploring_starts=0.5)
    assert memory_config_differences(starts, "minigrid", sidecar) == {
        "meta_exploring_starts": (0.0, 0.5)
    }


def test_meta_prior_replaces_the_suites_prior(tmp_path):
    # The paper's suites hold only their test domain in the prior; meta_prior
    # names the suite whose prior Meta-AURA meta-trains on instead.
    suite = "gdgr/minigrid-dynamic-v0"
    cold = MetaAuraRecognizer(replace(CONFIG, meta_iterations=1, meta_prior=suite))
    cold.init_memory((HELD_OUT,), Budget())
    assert cold.stats["meta_env_steps"] > 0
    _, sidecar = cold.save_meta_policy(tmp_path)
    assert json.loads(sidecar.read_text())["prior_hash"] == prior_hash(get_suite(suite).prior())
    # A shipped memory is checked against the same prior.
    strict = MetaAuraConfig(memory="shipped", memory_dir=str(tmp_path), strict_prior=True)
    shipped = MetaAuraRecognizer(replace(strict, meta_prior=suite))
    shipped.init_memory((HELD_OUT,), Budget())
    assert shipped.stats["memory_prior_match"] == 1.0
    with pytest.raises(ValueError, match="strict_prior"):
        MetaAuraRecognizer(strict).init_memory((HELD_OUT,), Budget())
    maze = make_domain({"family": "pointmaze", "maze": "four-rooms-11x11"})
    with pytest.raises(ValueError, match="meta_prior .* is a minigrid prior"):
        cold.init_memory((maze,), Budget())
    with pytest.raises(ValueError, match="meta_prior"):
        MetaAuraConfig(meta_prior="gdgr/no-such-suite-v0")


def test_meta_random_mazes_replace_the_prior_in_a_cold_and_a_shipped_run(tmp_path):
    # A cold run meta-trains on the drawn mazes (what train_meta_aura.py
    # --random-mazes writes), and a shipped run checks its memory against them.
    tiny = dict(adapt_bsz=2, meta_bsz=2, adapt_steps=1, hidden=(16,), max_episode_steps=20)
    config = MetaAuraConfig(meta_iterations=1, meta_overrides=tiny, meta_random_mazes=3, seed=5)
    maze = make_domain({"family": "pointmaze", "maze": "four-rooms-11x11"})
    cold = MetaAuraRecognizer(replace(config, meta_prior="gdgr/pointmaze-dynamic-v0"))
    cold.init_memory((maze,), Budget())
    _, sidecar = cold.save_meta_policy(tmp_path)
    drawn = prior_hash(random_maze_domains(3, seed=5))
    assert json.loads(sidecar.read_text())["prior_hash"] == drawn
    strict = MetaAuraConfig(memory="shipped", memory_dir=str(tmp_path), strict_prior=True)
    shipped = MetaAuraRecognizer(replace(strict, meta_random_mazes=3, seed=5))
    shipped.init_memory((maze,), Budget())
    assert shipped.stats["memory_prior_match"] == 1.0
    # Another seed draws other mazes: another prior.
    with pytest.raises(ValueError, match="this run's prior .* is [0-9a-f]{16} .strict_prior"):
        MetaAuraRecognizer(replace(strict, meta_random_mazes=3, seed=6)).init_memory(
            (maze,), Budget()
        )
    with pytest.raises(ValueError, match="meta_random_mazes draws pointmaze domains"):
        cold.init_memory((HELD_OUT,), Budget())
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="meta_random_mazes"):
            MetaAuraConfig(meta_random_mazes=bad)


def test_meta_random_layouts_replace_the_prior_and_keep_the_held_out_layouts_out(tmp_path):
    tiny = dict(adapt_bsz=2, meta_bsz=2, adapt_steps=1, hidden=(16,), max_episode_steps=20)
    config = MetaAuraConfig(meta_iterations=1, meta_overrides=tiny, meta_random_layouts=3, seed=5)
    cold = MetaAuraRecognizer(config)
    cold.init_memory((HELD_OUT,), Budget())
    _, sidecar = cold.save_meta_policy(tmp_path)
    held_out = [s.domain["lava"] for s in get_suite(HELD_OUT_SUITE).problem_specs("test")]
    expected = random_lava_domains(3, seed=5, exclude=held_out)
    assert json.loads(sidecar.read_text())["prior_hash"] == prior_hash(expected)
    # The draw is told to leave the held-out test layouts out (the redraw
    # itself is tested with the domain: test_domain_minigrid.py).
    drawn, family = random_prior(replace(config, meta_random_layouts=300))
    assert family == "minigrid" and len(drawn) == 300
    assert not {frozenset(d.lava) for d in drawn} & {
        frozenset(map(tuple, lava)) for lava in held_out
    }
    maze = make_domain({"family": "pointmaze", "maze": "four-rooms-11x11"})
    with pytest.raises(ValueError, match="meta_random_layouts draws minigrid domains"):
        cold.init_memory((maze,), Budget())
    with pytest.raises(ValueError, match="exclude each other"):
        MetaAuraConfig(meta_random_layouts=3, meta_random_mazes=3)
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="meta_random_layouts"):
            MetaAuraConfig(meta_random_layouts=bad)


def test_goal_conditioned_finetune_starts_as_the_meta_policy(trained, tmp_path):
    trained.save_meta_policy(tmp_path)
    goals = HELD_OUT.validate_goal("7x1"), HELD_OUT.validate_goal("4x1")
    rec = MetaAuraRecognizer(
        MetaAuraConfig(
            memory="shipped", memory_dir=str(tmp_path), goal_conditioned=True, finetune_iterations=0
        )
    )
    rec.init_memory(PRIOR, Budget())
    rec.adapt_domain(HELD_OUT, Budget())
    rec.adapt_goals(goals, Budget())
    for step in forward_steps(HELD_OUT, goals[0], 3):
        rec.observe(step)
    # The goal columns start at zero: every goal gets the meta-policy's distance.
    np.testing.assert_allclose(rec.posterior(), [0.5, 0.5], atol=1e-12)
    tuned = MetaAuraRecognizer(
        MetaAuraConfig(
            memory="shipped",
            memory_dir=str(tmp_path),
            goal_conditioned=True,
            finetune_iterations=1,
            finetune_batch_episodes=6,
            finetune_num_envs=6,
        )
    )
    tuned.init_memory(PRIOR, Budget())
    tuned.adapt_domain(HELD_OUT, Budget())
    before = HELD_OUT.env_steps
    tuned.adapt_goals(goals, Budget())
    assert HELD_OUT.env_steps - before == tuned.stats["finetune_env_steps"] > 0
    assert tuned.grad_updates == 1
    for step in forward_steps(HELD_OUT, goals[0], 3):
        tuned.observe(step)
    validate_posterior(tuned.posterior(), 2)


def test_finetune_init_temperature_softens_each_goals_start(trained, tmp_path):
    trained.save_meta_policy(tmp_path)
    goal = HELD_OUT.validate_goal("7x1")
    views = np.stack([s.observation for s in forward_steps(HELD_OUT, goal, 4)])
    probs = {}
    for temperature in (1.0, 3.0):
        rec = MetaAuraRecognizer(
            MetaAuraConfig(
                memory="shipped",
                memory_dir=str(tmp_path),
                finetune_iterations=0,
                finetune_init_temperature=temperature,
            )
        )
        rec.init_memory(PRIOR, Budget())
        rec.adapt_domain(HELD_OUT, Budget())
        rec.adapt_goals([goal], Budget())
        probs[temperature] = rec.action_distribution(views, goal).probs
    # With no fine-tune iterations the goal's policy is the meta-policy, logits / 3.
    softened = (probs[1.0].log() / 3.0).softmax(-1)
    torch.testing.assert_close(probs[3.0], softened, rtol=1e-5, atol=1e-6)


def test_finetune_stops_on_success_like_draco(trained, tmp_path):
    trained.save_meta_policy(tmp_path)
    goal = HELD_OUT.validate_goal("7x1")  # straight east of the start: the meta-policy's walk

    def finetune(**stop):
        rec = MetaAuraRecognizer(
            MetaAuraConfig(
                memory="shipped",
                memory_dir=str(tmp_path),
                finetune_iterations=6,
                finetune_batch_episodes=10,
                finetune_num_envs=10,
                **stop,
            )
        )
        rec.init_memory(PRIOR, Budget())
        rec.adapt_domain(HELD_OUT, Budget())
        rec.adapt_goals((goal,), Budget())
        return rec.finetune_histories[(HELD_OUT.domain_id, "7x1")]

    def learned(history):  # what the iterations did: no timings, no windowed rate
        return [
            {k: v for k, v in h.items() if "seconds" not in k and k != "success"} for h in history
        ]

    full = finetune()
    assert len(full) == 6 and min(h["success"] for h in full) > 0
    early = finetune(
        finetune_success_target=0.01, finetune_success_window=2, finetune_min_iterations=3
    )
    # Stops once past the minimum with the window at the target; the iterations
    # it ran are the full run's, bit for bit.
    assert len(early) == 3 and early[-1]["success"] >= 0.01
    assert learned(early) == learned(full[:3])
    # The window must fill before a stop: the minimum is at least the window.
    assert len(finetune(finetune_success_target=0.01, finetune_success_window=4)) == 4
    with pytest.raises(ValueError, match="finetune_success_target"):
        MetaAuraConfig(finetune_success_target=0.0)
    with pytest.raises(ValueError, match="finetune_success_window"):
        MetaAuraConfig(finetune_success_window=0)


def test_a_fine_tune_the_wall_clock_stopped_says_so(trained, tmp_path, caplog):
    trained.save_meta_policy(tmp_path)
    rec = MetaAuraRecognizer(replace(CONFIG, memory="shipped", memory_dir=str(tmp_path)))
    rec.init_memory(PRIOR, Budget())
    rec.adapt_domain(HELD_OUT, Budget())
    with caplog.at_level(logging.WARNING, logger="gdgr_bench.baselines.meta_aura"):
        rec.adapt_goals((HELD_OUT.validate_goal("5x1"),), Budget(seconds=1e-9))
    assert rec.finetune_histories[(HELD_OUT.domain_id, "5x1")] == []
    assert (
        "meta-aura fine-tune of 5x1 stopped by its 0 s wall-clock cap after 0 of 2 iterations"
        in caplog.text
    )
    assert "depends on this machine's speed and load" in caplog.text


def test_continuous_domain_uses_wasserstein():
    maze = [[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 0, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]]
    domain = make_domain({"family": "pointmaze", "maze_map": maze, "max_episode_steps": 30})
    rec = MetaAuraRecognizer(
        MetaAuraConfig(
            meta_iterations=0,
            meta_overrides=dict(hidden=(16,)),
            finetune_iterations=1,
            finetune_batch_episodes=2,
            finetune_num_envs=1,
        )
    )
    rec.init_memory((domain,), Budget())
    rec.adapt_domain(domain, Budget())
    rec.adapt_goals((domain.validate_goal("1x3"), domain.validate_goal("3x1")), Budget())
    assert rec.stats["finetune_env_steps"] == 2 * 2 * 30
    rng = np.random.default_rng(0)
    for t in range(3):
        obs = rng.normal(size=4).astype(np.float32)
        rec.observe(ObservationStep(t, obs, rng.uniform(-1, 1, size=2).astype(np.float32)))
    d = rec.distances()
    assert d.shape == (2,) and np.all(d > 0) and d[0] != d[1]
    validate_posterior(rec.posterior(), 2)


def test_reward_shaping_wraps_every_task_env():
    maze = [[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 0, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]]
    domain = make_domain({"family": "pointmaze", "maze_map": maze, "max_episode_steps": 30})
    goals = (domain.validate_goal("1x3"), domain.validate_goal("3x1"))
    shaped = shaped_env_factory(domain, 20.0, 0.99)
    assert isinstance(shaped(goals[0]), PotentialShaping)
    assert not isinstance(shaped_env_factory(domain, 0.0, 0.99)(goals[0]), PotentialShaping)
    rewards = {}
    for label, make in (("raw", None), ("shaped", shaped)):
        env = CandidateGoalEnv(domain, goals, make)
        env.reset(seed=0)
        rewards[label] = env.step(np.array([1.0, 0.0], np.float32))[1]
        env.close()
    assert rewards["raw"] == -1.0 and rewards["shaped"] != -1.0  # the sparse step cost, shaped
    # Exploring starts reach the task env through the same factory.
    exploring = shaped_env_factory(domain, 0.0, 0.99, exploring_starts=1.0)(goals[0])
    assert isinstance(exploring, ExploringStarts)
    exploring.close()
    with pytest.raises(ValueError, match="reward_shaping"):
        MetaAuraConfig(reward_shaping=-1.0)


def test_control_cost_reaches_meta_training_and_each_fine_tune():
    # Same seed, so the first batches are the same episodes: only the reward
    # differs, by the cost of the force applied.
    maze = [[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 0, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]]
    domain = make_domain({"family": "pointmaze", "maze_map": maze, "max_episode_steps": 20})
    goal = domain.validate_goal("1x3")
    tiny = MetaAuraConfig(
        meta_iterations=1,
        meta_overrides=dict(adapt_bsz=2, meta_bsz=1, adapt_steps=1, hidden=(16,), num_envs=2),
        finetune_iterations=1,
        finetune_batch_episodes=2,
        finetune_num_envs=1,
    )
    returns = {}
    for cost in (0.0, 0.5):
        rec = MetaAuraRecognizer(replace(tiny, action_cost=cost, meta_action_cost=cost))
        rec.init_memory((domain,), Budget())
        rec.adapt_domain(domain, Budget())
        rec.adapt_goals((goal,), Budget())
        (history,) = rec.finetune_histories.values()
        returns[cost] = (rec.meta_history[0]["pre_return"], history[0]["mean_return"])
    assert returns[0.5][0] < returns[0.0][0]  # meta-training's tasks
    assert returns[0.5][1] < returns[0.0][1]  # the goal's fine-tune
    # Discrete actions have no force to charge: refused, in both phases.
    with pytest.raises(ValueError, match="action_cost=0.1.*not continuous"):
        MetaAuraRecognizer(replace(CONFIG, meta_action_cost=0.1)).init_memory(PRIOR, Budget())
    minigrid = MetaAuraRecognizer(replace(CONFIG, action_cost=0.1, meta_iterations=0))
    minigrid.init_memory(PRIOR, Budget())
    with pytest.raises(ValueError, match="action_cost=0.1.*not continuous"):
        minigrid.adapt_domain(HELD_OUT, Budget())
    for name in ("action_cost", "meta_action_cost"):
        with pytest.raises(ValueError, match=name):
            MetaAuraConfig(**{name: -0.1})


def test_a_memory_without_a_recorded_aid_was_meta_trained_without_it():
    sidecar = load_memory(MEMORY_DIR, "pointmaze")[1]
    assert "meta_action_cost" not in sidecar  # shipped before the field existed
    preset = MetaAuraConfig(**training_preset("meta-aura", "pointmaze"))
    assert memory_config_differences(preset, "pointmaze", sidecar) == {}
    asked = replace(preset, meta_action_cost=0.1)
    assert memory_config_differences(asked, "pointmaze", sidecar) == {
        "meta_action_cost": (0.0, 0.1)
    }
    # It records no shaping or exploring starts either: meta-trained without them.
    assert "meta_reward_shaping" not in sidecar and "meta_exploring_starts" not in sidecar
    shaped = replace(preset, meta_reward_shaping=20.0, meta_exploring_starts=1.0)
    assert memory_config_differences(shaped, "pointmaze", sidecar) == {
        "meta_reward_shaping": (0.0, 20.0),
        "meta_exploring_starts": (0.0, 1.0),
    }
    assert meta_training_aids(sidecar) == dict.fromkeys(META_TRAINING_AIDS, 0.0)


def test_bad_config_and_phase_order():
    with pytest.raises(ValueError, match="memory"):
        MetaAuraConfig(memory="warm")
    with pytest.raises(ValueError, match="temperature"):
        MetaAuraConfig(temperature=0.0)
    with pytest.raises(ValueError, match="unknown MAMLConfig"):
        MetaAuraConfig(meta_overrides={"learning_rate": 1.0})
    with pytest.raises(ValueError, match="exploring_starts"):
        MetaAuraConfig(exploring_starts=2.0)
    with pytest.raises(ValueError, match="meta_exploring_starts"):
        MetaAuraConfig(meta_exploring_starts=-0.5)
    with pytest.raises(ValueError, match="meta_reward_shaping"):
        MetaAuraConfig(meta_reward_shaping=-1.0)
    with pytest.raises(ValueError, match="finetune_init_temperature"):
        MetaAuraConfig(finetune_init_temperature=0.0)
    rec = MetaAuraRecognizer()
    assert (rec.name, rec.view, rec.privileged, rec.grad_updates) == (
        "meta-aura",
        "observation",
        False,
        0,
    )
    with pytest.raises(ValueError, match="before init_memory"):
        rec.adapt_domain(HELD_OUT, Budget())
    with pytest.raises(ValueError, match="before adapt_domain"):
        rec.adapt_goals(HELD_OUT.all_goals()[:2], Budget())
    with pytest.raises(ValueError, match="at least one prior domain"):
        rec.init_memory((), Budget())
    maze = make_domain({"family": "pointmaze", "maze": "four-rooms-11x11"})
    with pytest.raises(ValueError, match="share state and action spaces"):
        rec.init_memory((HELD_OUT, maze), Budget())


def test_shipped_meta_policies_were_trained_with_the_family_presets():
    # A cold run with the preset must meta-train what is shipped: the sidecar
    # records the meta-training envs' random starts, shaping and control cost
    # (absent: none), the MAML-TRPO config and the iterations run (a
    # wall-clock cap may have cut them short of the config's).
    for family in ("minigrid", "pointmaze"):
        _, sidecar = load_memory(MEMORY_DIR, family)
        preset = training_preset("meta-aura", family)
        for field in ("meta_exploring_starts", "meta_reward_shaping", "meta_action_cost"):
            assert sidecar.get(field, 0.0) == preset.get(field, 0.0), (family, field)
        # ... on the prior the preset names, not the paper's suite's one-domain prior
        assert preset["meta_prior"] == sidecar["suite_id"], family
        assert prior_hash(get_suite(preset["meta_prior"]).prior()) == sidecar["prior_hash"]
        cold = maml_config_for(family, MetaAuraConfig(**preset), sidecar["seed"])
        shipped = MAMLConfig.from_dict(sidecar["maml_config"])
        assert cold.iterations == sidecar["meta_iterations"], family
        assert replace(cold, iterations=shipped.iterations) == shipped, family


def test_fine_tuning_cuts_episodes_where_meta_training_did() -> None:
    # The meta-policy learned to adapt from episodes of that length; the DRACO
    # arm it is compared with on PointMaze trains on 300-step episodes too.
    shipped = MAMLConfig.from_dict(load_memory(MEMORY_DIR, "pointmaze")[1]["maml_config"])
    assert finetune_config(MetaAuraConfig(), shipped, seed=0).max_episode_steps == 300
    assert finetune_config(MetaAuraConfig(), MAMLConfig.minigrid(), 0).max_episode_steps is None


def test_fine_tune_entropy_bonus_reaches_trpo_and_is_checked() -> None:
    minigrid = MAMLConfig.minigrid()
    assert finetune_config(MetaAuraConfig(), minigrid, 0).entropy_coeff == 0.0  # the paper's
    bonus = finetune_config(MetaAuraConfig(finetune_entropy_coeff=0.2), minigrid, 0)
    assert bonus.entropy_coeff == 0.2
    with pytest.raises(ValueError, match="finetune_entropy_coeff"):
        MetaAuraConfig(finetune_entropy_coeff=-0.1)


def test_the_run_seed_sets_the_config_seed_zero_included():
    from gdgr_bench.recognizers import make_recognizer

    for run_seed in (0, 3):
        assert make_recognizer("meta-aura", seed=run_seed).config.seed == run_seed
        # An override would be recorded for every seed and run for none but its own.
        with pytest.raises(ValueError, match="takes its seed from the run's"):
            make_recognizer("meta-aura", {"seed": "7"}, seed=run_seed)
    assert MetaAuraRecognizer(MetaAuraConfig(seed=7)).config.seed == 7
