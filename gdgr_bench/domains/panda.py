"""PandaReach: a Franka Panda arm reaching 3-D points, on panda-gym's PyBullet simulator.

The domain is panda-gym's ``PandaReach`` task (end-effector control, PyBullet in
``DIRECT`` mode, no GUI) with three changes that a goal-recognition benchmark needs:

* **Goals are set, not drawn by the task.** A goal-directed env pins the target
  to one goal at every reset; the goal-conditioned env draws a goal from the
  domain's goal space with the env's own ``np_random``.
* **Seeding is reproducible.** panda-gym's ``RobotTaskEnv.reset`` does
  ``self.task.np_random, _ = seeding.np_random(seed)``: every ``reset()``
  without a seed gets a *fresh, OS-seeded* generator, so ``reset(seed=s)``
  followed by ``reset()`` differs from run to run and
  ``gymnasium.utils.env_checker.check_env`` fails its determinism check. The
  task RNG is also a second generator beside ``Env.np_random``. Here the
  wrapper never calls panda-gym's ``reset``: it seeds ``Env.np_random`` through
  ``gymnasium.Env.reset``, ties the task's generator to it, restores the
  simulator's saved initial state and resets the robot itself.
* **The goal cannot leak through the physics.** panda-gym's target sphere has
  no collision shape but still sits in PyBullet's broadphase, so where it is
  changes the arm's trajectory (at the 1e-4 level after ~30 steps); it is
  masked out of every collision group.
* **The observer view holds no goal.** The Box observation is panda-gym's
  ``"observation"`` key for Reach: end-effector position and velocity,
  float32 ``(6,)``.

Nothing in panda-gym is patched globally.

The goal space is panda-gym's whole workspace, as its task draws goals: it
keeps the points within the 5 cm success distance of the arm's start
(about (0.04, 0.00, 0.20)), where an episode succeeds at reset with one
step: 27 of 2000 goal-conditioned resets (seeds 0-1999) start solved. One candidate of
``gdgr/panda-reach-aura-v0`` lies there (``0.01,-0.03,0.19``, 4.2 cm off)
and is never a true goal. A suite of one's own that wants no such goal
leaves them out of its problems.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import gc
import math
import os
import sys
import weakref
from collections.abc import Iterator, Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np

from gdgr_bench.core import Goal, ObservationStep
from gdgr_bench.domains.base import Domain, Trajectory, View, check_noise, noisy_actor_action

__all__ = ["GOAL_HIGH", "GOAL_LOW", "PandaReachDomain", "PandaReachGoalEnv"]

#: panda-gym ``Reach(goal_range=0.3)`` workspace, world frame (metres):
#: ``[-range/2, -range/2, 0]`` to ``[range/2, range/2, range]``.
GOAL_LOW = np.array([-0.15, -0.15, 0.0])
GOAL_HIGH = np.array([0.15, 0.15, 0.3])
#: Goals live on a 1 cm grid so that a two-decimal name identifies a goal exactly.
_GRID = 100
_GRID_LOW = np.rint(GOAL_LOW * _GRID).astype(np.int64)
_GRID_HIGH = np.rint(GOAL_HIGH * _GRID).astype(np.int64)
# Coordinates this close outside the workspace still count as inside (float spelling).
_TOLERANCE = 1e-9
_OBS_BOUND = 10.0  # panda-gym's own observation bound
_REWARD_TYPES = ("dense", "sparse")


#: The envs whose PyBullet client is still connected. An env still alive at
#: exit (a domain's rollout env, say) is closed by :func:`_close_open_envs`
#: while pybullet is still importable: left to interpreter teardown,
#: ``pybullet_utils``' ``BulletClient.__del__`` finds its module torn down and
#: prints "Exception ignored ... TypeError" after a run has finished cleanly.
_OPEN_ENVS: weakref.WeakSet[PandaReachGoalEnv] = weakref.WeakSet()


@atexit.register
def _close_open_envs() -> None:
    for env in list(_OPEN_ENVS):
        env.close()
    gc.collect()  # the closed simulators' objects go now, not during teardown


@contextlib.contextmanager
def _quiet_native_stdout() -> Iterator[None]:
    """Send file descriptor 1 to ``/dev/null`` for the duration.

    PyBullet's C code prints its build time on import and three
    ``argv[...]=--background_color...`` lines on every connect, straight to
    fd 1: hundreds of lines through a training run's progress bar.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _round_coords(coords: Sequence[float]) -> tuple[float, ...]:
    """Round to the 1 cm grid; ``+ 0.0`` turns ``-0.0`` into ``0.0``."""
    return tuple(round(float(c), 2) + 0.0 for c in coords)


def _sample_grid_goal(rng: np.random.Generator) -> tuple[float, ...]:
    """Draw one goal uniformly from the grid points of the workspace."""
    cells = rng.integers(_GRID_LOW, _GRID_HIGH + 1)
    return _round_coords(cells / _GRID)


def _check_coords(coords: Sequence[float], label: str) -> tuple[float, ...]:
    """Check that ``coords`` is a point of the workspace and round it to the grid.

    Raises:
        ValueError: Naming ``label``, for a wrong dimension, non-finite or
            out-of-workspace coordinates.
    """
    try:
        values = [float(c) for c in coords]
    except (TypeError, ValueError):
        raise ValueError(f"goal {label} is not a sequence of 3 numbers") from None
    if len(values) != 3:
        raise ValueError(
            f"goal {label} has {len(values)} coordinates; panda-reach goals are (x, y, z)"
        )
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"goal {label} has non-finite coordinates")
    array = np.asarray(values)
    if np.any(array < GOAL_LOW - _TOLERANCE) or np.any(array > GOAL_HIGH + _TOLERANCE):
        raise ValueError(
            f"goal {label} is outside the panda-reach workspace "
            f"x, y in [-0.15, 0.15], z in [0.00, 0.30]"
        )
    return _round_coords(values)


class PandaReachGoalEnv(gym.Env):
    """panda-gym PandaReach with a set goal, reproducible seeding and no goal leak.

    ## Description
    A Franka Panda arm (PyBullet, ``DIRECT`` mode) moves its end effector toward a
    target point. One step is 20 PyBullet substeps (0.04 s).

    ## Goal Space
    Points of panda-gym's Reach workspace, world frame, metres:
    x, y in ``[-0.15, 0.15]``, z in ``[0, 0.3]``, on a 1 cm grid.

    ## Action Space
    ``Box(-1, 1, (3,), float32)``: end-effector displacement, scaled by 0.05 m by
    panda-gym (end-effector control, gripper blocked).

    ## Observation Space
    Goal-directed (``goal`` given): ``Box(-10, 10, (6,), float32)``, the observer
    view: end-effector position ``(3,)`` then velocity ``(3,)``.
    Goal-conditioned (``goal=None``): ``Dict(observation=Box (6,), desired_goal=Box (3,))``.

    ## Rewards
    ``"dense"``: minus the distance to the goal; ``"sparse"``: -1 until within
    ``distance_threshold``, else 0 (panda-gym's ``Reach.compute_reward``).

    ## Episode End
    Terminates when the end effector is within ``distance_threshold`` of the goal;
    truncates after ``max_episode_steps`` steps.

    ## Arguments
    ``goal``: fixed goal ``(x, y, z)``, or ``None`` to draw one per reset (which
    ``reset(options={"goal": (x, y, z)})`` overrides). ``reward_type``,
    ``max_episode_steps``, ``distance_threshold``, ``render_mode`` (``None`` or
    ``"rgb_array"``).

    Pickling rebuilds the env from its arguments (a fresh simulator); the
    episode in progress is not carried over. Call :meth:`close` to free the
    PyBullet client (it is also freed when the env is garbage-collected).

    ## Version History
    * v0: initial version (panda-gym 3.0.7).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        goal: Sequence[float] | None = None,
        reward_type: str = "dense",
        max_episode_steps: int = 50,
        distance_threshold: float = 0.05,
        render_mode: str | None = None,
    ) -> None:
        self._init_kwargs = {
            "goal": None if goal is None else tuple(float(c) for c in goal),
            "reward_type": reward_type,
            "max_episode_steps": max_episode_steps,
            "distance_threshold": distance_threshold,
            "render_mode": render_mode,
        }
        _check_domain_kwargs(reward_type, max_episode_steps, distance_threshold)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self.fixed_goal = None if goal is None else _check_coords(goal, repr(goal))
        self.max_episode_steps = int(max_episode_steps)
        self.distance_threshold = float(distance_threshold)

        with _quiet_native_stdout():
            # Imported here so that importing gdgr_bench.domains does not import PyBullet.
            from panda_gym.envs.panda_tasks import PandaReachEnv

            self._panda = PandaReachEnv(reward_type=reward_type, control_type="ee")
        _OPEN_ENVS.add(self)
        self._panda.task.distance_threshold = self.distance_threshold
        # The target sphere is a "ghost" (no collision shape), yet PyBullet still
        # puts it in the broadphase: where it sits changes the arm's overlapping
        # pairs and so, after ~30 steps, the arm's trajectory at the 1e-4 level.
        # That is a goal leak through the observations; masking the sphere out of
        # every collision group removes it.
        client = self._panda.sim.physics_client
        client.setCollisionFilterGroupMask(self._panda.sim._bodies_idx["target"], -1, 0, 0)
        # The scene as built; every reset restores it so that an episode cannot
        # depend on the episodes before it (solver warm-start, contact caches).
        self._initial_state = client.saveState()

        obs_box = gym.spaces.Box(-_OBS_BOUND, _OBS_BOUND, shape=(6,), dtype=np.float32)
        if self.fixed_goal is None:
            goal_box = gym.spaces.Box(
                GOAL_LOW.astype(np.float32), GOAL_HIGH.astype(np.float32), dtype=np.float32
            )
            self.observation_space = gym.spaces.Dict(
                {"observation": obs_box, "desired_goal": goal_box}
            )
        else:
            self.observation_space = obs_box
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._goal = np.zeros(3)
        self._elapsed = 0

    def __getstate__(self) -> dict[str, Any]:
        # A live PyBullet client cannot be pickled: carry the arguments only.
        return {"init_kwargs": self._init_kwargs}

    def __setstate__(self, state: dict[str, Any]) -> None:
        type(self).__init__(self, **state["init_kwargs"])

    @property
    def goal(self) -> np.ndarray:
        """The current goal, float64 ``(3,)``."""
        return self._goal.copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset the arm to its neutral pose and set the goal.

        Args:
            seed: Seeds ``np_random`` (the goal draw of the goal-conditioned env).
            options: ``{"goal": (x, y, z)}`` sets the goal of a goal-conditioned env.

        Returns:
            The observation and ``{"is_success", "distance"}``.
        """
        super().reset(seed=seed)
        task = self._panda.task
        # The fix: one generator, seeded by gymnasium, shared with the task.
        task.np_random = self.np_random
        requested = (options or {}).get("goal")
        if requested is not None:
            if self.fixed_goal is not None:
                raise ValueError("options['goal'] is only for the goal-conditioned env")
            coords = _check_coords(requested, repr(requested))
        elif self.fixed_goal is not None:
            coords = self.fixed_goal
        else:
            coords = _sample_grid_goal(self.np_random)
        self._goal = np.asarray(coords, dtype=np.float64)
        sim = self._panda.sim
        sim.physics_client.restoreState(self._initial_state)
        with sim.no_rendering():
            self._panda.robot.reset()
            task.goal = self._goal.copy()
            sim.set_base_pose("target", task.goal, np.array([0.0, 0.0, 0.0, 1.0]))
        self._elapsed = 0
        observation = self._panda.robot.get_obs().astype(np.float32)
        return self._wrap(observation), self._info(observation)

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step panda-gym's env; see the class docstring for reward and episode end."""
        raw, reward, terminated, _, _ = self._panda.step(np.asarray(action, dtype=np.float32))
        self._elapsed += 1
        observation = raw["observation"]
        truncated = not terminated and self._elapsed >= self.max_episode_steps
        return (
            self._wrap(observation),
            float(reward),
            bool(terminated),
            truncated,
            self._info(observation),
        )

    def render(self) -> np.ndarray | None:
        """An RGB array ``(480, 720, 3)`` with ``render_mode="rgb_array"``, else ``None``."""
        if self.render_mode != "rgb_array":
            return None
        return self._panda.render()

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        panda = self.__dict__.get("_panda")
        if panda is not None:
            panda.close()
            self._panda = None
            _OPEN_ENVS.discard(self)

    def __del__(self) -> None:
        # A garbage-collected env must not leave its PyBullet client connected.
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown may have torn pybullet down
            pass

    def _wrap(self, observation: np.ndarray) -> Any:
        observation = np.array(observation, dtype=np.float32)
        if self.fixed_goal is not None:
            return observation
        return {"observation": observation, "desired_goal": self._goal.astype(np.float32)}

    def _info(self, observation: np.ndarray) -> dict[str, Any]:
        distance = float(np.linalg.norm(np.asarray(observation[:3], np.float64) - self._goal))
        return {"is_success": distance < self.distance_threshold, "distance": distance}


def _check_domain_kwargs(
    reward_type: str, max_episode_steps: int, distance_threshold: float
) -> None:
    if reward_type not in _REWARD_TYPES:
        raise ValueError(f"reward_type {reward_type!r}: expected one of {_REWARD_TYPES}")
    if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int):
        raise ValueError(f"max_episode_steps {max_episode_steps!r} is not an int")
    if max_episode_steps < 1:
        raise ValueError(f"max_episode_steps {max_episode_steps} must be >= 1")
    if not (math.isfinite(distance_threshold) and distance_threshold > 0):
        raise ValueError(f"distance_threshold {distance_threshold!r} must be > 0")


class PandaReachDomain(Domain):
    """PandaReach: reach a 3-D point of the workspace with a Panda arm.

    Goals: ``Goal((x, y, z), discrete=False)`` on the 1 cm grid of panda-gym's
    Reach workspace (x, y in ``[-0.15, 0.15]``, z in ``[0, 0.3]``), named
    ``"0.10,-0.05,0.12"``. Observer view: end-effector position and velocity,
    float32 ``(6,)`` (no goal). Actions: float32 ``(3,)`` in ``[-1, 1]``. The
    shipped actor is :class:`gdgr_bench.actors.panda.PandaActor`.

    Args:
        reward_type: ``"dense"`` (minus distance) or ``"sparse"``.
        max_episode_steps: Episode step limit (also the actor's).
        distance_threshold: Success radius in metres.
    """

    family = "panda-reach"
    discrete_actions = False
    num_actions = 0
    action_dim = 3
    goal_dim = 3
    discrete_goals = False
    has_symbolic_state = False
    supports_pddl = False

    def __init__(
        self,
        reward_type: str = "dense",
        max_episode_steps: int = 50,
        distance_threshold: float = 0.05,
    ) -> None:
        super().__init__()
        _check_domain_kwargs(reward_type, max_episode_steps, distance_threshold)
        self.reward_type = reward_type
        self.max_episode_steps = int(max_episode_steps)
        self.distance_threshold = float(distance_threshold)
        # Built lazily and dropped on pickling: a live PyBullet client cannot travel.
        self._rollout_env: PandaReachGoalEnv | None = None
        self._actor: Any = None

    # ----------------------------------------------------------------- identity
    @property
    def spec(self) -> dict[str, Any]:
        """JSON-able ``{"family", "reward_type", "max_episode_steps", "distance_threshold"}``."""
        return {
            "family": self.family,
            "reward_type": self.reward_type,
            "max_episode_steps": self.max_episode_steps,
            "distance_threshold": self.distance_threshold,
        }

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_rollout_env"] = None
        state["_actor"] = None
        return state

    def close(self) -> None:
        """Free the PyBullet client of the rollout env (rebuilt on demand)."""
        env = self.__dict__.get("_rollout_env")
        if env is not None:
            env.close()
            self._rollout_env = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass

    # --------------------------------------------------------------- goal space
    def validate_goal(self, goal: Goal | str | Sequence[float]) -> Goal:
        """Return ``goal`` as a :class:`Goal`, rounded to the 1 cm grid.

        Args:
            goal: A :class:`Goal`, a name like ``"0.10,-0.05,0.12"`` or 3 floats.

        Raises:
            ValueError: Naming the goal, for a wrong dimension, a discrete goal,
                an unparsable name or a point outside the workspace.
        """
        coords: Sequence[float]
        if isinstance(goal, Goal):
            if goal.discrete:
                raise ValueError(
                    f"goal {goal.name!r} is a grid cell; panda-reach goals are (x, y, z)"
                )
            label, coords = repr(goal.name), goal.coords
        elif isinstance(goal, str):
            label = repr(goal)
            if "," not in goal:
                raise ValueError(f"goal {label} is not 'x,y,z' (e.g. '0.10,-0.05,0.12')")
            coords = Goal.from_name(goal).coords
        else:
            label, coords = repr(goal), goal
        return Goal(_check_coords(coords, label), discrete=False)

    def sample_goal(self, rng: np.random.Generator) -> Goal:
        """Draw a goal uniformly from the 1 cm grid of the workspace."""
        return Goal(_sample_grid_goal(rng), discrete=False)

    # ------------------------------------------------------------- observation
    @property
    def observation_shape(self) -> tuple[int, ...]:
        """``(6,)``: end-effector position then velocity."""
        return (6,)

    def state_position(self, step: ObservationStep) -> np.ndarray:
        """End-effector position of a step, float32 ``(3,)``."""
        return np.asarray(step.observation[:3], dtype=np.float32).copy()

    def draw_map(self, ax: Any) -> tuple[int, int, bool]:
        """The goal workspace seen from above, dashed: x across, y up (names give z)."""
        from gdgr_bench.envs.picture import draw_box

        draw_box(ax, GOAL_LOW, GOAL_HIGH, "m")
        return 0, 1, False

    # -------------------------------------------------------------- envs built
    def _build_env(self, goal: Goal | None, view: View) -> gym.Env:
        return PandaReachGoalEnv(
            goal=None if goal is None else goal.coords,
            reward_type=self.reward_type,
            max_episode_steps=self.max_episode_steps,
            distance_threshold=self.distance_threshold,
        )

    def _rollout(self) -> PandaReachGoalEnv:
        # One uncounted goal-conditioned env reused for every rollout: building a
        # PyBullet scene costs far more than an episode.
        if self._rollout_env is None:
            self._rollout_env = cast(PandaReachGoalEnv, self._build_env(None, "observation"))
        return self._rollout_env

    def actor(self) -> Any:
        """The shipped :class:`~gdgr_bench.actors.panda.PandaActor` (loaded once)."""
        if self._actor is None:
            from gdgr_bench.actors.panda import PandaActor

            self._actor = PandaActor.from_shipped()
        return self._actor

    # ------------------------------------------------------------------- actor
    def generate_trajectory(self, goal: Goal, noise: float, seed: int) -> Trajectory:
        """Roll out the shipped actor toward ``goal``.

        Each step draws, from ``numpy.random.default_rng(seed)``, one uniform
        ``u``, a uniform action in ``[-1, 1]^3`` and a standard normal ``(3,)``,
        always all three, so the random stream does not depend on the goal:
        with ``u < noise`` the action is the uniform one, else
        ``tanh(loc + scale * z)`` from the actor's TanhNormal. The episode
        stops on success (at least one step is taken) or after
        ``max_episode_steps``.

        Args:
            goal: The actor's goal.
            noise: Probability in ``[0, 1]`` of a uniformly random action.
            seed: Seed of the env reset and the action draws.

        Returns:
            The trajectory; each step holds the observation *before* its action.
        """
        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        env = self._rollout()
        rng = np.random.default_rng(seed)
        observation, _ = env.reset(seed=int(seed), options={"goal": goal.coords})
        steps: list[ObservationStep] = []
        success = False
        for t in range(self.max_episode_steps):
            obs = observation["observation"]
            sample = functools.partial(self._actor_sample, obs, goal)
            action = noisy_actor_action(rng, noise, 3, sample)
            steps.append(ObservationStep(t=t, observation=obs.copy(), action=action))
            observation, _, terminated, _, info = env.step(action)
            if terminated:
                success = bool(info["is_success"])
                break
        return Trajectory(goal=goal, steps=tuple(steps), success=success)

    def _actor_sample(self, observation: np.ndarray, goal: Goal, z: np.ndarray) -> np.ndarray:
        """``tanh(loc + scale * z)`` from the actor's TanhNormal, float32 ``(3,)``."""
        loc, scale = self.actor().action_distribution(
            observation[None, :], goal.as_array()[None, :]
        )
        return np.tanh(loc[0] + scale[0] * z).astype(np.float32)

    def actor_log_likelihood(
        self, steps: Sequence[ObservationStep], goal: Goal, noise: float
    ) -> np.ndarray:
        """Log-density of each step's action under the actor pursuing ``goal``.

        ``log((1 - noise) * pi(a | o, g) + noise / 8)``, where ``pi`` is the
        actor's TanhNormal density (the exact law of its actions, no clipping:
        see :meth:`PandaActor.log_density`) and ``1/8`` the uniform density on
        ``[-1, 1]^3``.

        Returns:
            float64 array of shape ``(len(steps),)``.
        """
        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        if len(steps) == 0:
            return np.zeros(0)
        observations = np.stack([np.asarray(s.observation, np.float32) for s in steps])
        actions = np.stack([np.asarray(s.action, np.float32).reshape(3) for s in steps])
        goals = np.broadcast_to(goal.as_array(), (len(steps), 3))
        log_pi = self.actor().log_density(actions, observations, goals)
        with np.errstate(divide="ignore"):
            return np.logaddexp(np.log1p(-noise) + log_pi, np.log(noise) - np.log(8.0))
