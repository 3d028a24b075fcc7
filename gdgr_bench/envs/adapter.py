"""Drive the Gymnasium observer env with any Protocol recognizer.

One semantics, two views: :class:`RecognizerAgent` calls a recognizer's phases
exactly as the harness does (InitMemory once, DomainAdaptation on a domain
change, GoalsAdaptation on a goal-set or domain change, one ``observe`` per
observed step, UpdateMemory at the end), and breaks posterior ties with the
harness's own rule, so playing ``GDGR-MiniGrid-v0`` with a recognizer gives the
guesses that ``gdgr_bench.harness.evaluate`` records for it.

>>> env = gymnasium.make("GDGR-MiniGrid-v0")
>>> outcomes = play(env, make_recognizer("proximity"), seed=0)
"""

from __future__ import annotations

from typing import Any, cast

import gymnasium as gym
import numpy as np

from gdgr_bench.core import Budget, ObservationStep, ProblemOutcome, validate_posterior
from gdgr_bench.envs.observer import ObserverEnv

__all__ = ["RecognizerAgent", "play", "step_from_observation"]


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
        from gdgr_bench.harness.loop import tie_break

        self.recognizer.observe(step_from_observation(obs))
        self._count += 1
        self._posterior = validate_posterior(self.recognizer.posterior(), self._num_goals)
        values = self._posterior.tolist()
        best = max(values)
        ties = [i for i, v in enumerate(values) if v == best]
        pick = 0 if len(ties) == 1 else tie_break(len(ties), self.seed, self._index, self._count)
        self._guess = ties[pick]
        return self._guess

    def end(self, problem: Any) -> None:
        """UpdateMemory with the final posterior (no true goal)."""
        self.recognizer.update_memory(ProblemOutcome(problem, self._posterior, self._guess))


def play(
    env: gym.Env, recognizer: Any, seed: int = 0, episodes: int | None = None
) -> list[dict[str, Any]]:
    """Play ``episodes`` problems (default: the whole sequence) with a recognizer.

    Returns:
        One dict per problem: ``problem_index``, ``guess``, ``true_goal``,
        ``correct`` and ``guesses`` (one per observed step).
    """
    agent = RecognizerAgent(recognizer, seed=seed)
    observer = cast(ObserverEnv, env.unwrapped)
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
