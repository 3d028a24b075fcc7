"""The recognizer Protocol: AURA's phases as six methods, no base class needed.

A recognizer is any object with these attributes and methods. The harness calls
them in this order for every GR problem of a GDGR sequence::

    init_memory(prior_domains, budget)     once, before the first problem (optional)
    adapt_domain(domain, budget)           when the domain differs from the last one
    adapt_goals(goals, budget)             when the goal set differs from the last one
    observe(step)                          once per observed step, in order
    posterior()                            after every observe (and before the first)
    update_memory(outcome)                 after the problem; no true goal in it

``reset_problem()`` is called before the first observation of each problem so a
recognizer can clear its accumulated evidence. The true goal is never passed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

from gdgr_bench.core import Budget, Goal, ObservationStep, ProblemOutcome

__all__ = ["Recognizer", "RecognizerView", "REQUIRED_METHODS"]

RecognizerView = Literal["symbolic", "observation", "pddl"]

REQUIRED_METHODS = (
    "adapt_domain",
    "adapt_goals",
    "reset_problem",
    "observe",
    "posterior",
    "update_memory",
)


@runtime_checkable
class Recognizer(Protocol):
    """A goal recognizer, seen structurally.

    Attributes:
        name: Registry-style name reported in results (``"graql"``).
        view: What the recognizer consumes of an observation step: the symbolic
            ``state``, the raw ``observation``, or the domain's PDDL model.
        config: A dataclass instance with every parameter (written to results).
        privileged: ``True`` only for ceilings such as ``oracle`` that read the
            suite's actor model; such results are never ranked.

    Optional attributes the harness reads when present: ``grad_updates`` (an
    int, billed per phase), ``artifacts`` (every stored file read so far, in
    order, as ``{"name": str, "sha256": hex}``; each results record lists the
    ones read during its problem), ``get_state`` / ``set_state`` (a
    JSON-able state, for resuming a run), and ``replayed`` (``True`` for a
    recognizer that replays answers computed elsewhere, as ``gdgr-bench
    score`` does: its results say that the harness measured none of its cost).
    """

    name: str
    view: RecognizerView
    config: Any

    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """InitMemory: learn from the prior over domains ``p_D`` (may do nothing)."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """DomainAdaptation: prepare for ``domain`` (a :class:`~gdgr_bench.domains.Domain`)."""

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """GoalsAdaptation: prepare for the candidate goals, in this order."""

    def reset_problem(self) -> None:
        """Forget the evidence of the previous problem's observations."""

    def observe(self, step: ObservationStep) -> None:
        """RecognitionInference, online: take one more observed step."""

    def posterior(self) -> np.ndarray:
        """Probabilities over the current goals, shape ``(len(goals),)``, summing to 1."""

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """UpdateMemory: learn from the finished problem (no true goal given)."""
