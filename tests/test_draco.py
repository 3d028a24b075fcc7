from __future__ import annotations

import json
import logging
import warnings
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import torch
from gdgr_bench.baselines.deep_common import (
    ActionCost,
    ExploringStarts,
    MemoryMismatchWarning,
    PolicyScorer,
    PotentialShaping,
    _SpacesEnv,
    memory_stem,
)
from gdgr_bench.baselines.distances import wasserstein_l1
from gdgr_bench.baselines.draco import DracoConfig, DracoRecognizer
from gdgr_bench.baselines.trpo import TRPO, TRPOConfig

from gdgr_bench.core import Budget, ObservationStep
from gdgr_bench.domains import make_domain

torch.set_num_threads(1)


def tiny(iterations: int = 12, **kw) -> DracoConfig:
    trpo = TRPOConfig(batch_episodes=8, num_envs=4, max_episode_steps=60)
    return DracoConfig(iterations=iterations, trpo=trpo, **kw)


@pytest.fixture(scope="module")
def minigrid():
    return make_domain({"family": "minigrid"})


@pytest.fixture(scope="module")
def trained(minigrid, tmp_path_factory):
    """A DRACO instance trained on 7x1 and 1x7, its memory saved in a folder."""
    folder = tmp_path_factory.mktemp("draco-memory")
    rec = DracoRecognizer(tiny(memory_dir=str(folder)), seed=3)
    rec.adapt_domain(minigrid, Budget())
    before = minigrid.env_steps
    rec.adapt_goals([minigrid.validate_goal("7x1"), minigrid.validate_goal("1x7")], Budget())
    # for the count test: the module's later tests adapt this instance further
    rec.grad_updates_of_training = rec.grad_updates
    return rec, minigrid.env_steps - before, folder


def _play(rec, steps):
    rec.reset_problem()
    for step in steps:
        rec.observe(step)
    return rec.posterior()


def test_ranks_true_goal_first_on_full_observation(trained, minigrid):
    rec, spent, _ = trained
    assert spent > 0 and rec.grad_updates_of_training == 24
    for index, name in enumerate(("7x1", "1x7")):
        trajectory = minigrid.generate_trajectory(minigrid.validate_goal(name), 0.0, seed=5)
        posterior = _play(rec, trajectory.steps)
        assert posterior.shape == (2,) and np.isclose(posterior.sum(), 1.0)
        assert int(np.argmax(posterior)) == index, (name, posterior, rec.distances())


def test_scorer_gives_each_goals_policy(trained, minigrid):
    rec, _, _ = trained
    assert rec.scorer("7x1") is not rec.scorer("1x7")
    with pytest.raises(KeyError, match="4x4"):
        rec.scorer("4x4")
    steps = minigrid.generate_trajectory(minigrid.validate_goal("7x1"), 0.0, seed=5).steps
    views = np.stack([s.observation for s in steps])
    probs = rec.action_distribution(views, "7x1").probs
    assert probs.shape == (len(steps), 3)
    assert not np.allclose(probs, rec.action_distribution(views, "1x7").probs)
    with pytest.raises(KeyError, match="4x4"):
        rec.action_distribution(views, "4x4")


def test_goal_recall_costs_no_env_step(trained, minigrid):
    rec, _, _ = trained
    grads = rec.grad_updates
    before = minigrid.env_steps
    rec.adapt_domain(minigrid, Budget())
    rec.adapt_goals([minigrid.validate_goal("1x7")], Budget())
    assert minigrid.env_steps == before and rec.grad_updates == grads
    assert rec.posterior().tolist() == [1.0]


def test_memory_files_round_trip(trained, minigrid):
    rec, _, folder = trained
    stem = memory_stem(minigrid.domain_id, "7x1")
    state = torch.load(folder / f"{stem}.pt", weights_only=True)
    assert state["obs_dim"] == 148 and state["discrete"] is True
    meta = json.loads((folder / f"{stem}.json").read_text())
    assert meta["domain_spec"] == minigrid.spec and meta["goal"] == "7x1"
    assert meta["seed"] == 3 and meta["recognizer_config"]["iterations"] == 12
    again = DracoRecognizer(tiny(memory_dir=str(folder)), seed=3)
    again.adapt_domain(minigrid, Budget())
    before = minigrid.env_steps
    goals = [minigrid.validate_goal("7x1"), minigrid.validate_goal("1x7")]
    again.adapt_goals(goals, Budget())
    assert minigrid.env_steps == before and again.grad_updates == 0
    rec.adapt_goals(goals, Budget())  # recalled: the fixture may hold another goal set
    steps = minigrid.generate_trajectory(goals[0], 0.0, seed=9).steps
    np.testing.assert_array_equal(_play(again, steps), _play(rec, steps))


def test_a_stored_policy_trained_with_other_aids_is_used_with_a_warning(trained, minigrid):
    _, _, folder = trained
    again = DracoRecognizer(tiny(memory_dir=str(folder), reward_shaping=1.0), seed=3)
    again.adapt_domain(minigrid, Budget())
    before = minigrid.env_steps
    with pytest.warns(MemoryMismatchWarning) as caught:
        again.adapt_goals([minigrid.validate_goal("7x1")], Budget())
    assert minigrid.env_steps == before  # loaded, not retrained
    messages = " ".join(str(w.message) for w in caught)
    assert "trained otherwise than this config asks (reward_shaping: 0.0 -> 1.0)" in messages
    # the budget, the stopping rules and TRPO's settings too, its seed aside
    # (they were not compared: a 12-iteration policy served a 300-iteration run)
    longer = tiny(memory_dir=str(folder), iterations=300, success_target=0.9)
    longer.trpo = replace(longer.trpo, max_kl=0.02)
    other = DracoRecognizer(longer, seed=4)
    other.adapt_domain(minigrid, Budget())
    with pytest.warns(MemoryMismatchWarning) as caught:
        other.adapt_goals([minigrid.validate_goal("7x1")], Budget())
    message = str(caught[0].message)
    assert "iterations: 12 -> 300; success_target: None -> 0.9; trpo.max_kl" in message
    assert "trpo.seed" not in message
    same = DracoRecognizer(tiny(memory_dir=str(folder)), seed=3)
    same.adapt_domain(minigrid, Budget())
    with warnings.catch_warnings():
        warnings.simplefilter("error", MemoryMismatchWarning)
        same.adapt_goals([minigrid.validate_goal("7x1")], Budget())


def test_shipped_memory_missing_falls_back_to_training(caplog):
    domain = make_domain({"family": "minigrid", "size": 6})
    rec = DracoRecognizer(tiny(iterations=1, memory="shipped"))
    rec.adapt_domain(domain, Budget())
    with caplog.at_level(logging.WARNING, logger="gdgr_bench.baselines.draco"):
        rec.adapt_goals([domain.validate_goal("4x4")], Budget())
    assert "no shipped memory" in caplog.text and "training it instead" in caplog.text
    assert domain.env_steps > 0 and rec.grad_updates == 1


def test_continuous_distance_is_the_closed_form_wasserstein():
    # A Gaussian TRPO policy on a 3-D Box: the scorer's distance must be
    # E||a - clip(N(mu, s))||_1, not ||a - mu||_1.
    spaces = _SpacesEnv(gym.spaces.Box(-1, 1, (6,)), gym.spaces.Box(-1, 1, (3,)))
    trainer = TRPO(lambda: spaces, TRPOConfig(num_envs=1, seed=1))
    scorer = PolicyScorer(trainer)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(4, 6)).astype(np.float32)
    actions = [rng.uniform(-1, 1, 3).astype(np.float32) for _ in range(4)]
    got = scorer.distances(obs, actions)
    dist = trainer.action_distribution(obs)
    loc, scale = dist.base_dist.loc.detach().numpy(), dist.base_dist.scale.detach().numpy()
    for i in range(4):
        want = wasserstein_l1(
            actions[i][None], mean=loc[i : i + 1], std=scale[i : i + 1], low=-1.0, high=1.0
        )
        assert got[i] == pytest.approx(want)
        assert got[i] != pytest.approx(np.abs(actions[i] - np.clip(loc[i], -1, 1)).sum())


def _sure_discrete_scorer(direction: str) -> tuple[PolicyScorer, TRPO]:
    # A categorical policy on Discrete(3, start=1) whose logits are (200, 0, 0)
    # everywhere: in float32 the other two probabilities round to exactly 0.
    spaces = _SpacesEnv(gym.spaces.Box(-1, 1, (4,)), gym.spaces.Discrete(3, start=1))
    trainer = TRPO(lambda: spaces, TRPOConfig(num_envs=1, seed=1))
    last = [m for m in trainer._policy_net if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.tensor([200.0, 0.0, 0.0]))
    return PolicyScorer(trainer, kl_direction=direction), trainer  # type: ignore[arg-type]


@pytest.mark.parametrize("direction", ["policy_to_observed", "observed_to_policy"])
def test_discrete_distance_of_a_sure_policy_uses_the_env_labels(direction):
    scorer, _ = _sure_discrete_scorer(direction)
    obs = np.zeros((3, 4), np.float32)
    # Label 1 is the policy's column 0, the action it is sure of.
    got = scorer.distances(obs, [1, 2, 3])
    assert np.all(np.isfinite(got)), got
    assert got[0] < got[1] and got[1] == pytest.approx(got[2])
    if direction == "observed_to_policy":
        # KL(q || p) with log p from the logits in float64: p = (1, e^-200, e^-200).
        s = 1e-3
        q = np.array([1 - s + s / 3, s / 3, s / 3])
        log_p = np.array([0.0, -200.0, -200.0]) - np.log1p(2 * np.exp(-200.0))
        assert got[0] == pytest.approx(float(np.sum(q * (np.log(q) - log_p))), rel=1e-9)


def test_passes_check_recognizer():
    from gdgr_bench.recognizers import check_recognizer

    config = DracoConfig(
        iterations=1, trpo=TRPOConfig(batch_episodes=2, num_envs=2, max_episode_steps=20)
    )
    check_recognizer(lambda: DracoRecognizer(config, seed=0), "gdgr/minigrid-tiny-v0")


def test_bad_config_is_a_value_error():
    with pytest.raises(ValueError, match="temperature"):
        DracoConfig(temperature=0.0)
    with pytest.raises(ValueError, match="memory"):
        DracoConfig(memory="warm")


def test_potential_shaping_prices_progress_at_the_discounted_value():
    domain = make_domain({"family": "pointmaze", "maze": "four-rooms-11x11"})
    goal = domain.validate_goal("9x9")
    gamma, coef = 0.99, 20.0
    env = PotentialShaping(domain.make_env(goal), domain, goal, coef, gamma)
    obs, _ = env.reset(seed=0)

    def potential(observation):
        step = ObservationStep(t=0, observation=np.asarray(observation, np.float32), action=0)
        steps = coef * domain.goal_distance(step, goal)
        return -(1.0 - gamma**steps) / (1.0 - gamma)

    assert env._phi == pytest.approx(potential(obs))
    assert -1.0 / (1.0 - gamma) < env._phi < 0.0  # bounded: no reward for staying far
    # Of two pushes, the one that ends nearer the goal (along the walls) earns more.
    shaped, ends = [], []
    for action in ([1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]):
        env.reset(seed=0)
        total = 0.0
        for _ in range(10):
            obs, reward, terminated, truncated, _ = env.step(np.asarray(action, np.float32))
            total += reward
        shaped.append(total)
        ends.append(env._phi)
        assert env._phi == pytest.approx(potential(obs))
    assert np.argmax(shaped) == np.argmax(ends) and np.argmin(shaped) == np.argmin(ends)
    assert max(ends) > min(ends)
    env.close()


def test_potential_shaping_on_minigrid_reads_the_env_state():
    """MiniGrid's egocentric view has no position: the shaping asks the env for it."""
    domain = make_domain({"family": "minigrid"})
    goal = domain.validate_goal("4x4")
    gamma = 0.99
    env = PotentialShaping(domain.make_env(goal), domain, goal, 1.0, gamma)
    env.reset(seed=0)
    table = domain.distance_table(goal)

    def potential():
        x, y, d = domain.env_state(env)
        return -(1.0 - gamma ** table[x, y, d]) / (1.0 - gamma)

    assert env._phi == pytest.approx(potential())
    forward, right = 2, 1
    # From (1, 1) facing east, forward is a shortest-path action toward 4x4:
    # one step of progress is worth exactly 1 at this potential.
    _, reward, *_ = env.step(forward)
    assert reward == pytest.approx(1.0) and env._phi == pytest.approx(potential())
    env.step(right)  # faces south: still on a shortest path
    env.step(right)  # faces west: away from the goal
    _, reward, *_ = env.step(forward)
    assert reward < 0.0
    env.close()


def test_action_cost_charges_the_applied_action_and_nothing_else():
    domain = make_domain({"family": "pointmaze", "maze": "four-rooms-11x11"})
    goal = domain.validate_goal("9x9")
    plain, charged = domain.make_env(goal), ActionCost(domain.make_env(goal), 0.25)
    plain.reset(seed=0)
    charged.reset(seed=0)
    # (2, -0.5) is applied as (1, -0.5): the cost is 0.25 * (1 + 0.25).
    for action in ([2.0, -0.5], [0.0, 0.0], [-0.3, 0.4]):
        a = np.asarray(action, np.float32)
        obs, reward, *_ = plain.step(a)
        obs_c, reward_c, *_ = charged.step(a)
        applied = np.clip(a, -1.0, 1.0)
        assert np.array_equal(obs, obs_c)  # the dynamics are untouched
        assert reward_c == pytest.approx(reward - 0.25 * float(np.sum(applied**2)))
    plain.close()
    charged.close()


def test_action_cost_is_refused_on_discrete_actions_and_when_negative(minigrid):
    with pytest.raises(ValueError, match="action_cost"):
        DracoConfig(action_cost=-0.1)
    rec = DracoRecognizer(tiny(action_cost=0.1), seed=0)
    with pytest.raises(ValueError, match="action_cost=0.1, but minigrid actions"):
        rec.adapt_domain(minigrid, Budget())
    with pytest.raises(ValueError, match="Box actions"):
        ActionCost(minigrid.make_env(minigrid.validate_goal("4x4")), 0.1)


def test_action_cost_changes_training_but_not_the_steps_billed():
    domain = make_domain({"family": "pointmaze", "maze": "four-rooms-11x11"})
    goal = domain.validate_goal("1x6")
    trpo = TRPOConfig(batch_episodes=4, num_envs=2, max_episode_steps=30)
    states, spent = [], []
    for cost in (0.0, 0.5):
        rec = DracoRecognizer(DracoConfig(iterations=2, trpo=trpo, action_cost=cost), seed=2)
        rec.adapt_domain(domain, Budget())
        before = domain.env_steps
        rec.adapt_goals([goal], Budget())
        spent.append(domain.env_steps - before)
        states.append(rec.scorer("1x6").trainer.policy.state_dict())
    assert spent[0] == spent[1] == 2 * 4 * 30
    assert any(not torch.equal(states[0][k], states[1][k]) for k in states[0])


@pytest.mark.parametrize(
    "spec", [{"family": "minigrid"}, {"family": "pointmaze", "maze": "four-rooms-11x11"}]
)
def test_exploring_starts_draw_seeded_starts_off_the_goal(spec):
    domain = make_domain(spec)
    goal = domain.all_goals()[0]
    view = "symbolic" if domain.family == "minigrid" else "observation"

    def start_cell(env, seed):
        obs, _ = env.reset(seed=seed)
        if domain.family == "minigrid":
            return tuple(int(v) for v in obs[:2])  # (x, y); the goal is "XxY"
        step = ObservationStep(t=0, observation=np.asarray(obs, np.float32), action=0)
        cell = domain.planner.xy_to_cell(domain.state_position(step))
        return tuple(int(v) for v in np.rint(cell))

    plain = domain.make_env(goal, view=view)
    exploring = ExploringStarts(domain.make_env(goal, view=view))
    starts = [start_cell(exploring, seed) for seed in range(40)]
    assert len(set(starts)) > 10  # spread over the domain ...
    goal_cell = tuple(int(v) for v in goal.coords)
    assert goal_cell not in starts  # ... never on the goal
    assert starts == [start_cell(exploring, seed) for seed in range(40)]  # seeded
    # The plain env still starts where the domain says, whatever the seed.
    assert len({start_cell(plain, seed) for seed in range(5)}) == 1
    # A share of 0.5: some episodes start where the domain says, some elsewhere.
    half = ExploringStarts(domain.make_env(goal, view=view), 0.5)
    halves = [start_cell(half, seed) for seed in range(40)]
    at_start = sum(cell == start_cell(plain, 0) for cell in halves)
    assert 8 < at_start < 32
    plain.close()
    exploring.close()
    half.close()


def test_exploring_starts_on_a_domain_without_them_is_a_value_error():
    with pytest.raises(ValueError, match="exploring_starts"):
        DracoConfig(exploring_starts=1.5)
    with pytest.raises(ValueError, match="exploring_starts"):
        DracoConfig(exploring_starts=True)  # a share, not a switch
    rec = DracoRecognizer(tiny(exploring_starts=1.0), seed=0)
    with pytest.raises(ValueError, match="panda-reach envs have no random start"):
        rec.adapt_domain(make_domain({"family": "panda-reach"}), Budget())


def test_exploring_starts_training_is_deterministic(minigrid):
    states = []
    for _ in range(2):
        rec = DracoRecognizer(tiny(iterations=3, exploring_starts=1.0), seed=1)
        rec.adapt_domain(minigrid, Budget())
        rec.adapt_goals([minigrid.validate_goal("4x4")], Budget())
        states.append(rec.scorer("4x4").trainer.policy.state_dict())
    assert states[0].keys() == states[1].keys()
    assert all(torch.equal(states[0][k], states[1][k]) for k in states[0])


def test_a_resumed_problem_bills_the_memories_its_killed_run_had_saved(tmp_path) -> None:
    from gdgr_bench.harness import evaluate
    from gdgr_bench.harness.evaluate import journal_path, run_key_of

    overrides = {
        "iterations": 2,
        "trpo": {"num_envs": 4, "batch_episodes": 4, "hidden": [16, 16]},
        "memory_dir": str(tmp_path / "memory"),
    }

    def run(out, resume=False):
        return evaluate(
            "draco",
            "gdgr/minigrid-tiny-v0",
            seeds=[0],
            out=out,
            resume=resume,
            config_overrides=overrides,
            preset=False,
            progress=False,
        )

    out = tmp_path / "run.json"
    straight = run(out)
    # As a run killed in problem 1 once its goals' memories were saved leaves
    # it: the journal holds problem 0's record only, the memory folder all.
    lines = [{"type": "header", "run_key": run_key_of(straight)}]
    lines.append({"type": "record", "record": straight.records[0]})
    journal_path(out).write_text("".join(json.dumps(line) + "\n" for line in lines))
    out.unlink()
    resumed = run(out, resume=True)

    def steps(results):
        return [{k: v["env_steps"] for k, v in r["phases"].items()} for r in results.records]

    assert steps(straight)[1]["adapt_goals"] > 0  # problem 1 trains goals of its own
    # each problem bills what the straight run billed: loaded at no cost, the
    # goals problem 1 had trained cost it nothing before
    assert steps(resumed) == steps(straight)
    assert [r["final_posterior"] for r in resumed.records] == [
        r["final_posterior"] for r in straight.records
    ]
    # a memory trained in another run, or another problem, still costs nothing
    overrides["kl_smoothing"] = 0.002  # another config: another run
    other = evaluate(
        "draco",
        "gdgr/minigrid-tiny-v0",
        seeds=[0],
        config_overrides=overrides,
        preset=False,
        progress=False,
    )
    assert sum(s["adapt_goals"] for s in steps(other)) == 0
