from __future__ import annotations

import gc
import os
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pybullet
import pytest
import torch
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env
from tensordict import TensorDict

from gdgr_bench.actors.panda import PandaActor, PandaActorNet, evaluate_actor
from gdgr_bench.core import Goal
from gdgr_bench.domains import make_domain
from gdgr_bench.domains.panda import PandaReachDomain, PandaReachGoalEnv

torch.set_num_threads(1)
GOAL = Goal((0.10, -0.05, 0.12), discrete=False)
FAR_GOAL = Goal((-0.15, 0.15, 0.0), discrete=False)


@pytest.fixture(scope="module")
def domain() -> PandaReachDomain:
    return PandaReachDomain()


def test_building_an_env_prints_nothing(capfd) -> None:
    """PyBullet's connect banner (fd 1, from C) does not reach the console."""
    capfd.readouterr()
    env = PandaReachGoalEnv(goal=GOAL.coords)
    env.reset(seed=0)
    env.close()
    print("python output still flows")
    out = capfd.readouterr().out
    assert "background_color" not in out
    assert "python output still flows" in out


def _with_spec(env: gym.Env, goal: tuple[float, ...] | None) -> gym.Env:
    # check_env only compares seeded observations when the env has a spec that
    # declares it deterministic; give the raw env one so the check really runs.
    env.unwrapped.spec = EnvSpec(
        "GDGRPandaReachTest-v0",
        entry_point="gdgr_bench.domains.panda:PandaReachGoalEnv",
        kwargs={"goal": goal},
        nondeterministic=False,
    )
    return env.unwrapped


@pytest.mark.parametrize(
    "bad",
    [
        "0.20,0.00,0.10",
        (0.0, 0.0, -0.01),
        (0.0, 0.0, 0.31),
        (0.1, 0.1),
        Goal((3, 4), discrete=True),
        "7x1",
        (0.0, float("nan"), 0.1),
    ],
)
def test_invalid_goal_raises_naming_it(domain: PandaReachDomain, bad: object) -> None:
    with pytest.raises(ValueError) as info:
        domain.validate_goal(bad)  # type: ignore[arg-type]
    text = str(info.value)
    assert "goal" in text
    name = bad.name if isinstance(bad, Goal) else str(bad)
    assert name.split(",")[0].strip("()") in text


def test_goal_forms_agree(domain: PandaReachDomain) -> None:
    assert domain.validate_goal("0.10,-0.05,0.12") == GOAL
    assert domain.validate_goal((0.1, -0.05, 0.12)) == GOAL
    assert domain.validate_goal(GOAL).name == "0.10,-0.05,0.12"
    rng = np.random.default_rng(0)
    for _ in range(50):
        goal = domain.sample_goal(rng)
        assert domain.validate_goal(goal.name) == goal


def test_check_env_both_envs(domain: PandaReachDomain) -> None:
    check_env(_with_spec(domain.make_env(GOAL), GOAL.coords), skip_render_check=True)
    check_env(_with_spec(domain.make_goal_conditioned_env(), None), skip_render_check=True)


def test_panda_gym_itself_fails_determinism_check() -> None:
    # Documents the bug the wrapper fixes: panda-gym reseeds its task per reset.
    import panda_gym  # noqa: F401  (registers its ids; nothing else here may have)

    env = gym.make("PandaReachDense-v3")
    try:
        with pytest.raises(AssertionError, match="non-deterministic"):
            check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def _rollout(env: gym.Env, seed: int) -> list[np.ndarray]:
    """Goal (goal-conditioned env) and observations of 8 seeded random steps."""
    obs, _ = env.reset(seed=seed)
    if isinstance(obs, dict):
        out = [obs["desired_goal"], obs["observation"]]
    else:
        out = [np.zeros(3, np.float32), obs]
    actions = np.random.default_rng(seed).uniform(-1, 1, size=(8, 3)).astype(np.float32)
    for action in actions:
        obs, *_ = env.step(action)
        out.append(obs["observation"] if isinstance(obs, dict) else obs)
    return out


def _equal(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_reset_seed_reproducible(domain: PandaReachDomain) -> None:
    env_a = domain.make_goal_conditioned_env()
    env_b = domain.make_goal_conditioned_env()
    first = _rollout(env_a, 7)
    _rollout(env_a, 8)  # another episode in between must not matter
    assert _equal(first, _rollout(env_a, 7))
    assert _equal(first, _rollout(env_b, 7))
    assert not np.array_equal(first[0], _rollout(env_b, 8)[0])
    # Unseeded resets continue the seeded stream.
    env_a.reset(seed=3)
    goal_a = env_a.reset()[0]["desired_goal"]
    env_b.reset(seed=3)
    assert np.array_equal(goal_a, env_b.reset()[0]["desired_goal"])
    env_a.close()
    env_b.close()


def test_pickle(domain: PandaReachDomain) -> None:
    domain.generate_trajectory(GOAL, noise=0.0, seed=0)  # builds live clients
    clone = pickle.loads(pickle.dumps(domain))
    assert clone == domain and clone.spec == domain.spec
    assert (
        clone.generate_trajectory(GOAL, 0.3, 5).steps
        == domain.generate_trajectory(GOAL, 0.3, 5).steps
    )
    for env in (domain.make_env(GOAL), domain.make_goal_conditioned_env()):
        env_clone = pickle.loads(pickle.dumps(env))
        assert _equal(_rollout(env, 2), _rollout(env_clone, 2))
        env.close()
        env_clone.close()


def test_pybullet_clients_are_freed() -> None:
    clients = []
    for _ in range(6):
        env = PandaReachGoalEnv(goal=GOAL.coords)
        clients.append(env._panda.sim.physics_client._client)
        env.close()
        env.close()  # idempotent
    env = PandaReachGoalEnv()
    clients.append(env._panda.sim.physics_client._client)
    del env
    other = PandaReachDomain()
    other.generate_trajectory(GOAL, 0.0, 0)
    clients.append(other._rollout_env._panda.sim.physics_client._client)
    del other
    gc.collect()
    for client in clients:
        assert not pybullet.getConnectionInfo(physicsClientId=client)["isConnected"]


def test_an_env_still_open_at_exit_is_closed_without_a_teardown_error() -> None:
    # With MuJoCo imported (MUJOCO_GL=egl, as the README runs it), pybullet_utils'
    # BulletClient.__del__ used to run during interpreter teardown and print
    # "Exception ignored ... TypeError" after every cold PandaReach run.
    script = (
        "import mujoco\n"
        "from gdgr_bench.domains import make_domain\n"
        "domain = make_domain('panda-reach')\n"
        "env = domain.make_env([0.1, 0.0, 0.1])\n"
        "env.reset(seed=0)\n"
        "domain.generate_trajectory(domain.validate_goal([0.1, 0.0, 0.1]), 0.0, 0)\n"
    )
    env = {**os.environ, "MUJOCO_GL": "egl"}
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "Exception ignored" not in done.stderr, done.stderr


def test_no_goal_leak(domain: PandaReachDomain) -> None:
    # Uniform actions: the observed steps must not depend on the goal at all,
    # bit for bit, until one of the two episodes ends.
    a = domain.generate_trajectory(GOAL, noise=1.0, seed=11)
    for other in (FAR_GOAL, Goal((0.0, 0.0, 0.3), discrete=False)):
        b = domain.generate_trajectory(other, noise=1.0, seed=11)
        n = min(len(a), len(b))
        assert n >= 20 and a.steps[:n] == b.steps[:n]
    assert domain.observation_shape == (6,)
    for step in a.steps:
        assert step.observation.shape == (6,) and step.observation.dtype == np.float32
        assert step.state is None
        assert step.action.shape == (3,) and step.action.dtype == np.float32
    assert domain.make_env(GOAL).observation_space.shape == (6,)


def test_generate_trajectory_deterministic(domain: PandaReachDomain) -> None:
    env_steps = domain.env_steps
    first = domain.generate_trajectory(GOAL, noise=0.2, seed=3)
    domain.generate_trajectory(FAR_GOAL, noise=0.5, seed=4)
    again = domain.generate_trajectory(GOAL, noise=0.2, seed=3)
    fresh = PandaReachDomain().generate_trajectory(GOAL, noise=0.2, seed=3)
    assert first.steps == again.steps == fresh.steps
    assert [s.t for s in first.steps] == list(range(len(first)))
    assert domain.env_steps == env_steps  # rollouts are the benchmark's cost
    np.testing.assert_array_equal(
        domain.state_position(first.steps[0]), first.steps[0].observation[:3]
    )


def test_actor_reaches_goals(domain: PandaReachDomain) -> None:
    for goal in (GOAL, FAR_GOAL):
        trajectory = domain.generate_trajectory(goal, noise=0.0, seed=1)
        assert trajectory.success and len(trajectory) < domain.max_episode_steps
    report = evaluate_actor(domain, n_goals=10, seed=0)
    assert report["success_rate"] >= 0.9


def test_log_likelihood_prefers_true_goal(domain: PandaReachDomain) -> None:
    trajectory = domain.generate_trajectory(GOAL, noise=0.1, seed=2)
    for noise in (0.0, 0.1, 0.5):
        true_ll = domain.actor_log_likelihood(trajectory.steps, GOAL, noise)
        far_ll = domain.actor_log_likelihood(trajectory.steps, FAR_GOAL, noise)
        assert true_ll.shape == (len(trajectory),)
        assert np.all(np.isfinite(true_ll))
        assert true_ll.sum() > far_ll.sum()
    uniform = domain.actor_log_likelihood(trajectory.steps, GOAL, 1.0)
    np.testing.assert_allclose(uniform, np.log(1 / 8))


def test_numpy_fast_path_matches_torchrl_module() -> None:
    actor = PandaActor.from_shipped()
    rng = np.random.default_rng(0)
    obs = rng.uniform(-0.2, 0.3, size=(16, 6)).astype(np.float32)
    goals = rng.uniform(-0.15, 0.15, size=(16, 3)).astype(np.float32)
    loc, scale = actor.action_distribution(obs, goals)
    td = TensorDict({"observation": torch.from_numpy(obs), "goal": torch.from_numpy(goals)}, [16])
    out = actor.module(td)
    np.testing.assert_allclose(out["loc"].detach().numpy(), loc, atol=1e-5)
    np.testing.assert_allclose(out["scale"].detach().numpy(), scale, atol=1e-6)
    action = out["action"].detach()
    assert action.shape == (16, 3) and bool((action.abs() < 1).all())
    # The domain's density is TorchRL's TanhNormal log-prob.
    torch_lp = actor.module.get_dist(td).log_prob(action).detach().numpy()
    np.testing.assert_allclose(actor.log_density(action.numpy(), obs, goals), torch_lp, atol=1e-3)


def test_spec_round_trip(domain: PandaReachDomain) -> None:
    assert make_domain(domain.spec) == domain
    other = PandaReachDomain(reward_type="sparse", max_episode_steps=30, distance_threshold=0.03)
    rebuilt = make_domain(other.spec)
    assert rebuilt == other and rebuilt.spec == other.spec and rebuilt != domain
    assert make_domain("panda-reach") == domain
    with pytest.raises(ValueError, match="reward_type"):
        PandaReachDomain(reward_type="shaped")


def test_actor_action_acts_as_the_suites_actor(domain: PandaReachDomain) -> None:
    # One actor_action call per step on one rng draws what generate_trajectory
    # draws, so the PettingZoo env's shipped actor is the suites' actor.
    traj = domain.generate_trajectory(GOAL, 0.3, seed=4)
    rng = np.random.default_rng(4)
    for step in traj.steps:
        np.testing.assert_array_equal(domain.actor_action(step, GOAL, 0.3, rng), step.action)
    with pytest.raises(ValueError, match="noise"):
        domain.actor_action(traj.steps[0], GOAL, 1.5, rng)


class _Payload:
    """An object whose unpickling would run code: a weights file must not hold one."""

    def __reduce__(self):
        return (os.system, ("echo should-never-run",))


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (None, "no actor weights file"),
        ("truncated", "cannot be read"),
        (b"not a torch file" * 8, "not a weights-only torch file"),
        ({"x": _Payload()}, "not a weights-only torch file"),
        ({"a": torch.zeros(2)}, r"do not fit PandaActorNet: .*Missing key"),
    ],
)
def test_a_bad_actor_weights_file_is_named_and_never_unpickled(tmp_path, content, why) -> None:
    from gdgr_bench.actors.pointmaze import PointMazeActor

    path = tmp_path / "weights.pt"
    if content == "truncated":
        torch.save(PandaActorNet().state_dict(), path)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        torch.save(content, path)
    with pytest.raises(ValueError, match=why) as info:
        PandaActor.from_file(path)
    assert str(path) in str(info.value) and "weights_only=False" not in str(info.value)
    with pytest.raises(ValueError, match=str(path).replace(".", r"\.")):
        PointMazeActor.from_shipped(path)
