"""Drive the Gymnasium observer env with any Protocol recognizer.

One semantics, two views: :class:`RecognizerAgent` calls a recognizer's phases
exactly as the harness does (InitMemory once, DomainAdaptation on a domain
change, GoalsAdaptation on a goal-set or domain change, one ``observe`` per
observed step, UpdateMemory at the end), and breaks posterior ties with the
harness's own rule, so playing ``GDGR-MiniGrid-v0`` with a recognizer gives the
guesses that ``gdgr_bench.harness.evaluate`` records for it.

>>> env = gymnasium.make("GDGR-MiniGrid-v0")
>>> outcomes = play(env, make_recognizer("proximity"), seed=0)

The other way round, :class:`PolicyRecognizer` makes an observer-env policy
(observation dict in, guess out: what an RL agent trained on the env is) a
Protocol recognizer, so that the harness scores it as it scores any other,
with every metric, the results file and the leaderboard:

>>> suite = "gdgr/minigrid-aura-v0"
>>> results = evaluate(PolicyRecognizer(my_policy, suite), suite, seeds=(0, 1, 2))
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, cast

import gymnasium as gym
import numpy as np

from gdgr_bench.core import Budget, Goal, ObservationStep, ProblemOutcome, validate_posterior
from gdgr_bench.envs.observer import ObserverEnv, goal_index, goal_slots

__all__ = [
    "PolicyRecognizer",
    "PolicyRecognizerConfig",
    "RecognizerAgent",
    "observation_from_step",
    "play",
    "step_from_observation",
    "torchrl_policy",
]


def step_from_observation(obs: dict[str, Any]) -> ObservationStep:
    """The :class:`ObservationStep` an observer-env observation carries."""
    action = obs["actor_action"]
    state = obs.get("state")
    return ObservationStep(
        t=int(np.asarray(obs["t"]).reshape(-1)[0]),
        observation=np.asarray(obs["observation"], dtype=np.float32),
        action=int(action) if np.ndim(action) == 0 else np.asarray(action, dtype=np.float32),
        state=None if state is None else tuple(int(v) for v in state),
    )


def observation_from_step(
    step: ObservationStep, goals: Sequence[Goal], max_goals: int
) -> dict[str, Any]:
    """The observer env's observation of ``step`` among ``goals``, its keys, dtypes and shapes.

    The inverse of :func:`step_from_observation`.

    Args:
        step: The observed step.
        goals: The problem's candidate goals, in order.
        max_goals: The env's goal slots (its suite's largest goal count).
    """
    candidate_goals, action_mask = goal_slots(goals, max_goals)
    action = np.asarray(step.action)
    obs: dict[str, Any] = {
        "observation": np.array(step.observation, dtype=np.float32),
        "t": np.array([step.t], dtype=np.int64),
        "candidate_goals": candidate_goals,
        "action_mask": action_mask,
        "actor_action": action.astype(np.int64 if action.ndim == 0 else np.float32),
    }
    if step.state is not None:
        obs["state"] = np.array(step.state, dtype=np.int64)
    return obs


@dataclass(frozen=True)
class PolicyRecognizerConfig:
    """What a results file records of a :class:`PolicyRecognizer`.

    Attributes:
        suite: The suite whose observer env the policy plays (its goal slots).
        action_mode: ``"index"`` (a goal index, as ``GDGR-*-v0``'s default)
            or ``"probabilities"`` (a vector over the goal slots).
    """

    suite: str = ""
    action_mode: Literal["index", "probabilities"] = "index"


class PolicyRecognizer:
    """An observer-env policy as a Protocol recognizer: the harness scores what plays the env.

    After each observed step the policy gets the observation the observer env
    would show for it (:func:`observation_from_step`) and its action becomes
    the posterior: a goal index a one-hot vector, a probability vector the
    posterior over the current goals. So the harness's guesses are the
    env's, step for step (the harness breaks a tie in a probability vector
    with its seeded rule, where the env takes the first largest entry).
    Before the first observation (the env asks nothing there) the posterior
    is uniform.

    Args:
        policy: ``policy(observation) -> action``. If it has a ``reset()``
            method, that is called at the start of every problem (a policy
            with memory, such as a recurrent one, starts afresh).
        suite: The suite id whose observer env the policy was made for.
        action_mode: ``"index"`` or ``"probabilities"``, as the env's.
        name: The name results and the leaderboard show.
    """

    view = "observation"
    privileged = False

    def __init__(
        self,
        policy: Callable[[dict[str, Any]], Any],
        suite: str,
        action_mode: Literal["index", "probabilities"] = "index",
        name: str = "observer-policy",
    ) -> None:
        from gdgr_bench.suites import get_suite

        if action_mode not in ("index", "probabilities"):
            raise ValueError(f"action_mode must be 'index' or 'probabilities', got {action_mode!r}")
        self.policy = policy
        self.name = name
        self.config = PolicyRecognizerConfig(suite=suite, action_mode=action_mode)
        self.max_goals = get_suite(suite).max_goals
        self._goals: tuple[Goal, ...] = ()
        self._posterior = np.ones(1)

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Nothing to adapt: the policy is what it was trained to be."""

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Keep the candidate goals, for the observations' goal slots."""
        if len(goals) > self.max_goals:
            raise ValueError(
                f"{len(goals)} goals do not fit the {self.max_goals} goal slots of "
                f"{self.config.suite}'s observer env: score the policy on the suite it was made for"
            )
        self._goals = tuple(goals)

    def reset_problem(self) -> None:
        """Uniform until the first observation; the policy's own ``reset()``, if any."""
        self._posterior = np.full(len(self._goals), 1.0 / len(self._goals))
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            reset()

    def observe(self, step: ObservationStep) -> None:
        """Ask the policy for its guess after this step."""
        action = self.policy(observation_from_step(step, self._goals, self.max_goals))
        count = len(self._goals)
        if self.config.action_mode == "index":
            # The env's own check: a guess it refuses (1.7, a vector) is refused here,
            # where int() would have taken 1.7 for 1.
            scalar = np.asarray(action).reshape(-1)[0] if np.size(action) == 1 else action
            try:
                index = goal_index(scalar, tuple(g.name for g in self._goals))
            except ValueError:
                raise ValueError(
                    f"the policy guessed {action!r}, not a goal index below {count}"
                ) from None
            self._posterior = np.eye(count)[index]
            return
        probs = np.asarray(action, dtype=np.float64).reshape(-1)
        if probs.shape != (self.max_goals,) or np.any(probs[count:] != 0):
            raise ValueError(
                f"the policy's action must be {self.max_goals} probabilities, zero past the "
                f"{count} current goals; got {action!r}"
            )
        self._posterior = validate_posterior(probs[:count], count)

    def posterior(self) -> np.ndarray:
        """The policy's last guess as a posterior over the current goals."""
        return self._posterior

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """Nothing to remember."""


def torchrl_policy(
    module: Callable[[Any], Any], env: Any, action_key: str = "action"
) -> Callable[[dict[str, Any]], Any]:
    """A TorchRL policy of an observer env as a :class:`PolicyRecognizer` policy.

    Args:
        module: The policy (a ``TensorDictModule``, a ``ProbabilisticActor``)
            as it acts in ``env``: it reads the env's keys and writes
            ``action_key``.
        env: The TorchRL env it was made for: ``GymEnv("GDGR-...-v0")``,
            possibly inside a ``TransformedEnv``. Its own reading of a
            Gymnasium observation (``GymEnv.read_obs``: TorchRL one-hot
            encodes ``actor_action``) and then its transforms make each
            observation the TensorDict the policy saw in training.
        action_key: Where the module writes its action.

    The policy acts deterministically (``ExplorationType.DETERMINISTIC``,
    no gradient). A one-hot action (TorchRL's default for the guess space)
    becomes its index, a categorical one its value, a continuous one (the
    envs' ``action_mode="probabilities"``) a NumPy vector. A recurrent
    TorchRL policy keeps its state in the TensorDict, which this does not
    carry from step to step.
    """
    import torch
    from tensordict import TensorDict
    from torchrl.data import Categorical, OneHot
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    base = getattr(env, "base_env", env)
    transform = getattr(env, "transform", None)
    spec = env.action_spec

    def policy(obs: dict[str, Any]) -> Any:
        td = TensorDict(base.read_obs(obs), batch_size=[])
        if transform is not None:
            # _call is what the env applies to each observation it hands out;
            # a transform's forward() may refuse to run outside an env
            # (ActionMask does).
            td = transform._call(td)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            action = module(td).get(action_key)
        if isinstance(spec, OneHot):
            return int(action.argmax())
        if isinstance(spec, Categorical):
            return int(action)
        return action.numpy()

    return policy


class RecognizerAgent:
    """A Protocol recognizer as an observer-env policy.

    Args:
        recognizer: Any object following :class:`~gdgr_bench.recognizers.protocol.Recognizer`.
        seed: The sequence seed (the harness's tie-break uses it).
        budget: Budget handed to every adaptation phase.
    """

    def __init__(self, recognizer: Any, seed: int = 0, budget: Budget | None = None) -> None:
        self.recognizer = recognizer
        self.seed = seed
        self.budget = budget or Budget()
        self._initialised = False
        self._index = 0
        self._count = 0
        self._num_goals = 0
        self._posterior = np.zeros(0)
        self._guess = 0

    def begin(self, info: dict[str, Any], problem: Any = None) -> None:
        """Run the adaptation phases the reset ``info`` calls for.

        ``problem`` (``env.unwrapped.problem``) is given to privileged
        recognizers only, as the harness does.
        """
        rec = self.recognizer
        if not self._initialised:
            self._initialised = True
            if hasattr(rec, "init_memory"):
                rec.init_memory(info.get("prior_domains", ()), self.budget)
        if getattr(rec, "privileged", False) and problem is not None:
            rec.bind_problem(problem)
        if info["domain_changed"]:
            rec.adapt_domain(info["domain"], self.budget)
        if info["domain_changed"] or info["goals_changed"]:
            rec.adapt_goals(info["goals"], self.budget)
        rec.reset_problem()
        self._index = int(info["problem_index"])
        self._num_goals = len(info["goals"])
        self._count = 0

    def act(self, obs: dict[str, Any]) -> int:
        """Observe the step in ``obs`` and return the guess (harness tie-break)."""
        from gdgr_bench.harness.loop import pick_guess

        self.recognizer.observe(step_from_observation(obs))
        self._count += 1
        self._posterior = validate_posterior(self.recognizer.posterior(), self._num_goals)
        self._guess = pick_guess(self._posterior.tolist(), self.seed, self._index, self._count)
        return self._guess

    def end(self, problem: Any) -> None:
        """UpdateMemory with the final posterior (no true goal)."""
        self.recognizer.update_memory(ProblemOutcome(problem, self._posterior, self._guess))


def play(
    env: gym.Env, recognizer: Any, seed: int = 0, episodes: int | None = None
) -> list[dict[str, Any]]:
    """Play ``episodes`` problems (default: the whole sequence) with a recognizer.

    The recognizer sees only what the harness gives it (no reward, no true
    goal), so ``feedback`` may stay on; the outcomes read the true goal from it.

    Returns:
        One dict per problem: ``problem_index``, ``guess``, ``true_goal``,
        ``correct`` and ``guesses`` (one per observed step).

    Raises:
        ValueError: For an env made with ``feedback=False``: nothing says
            whether a guess was right.
    """
    agent = RecognizerAgent(recognizer, seed=seed)
    observer = cast(ObserverEnv, env.unwrapped)
    if not observer.feedback:
        raise ValueError("play scores each guess by the true goal: make the env with feedback=True")
    obs, info = env.reset(seed=seed)
    total = observer.num_problems if episodes is None else episodes
    outcomes = []
    for episode in range(total):
        if episode:
            obs, info = env.reset()
        problem = observer.problem
        agent.begin(info, problem)
        done = False
        while not done:
            obs, _, done, _, final = env.step(agent.act(obs))
        agent.end(problem)
        outcomes.append(
            {
                "problem_index": info["problem_index"],
                "guess": final["guess"],
                "true_goal": final["true_goal"],
                "correct": final["correct"],
                "guesses": final["guesses"],
            }
        )
    return outcomes
