"""Suites: named, versioned, seeded recipes for GDGR sequences.

A suite is data (:class:`SuiteSpec`): the prior over domains ``p_D`` and the
list of GR problems per split (domain spec, candidate goals, true goal,
observability, noise). Instantiating it for a seed (:meth:`Suite.sequence`)
rolls out the shipped actors and samples the observed steps, deterministically
in the seed; the result is cached on disk keyed by the suite's content hash.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from gdgr_bench.core import GRProblem, ProblemKey, plain_data

__all__ = ["ProblemSpec", "SuiteSpec", "GDGRSequence", "SUITE_FORMAT_VERSION"]

#: Bumped whenever trajectory generation changes in a way that alters results.
SUITE_FORMAT_VERSION = 1


@dataclass(frozen=True)
class ProblemSpec:
    """The recipe for one GR problem of a suite.

    Attributes:
        domain: Domain spec, as accepted by :func:`gdgr_bench.domains.make_domain`.
        goals: Candidate goal names, in order.
        true_goal: Name of the goal the actor pursues (one of ``goals``).
        observability: Fraction ``p`` of the trajectory observed.
        noise: Action noise ``eps`` of the actor.
        consecutive: Observe a prefix instead of a sorted random subset.
        tags: Labels for reports (``{"goal_count": "2"}``). One is more:
            problems with the same domain, true goal, noise and
            ``tags["episode"]`` (``"0"`` when absent) observe one rollout.
    """

    domain: dict[str, Any]
    goals: tuple[str, ...]
    true_goal: str
    observability: float
    noise: float = 0.0
    consecutive: bool = False
    tags: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.true_goal not in self.goals:
            raise ValueError(f"true goal {self.true_goal!r} is not among the goals {self.goals}")
        if not 0.0 < self.observability <= 1.0:
            raise ValueError(f"observability must be in (0, 1], got {self.observability}")
        if not 0.0 <= self.noise <= 1.0:
            raise ValueError(f"noise must be in [0, 1], got {self.noise}")


@dataclass(frozen=True)
class SuiteSpec:
    """A suite's full content; its hash identifies it in every result.

    Attributes:
        suite_id: Versioned id, ``"gdgr/minigrid-aura-v0"``.
        description: One paragraph for ``gdgr-bench list`` and the docs.
        family: Domain family of every problem.
        prior_domains: Domain specs of the prior ``p_D`` (InitMemory input).
        splits: Split name -> ordered problems (the GDGR sequence).
        default_split: Split used when none is named.
    """

    suite_id: str
    description: str
    family: str
    prior_domains: tuple[dict[str, Any], ...]
    splits: dict[str, tuple[ProblemSpec, ...]]
    default_split: str = "test"

    @property
    def content_hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the canonical JSON of the spec."""
        spec = plain_data(self)  # asdict's JSON, without its deep copy
        payload = json.dumps({"format": SUITE_FORMAT_VERSION, "spec": spec}, sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class GDGRSequence:
    """One seeded instance of a suite split: ``<p_D, (T_1, ..., T_n)>``.

    Attributes:
        suite_id: The suite's id.
        suite_hash: The suite's content hash.
        split: The split name.
        seed: The seed that drew trajectories and observations.
        prior_domains: The prior ``p_D`` as domain handles.
        problems: The GR problems, in order (no true goal inside).
        keys: The answers, aligned with ``problems``; harness-only.
        specs: The recipes, aligned with ``problems``.
        actor: What rolled out the trajectories (:attr:`Suite.actor_fingerprint`).
    """

    suite_id: str
    suite_hash: str
    split: str
    seed: int
    prior_domains: tuple[Any, ...]
    problems: tuple[GRProblem, ...] = field(repr=False)
    keys: tuple[ProblemKey, ...] = field(repr=False)
    specs: tuple[ProblemSpec, ...] = field(repr=False)
    actor: str = ""

    def __len__(self) -> int:
        return len(self.problems)

    def __iter__(self) -> Iterator[tuple[GRProblem, ProblemKey, ProblemSpec]]:
        return iter(zip(self.problems, self.keys, self.specs, strict=True))
