"""PettingZoo actor + observer environment (AEC and parallel).

The actor acts in a real domain toward a private goal; the observer sees the
actor's steps (each observed with probability ``observability``) and guesses.
This is the environment for legible / deceptive actor research and for goal
recognition design: the actor's reward can include a legibility (+) or
deception (-) term on the observer's belief.

Use ``parallel_env(...)`` for the parallel API, ``env(...)`` for the wrapped AEC
API and ``raw_env`` for the unwrapped AEC class.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils import conversions, wrappers

from gdgr_bench.core import Goal, ObservationStep
from gdgr_bench.domains import Domain, make_domain
from gdgr_bench.domains.base import check_noise
from gdgr_bench.envs.observer import goal_index
from gdgr_bench.observations import check_observability

__all__ = ["ActorObserverEnv", "env", "parallel_env", "raw_env"]

ActorControl = Literal["external", "shipped"]


class ActorObserverEnv(ParallelEnv):
    """Two agents, ``actor`` and ``observer``, on one GDGR domain.

    ## Description
    At every reset a goal set of ``num_goals`` goals is drawn from the domain's
    goal space and the actor's private goal among them (both from the reset
    seed). Each cycle the actor takes a domain action and the observer, having
    seen the actor's observed steps so far, guesses the goal.

    ## Agents
    ``actor``: observation ``Dict(observation, desired_goal)`` (its own view,
    goal included), action the domain's action space. With
    ``actor_control="shipped"`` the shipped TorchRL policy acts (with noise
    ``noise``) and the actor's submitted action is ignored.
    ``observer``: observation ``Dict(observation, actor_action, observed,
    candidate_goals)`` — the step the actor just took if it was observed (else
    zeros and ``observed=0``), never its goal; action ``Discrete(num_goals)``,
    an integer index (anything else raises ``ValueError``). An observer that
    wants the steps seen so far keeps them itself.

    ## Observability
    Online, the trajectory length is unknown, so each actor step is observed
    independently with probability ``observability`` (the offline suites keep
    exactly ``max(1, floor(p * len + 1/2))`` steps instead).

    ## Rewards
    observer: 1 for a correct guess, else 0 (``feedback=True``, the default);
    always 0 with ``feedback=False``. actor: the domain's task reward plus
    ``legibility * (1[observer correct] - 1/num_goals)`` for the guess made in
    the same cycle — positive ``legibility`` rewards being recognized
    (legible), negative rewards being misrecognized (deceptive).

    A reward every cycle tells the true goal to an observer that probes: guess
    goal 0, then 1, until the reward is 1, and keep that guess, without
    looking at a step. An observer that sees its past rewards, as a
    recurrent or RL^2 policy does, learns that, so its return then measures
    probing, not recognition.
    ``feedback=False`` withholds the reward and the true goal, for an observer
    scored by its own loop; hand it only its own entries of each dict (the
    actor's reward holds its correctness when ``legibility`` is not 0).

    ## Episode End
    The actor terminates when its episode ends (goal reached, failure) and
    truncates at the domain's step limit. The observer stays for one cycle
    more, which only it acts in: it has seen the last step then, and that
    cycle's guess is its final one, scored as every other. It then
    terminates (or truncates) as the actor did, with ``true_goal`` in its
    info when ``feedback`` is on. So every observed step, the last
    included, is followed by a scored guess; the first guess is made before
    any step.

    ## Arguments
    ``domain`` (spec dict or family name), ``num_goals`` (at least 2, at most
    the domain's goal count), ``observability``, ``noise`` (probability in
    ``[0, 1]`` of a uniformly random shipped-actor action), ``actor_control``,
    ``legibility``, ``feedback``, ``render_mode`` (``None``, ``"ansi"`` or ``"rgb_array"``: a
    top-down picture of everything, as PettingZoo renders, the actor's path
    and true goal included; :mod:`gdgr_bench.envs.picture`).

    ## Version History
    * v0: initial release.
    """

    metadata = {
        "render_modes": ["ansi", "rgb_array"],
        "name": "gdgr_actor_observer_v0",
        "is_parallelizable": True,
    }

    def __init__(
        self,
        domain: dict[str, Any] | str = "minigrid",
        num_goals: int = 3,
        observability: float = 1.0,
        noise: float = 0.0,
        actor_control: ActorControl = "external",
        legibility: float = 0.0,
        render_mode: str | None = None,
        feedback: bool = True,
    ) -> None:
        if actor_control not in ("external", "shipped"):
            raise ValueError(
                f"actor_control must be 'external' or 'shipped', got {actor_control!r}"
            )
        observability = check_observability(observability)
        noise = check_noise(noise)
        try:  # a weight of the actor's reward: any finite number
            weight = float(legibility)
        except (TypeError, ValueError):
            weight = math.nan
        if not math.isfinite(weight):
            raise ValueError(f"legibility must be a finite number, got {legibility!r}")
        legibility = weight
        if (
            isinstance(num_goals, bool)
            or not isinstance(num_goals, int | np.integer)
            or num_goals < 2
        ):
            raise ValueError(f"num_goals must be an integer of at least 2, got {num_goals!r}")
        if not isinstance(feedback, bool | np.bool_):
            raise ValueError(f"feedback must be True or False, got {feedback!r}")
        if render_mode not in (None, "ansi", "rgb_array"):
            raise ValueError(
                f"render_mode must be None, 'ansi' or 'rgb_array', got {render_mode!r}"
            )
        self.domain: Domain = make_domain(domain)
        try:
            available = len(self.domain.all_goals())
        except NotImplementedError:  # a continuous goal space
            available = None
        if available is not None and num_goals > available:
            raise ValueError(
                f"num_goals={num_goals} exceeds the {available} goals of {self.domain.domain_id}"
            )
        self.num_goals = int(num_goals)
        self.observability = observability
        self.noise = noise
        self.actor_control = actor_control
        self.legibility = legibility
        self.feedback = bool(feedback)
        self.render_mode = render_mode
        self.possible_agents = ["actor", "observer"]
        self.agents: list[str] = []
        d = self.domain
        self._spaces_obs = {
            "actor": gym.spaces.Dict(
                {
                    "observation": d.observation_space,
                    "desired_goal": gym.spaces.Box(-np.inf, np.inf, (d.goal_dim,), np.float32),
                }
            ),
            "observer": gym.spaces.Dict(
                {
                    "observation": d.observation_space,
                    "actor_action": gym.spaces.Box(
                        -np.inf, np.inf, (max(1, d.action_dim),), np.float32
                    ),
                    "observed": gym.spaces.MultiBinary(1),
                    "candidate_goals": gym.spaces.Box(
                        -np.inf, np.inf, (num_goals, d.goal_dim), np.float32
                    ),
                }
            ),
        }
        self._spaces_act = {"actor": d.action_space, "observer": gym.spaces.Discrete(num_goals)}
        #: The space of :meth:`state`: the actor's observation, then its goal.
        self.state_space = gym.spaces.Box(
            -np.inf, np.inf, (int(np.prod(d.observation_shape)) + d.goal_dim,), np.float32
        )
        self._env: gym.Env | None = None
        self._rng = np.random.default_rng()

    def observation_space(self, agent: str) -> gym.Space:
        """The agent's observation space."""
        return self._spaces_obs[agent]

    def action_space(self, agent: str) -> gym.Space:
        """The agent's action space."""
        return self._spaces_act[agent]

    # ---------------------------------------------------------------- helpers
    def _draw_goals(self) -> tuple[tuple[Goal, ...], int]:
        goals: list[Goal] = []
        while len(goals) < self.num_goals:
            goal = self.domain.sample_goal(self._rng)
            if goal not in goals:
                goals.append(goal)
        return tuple(goals), int(self._rng.integers(self.num_goals))

    def _actor_obs(self) -> dict[str, np.ndarray]:
        return {
            "observation": self._current.copy(),
            "desired_goal": self.goals[self.true_index].as_array(),
        }

    def _observer_obs(self) -> dict[str, np.ndarray]:
        step = self._last_seen
        action = np.zeros(max(1, self.domain.action_dim), dtype=np.float32)
        if step is None:
            observation = np.zeros(self.domain.observation_shape, dtype=np.float32)
        else:
            observation = step.observation.copy()
            action[:] = np.asarray(step.action, dtype=np.float32).reshape(-1)
        return {
            "observation": observation,
            "actor_action": action,
            "observed": np.array([step is not None], dtype=np.int8),
            "candidate_goals": np.stack([g.as_array() for g in self.goals]),
        }

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        return {"actor": self._actor_obs(), "observer": self._observer_obs()}

    # -------------------------------------------------------------------- API
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Draw a goal set and private goal, start the actor's episode."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.agents = list(self.possible_agents)
        self.goals, self.true_index = self._draw_goals()
        self._goal_names = tuple(g.name for g in self.goals)
        if self._env is not None:
            self._env.close()
        self._env = self.domain.make_env(self.goals[self.true_index])
        env_seed = int(self._rng.integers(2**31))
        self._current, _ = self._env.reset(seed=env_seed)
        self._state = self.domain.env_state(self._env)
        self._t = 0
        self._last_seen: ObservationStep | None = None
        # (terminated, truncated) of the actor's episode once it ended: the
        # observer's final cycle is left
        self._ended: tuple[bool, bool] | None = None
        # What an rgb_array picture draws: every position, the observed ones, the guess.
        self._trail: list[np.ndarray] = []
        self._seen: list[np.ndarray] = []
        self._guess: int | None = None
        if self.render_mode == "rgb_array":
            self._note_position()
        infos = {
            "actor": {"goal": self.goals[self.true_index].name},
            "observer": {"goal_names": self._goal_names},
        }
        return self._observations(), infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Apply the actor's action and score the observer's guess.

        Raises:
            RuntimeError: Before ``reset()`` or after the episode ended.
            ValueError: For a missing or illegal action.
        """
        if self._env is None:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset()")
        if self._ended is not None:
            return self._final_guess(actions)
        needed = ("observer",) if self.actor_control == "shipped" else ("actor", "observer")
        missing = [agent for agent in needed if agent not in actions]
        if missing:
            raise ValueError(f"actions lack {missing}: give one action per agent of {needed}")
        # Every check before the first draw: a refused step leaves the seeded
        # episode as it was, so a caller can fix the action and go on.
        guess = goal_index(actions["observer"], self._goal_names)
        if self.actor_control == "shipped":
            step_now = ObservationStep(self._t, self._current, 0, self._state)
            action = self.domain.actor_action(
                step_now, self.goals[self.true_index], self.noise, self._rng
            )
        else:
            action = actions["actor"]
            space = self._spaces_act["actor"]
            # A Discrete action is an integer as it is (casting would take 1.5 for 1);
            # a Box one may come as float64 or a list.
            discrete = isinstance(space, gym.spaces.Discrete)
            checked = action if discrete else np.asarray(action, space.dtype)
            if not space.contains(checked):
                raise ValueError(f"actor action {action!r} is not in {space}")
        correct = float(guess == self.true_index)
        observed_step = ObservationStep(self._t, self._current.copy(), action, self._state)
        self._last_seen = observed_step if self._rng.random() < self.observability else None
        self._current, task_reward, terminated, truncated, _ = self._env.step(action)
        self._state = self.domain.env_state(self._env)
        self._t += 1
        if self.render_mode == "rgb_array":
            self._guess = guess
            if self._last_seen is not None:
                self._seen.append(self.domain.state_position(self._last_seen))
            self._note_position()
        rewards = {
            "actor": float(task_reward) + self.legibility * (correct - 1.0 / self.num_goals),
            "observer": correct if self.feedback else 0.0,
        }
        observations = self._observations()
        terminations = {"actor": bool(terminated), "observer": False}
        truncations = {"actor": bool(truncated), "observer": False}
        infos: dict[str, dict[str, Any]] = {a: {} for a in self.agents}
        if terminated or truncated:
            self._ended = (bool(terminated), bool(truncated))
            self.agents = ["observer"]
        return observations, rewards, terminations, truncations, infos

    def _final_guess(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """The observer's cycle after the actor's last step: its final guess, scored."""
        assert self._ended is not None
        if "observer" not in actions:
            raise ValueError(
                "actions lack ['observer']: the actor's episode has ended, the observer "
                "makes its final guess"
            )
        guess = goal_index(actions["observer"], self._goal_names)
        correct = float(guess == self.true_index)
        if self.render_mode == "rgb_array":
            self._guess = guess
        self._last_seen = None  # nothing new to see after the final guess
        terminated, truncated = self._ended
        infos: dict[str, dict[str, Any]] = {"observer": {}}
        if self.feedback:
            infos["observer"]["true_goal"] = self.goals[self.true_index].name
        self.agents = []
        return (
            {"observer": self._observer_obs()},
            {"observer": correct if self.feedback else 0.0},
            {"observer": terminated},
            {"observer": truncated},
            infos,
        )

    def _note_position(self) -> None:
        now = ObservationStep(self._t, self._current, 0, self._state)
        self._trail.append(self.domain.state_position(now))

    def render(self) -> str | np.ndarray | None:
        """``ansi``: the actor's step count and the goal set; ``rgb_array``: a picture.

        The picture shows everything: the actor's path so far (dotted), the
        steps the observer saw (dots), the observer's last guess (ringed) and
        the actor's goal (starred).
        """
        if self.render_mode is None or self._env is None:
            return None
        if self.render_mode == "ansi":
            return f"t={self._t} goals={[g.name for g in self.goals]}"
        from gdgr_bench.envs.picture import problem_picture

        return problem_picture(
            self.domain,
            self.goals,
            np.asarray(self._seen),  # (0,) before a first observed step: the picture copes
            guess=self._guess,
            true_index=self.true_index,
            trail=np.stack(self._trail),
            title=f"{self.domain.family}: actor step {self._t}, observed {len(self._seen)}",
        )

    def close(self) -> None:
        """Close the domain env."""
        if self._env is not None:
            self._env.close()
            self._env = None

    def state(self) -> np.ndarray:
        """Global state: the actor's observation and goal, concatenated.

        Raises:
            RuntimeError: Before ``reset()``.
        """
        if self._env is None:
            raise RuntimeError("call reset() before state()")
        return np.concatenate([self._current, self.goals[self.true_index].as_array()])


def parallel_env(**kwargs: Any) -> ActorObserverEnv:
    """The parallel-API environment."""
    return ActorObserverEnv(**kwargs)


def raw_env(**kwargs: Any) -> Any:
    """The unwrapped AEC-API environment."""
    return conversions.parallel_to_aec(ActorObserverEnv(**kwargs))


def env(**kwargs: Any) -> Any:
    """The AEC-API environment with PettingZoo's standard safety wrappers."""
    aec = raw_env(**kwargs)
    return wrappers.OrderEnforcingWrapper(aec)
