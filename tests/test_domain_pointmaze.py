from __future__ import annotations

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from tensordict import TensorDict

from gdgr_bench.core import Goal
from gdgr_bench.domains import make_domain
from gdgr_bench.domains.pointmaze import (
    FOUR_ROOMS_11X11,
    FOUR_ROOMS_11X11_GRENVS,
    PointMazeDomain,
    random_maze,
    random_maze_domains,
)

torch.set_num_threads(1)

PAPER_GOALS = ("1x9", "1x6", "4x9", "9x1", "9x9")


@pytest.fixture(scope="module")
def domain() -> PointMazeDomain:
    return PointMazeDomain()


def test_building_an_env_prints_no_upstream_notice() -> None:
    # gymnasium-robotics prints a notice about its Adroit envs on import; a fresh
    # process (as every worker of a run is) must not pass it on.
    script = (
        "from gdgr_bench.domains import make_domain\n"
        "make_domain('pointmaze').make_env((1, 9)).reset(seed=0)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "Adroit" not in done.stderr, done.stderr


def test_four_rooms_layout(domain: PointMazeDomain) -> None:
    grid = np.asarray(FOUR_ROOMS_11X11)
    assert grid.shape == (11, 11)
    names = {g.name for g in domain.all_goals()}
    assert set(PAPER_GOALS) <= names
    assert "1x1" not in names
    assert len(names) == int((grid == 0).sum()) - 1
    assert domain.validate_goal("1x9") == Goal((1, 9))
    assert domain.validate_goal((1, 9)) == Goal((1, 9))
    assert domain.validate_goal(Goal((1, 9))) == Goal((1, 9))


@pytest.mark.parametrize(
    ("goal", "why"),
    [
        ("0x0", "wall"),
        ("5x5", "wall"),
        ((1, 1), "start"),
        ("12x3", "outside"),
        ("-1x2", "outside"),
        ((float("inf"), 1), "integer cell"),
        ((float("nan"), 1), "integer cell"),
        ((1.5, 9), "integer cell"),
    ],
)
def test_invalid_goals_raise(domain: PointMazeDomain, goal: object, why: str) -> None:
    with pytest.raises(ValueError, match=why) as info:
        domain.validate_goal(goal)  # type: ignore[arg-type]
    if isinstance(goal, str):
        assert goal in str(info.value)


def test_bad_domains_raise() -> None:
    with pytest.raises(ValueError, match="unknown maze"):
        PointMazeDomain(maze="nope")
    with pytest.raises(ValueError, match="wall"):
        PointMazeDomain(start=[0, 0])
    with pytest.raises(ValueError, match="border"):
        PointMazeDomain(maze_map=[[0, 0, 0], [0, 0, 0], [0, 0, 0]])
    split = [[1, 1, 1, 1, 1], [1, 0, 1, 0, 1], [1, 1, 1, 1, 1]]
    with pytest.raises(ValueError, match="unreachable"):
        PointMazeDomain(maze_map=split)


def test_random_maze_domains_are_seeded_and_of_the_meta_priors_kind() -> None:
    drawn = random_maze_domains(6, seed=3)
    assert [d.spec for d in drawn] == [d.spec for d in random_maze_domains(6, seed=3)]
    assert [d.spec for d in drawn] != [d.spec for d in random_maze_domains(6, seed=4)]
    for domain in drawn:
        assert domain.family == "pointmaze" and 6 <= len(domain.spec["maze_map"]) <= 9
        assert list(domain.spec["start"]) == [1, 1]
    assert random_maze_domains(0, seed=3) == ()
    with pytest.raises(ValueError, match="count"):
        random_maze_domains(-1, seed=3)


def test_random_maze_connected_and_bordered() -> None:
    for size in (6, 7, 8, 9):
        grid = np.asarray(random_maze(size, np.random.default_rng(size), 0.25))
        assert grid.shape == (size, size)
        assert (grid[0] == 1).all() and (grid[:, -1] == 1).all()
        assert grid[1, 1] == 0 and grid[1:-1, 1:-1].sum() > 0
        PointMazeDomain(maze_map=grid.tolist())  # raises if disconnected


def test_check_env_both_envs(domain: PointMazeDomain) -> None:
    env = domain.make_env("1x9")
    check_env(env.unwrapped)
    assert env.observation_space.shape == (4,)
    gc_env = domain.make_goal_conditioned_env()
    check_env(gc_env.unwrapped)
    obs, _ = gc_env.reset(seed=3)
    assert set(obs) == {"observation", "desired_goal"}
    assert obs["desired_goal"].dtype == np.float32
    assert Goal(tuple(int(v) for v in obs["desired_goal"])) in domain.all_goals()
    before = domain.env_steps
    gc_env.step(gc_env.action_space.sample())
    assert domain.env_steps == before + 1


@pytest.mark.parametrize(
    ("cell", "why"),
    [((1, -2), "outside"), ((0, 0), "wall"), ((1, 1), "start"), ((1.5, 9), "integer")],
)
def test_a_goal_cell_option_must_be_a_cell_to_head_for(
    domain: PointMazeDomain, cell: tuple, why: str
) -> None:
    env = domain.make_goal_conditioned_env()
    with pytest.raises(ValueError, match=why):
        env.reset(seed=0, options={"goal_cell": cell})
    obs, _ = env.reset(seed=0, options={"goal_cell": (1, 9)})
    assert obs["desired_goal"].tolist() == [1.0, 9.0]
    # an env of one goal refuses another, as PandaReach's does, where it ignored it
    with pytest.raises(ValueError, match="only for the goal-conditioned env"):
        domain.make_env("9x9").reset(seed=0, options={"goal_cell": (1, 9)})


def test_a_named_map_spelt_out_is_the_named_map() -> None:
    spelt = PointMazeDomain(maze_map=[list(row) for row in FOUR_ROOMS_11X11])
    assert spelt.spec == PointMazeDomain().spec
    assert spelt.domain_id == PointMazeDomain().domain_id  # its shipped memories are found


def test_sparse_reward_and_termination(domain: PointMazeDomain) -> None:
    env = domain.make_env("1x2")
    env.reset(seed=0)
    rewards, terminated = [], False
    for _ in range(100):
        _, reward, terminated, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        rewards.append(reward)
        if terminated:
            break
    assert terminated and info["success"]
    assert rewards[-1] == 0.0 and set(rewards[:-1]) == {-1.0}


def test_pickle(domain: PointMazeDomain) -> None:
    domain.generate_trajectory(Goal((1, 2)), 0.0, 0)  # builds the lazy rollout env
    clone = pickle.loads(pickle.dumps(domain))
    assert clone == domain
    env = pickle.loads(pickle.dumps(domain.make_env("9x9")))
    obs, _ = env.reset(seed=1)
    assert obs.shape == (4,)
    gc = pickle.loads(pickle.dumps(domain.make_goal_conditioned_env()))
    assert gc.reset(seed=1)[0]["observation"].shape == (4,)


def test_env_leaves_no_maze_file(domain: PointMazeDomain) -> None:
    """gymnasium-robotics' temporary MJCF is removed once MuJoCo has read it."""
    env = domain.make_env("9x9")
    path = env.unwrapped._maze.tmp_xml_file_path
    assert not os.path.exists(path)
    obs, _ = env.reset(seed=0)
    env.step(env.action_space.sample())
    assert obs.shape == (4,)


def test_spec_round_trip() -> None:
    for dom in (
        PointMazeDomain(),
        PointMazeDomain(maze_map=random_maze(7, np.random.default_rng(0), 0.2), start=[1, 1]),
    ):
        rebuilt = make_domain(dom.spec)
        assert isinstance(rebuilt, PointMazeDomain)
        assert rebuilt == dom and rebuilt.spec == dom.spec
        assert rebuilt.all_goals() == dom.all_goals()


def test_no_goal_leak(domain: PointMazeDomain) -> None:
    a = domain.generate_trajectory(domain.validate_goal("1x9"), 1.0, seed=5)
    b = domain.generate_trajectory(domain.validate_goal("9x1"), 1.0, seed=5)
    k = min(len(a), len(b), 50)
    assert k > 10
    assert a.steps[:k] == b.steps[:k]
    for step in a.steps:
        assert step.observation.shape == (4,) and step.observation.dtype == np.float32
        assert step.state is None
        assert step.action.shape == (2,) and step.action.dtype == np.float32


def test_generate_trajectory_deterministic(domain: PointMazeDomain) -> None:
    goal = domain.validate_goal("4x9")
    a = domain.generate_trajectory(goal, 0.1, seed=11)
    b = domain.generate_trajectory(goal, 0.1, seed=11)
    c = domain.generate_trajectory(goal, 0.1, seed=12)
    assert a.steps == b.steps and a.success == b.success
    assert a.steps != c.steps
    assert [s.t for s in a.steps] == list(range(len(a)))


def test_actor_reaches_near_goal_and_state_position(domain: PointMazeDomain) -> None:
    goal = domain.validate_goal("2x3")
    traj = domain.generate_trajectory(goal, 0.0, seed=0)
    assert traj.success and len(traj) < 150
    first = domain.state_position(traj.steps[0])
    assert np.all(np.abs(first - np.array([1.0, 1.0])) <= 0.26)
    last = domain.state_position(traj.steps[-1])
    assert np.linalg.norm(last - goal.as_array()) < 0.8
    assert domain.goal_distance(traj.steps[-1], goal) < domain.goal_distance(traj.steps[0], goal)


def test_log_likelihood_prefers_true_goal(domain: PointMazeDomain) -> None:
    true, far = domain.validate_goal("1x9"), domain.validate_goal("9x1")
    traj = domain.generate_trajectory(true, 0.1, seed=2)
    lp_true = domain.actor_log_likelihood(traj.steps, true, 0.1)
    lp_far = domain.actor_log_likelihood(traj.steps, far, 0.1)
    assert lp_true.shape == (len(traj),) and np.all(np.isfinite(lp_true))
    assert lp_true.sum() > lp_far.sum() + 50
    uniform = domain.actor_log_likelihood(traj.steps, true, 1.0)
    assert np.allclose(uniform, np.log(0.25))


def test_torchrl_module_matches_fast_path(domain: PointMazeDomain) -> None:
    from gdgr_bench.actors.pointmaze import PointMazeActor

    actor = PointMazeActor.from_shipped()
    goal = domain.validate_goal("9x9")
    steps = domain.generate_trajectory(goal, 0.0, seed=0).steps[:40]
    obs = np.stack([s.observation for s in steps])
    actions = np.stack([s.action for s in steps])
    mean, std = actor.action_distribution(domain, obs, goal)
    td = TensorDict(
        {"features": torch.as_tensor(actor.features(domain, obs, goal), dtype=torch.float32)},
        batch_size=[len(obs)],
    )
    with torch.no_grad():
        out = actor.module(td)
        dist = actor.module.get_dist(td)
        torch_lp = dist.log_prob(torch.as_tensor(actions)).double().numpy()
    assert torch_lp.shape == (len(obs),)  # TanhNormal sums over the action dimension
    assert out["action"].shape == (len(obs), 2)
    np.testing.assert_allclose(out["loc"].numpy(), mean, atol=1e-5)
    np.testing.assert_allclose(out["scale"].numpy(), std, atol=1e-6)
    np.testing.assert_allclose(actor.log_prob(domain, obs, goal, actions), torch_lp, atol=2e-2)


def test_expert_cruise_speed_changes_only_the_speed(domain: PointMazeDomain) -> None:
    from gdgr_bench.actors.pointmaze import EXPERT_TOP_SPEED, expert_action

    goal = domain.validate_goal("9x9")
    steps = domain.generate_trajectory(goal, 0.0, seed=0).steps
    features = domain.planner.features(np.stack([s.observation for s in steps]), (9, 9))
    at_rest = features.copy()
    at_rest[:, 4:6] = 0.0
    slow = expert_action(at_rest, cruise_speed=0.1)  # 1.5 * 0.1 m/s: never saturates
    fast = expert_action(at_rest, cruise_speed=EXPERT_TOP_SPEED)
    np.testing.assert_allclose(np.linalg.norm(slow, axis=1), 0.15, atol=1e-9)
    # The same aim at either speed: fast is slow scaled up, then clipped per axis.
    np.testing.assert_allclose(np.clip(slow * EXPERT_TOP_SPEED / 0.1, -1, 1), fast, atol=1e-9)
    np.testing.assert_array_equal(expert_action(features), expert_action(features, None))


def test_actor_action_acts_as_the_suites_actor(domain: PointMazeDomain) -> None:
    # One actor_action call per step on one rng draws what generate_trajectory
    # draws, so the PettingZoo env's shipped actor is the suites' actor.
    goal = domain.validate_goal("1x9")
    traj = domain.generate_trajectory(goal, 0.3, seed=4)
    rng = np.random.default_rng(4)
    for step in traj.steps[:60]:
        np.testing.assert_array_equal(domain.actor_action(step, goal, 0.3, rng), step.action)
    with pytest.raises(ValueError, match="noise"):
        domain.actor_action(traj.steps[0], goal, -0.1, rng)


def test_the_authors_four_rooms_map_is_named_and_the_actor_reaches_the_papers_goals() -> None:
    # The authors' generator: border walls, a wall cross through the middle
    # row and column, doorways a quarter and three quarters along each wall.
    n = 11
    walls = {(r, c) for r in range(n) for c in range(n) if r in (0, n - 1) or c in (0, n - 1)}
    walls |= {(r, n // 2) for r in range(1, n - 1) if r not in (n // 4, 3 * n // 4)}
    walls |= {(n // 2, c) for c in range(1, n - 1) if c not in (n // 4, 3 * n // 4)}
    expected = [[int((r, c) in walls) for c in range(n)] for r in range(n)]
    assert [list(row) for row in FOUR_ROOMS_11X11_GRENVS] == expected
    grid = np.array(expected)
    assert (grid == grid.T).all() and not (np.array(FOUR_ROOMS_11X11) == grid).all()
    domain = PointMazeDomain(maze="four-rooms-11x11-grenvs")
    assert domain.spec == PointMazeDomain(maze_map=expected).spec
    for goal in ("1x9", "1x6", "4x9", "9x1", "9x9"):
        assert domain.generate_trajectory(domain.validate_goal(goal), 0.0, seed=0).success
