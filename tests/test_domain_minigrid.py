"""Tests of the MiniGrid domain and its shipped TorchRL actor (real minigrid, no mocks)."""

from __future__ import annotations

import importlib.util
import pickle
import warnings

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from gdgr_bench.core import Goal, ObservationStep
from gdgr_bench.domains import make_domain
from gdgr_bench.domains.layouts import random_lava_layout
from gdgr_bench.domains.minigrid import MiniGridDomain, random_lava_domains

torch.set_num_threads(1)

LAVA = [[3, 3], [4, 5], [6, 2]]


@pytest.fixture(scope="module")
def empty() -> MiniGridDomain:
    return MiniGridDomain()


@pytest.fixture(scope="module")
def lava() -> MiniGridDomain:
    return MiniGridDomain(lava=LAVA)


# ---------------------------------------------------------------- goal space
@pytest.mark.parametrize(
    ("goal", "why"),
    [
        ("0x3", "wall"),
        ((8, 8), "wall"),
        ("3x3", "lava"),
        (Goal((4, 5)), "lava"),
        ("1x1", "start"),
        ((12, 3), "outside"),
        ("-1x2", "outside"),
        ((2.5, 3), "not a grid cell"),
        ((1, 2, 3), "coordinates"),
    ],
)
def test_invalid_goal_raises_naming_it(lava: MiniGridDomain, goal, why: str) -> None:
    with pytest.raises(ValueError, match=why) as info:
        lava.validate_goal(goal)
    if why in ("wall", "lava", "start", "outside"):
        name = (
            goal.name
            if isinstance(goal, Goal)
            else (goal if isinstance(goal, str) else "x".join(map(str, goal)))
        )
        assert repr(name) in str(info.value)


def test_goal_forms_and_order(lava: MiniGridDomain) -> None:
    assert lava.validate_goal("7x1") == lava.validate_goal((7, 1)) == Goal((7, 1))
    assert lava.validate_goal(Goal((7.0, 1.0), discrete=False)) == Goal((7, 1))
    goals = lava.all_goals()
    assert len(goals) == 7 * 7 - 1 - len(LAVA)
    assert goals == lava.all_goals() and goals[0].name == "2x1" and goals[-1].name == "7x7"
    assert all(g.discrete for g in goals)
    assert lava.sample_goal(np.random.default_rng(0)) in goals


@pytest.mark.parametrize(
    ("text", "coords"),
    [
        ("7x1", (7, 1)),
        (" 7x1 ", (7, 1)),
        ("-1x3", (-1, 3)),
        ("0.10,-0.05,0.12", (0.1, -0.05, 0.12)),
    ],
)
def test_goal_names_parse_to_their_coordinates(text: str, coords: tuple) -> None:
    assert Goal.from_name(text).coords == coords


@pytest.mark.parametrize(
    "text", [" 7 x 1", "1_000x2", "7x", "1.5", "nan,1", "1e999,2", "7x1,2", ""]
)
def test_goal_names_out_of_the_two_spellings_are_refused(text: str) -> None:
    # Python's int() and float() take these; a goal keyed by such a string
    # would not be the goal its canonical name keys in a results file.
    with pytest.raises(ValueError, match="cannot parse goal name"):
        Goal.from_name(text)


def test_walled_in_cell_is_not_a_goal() -> None:
    domain = MiniGridDomain(lava=[[6, 7], [7, 6]])
    assert Goal((7, 7)) not in domain.all_goals()
    with pytest.raises(ValueError, match="'7x7' is unreachable"):
        domain.validate_goal("7x7")


@pytest.mark.parametrize(
    ("kwargs", "why"),
    [
        ({"lava": [[1, 1]]}, "start"),
        ({"lava": [[0, 4]]}, "outside"),
        ({"lava": [[2, 2], [2, 2]]}, "twice"),
        ({"start_dir": 4}, "start_dir"),
        ({"size": 2}, "size"),
        ({"max_steps": 0}, "max_steps"),
        ({"lava": [[2, 1], [1, 2]]}, "no goal"),
        ({"lava": [[3.7, 3.2]]}, "not an"),  # int() would take it for 3x3
        ({"start": (1.9, 1)}, "not an"),
    ],
)
def test_bad_layout_raises(kwargs: dict, why: str) -> None:
    with pytest.raises(ValueError, match=why):
        MiniGridDomain(**kwargs)


def test_a_spec_key_that_is_no_parameter_is_named() -> None:
    from gdgr_bench.domains import make_domain

    message = r"key 'sizee' is not a parameter of the 'minigrid' family\. Did you mean 'size'\?"
    with pytest.raises(ValueError, match=message):
        make_domain({"family": "minigrid", "sizee": 7})


def test_layout_properties(lava: MiniGridDomain) -> None:
    assert lava.lava == [(3, 3), (4, 5), (6, 2)]
    assert len(lava.walls) == 4 * 8 and (0, 0) in lava.walls and (4, 8) in lava.walls
    assert lava.has_symbolic_state and lava.supports_pddl and lava.num_actions == 3
    assert lava.observation_shape == (148,)


# ---------------------------------------------------------------------- envs
@pytest.mark.parametrize("view", ["observation", "symbolic"])
def test_check_env(lava: MiniGridDomain, view: str) -> None:
    with warnings.catch_warnings():
        # check_env notes that it was handed the step-counting wrapper: expected.
        warnings.filterwarnings("ignore", message=".*different from the unwrapped")
        warnings.filterwarnings("ignore", message=".*alternative render modes")
        check_env(lava.make_env("7x7", view))
        check_env(lava.make_goal_conditioned_env(view))


def test_env_semantics_and_counting() -> None:
    domain = MiniGridDomain(lava=[[3, 1]])
    env = domain.make_env("2x1")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (148,) and obs.dtype == np.float32 and obs[-1] == 0
    before = domain.env_steps
    obs, reward, terminated, truncated, info = env.step(2)  # forward onto the goal
    assert terminated and not truncated and info["is_success"]
    assert reward == pytest.approx(1 - 0.9 * 1 / domain.max_steps)
    assert domain.env_steps == before + 1
    env = domain.make_env("7x7", "symbolic")
    env.reset(seed=0)
    env.step(2)
    state, reward, terminated, _, info = env.step(2)  # into lava at (3, 1)
    assert terminated and reward == 0.0 and not info["is_success"]
    assert state.tolist() == [3, 1, 0]
    with pytest.raises(ValueError, match="Discrete"):
        env.step(3)


def test_goal_conditioned_resamples_goals(lava: MiniGridDomain) -> None:
    env = lava.make_goal_conditioned_env()
    goals = set()
    for seed in range(30):
        obs, _ = env.reset(seed=seed)
        assert obs["desired_goal"].dtype == np.float32
        goals.add(Goal(tuple(int(c) for c in obs["desired_goal"])))
    assert len(goals) > 10 and goals <= set(lava.all_goals())
    first = [env.reset(seed=3)[0]["desired_goal"].tolist() for _ in range(2)]
    assert first[0] == first[1]


def test_pickle(lava: MiniGridDomain) -> None:
    for env in (lava.make_env("7x7"), lava.make_goal_conditioned_env("symbolic")):
        env.reset(seed=1)
        env.step(2)
        clone = pickle.loads(pickle.dumps(env))
        assert clone.unwrapped.agent_pos == env.unwrapped.agent_pos
    lava.generate_trajectory("7x7", 0.0, 0)  # builds the live rollout env and caches
    clone = pickle.loads(pickle.dumps(lava))
    assert clone == lava
    assert (
        clone.generate_trajectory("7x7", 0.3, 5).steps
        == lava.generate_trajectory("7x7", 0.3, 5).steps
    )


def test_spec_round_trip(lava: MiniGridDomain) -> None:
    assert make_domain(lava.spec) == lava
    assert make_domain("minigrid") == MiniGridDomain()
    assert make_domain(lava.spec).domain_id == lava.domain_id
    assert MiniGridDomain(lava=[[4, 5], [3, 3], [6, 2]]) == lava  # order-free


# ------------------------------------------------------------- trajectories
def test_no_goal_leak_in_observations(lava: MiniGridDomain) -> None:
    a = lava.generate_trajectory("7x1", 1.0, seed=11)
    b = lava.generate_trajectory("1x7", 1.0, seed=11)
    assert a.steps[0] == b.steps[0]
    n = min(len(a), len(b), 5)
    assert a.steps[:n] == b.steps[:n]  # pure noise: the same walk under both goals


def test_trajectory_matches_env(lava: MiniGridDomain) -> None:
    traj = lava.generate_trajectory("7x7", 0.2, seed=3)
    env = lava.make_env("7x7")
    obs, _ = env.reset(seed=0)
    for step in traj.steps:
        assert isinstance(step, ObservationStep) and isinstance(step.action, int)
        assert np.array_equal(step.observation, obs)
        assert step.observation.shape == (148,) and len(step.state) == 3
        obs, *_ = env.step(step.action)
    assert [s.t for s in traj.steps] == list(range(len(traj)))


def test_generate_trajectory_deterministic(lava: MiniGridDomain) -> None:
    one = lava.generate_trajectory("4x7", 0.3, seed=7)
    two = lava.generate_trajectory("4x7", 0.3, seed=7)
    other = lava.generate_trajectory("4x7", 0.3, seed=8)
    assert one.steps == two.steps and one.success == two.success
    assert one.steps != other.steps
    with pytest.raises(ValueError, match="noise"):
        lava.generate_trajectory("4x7", 1.5, seed=0)


@pytest.mark.parametrize("layout", [[], LAVA, [[2, 2], [5, 4], [4, 2], [6, 6]]])
def test_actor_reaches_goals_on_shortest_paths(layout: list) -> None:
    domain = MiniGridDomain(lava=layout)
    start = domain.start_state
    for goal in domain.all_goals():
        traj = domain.generate_trajectory(goal, 0.0, seed=0)
        assert traj.success, goal
        assert len(traj) <= 1.2 * domain.distance_table(goal)[start]


def test_actor_log_likelihood_prefers_true_goal(lava: MiniGridDomain) -> None:
    traj = lava.generate_trajectory("7x7", 0.1, seed=2)
    true = lava.actor_log_likelihood(traj.steps, Goal((7, 7)), 0.1)
    far = lava.actor_log_likelihood(traj.steps, Goal((7, 1)), 0.1)
    assert true.shape == (len(traj),) and np.all(true <= 0)
    assert true.sum() > far.sum()
    # With noise 1 every action has probability 1/3 whatever the goal.
    assert np.allclose(lava.actor_log_likelihood(traj.steps, "7x1", 1.0), np.log(1 / 3))


def test_goal_distance_is_bfs_length(empty: MiniGridDomain) -> None:
    step = ObservationStep(t=0, observation=np.zeros(148, np.float32), action=2, state=(1, 1, 0))
    assert empty.goal_distance(step, Goal((7, 1))) == 6  # straight right
    assert empty.goal_distance(step, Goal((1, 7))) == 7  # turn right, 6 forward
    assert empty.goal_distance(step, Goal((7, 7))) == 13  # 12 moves, 1 turn
    assert empty.goal_distance(step, Goal((1, 2))) == 2
    blocked = MiniGridDomain(lava=[[2, 1], [2, 2], [2, 3], [2, 4], [2, 5], [2, 6]])
    # Down the column x=1 to y=7, then right along y=7 to x=3, then up to y=1.
    assert blocked.goal_distance(step, Goal((3, 1))) == 1 + 6 + 1 + 2 + 1 + 6
    assert np.allclose(empty.state_position(step), [1, 1])
    # BFS agrees with the env: the actor's noiseless paths have exactly this length.
    for goal in (Goal((7, 1)), Goal((4, 7)), Goal((7, 7))):
        traj = empty.generate_trajectory(goal, 0.0, seed=1)
        assert len(traj) == empty.goal_distance(traj.steps[0], goal)


def test_torchrl_actor_module(lava: MiniGridDomain) -> None:
    from gdgr_bench.actors.minigrid import MiniGridActor, evaluate_actor

    actor = MiniGridActor.from_shipped()
    states = np.array([[1, 1, 0], [5, 5, 2], [7, 6, 1]])
    td = actor.tensordict(lava, states, "7x7")
    out = actor.module(td)
    assert out["logits"].shape == (3, 3) and out["action"].shape == (3,)
    probs = actor.action_probs(lava, states, "7x7")
    assert np.allclose(torch.softmax(out["logits"].detach().double(), -1).numpy(), probs)
    assert np.allclose(lava.policy_table("7x7")[states[:, 0], states[:, 1], states[:, 2]], probs)
    report = evaluate_actor(lava, seeds=[0])
    assert report["success_rate"] == 1.0 and report["mean_path_ratio"] <= 1.2


@pytest.mark.skipif(
    importlib.util.find_spec("gdgr_bench.domains.minigrid_pddl") is None,
    reason="minigrid_pddl is written by another helper",
)
def test_to_pddl(lava: MiniGridDomain) -> None:
    domain_text, problem_text = lava.to_pddl(Goal((7, 7)))
    assert isinstance(domain_text, str) and isinstance(problem_text, str)


def test_random_lava_domains_are_seeded_of_the_priors_kind_and_skip_excluded() -> None:
    drawn = random_lava_domains(40, seed=3)
    assert [d.spec for d in drawn] == [d.spec for d in random_lava_domains(40, seed=3)]
    assert [d.spec for d in drawn] != [d.spec for d in random_lava_domains(40, seed=4)]
    counts = {len(d.lava) for d in drawn}
    assert counts == {0, 1, 2, 3, 4}  # the 0-4 tiles, the empty room included
    for domain in drawn:
        free = {(x, y) for x in range(1, 8) for y in range(1, 8)} - set(domain.lava)
        assert set(g.name for g in domain.all_goals()) == {f"{x}x{y}" for x, y in free} - {"1x1"}
    # An excluded layout (cells in any order) is redrawn, not dropped.
    target = next(d for d in drawn if len(d.lava) >= 2)
    excluded = [list(c) for c in reversed(target.lava)]
    again = random_lava_domains(40, seed=3, exclude=[excluded])
    assert len(again) == 40 and all(set(d.lava) != set(target.lava) for d in again)
    assert random_lava_domains(0, seed=3) == ()
    with pytest.raises(ValueError, match="count"):
        random_lava_domains(-1, seed=3)
    with pytest.raises(ValueError, match="lava_counts"):
        random_lava_layout(np.random.default_rng(0), lava_counts=(3, 2))
