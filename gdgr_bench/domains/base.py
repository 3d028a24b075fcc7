"""The domain interface every GDGR domain implements.

A domain is one goal-augmented MDP instance (a MiniGrid layout, a PointMaze map,
the Panda reach workspace). It is the *domain handle* a recognizer receives: it
knows its goal space and builds environments a recognizer may practise in, but
it never knows which goal an actor pursues in a GR problem.

Every environment a domain builds is wrapped so that its steps are counted in
:attr:`Domain.env_steps` and in the process-wide :func:`process_env_steps`; the
harness reads the process-wide counter around each adaptation phase to report
what the phase cost, so steps in a domain the recognizer built itself (another
suite's prior, ``make_domain(domain.spec)``) are billed too.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import json
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal, SupportsFloat

import gymnasium as gym
import numpy as np

from gdgr_bench.core import Goal, ObservationStep, is_real_number
from gdgr_bench.observations import Sampling
from gdgr_bench.registry import did_you_mean

__all__ = [
    "Domain",
    "StepCountingWrapper",
    "Trajectory",
    "View",
    "check_noise",
    "noisy_actor_action",
    "process_env_steps",
]

View = Literal["observation", "symbolic"]

_process_env_steps = 0


def check_noise(noise: float) -> float:
    """``noise`` as a float, the probability of a uniformly random actor action.

    Raises:
        ValueError: If it is not a number in ``[0, 1]`` (a bool or a string is
            none: ``float()`` would take ``True`` and ``"0.5"``).
    """
    value = float(noise) if is_real_number(noise) else math.nan
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"noise must be a probability in [0, 1], got {noise!r}")
    return value


def noisy_actor_action(
    rng: np.random.Generator,
    noise: float,
    action_dim: int,
    policy_action: Callable[[np.ndarray], np.ndarray],
) -> np.ndarray:
    """One action of a continuous shipped actor under action noise.

    Draws a coin, a uniform action in ``[-1, 1]^action_dim`` and a standard
    normal ``z`` every step, whatever the branch, so that the random stream
    does not depend on the goal: with probability ``noise`` the uniform action
    (float32), else ``policy_action(z)``, the actor's sample for that ``z``.
    """
    coin = rng.random()
    uniform = rng.uniform(-1.0, 1.0, size=action_dim)
    z = rng.standard_normal(action_dim)
    if coin < noise:
        return uniform.astype(np.float32)
    return policy_action(z)


def process_env_steps() -> int:
    """Steps taken so far in this process by every env any domain built.

    An env stepped in another process (a subprocess vector env) counts in that
    process, so the harness does not bill it; the shipped recognizers step
    every env in their own process.
    """
    return _process_env_steps


@dataclass(frozen=True)
class Trajectory:
    """A full actor trajectory in a domain, before observability is applied.

    Attributes:
        goal: The goal the actor pursued.
        steps: Every step, ``steps[i].t == i``.
        success: Whether the actor reached the goal within the step limit.
    """

    goal: Goal
    steps: tuple[ObservationStep, ...] = field(repr=False)
    success: bool

    def __len__(self) -> int:
        return len(self.steps)


class StepCountingWrapper(gym.Wrapper):
    """Counts each ``step`` call in its domain and in the process (:func:`process_env_steps`)."""

    def __init__(self, env: gym.Env, domain: Domain) -> None:
        super().__init__(env)
        self._domain = domain

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Count the step, then take it."""
        global _process_env_steps
        _process_env_steps += 1
        self._domain.env_steps += 1
        return self.env.step(action)


class Domain(ABC):
    """A goal-augmented MDP instance with its goal space.

    Subclasses set the class attributes and implement the abstract methods.

    Attributes:
        family: Domain family name (``"minigrid"``, ``"pointmaze"``, ``"panda-reach"``).
        discrete_actions: Whether actions are integers in ``range(num_actions)``.
        num_actions: Number of discrete actions (0 for continuous domains).
        action_dim: Dimension of a continuous action (0 for discrete domains).
        goal_dim: Number of goal coordinates.
        discrete_goals: Whether goals are grid cells (enumerable).
        has_symbolic_state: Whether observation steps carry ``state``.
        state_size: The length of that ``state`` tuple (MiniGrid's ``(x, y,
            direction)``: 3); 0 without one.
        supports_pddl: Whether :meth:`to_pddl` is implemented.
        supports_random_start: Whether the envs it builds take
            ``reset(options={"random_start": True})``: the episode then starts
            from a uniformly random state other than the goal (*exploring
            starts*, so a learner sees the states an actor may pass through).
        online_sampling_evidence: Whether :meth:`observation_log_likelihood`
            takes ``sampling=(observability, consecutive, count)`` for the
            first of a problem's ``count`` observed steps (passing it on to
            :func:`~gdgr_bench.observations.length_evidence`). The ``oracle``
            then asks it at every observation; a family without it is asked
            ``(observability, consecutive)`` once all are in, as before.
        actor_version: The version of the family's actor. The suites' on-disk
            cache of rolled-out trajectories is keyed by it (the package's
            own families also by their shipped weights): a family of your
            own that changes its actor must change it, or old trajectories
            are reused.
        training_presets: Config overrides a registry recognizer should
            train with on this family, by name (``{"draco": {"reward_shaping":
            1.0}}``): the training aids a family's author found it needs, as
            the package's presets are for its own families
            (:func:`~gdgr_bench.recognizers.training_preset`). ``gdgr-bench
            run`` and ``evaluate(..., preset=True)`` start from them. The
            package's own families keep theirs in the baselines, beside the
            measurements that chose them.
        env_steps: Steps taken so far in every env this domain built.
    """

    family: str = ""
    discrete_actions: bool = True
    num_actions: int = 0
    action_dim: int = 0
    goal_dim: int = 2
    discrete_goals: bool = True
    has_symbolic_state: bool = False
    state_size: int = 0
    supports_pddl: bool = False
    supports_random_start: bool = False
    online_sampling_evidence: bool = False
    actor_version: str = "1"
    training_presets: ClassVar[Mapping[str, Mapping[str, Any]]] = {}

    def __init__(self) -> None:
        self.env_steps = 0

    def bill_env_steps(self, steps: int) -> None:
        """Count ``steps`` env steps that an earlier process took for this domain.

        A training resumed from a checkpoint (:mod:`~gdgr_bench.baselines.checkpoint`)
        calls it with the steps trained before, so the harness bills a resumed
        run what an uninterrupted one costs (its wall time aside).
        """
        global _process_env_steps
        if isinstance(steps, bool) or int(steps) < 0:
            raise ValueError(f"env steps to bill must be >= 0, got {steps!r}")
        _process_env_steps += int(steps)
        self.env_steps += int(steps)

    # ----------------------------------------------------------------- identity
    @property
    @abstractmethod
    def spec(self) -> dict[str, Any]:
        """JSON-able description (with ``"family"``) that rebuilds this domain.

        ``make_domain(domain.spec)`` returns an equal domain.
        """

    @classmethod
    def from_spec(cls, spec: dict[str, Any]) -> Domain:
        """Build a domain from :attr:`spec` (keys other than ``family`` are kwargs).

        Raises:
            ValueError: For a key that is not a parameter of the family
                (Python's TypeError said only which class refused it).
        """
        kwargs = {k: v for k, v in spec.items() if k != "family"}
        params = inspect.signature(cls).parameters
        if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
            names = [n for n, p in params.items() if p.kind is not p.VAR_POSITIONAL]
            for key in kwargs:
                if key not in params:
                    raise ValueError(
                        f"domain spec key {key!r} is not a parameter of the "
                        f"{spec.get('family', cls.family)!r} family.{did_you_mean(key, names)} "
                        f"Parameters: {', '.join(names) or '(none)'}"
                    )
        return cls(**kwargs)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Domain) and self.spec == other.spec

    def __hash__(self) -> int:
        return hash(self.domain_id)

    @property
    def domain_id(self) -> str:
        """Stable identifier ``"<family>/<hash of spec>"``; differs for every layout."""
        cached = self.__dict__.get("_domain_id")
        if cached is None:  # the spec is immutable, so hash it once
            digest = hashlib.sha256(json.dumps(self.spec, sort_keys=True).encode()).hexdigest()
            cached = self.__dict__["_domain_id"] = f"{self.family}/{digest[:10]}"
        return cached

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.domain_id!r})"

    # --------------------------------------------------------------- goal space
    @abstractmethod
    def validate_goal(self, goal: Goal | str | Sequence[float]) -> Goal:
        """Return ``goal`` as a :class:`Goal` of this domain.

        Raises:
            ValueError: Naming the goal, if it is not in the goal space (a wall
                cell, a lava cell, the start cell, outside the workspace).
        """

    @abstractmethod
    def sample_goal(self, rng: np.random.Generator) -> Goal:
        """Draw a goal uniformly from the goal space."""

    def all_goals(self) -> tuple[Goal, ...]:
        """Every goal of a discrete goal space, in a fixed order.

        Raises:
            NotImplementedError: For continuous goal spaces.
        """
        raise NotImplementedError(f"{self.family} has a continuous goal space")

    # ------------------------------------------------------------- observation
    @property
    @abstractmethod
    def observation_shape(self) -> tuple[int, ...]:
        """Shape of :attr:`ObservationStep.observation` (the observer view)."""

    @property
    def observation_space(self) -> gym.spaces.Box:
        """Box of :attr:`ObservationStep.observation`."""
        return gym.spaces.Box(-np.inf, np.inf, shape=self.observation_shape, dtype=np.float32)

    @property
    def action_space(self) -> gym.spaces.Space:
        """The actor's action space."""
        if self.discrete_actions:
            return gym.spaces.Discrete(self.num_actions)
        return gym.spaces.Box(-1.0, 1.0, shape=(self.action_dim,), dtype=np.float32)

    @abstractmethod
    def state_position(self, step: ObservationStep) -> np.ndarray:
        """Position of the actor in goal coordinates for one observed step.

        Used by the ``proximity`` floor recognizer; shape ``(goal_dim,)``.
        """

    def goal_distance(self, step: ObservationStep, goal: Goal) -> float:
        """Distance from an observed step's position to ``goal`` (domain metric).

        Grid domains override this with the shortest-path length.
        """
        return float(np.linalg.norm(self.state_position(step) - goal.as_array()))

    # -------------------------------------------------------------- envs built
    @abstractmethod
    def _build_env(self, goal: Goal | None, view: View) -> gym.Env:
        """Build the raw env: goal-directed when ``goal`` is given, else goal-conditioned."""

    def make_env(self, goal: Goal | str, view: View = "observation") -> gym.Env:
        """The goal-directed env for ``goal`` that a recognizer may train in.

        Its observation is the observer view (``view="observation"``: the same
        array as :attr:`ObservationStep.observation`; ``"symbolic"``: the state
        tuple, where the domain has one). The reward is the domain's task reward.
        Steps count in :attr:`env_steps`.
        """
        goal = self.validate_goal(goal)
        self._check_view(view)
        return StepCountingWrapper(self._build_env(goal, view), self)

    def make_goal_conditioned_env(self, view: View = "observation") -> gym.Env:
        """An env that draws a new goal from the goal space at every reset.

        Its observation is a Dict with ``"observation"`` (observer view) and
        ``"desired_goal"`` (goal coordinates, float32 ``(goal_dim,)``).
        Steps count in :attr:`env_steps`.
        """
        self._check_view(view)
        return StepCountingWrapper(self._build_env(None, view), self)

    def _check_view(self, view: str) -> None:
        if view not in ("observation", "symbolic"):
            raise ValueError(f"unknown view {view!r}: expected 'observation' or 'symbolic'")
        if view == "symbolic" and not self.has_symbolic_state:
            raise ValueError(f"domain {self.family} has no symbolic view")

    # ------------------------------------------------------------------- actor
    @abstractmethod
    def generate_trajectory(self, goal: Goal, noise: float, seed: int) -> Trajectory:
        """Roll out the shipped actor toward ``goal`` with action noise ``noise``.

        With probability ``noise`` each action is uniformly random. Deterministic
        in ``seed``. Does not count in :attr:`env_steps` (it is the benchmark's
        cost, not a recognizer's).
        """

    @abstractmethod
    def actor_log_likelihood(
        self, steps: Sequence[ObservationStep], goal: Goal, noise: float
    ) -> np.ndarray:
        """Log-probability (density) of each observed action under the shipped actor.

        The actor pursues ``goal`` with noise ``noise``.

        This is the privileged model used by the ``oracle`` ceiling. Returns an
        array of shape ``(len(steps),)``.
        """

    def observation_log_likelihood(
        self,
        steps: Sequence[ObservationStep],
        goal: Goal,
        noise: float,
        sampling: Sampling | None = None,
    ) -> float:
        """``log P(O | goal)`` of the observed sequence under the shipped actor.

        The default scores the observed actions only (the sum of
        :meth:`actor_log_likelihood`) and ignores ``sampling``: the visitation
        density of continuous states is intractable. Domains with a tractable
        model (MiniGrid) override it to include the probability of being in
        each observed state at its time step and, with ``sampling=
        (observability, consecutive)``, the evidence in which steps were kept
        (``(observability, consecutive, count)``: ``steps`` are the first of
        the problem's ``count``; pass it on to
        :func:`~gdgr_bench.observations.length_evidence`).
        """
        return float(np.sum(self.actor_log_likelihood(steps, goal, noise)))

    def actor_action(
        self, step: ObservationStep, goal: Goal, noise: float, rng: np.random.Generator
    ) -> int | np.ndarray:
        """One action of the shipped actor pursuing ``goal`` from ``step``'s state.

        ``step.action`` is ignored. Discrete domains sample from the actor's
        probabilities via :meth:`actor_log_likelihood`. Continuous ones mix in
        noise by :func:`noisy_actor_action` around their :meth:`_actor_sample`:
        the draws of one step of :meth:`generate_trajectory`, so a loop of
        these calls on one ``rng`` acts as the suites' actor does.
        """
        if not self.discrete_actions:
            goal = self.validate_goal(goal)
            noise = check_noise(noise)
            sample = functools.partial(self._actor_sample, np.asarray(step.observation), goal)
            return noisy_actor_action(rng, noise, self.action_dim, sample)
        candidates = [
            ObservationStep(step.t, step.observation, a, step.state)
            for a in range(self.num_actions)
        ]
        probs = np.exp(self.actor_log_likelihood(candidates, goal, noise))
        return int(rng.choice(self.num_actions, p=probs / probs.sum()))

    def _actor_sample(self, observation: np.ndarray, goal: Goal, z: np.ndarray) -> np.ndarray:
        """A continuous actor's action at ``observation`` for the standard normal ``z``."""
        raise NotImplementedError(f"{self.family} must override _actor_sample")

    def env_state(self, env: gym.Env) -> tuple[int, ...] | None:
        """The symbolic state of an env this domain built (``None`` where there is none)."""
        return None

    def draw_map(self, ax: Any) -> tuple[int, int, bool] | None:
        """Draw this domain's map on a matplotlib ``Axes`` for its pictures (optional).

        The observer env's ``render_mode="rgb_array"`` frames
        (:func:`~gdgr_bench.envs.picture.problem_picture`) then plot the
        goals and observed positions over it. The package's families draw
        their own maps; a family of yours that returns ``None`` (the
        default) gets plain axes of the first two goal coordinates.

        Returns:
            ``(horizontal, vertical, y_down)``: the goal coordinates plotted
            across and up the picture, and whether the vertical one grows
            downward (as grid rows do); or ``None`` for no map.
        """
        return None

    # -------------------------------------------------------------------- PDDL
    def to_pddl(self, goal: Goal) -> tuple[str, str]:
        """PDDL ``(domain_text, problem_text)`` for reaching ``goal``.

        Raises:
            NotImplementedError: For domains with no symbolic model.
        """
        raise NotImplementedError(f"{self.family} has no PDDL model")

    def pddl_action(self, step: ObservationStep) -> str | None:
        """The grounded action of :meth:`to_pddl`'s model that an observed step took.

        R&G compiles the observations from these (``"(move-forward c1x1 c2x1
        east)"``). ``None`` for a step the model cannot hold (MiniGrid's
        model forbids lava: a step into it ends the episode).

        Raises:
            NotImplementedError: For domains with no symbolic model.
            ValueError: For a step that cannot be grounded.
        """
        raise NotImplementedError(f"{self.family} has no PDDL model")
