"""The Gymnasium observer environment: a GDGR sequence streamed step by step.

Registered as ``GDGR-MiniGrid-v0``, ``GDGR-PointMaze-v0`` and
``GDGR-PandaReach-v0`` (see :mod:`gdgr_bench.envs`). The same semantics as the
harness: one episode is one GR problem, successive resets walk the sequence.
"""

from __future__ import annotations

from typing import Any, Literal

import gymnasium as gym
import numpy as np

from gdgr_bench.core import GRProblem, validate_posterior
from gdgr_bench.domains import Domain, make_domain
from gdgr_bench.suites import GDGRSequence, get_suite

__all__ = ["GoalGuessSpace", "GoalPosteriorSpace", "ObserverEnv", "goal_index"]

ActionMode = Literal["index", "probabilities"]
# A vector env batches the action space without the current goal count, so
# its sample() can pick a padded slot.
_VECTOR_HINT = "; in a vector env, draw guesses from obs['action_mask']"


class GoalGuessSpace(gym.spaces.Discrete):
    """``Discrete(max_goals)`` whose ``sample()`` draws among the current goals only.

    The env sets :attr:`valid` to the current problem's goal count at every
    reset, so ``env.action_space.sample()`` is always a legal guess (padded
    slots are masked like PettingZoo's action masks; ``obs["action_mask"]`` says
    the same).
    """

    def __init__(self, n: int, seed: int | np.random.Generator | None = None) -> None:
        super().__init__(n, seed=seed)
        self.valid = n

    def sample(self, mask: np.ndarray | None = None, probability: Any = None) -> np.int64:
        """A uniformly random legal guess (or as ``mask`` / ``probability`` say)."""
        if mask is None and probability is None and self.valid < self.n:
            mask = np.zeros(self.n, dtype=np.int8)
            mask[: self.valid] = 1
        return super().sample(mask=mask, probability=probability)


class GoalPosteriorSpace(gym.spaces.Box):
    """``Box(0, 1, (max_goals,))`` whose ``sample()`` is a posterior over the current goals.

    As :class:`GoalGuessSpace`, the env sets :attr:`valid` at every reset: a
    sample sums to 1 over the first ``valid`` entries and is 0 past them, so
    ``env.action_space.sample()`` is always a legal action.
    """

    def __init__(self, n: int, seed: int | np.random.Generator | None = None) -> None:
        super().__init__(0.0, 1.0, (n,), np.float32, seed=seed)
        self.valid = n

    def sample(self, mask: None = None, probability: None = None) -> np.ndarray:
        """A random posterior: uniform weights over the current goals, normalised."""
        weights = super().sample(mask=mask, probability=probability).astype(np.float64)
        weights[self.valid :] = 0.0
        weights[: self.valid] += 1e-3  # never all zero
        return (weights / weights.sum()).astype(np.float32)


def goal_index(action: Any, goal_names: tuple[str, ...], hint: str = "") -> int:
    """``action`` as the index of one of ``goal_names``; ``hint`` ends the error message.

    Raises:
        ValueError: If it is not an integer (``1.5``, ``None``, a vector) or
            not an index into ``goal_names``.
    """
    count = len(goal_names)
    if isinstance(action, int | np.integer) and 0 <= action < count:
        return int(action)  # the fast path: a plain legal index
    try:
        guess = int(action)
    except (TypeError, ValueError):
        raise ValueError(f"action must be a goal index, got {action!r}") from None
    if not 0 <= guess < count or guess != np.asarray(action).item():
        raise ValueError(
            f"guess {action!r} is not a goal index: this problem has {count} "
            f"goals {goal_names} (indices 0..{count - 1}){hint}"
        )
    return guess


class ObserverEnv(gym.Env):
    """Watch a goal-directed actor and guess its goal, one observed step at a time.

    ## Description
    Each episode is one GR problem ``T = (D, DG, O)`` of a gdgr_bench suite. The
    actor (the shipped TorchRL policy of the domain) pursued a hidden goal from
    ``DG``; the observer sees only a subset of its steps (observability ``p``,
    action noise ``eps``) and, after each observed step, guesses the goal.
    Successive ``reset()`` calls walk the suite's GDGR sequence; ``info`` at reset
    hands over the domain handle and candidate goals and says whether either
    changed, so an observer can adapt (train in ``info["domain"].make_env(goal)``)
    before its first guess. After the last problem the sequence starts again
    (``info["sequence_restarted"]``).

    ## Action Space
    ``action_mode="index"`` (default): :class:`GoalGuessSpace` ``Discrete(max_goals)``,
    the index of the guessed goal in ``info["goal_names"]``; an index past the
    current goal count raises ``ValueError``. ``action_mode="probabilities"``:
    ``Box(0, 1, (max_goals,))``, a posterior over the goals (padded entries must be
    0; the guess is its argmax).

    ## Observation Space
    ``Dict`` with ``observation`` (the actor's own observation with its goal
    removed: MiniGrid flattened 7x7x3 image + direction (148,), PointMaze
    ``(x, y, vx, vy)``, Panda end-effector position + velocity (6,)), ``actor_action``
    (the actor's action: ``Discrete(3)`` or ``Box(-1, 1, (d,))``), ``t`` (step
    index in the full trajectory), ``state`` (MiniGrid only: ``(x, y, dir)``),
    ``candidate_goals`` ``(max_goals, goal_dim)`` zero-padded and ``action_mask``.

    ## Observer View
    Behaviour only. No ``desired_goal`` in any observation and no goal tile in
    MiniGrid images: the same state under two goals gives identical steps.

    ## Goal Space
    MiniGrid: free cells ``"XxY"``; PointMaze: open cells ``"RxC"``; Panda: 3-D
    points of the reach workspace ``"x,y,z"`` (metres, 2 decimals).

    ## Actor
    The domain's shipped goal-conditioned TorchRL policy; with probability
    ``noise`` each action was uniformly random.

    ## Rewards
    1 for a correct guess, else 0, at every step.

    ## Episode End
    Terminates after the guess that follows the last observed step; that step's
    ``info`` holds ``true_goal``, ``true_index``, ``correct`` and ``guesses``.

    ## Arguments
    ``suite`` (id), ``split``, ``observability`` / ``noise`` / ``consecutive``
    (override the suite's conditions), ``action_mode``, ``render_mode``
    (``None`` or ``"ansi"``). ``family`` is set by each registered id
    (``GDGR-PointMaze-v0``: ``"pointmaze"``), which then refuses a suite of
    another domain family. ``reset(seed=s)`` starts
    instance ``s`` of the suite's sequence (generated once, then cached on disk).

    ## Version History
    * v0: initial release.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        suite: str = "gdgr/minigrid-aura-v0",
        split: str | None = None,
        observability: float | None = None,
        noise: float | None = None,
        consecutive: bool | None = None,
        action_mode: ActionMode = "index",
        render_mode: str | None = None,
        family: str | None = None,
    ) -> None:
        if action_mode not in ("index", "probabilities"):
            raise ValueError(f"action_mode must be 'index' or 'probabilities', got {action_mode!r}")
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self.suite = get_suite(suite)
        if family is not None and self.suite.spec.family != family:
            from gdgr_bench.envs import OBSERVER_ENV_IDS

            family_of = self.suite.spec.family
            ids = [i for i, kw in OBSERVER_ENV_IDS.items() if kw["family"] == family_of]
            instead = f"; make {ids[0]} instead" if ids else ""
            raise ValueError(
                f"{suite} is a {self.suite.spec.family} suite and this env observes "
                f"{family} suites{instead}"
            )
        self.split = split or self.suite.spec.default_split
        self.suite.problem_specs(self.split)  # validates the split name early
        self._overrides: dict[str, Any] = {
            "observability": observability,
            "noise": noise,
            "consecutive": consecutive,
        }
        self.action_mode = action_mode
        self.render_mode = render_mode
        probe: Domain = make_domain(self.suite.spec.splits[self.split][0].domain)
        self.max_goals = self.suite.max_goals
        self._probe = probe
        spaces: dict[str, gym.Space] = {
            "observation": gym.spaces.Box(-np.inf, np.inf, probe.observation_shape, np.float32),
            # Not "action": TorchRL's GymEnv puts Dict keys at the root, where
            # "action" is the observer's own guess.
            "actor_action": probe.action_space,
            "t": gym.spaces.Box(0, np.iinfo(np.int64).max, (1,), np.int64),
            "candidate_goals": gym.spaces.Box(
                -np.inf, np.inf, (self.max_goals, probe.goal_dim), np.float32
            ),
            "action_mask": gym.spaces.MultiBinary(self.max_goals),
        }
        if probe.has_symbolic_state:
            spaces["state"] = gym.spaces.Box(0, 1024, (3,), np.int64)
        self.observation_space = gym.spaces.Dict(spaces)
        if action_mode == "index":
            self.action_space = GoalGuessSpace(self.max_goals)
        else:
            self.action_space = GoalPosteriorSpace(self.max_goals)
        self._sequence: GDGRSequence | None = None
        self._position = -1
        self._cursor = 0
        self._guesses: list[int] = []
        self._last: tuple[str, tuple[str, ...]] | None = None

    # ------------------------------------------------------------------ state
    def _load(self, seed: int) -> None:
        self._sequence = self.suite.sequence(seed=seed, split=self.split, **self._overrides)
        # Pre-pack every problem's arrays: step() then only slices and copies.
        self._packed = [self._pack(problem) for problem in self._sequence.problems]
        self._position = -1
        self._last = None

    def _pack(self, problem: GRProblem) -> dict[str, Any]:
        steps = problem.observations
        goals = np.zeros((self.max_goals, self._probe.goal_dim), dtype=np.float32)
        goals[: len(problem.goals)] = np.stack([g.as_array() for g in problem.goals])
        mask = np.zeros(self.max_goals, dtype=np.int8)
        mask[: len(problem.goals)] = 1
        packed: dict[str, Any] = {
            "count": len(steps),
            "goal_names": problem.goal_names,
            "domain_id": problem.domain.domain_id,
            "true_name": self._sequence.keys[problem.index].true_goal.name,  # type: ignore[union-attr]
            # Everything in reset()'s info that never changes, built once.
            "info": {
                "problem_index": problem.index,
                "domain": problem.domain,
                "goals": problem.goals,
                "goal_names": problem.goal_names,
                "observability": problem.observability,
                "noise": problem.noise,
                "consecutive": problem.consecutive,
                "num_observations": len(steps),
            },
            "observation": np.stack([s.observation for s in steps]).astype(np.float32),
            "t": np.asarray([[s.t] for s in steps], dtype=np.int64),
            "candidate_goals": goals,
            "action_mask": mask,
        }
        if self._probe.discrete_actions:
            packed["actor_action"] = np.asarray([s.action for s in steps], dtype=np.int64)
        else:
            packed["actor_action"] = np.stack([s.action for s in steps]).astype(np.float32)
        if self._probe.has_symbolic_state:
            packed["state"] = np.asarray([s.state for s in steps], dtype=np.int64)
        return packed

    @property
    def problem(self) -> GRProblem:
        """The current GR problem (what an observer may know)."""
        if self._sequence is None or self._position < 0:
            raise RuntimeError("call reset() first")
        return self._sequence.problems[self._position]

    @property
    def num_problems(self) -> int:
        """How many GR problems the sequence of the last seeded reset holds."""
        if self._sequence is None:
            raise RuntimeError("call reset() first")
        return len(self._sequence)

    def _observation(self) -> dict[str, Any]:
        packed = self._packed[self._position]
        i = self._cursor
        # Fresh copies every call: users may keep (and modify) what they get.
        obs: dict[str, Any] = {
            "observation": packed["observation"][i].copy(),
            "t": packed["t"][i].copy(),
            "candidate_goals": packed["candidate_goals"].copy(),
            "action_mask": packed["action_mask"].copy(),
            "actor_action": packed["actor_action"][i].copy(),
        }
        if "state" in packed:
            obs["state"] = packed["state"][i].copy()
        return obs

    # -------------------------------------------------------------------- API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start the next GR problem; ``seed`` starts instance ``seed`` of the sequence."""
        super().reset(seed=seed)
        if seed is not None or self._sequence is None:
            self._load(0 if seed is None else int(seed))
        assert self._sequence is not None
        restarted = self._position + 1 >= len(self._sequence)
        self._position = 0 if restarted else self._position + 1
        self._cursor = 0
        self._guesses = []
        packed = self._packed[self._position]
        identity = (packed["domain_id"], packed["goal_names"])
        previous = self._last
        self._last = identity
        if isinstance(self.action_space, GoalGuessSpace | GoalPosteriorSpace):
            self.action_space.valid = len(identity[1])
        info: dict[str, Any] = dict(packed["info"])
        info["sequence_seed"] = self._sequence.seed
        info["domain_changed"] = previous is None or previous[0] != identity[0]
        info["goals_changed"] = previous is None or previous[1] != identity[1]
        info["sequence_restarted"] = restarted and previous is not None
        if self._position == 0:
            info["prior_domains"] = self._sequence.prior_domains
        return self._observation(), info

    def _guess(self, action: Any) -> int:
        goal_names = self._packed[self._position]["goal_names"]
        if self.action_mode == "index":
            return goal_index(action, goal_names, _VECTOR_HINT)
        count = len(goal_names)
        try:
            probs = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            probs = np.empty(0)
        if probs.shape != (self.max_goals,):
            raise ValueError(
                f"action must be a vector of {self.max_goals} probabilities, got {action!r}"
            )
        if np.any(probs[count:] != 0):
            raise ValueError(
                f"probabilities past the {count} current goals must be 0, got {probs.tolist()}"
            )
        try:
            posterior = validate_posterior(probs[:count], count)
        except ValueError as exc:
            raise ValueError(f"action is not a posterior over the {count} goals: {exc}") from None
        return int(np.argmax(posterior))

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Guess the goal after the current observation; reveal the next one."""
        if self._sequence is None or self._position < 0:
            raise RuntimeError("call reset() before step()")
        count = self._packed[self._position]["count"]
        if self._cursor >= count:
            raise RuntimeError("the episode has ended: call reset()")
        guess = self._guess(action)
        self._guesses.append(guess)
        key = self._sequence.keys[self._position]
        reward = float(guess == key.true_index)
        self._cursor += 1
        terminated = self._cursor >= count
        info: dict[str, Any] = {"guess": guess}
        if terminated:
            self._cursor -= 1  # the last observation stays on show
            observation = self._observation()
            self._cursor += 1
            info.update(
                true_goal=self._packed[self._position]["true_name"],
                true_index=key.true_index,
                correct=bool(guess == key.true_index),
                guesses=tuple(self._guesses),
                actor_success=key.actor_success,
                # The full length hints at the goal's distance: shown only at the end.
                trajectory_length=self.problem.trajectory_length,
            )
        else:
            observation = self._observation()
        return observation, reward, terminated, False, info

    def render(self) -> str | None:
        """``ansi``: one line on the current problem and observation."""
        if self.render_mode != "ansi" or self._sequence is None or self._position < 0:
            return None
        problem = self.problem
        step = problem.observations[min(self._cursor, len(problem.observations) - 1)]
        return (
            f"problem {problem.index} goals={list(problem.goal_names)} "
            f"obs {self._cursor + 1}/{len(problem.observations)} t={step.t} "
            f"state={step.state} action={step.action}"
        )
