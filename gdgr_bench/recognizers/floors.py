"""The floor recognizers: what any learned method must beat.

* ``uniform``: the same probability for every candidate goal, always.
* ``proximity``: the goal nearest the last observed state wins; the posterior
  is a softmax of ``-goal_distance(last_step, goal) / temperature`` using the
  domain's own metric (shortest-path actions in MiniGrid, the shortest path
  around the walls in PointMaze's cells, Euclidean distance in PandaReach).
  It uses no model of the actor and no training.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gdgr_bench.core import Budget, Goal, ObservationStep, ProblemOutcome

__all__ = ["UniformConfig", "UniformRecognizer", "ProximityConfig", "ProximityRecognizer"]


def softmax_neg(values: np.ndarray, temperature: float) -> np.ndarray:
    """``softmax(-values / temperature)`` with ``inf`` values getting 0.

    If every value is ``inf`` (no goal reachable) the result is uniform.

    Args:
        values: Shape ``(k,)``, may hold ``inf``.
        temperature: Positive scale.

    Returns:
        Probabilities of shape ``(k,)``.
    """
    logits = -np.asarray(values, dtype=np.float64) / temperature
    finite = np.isfinite(logits)
    if not finite.any():
        return np.full(logits.shape, 1.0 / logits.size)
    logits = np.where(finite, logits, -np.inf)
    weights = np.exp(logits - logits[finite].max())
    return weights / weights.sum()


@dataclass
class UniformConfig:
    """The uniform floor has no parameter."""


class UniformRecognizer:
    """Always the uniform posterior over the current candidate goals.

    Args:
        config: Unused (:class:`UniformConfig`).
        seed: Unused; kept for the constructor contract.
    """

    name = "uniform"
    view = "observation"
    privileged = False

    def __init__(self, config: UniformConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else UniformConfig()
        self.seed = seed
        self._posterior = np.ones(1)

    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """Nothing to learn."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Nothing to adapt."""

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Remember how many goals there are."""
        self._posterior = np.full(len(goals), 1.0 / len(goals))

    def reset_problem(self) -> None:
        """No evidence to forget."""

    def observe(self, step: ObservationStep) -> None:
        """Observations are ignored."""

    def posterior(self) -> np.ndarray:
        """Uniform probabilities, shape ``(len(goals),)``."""
        return self._posterior

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """No memory."""


@dataclass
class ProximityConfig:
    """Parameters of the proximity floor.

    Attributes:
        temperature: Softmax temperature in the domain's distance unit
            (MiniGrid: actions; PointMaze: cells; Panda: metres). Smaller is
            sharper; the guess (argmax) does not depend on it.
    """

    temperature: float = 1.0

    def __post_init__(self) -> None:
        if not 0 < self.temperature < float("inf"):  # NaN too
            raise ValueError(f"temperature must be a positive number, got {self.temperature}")


class ProximityRecognizer:
    """Posterior ``softmax(-goal_distance(last_step, g) / temperature)`` over goals.

    Before any observation the posterior is uniform.

    Args:
        config: A :class:`ProximityConfig` (defaults when ``None``).
        seed: Unused; the recognizer is deterministic.
    """

    name = "proximity"
    view = "observation"
    privileged = False

    def __init__(self, config: ProximityConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else ProximityConfig()
        self.seed = seed
        self._domain: Any = None
        self._goals: tuple[Goal, ...] = ()
        self._posterior = np.ones(1)

    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """Nothing to learn."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Keep the domain handle for its distance metric."""
        self._domain = domain

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Keep the candidate goals."""
        self._goals = tuple(goals)
        self.reset_problem()

    def reset_problem(self) -> None:
        """Back to the uniform posterior."""
        k = max(len(self._goals), 1)
        self._posterior = np.full(k, 1.0 / k)

    def observe(self, step: ObservationStep) -> None:
        """Score every goal by its distance from this (the latest) step."""
        distances = np.array([self._domain.goal_distance(step, g) for g in self._goals])
        self._posterior = softmax_neg(distances, self.config.temperature)

    def posterior(self) -> np.ndarray:
        """Probabilities over the goals, shape ``(len(goals),)``."""
        return self._posterior

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """No memory."""
