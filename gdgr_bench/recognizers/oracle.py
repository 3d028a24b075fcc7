"""The ``oracle`` ceiling: Bayes with the suite's own actor and noise model.

Its posterior is ``P(g | O) ∝ P(O | g)`` with a uniform prior over the
candidate goals, where ``P(O | g)`` is the exact likelihood of the observed
sequence under the shipped actor mixed with uniform noise at the problem's own
noise level (:meth:`~gdgr_bench.domains.Domain.observation_log_likelihood`):

* MiniGrid: the forward algorithm over the actor's Markov chain, so the
  observed *states* at their time steps count as evidence as well as the
  actions, and so does which steps were kept (the suite keeps
  ``max(1, round(p * L))`` of ``L`` steps, so their number and times speak
  for the trajectory length): the Bayes-optimal recognizer for the suite,
  online too. After the first ``j`` of the problem's ``k`` observed steps,
  the other ``k - j`` must lie after the last one seen; the oracle knows
  ``k`` (it is privileged), so its online posterior bounds every observer's,
  which learns ``k`` only at the end. (Scoring the actions alone, ``prod_t pi_eps(a_t | s_t, g)``,
  is beaten by planners such as R&G, which read where the actor is.)
* PointMaze and Panda: the observed actions, ``prod_t pi_eps(a_t | s_t, g)``;
  the density of visiting the observed continuous states is intractable, so
  there the oracle is the ceiling of action-based recognizers.

A floor close to it means the suite is too easy.

It is *privileged*: it reads the actor model and the problem's noise level,
which a real observer does not know. The harness gives it the problem through
the optional hook ``bind_problem(problem)``, called only for recognizers with
``privileged = True``, before the problem's adaptation phases. The
:class:`~gdgr_bench.core.GRProblem` holds no true goal. Results of privileged
recognizers are marked ``privileged`` and never ranked.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gdgr_bench.core import Budget, Goal, GRProblem, ObservationStep, ProblemOutcome

__all__ = ["OracleConfig", "OracleRecognizer"]


@dataclass
class OracleConfig:
    """The oracle has no parameter: the suite fixes its model."""


class OracleRecognizer:
    """Exact likelihood of the observations under the suite's actor, uniform prior.

    Args:
        config: Unused (:class:`OracleConfig`).
        seed: Unused; the recognizer is deterministic.
    """

    name = "oracle"
    view = "observation"
    privileged = True

    def __init__(self, config: OracleConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else OracleConfig()
        self.seed = seed
        self._domain: Any = None
        self._goals: tuple[Goal, ...] = ()
        self._noise: float | None = None
        self._log_like = np.zeros(1)
        self._steps: list[ObservationStep] = []
        self._sampling: tuple[float, bool] | None = None  # (observability, consecutive)
        self._count = -1

    def bind_problem(self, problem: GRProblem) -> None:
        """Privileged hook: read the problem's noise and sampling (called by the harness)."""
        self._noise = float(problem.noise)
        self._sampling = (float(problem.observability), bool(problem.consecutive))
        self._count = len(problem.observations)

    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """Nothing to learn."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Keep the domain handle: it holds the actor model."""
        self._domain = domain

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Keep the candidate goals."""
        self._goals = tuple(goals)
        self.reset_problem()

    def reset_problem(self) -> None:
        """Forget the observations and their log-likelihoods."""
        self._log_like = np.zeros(max(len(self._goals), 1))
        self._steps = []

    def observe(self, step: ObservationStep) -> None:
        """Recompute ``log P(O | g)`` of the observations so far for every goal.

        Raises:
            RuntimeError: If ``bind_problem`` was not called (noise unknown).
        """
        if self._noise is None:
            raise RuntimeError(
                "oracle is privileged: the harness must call bind_problem(problem) "
                "before its observations (it needs the problem's noise level)"
            )
        self._steps.append(step)
        sampling = self._sampling_now()
        for i, goal in enumerate(self._goals):
            self._log_like[i] = self._domain.observation_log_likelihood(
                self._steps, goal, self._noise, sampling
            )

    def _sampling_now(self) -> tuple[Any, ...] | None:
        """What the domain's likelihood is told of which steps were kept, now.

        Which steps were kept is evidence at every step: the first ``j`` of
        the problem's ``k`` leave ``k - j`` to fit after the last one seen.
        A family that does not take the count
        (``Domain.online_sampling_evidence``) is told once all are in.
        """
        if self._sampling is None:
            return None
        if getattr(self._domain, "online_sampling_evidence", False):
            return (*self._sampling, self._count)
        return self._sampling if len(self._steps) == self._count else None

    def posterior(self) -> np.ndarray:
        """Bayes posterior, shape ``(len(goals),)``; uniform if every goal is impossible."""
        finite = np.isfinite(self._log_like)
        if not finite.any():
            return np.full(self._log_like.size, 1.0 / self._log_like.size)
        logits = np.where(finite, self._log_like, -np.inf)
        weights = np.exp(logits - logits[finite].max())
        return weights / weights.sum()

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """No memory."""
