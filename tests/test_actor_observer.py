from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

from gdgr_bench.envs import actor_observer


@pytest.mark.parametrize("control", ["external", "shipped"])
def test_aec_api(control: str) -> None:
    api_test(actor_observer.env(actor_control=control, observability=0.5), num_cycles=40)


def test_parallel_api() -> None:
    parallel_api_test(actor_observer.parallel_env(observability=0.5), num_cycles=40)


def test_seed_tests() -> None:
    seed_test(lambda: actor_observer.env(actor_control="shipped", noise=0.1), num_cycles=30)
    parallel_seed_test(lambda: actor_observer.parallel_env(actor_control="shipped"), num_cycles=30)


def test_shipped_actor_reaches_goal_and_observer_scores() -> None:
    env = actor_observer.parallel_env(actor_control="shipped", num_goals=2, legibility=0.5)
    obs, infos = env.reset(seed=3)
    assert "desired_goal" not in obs["observer"]
    steps = 0
    while "actor" in env.agents:
        obs, rewards, terms, truncs, infos = env.step({"actor": 0, "observer": 0})
        steps += 1
        if "actor" in env.agents:  # MiniGrid pays the task reward at the goal only
            # the legibility term: 0.5 * (1[observer right] - 1 / num_goals)
            assert rewards["actor"] == 0.5 * (rewards["observer"] - 0.5)
    # at the goal: the task's positive reward on top of it
    assert rewards["actor"] > 0.5 * (rewards["observer"] - 0.5)
    assert terms["actor"] and not truncs["actor"], "the shipped actor reaches its goal"
    assert steps < 40
    # the observer stays one cycle: its final guess, after the last step
    assert env.agents == ["observer"] and not terms["observer"] and not infos["observer"]
    assert obs["observer"]["observed"][0] == 1  # observability 1: the last step is seen
    with pytest.raises(ValueError, match="observer makes its final guess"):
        env.step({"actor": 0})
    obs, rewards, terms, truncs, infos = env.step({"observer": env.true_index})
    assert rewards == {"observer": 1.0} and terms == {"observer": True}
    assert truncs == {"observer": False} and env.agents == []
    assert infos["observer"]["true_goal"] == env.goals[env.true_index].name
    assert obs["observer"]["observed"][0] == 0  # nothing new after it


def test_without_feedback_the_observer_is_told_nothing_of_the_goal() -> None:
    env = actor_observer.parallel_env(actor_control="shipped", feedback=False)
    env.reset(seed=3)
    rewards_seen, infos_seen = [], []
    while env.agents:
        _, rewards, _, _, infos = env.step({"observer": env.true_index})  # always right
        rewards_seen.append(rewards["observer"])
        infos_seen.append(infos["observer"])
    assert set(rewards_seen) == {0.0} and all("true_goal" not in i for i in infos_seen)
    with pytest.raises(ValueError, match="feedback must be True or False"):
        actor_observer.parallel_env(feedback=1)


def test_bad_actions_raise() -> None:
    env = actor_observer.parallel_env()
    with pytest.raises(RuntimeError, match=r"call reset\(\) before state\(\)"):
        env.state()
    env.reset(seed=0)
    for guess in (7, -1):
        with pytest.raises(ValueError, match="not a goal index"):
            env.step({"actor": 0, "observer": guess})
    # not integers, as Discrete.contains has it: int() would take 1.0 and True
    for guess in (None, np.array([1]), "a", float("inf"), 1.7, 1.0, True, np.float32(2.0)):
        with pytest.raises(ValueError, match="goal index"):
            env.step({"actor": 0, "observer": guess})
    with pytest.raises(ValueError, match="actor action"):
        env.step({"actor": 9, "observer": 0})
    with pytest.raises(ValueError, match=r"lack \['actor'\]"):
        env.step({"observer": 0})
    # the shipped actor needs no actor action, only the observer's
    shipped = actor_observer.parallel_env(actor_control="shipped")
    shipped.reset(seed=0)
    shipped.step({"observer": 0})
    while shipped.agents:
        shipped.step({"observer": 0})
    with pytest.raises(RuntimeError, match="episode has ended"):
        shipped.step({"observer": 0})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_goals": 1000}, "exceeds the 48 goals"),
        ({"num_goals": 2.5}, "integer of at least 2"),
        ({"noise": 2.0}, "noise must be a probability"),
        ({"render_mode": "human"}, "render_mode"),
        ({"observability": None}, r"observability must be a number in \(0, 1\], got None"),
        ({"legibility": None}, "legibility must be a finite number, got None"),
        ({"legibility": float("nan")}, "legibility must be a finite number, got nan"),
    ],
)
def test_bad_arguments_raise_at_construction(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        actor_observer.parallel_env(domain="minigrid", **kwargs)


def test_observer_sees_only_the_step_just_observed() -> None:
    env = actor_observer.parallel_env(actor_control="shipped", observability=0.3)
    env.reset(seed=2)
    flags, previous = [], None
    while env.agents:
        obs, *_ = env.step({"observer": 0})
        seen = obs["observer"]
        flags.append(int(seen["observed"][0]))
        if not flags[-1]:
            assert not seen["observation"].any() and not seen["actor_action"].any()
        elif previous is not None:  # a new step, never the last one shown again
            assert not np.array_equal(seen["observation"], previous)
        previous = seen["observation"].copy() if flags[-1] else None
    assert 0 < sum(flags) < len(flags)


@pytest.mark.parametrize("domain", ["pointmaze", "panda-reach"])
def test_shipped_actor_on_continuous_domains(domain: str) -> None:
    parallel_api_test(
        actor_observer.parallel_env(domain=domain, actor_control="shipped"), num_cycles=15
    )
    parallel_seed_test(
        lambda: actor_observer.parallel_env(domain=domain, actor_control="shipped"),
        num_cycles=10,
    )


def test_pointmaze_parallel_api() -> None:
    env = actor_observer.parallel_env(domain="pointmaze", observability=0.2)
    parallel_api_test(env, num_cycles=20)
    obs, _ = env.reset(seed=0)
    assert obs["observer"]["observation"].shape == (4,)
    assert np.all(obs["observer"]["observed"] == 0)


@pytest.mark.parametrize("domain", ["minigrid", "pointmaze", "panda-reach"])
def test_rgb_array_draws_the_whole_episode(domain: str) -> None:
    env = actor_observer.parallel_env(
        domain=domain, actor_control="shipped", observability=0.5, render_mode="rgb_array"
    )
    env.reset(seed=0)
    first = env.render()
    steps = 0
    while env.agents and steps < 5:
        env.step({"observer": 0})
        steps += 1
    frame = env.render()
    env.close()
    assert isinstance(frame, np.ndarray) and frame.shape == (400, 400, 3)
    assert frame.dtype == np.uint8 and not np.array_equal(first, frame)
    # A view of everything: the actor's goal is starred from the start.
    assert np.all(first == (44, 160, 44), axis=-1).any()
    assert len(env._trail) == steps + 1


@pytest.mark.parametrize(
    ("control", "bad"),
    [("shipped", {"observer": 99}), ("external", {"actor": 1.5, "observer": 0})],
)
def test_a_refused_step_leaves_the_seeded_episode_as_it_was(control, bad):
    def episode(refused: dict | None) -> list:
        env = actor_observer.parallel_env(actor_control=control, observability=0.5, noise=0.5)
        env.reset(seed=7)
        if refused is not None:
            with pytest.raises(ValueError, match="not"):
                env.step(refused)
        trace = []
        while env.agents and len(trace) < 60:
            obs, *_ = env.step({"actor": 2, "observer": 0})
            seen = obs["observer"]
            trace.append((seen["observed"].tolist(), seen["observation"].tolist()))
        return trace

    assert episode(bad) == episode(None)
