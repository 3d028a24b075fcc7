"""Where the leaderboard finds things in a results document.

Every read of the harness's results layout goes through this module, so the
leaderboard depends on that layout in one place only. The layout itself is
defined (and validated) by :mod:`gdgr_bench.harness`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from gdgr_bench.harness.aggregates import ADAPTATION_PHASES
from gdgr_bench.harness.results import Results, stored_files

__all__ = [
    "Provenance",
    "Record",
    "provenance",
    "records",
]


@dataclass(frozen=True)
class Provenance:
    """Who produced a results file, with what.

    Attributes:
        package_version: ``gdgr_bench`` version that ran the evaluation.
        suite_id: Versioned suite id.
        suite_hash: Content hash of the suite the run used.
        split: Split evaluated.
        recognizer: Registry-style recognizer name.
        config: The recognizer's config, as written in the file.
        privileged: Whether the recognizer reads privileged information (ceilings).
        seeds: Seeds evaluated.
        hardware: Free-form hardware description.
        stored_files: The trained memories the records say the recognizer
            read (:func:`~gdgr_bench.harness.results.stored_files`); their
            training is not part of the row's adaptation cost.
        replayed: The answers were computed outside the harness and replayed
            from a predictions file (``gdgr-bench score``), so the harness
            measured none of the recognizer's cost.
    """

    package_version: str
    suite_id: str
    suite_hash: str
    split: str
    recognizer: str
    config: dict[str, Any]
    privileged: bool
    seeds: tuple[int, ...]
    hardware: dict[str, Any]
    stored_files: tuple[tuple[str, str], ...] = ()
    replayed: bool = False


@dataclass(frozen=True)
class Record:
    """One per-problem record, reduced to what the leaderboard scores.

    Attributes:
        seed: Seed of the GDGR sequence.
        index: Problem index in the sequence.
        observability: Observed fraction ``p``.
        noise: Actor noise ``eps``.
        true_index: Index of the true goal among the candidates.
        guess: Final guess index (``-1`` for a failed problem).
        goals: Candidate goal names, in order.
        adapt_env_steps: Env steps spent adapting for this problem.
        adapt_seconds: Wall seconds spent adapting for this problem.
        posterior: Final posterior, shape ``(num_goals,)`` (empty on failure).
        failed: Whether the recognizer failed on this problem.
    """

    seed: int
    index: int
    observability: float
    noise: float
    true_index: int
    guess: int
    goals: tuple[str, ...]
    adapt_env_steps: int
    adapt_seconds: float
    posterior: tuple[float, ...]
    failed: bool

    @property
    def true_goal(self) -> str:
        """Name of the true goal."""
        return self.goals[self.true_index]

    @property
    def guess_goal(self) -> str | None:
        """Name of the guessed goal (``None`` for a failed problem)."""
        return None if self.guess < 0 else self.goals[self.guess]


def provenance(doc: dict[str, Any]) -> Provenance:
    """Read the provenance block of an already validated results document."""
    suite = doc["suite"]
    rec = doc["recognizer"]
    return Provenance(
        package_version=str(doc["package"]["version"]),
        suite_id=str(suite["id"]),
        suite_hash=str(suite["content_hash"]),
        split=str(suite.get("split", "test")),
        recognizer=str(rec["name"]),
        config=dict(rec.get("config") or {}),
        privileged=bool(rec.get("privileged", False)),
        seeds=tuple(int(s) for s in doc["seeds"]),
        hardware=dict(doc.get("hardware") or {}),
        stored_files=stored_files(doc["records"]),
        replayed=Results(doc).replayed,
    )


def _phase_cost(phases: dict[str, Any], key: str) -> float:
    return float(sum(float((phases.get(p) or {}).get(key, 0) or 0) for p in ADAPTATION_PHASES))


def records(doc: dict[str, Any]) -> list[Record]:
    """The per-problem records of an already validated results document."""
    out = []
    for r in doc["records"]:
        phases = r.get("phases") or {}
        tags = r.get("tags") or {}
        failed = r.get("status") != "ok"
        guess = r.get("guess")
        out.append(
            Record(
                seed=int(r["seed"]),
                index=int(r["index"]),
                observability=float(tags["observability"]),
                noise=float(tags.get("noise", 0.0)),
                true_index=int(r["true_index"]),
                guess=-1 if failed or guess is None else int(guess),
                goals=tuple(str(g) for g in r["goals"]),
                adapt_env_steps=int(_phase_cost(phases, "env_steps")),
                adapt_seconds=_phase_cost(phases, "wall_s"),
                posterior=tuple(float(x) for x in (r.get("final_posterior") or ())),
                failed=failed,
            )
        )
    return out
