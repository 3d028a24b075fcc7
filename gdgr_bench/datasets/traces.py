"""A suite's GR problems as plain data: one JSON object per problem (JSON Lines).

>>> from gdgr_bench.datasets import write_traces
>>> write_traces("gdgr/minigrid-aura-v0", [0, 1, 2], "minigrid-aura.jsonl")  # doctest: +SKIP

Every line holds one problem of one seeded GDGR sequence, in sequence order:
where it comes from (suite id and content hash, what rolled out its
trajectory (``actor``: the shipped weights' hash), the package version,
split, seed, index), its
domain (family, id, the spec :func:`~gdgr_bench.domains.make_domain` rebuilds
it from), whether the domain and the goal set changed since the previous
problem (GDGR's adaptation points), the candidate goals (names and
coordinates), the conditions (observability, noise, consecutive, the suite's
tags), every observed step exactly as a recognizer receives it (``t``, the
observation, the action, the symbolic state where the domain has one) and,
unless ``labels=False``, the answer (true goal, its index, whether the actor
reached it).

The file is for recognizers outside Python, for learning from traces and for
analyses of one's own; what it holds is what the harness and the observer
envs stream, from the same cache. Floats are the float32 values written as
JSON numbers, so reading them back as float32 gives the same bits. Each
line follows :data:`TRACES_SCHEMA_PATH` (``traces.schema.json``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gdgr_bench import __version__
from gdgr_bench.core import ObservationStep
from gdgr_bench.harness.evaluate import check_seeds
from gdgr_bench.suites import Suite, get_suite
from gdgr_bench.suites.base import GDGRSequence

__all__ = [
    "TRACES_FORMAT",
    "TRACES_SCHEMA_PATH",
    "problem_rows",
    "suite_sequences",
    "write_traces",
]

#: The ``format`` every line of a traces file carries. In ``/1``
#: ``goals_changed`` was also set on every domain change; since ``/2`` it says
#: what the observer env's reset info says: the goal names changed.
TRACES_FORMAT = "gdgr-bench-traces/2"
#: The JSON Schema (draft 2020-12) of one line, for readers in other languages.
TRACES_SCHEMA_PATH = Path(__file__).with_name("traces.schema.json")


def suite_sequences(
    suite: str | Suite, seeds: Sequence[int], split: str | None, progress: bool
) -> tuple[Suite, list[int], Iterator[GDGRSequence]]:
    """The suite, its checked seeds and their sequences, for a dataset writer.

    The seeds (:func:`~gdgr_bench.harness.evaluate.check_seeds`) and the split
    are checked now, before any work; the sequences are generated as they are
    iterated, with a bar over the seeds where stderr is a terminal.

    Raises:
        KeyError: For an unknown suite id or split.
        ValueError: For bad seeds.
    """
    from tqdm.auto import tqdm

    suite = get_suite(suite) if isinstance(suite, str) else suite
    checked = check_seeds(seeds)
    suite.problem_specs(split)  # an unknown split raises (KeyError) before any work
    bar = tqdm(checked, desc="writing seeds", unit="seed", disable=None if progress else True)
    sequences = (suite.sequence(seed=seed, split=split, progress=progress) for seed in bar)
    return suite, checked, sequences


def _step(step: ObservationStep) -> dict[str, Any]:
    return {
        "t": int(step.t),
        "observation": np.asarray(step.observation).tolist(),
        "action": np.asarray(step.action).tolist(),
        "state": None if step.state is None else [int(v) for v in step.state],
    }


def problem_rows(sequence: GDGRSequence, labels: bool = True) -> Iterator[dict[str, Any]]:
    """The problems of one seeded sequence as JSON-able dicts, in order.

    Args:
        sequence: A suite's seeded sequence (:meth:`Suite.sequence`).
        labels: Include the answer (``true_goal``, ``true_index``,
            ``actor_success``); without it a file can go to a recognizer's
            author for a blind run.
    """
    previous_domain: str | None = None
    previous_goals: tuple[str, ...] | None = None
    for problem, key, spec in sequence:
        domain = problem.domain
        row: dict[str, Any] = {
            "format": TRACES_FORMAT,
            "suite": sequence.suite_id,
            "suite_hash": sequence.suite_hash,
            "actor": sequence.actor,
            "package_version": __version__,
            "split": sequence.split,
            "seed": sequence.seed,
            "index": problem.index,
            "domain": {"family": domain.family, "id": domain.domain_id, "spec": domain.spec},
            # The two flags mean what the observer env's reset info means by
            # them; AURA's GoalsAdaptation runs when either is set.
            "domain_changed": domain.domain_id != previous_domain,
            "goals_changed": problem.goal_names != previous_goals,
            "goals": list(problem.goal_names),
            "goal_coords": [
                [int(c) if g.discrete else float(c) for c in g.coords] for g in problem.goals
            ],
            "observability": float(problem.observability),
            "noise": float(problem.noise),
            "consecutive": bool(problem.consecutive),
            "tags": {str(k): str(v) for k, v in spec.tags.items()},
            "trajectory_length": int(problem.trajectory_length),
            "observations": [_step(s) for s in problem.observations],
        }
        if labels:
            row["true_goal"] = key.true_goal.name
            row["true_index"] = int(key.true_index)
            row["actor_success"] = bool(key.actor_success)
        previous_domain, previous_goals = domain.domain_id, problem.goal_names
        yield row


def write_traces(
    suite: str | Suite,
    seeds: Sequence[int],
    path: str | os.PathLike[str],
    split: str | None = None,
    labels: bool = True,
    progress: bool = True,
) -> Path:
    """Write the problems of ``seeds`` as JSON Lines (atomically; see the module docstring).

    Args:
        suite: A suite id or :class:`~gdgr_bench.suites.Suite`.
        seeds: The sequence seeds, written in this order.
        path: Destination file (``.jsonl``).
        split: The split (the suite's default when ``None``).
        labels: Include the answers.
        progress: Show a progress bar while a sequence is generated.

    Returns:
        The path written.

    Raises:
        KeyError: For an unknown suite id or split.
        ValueError: For bad ``seeds`` (:func:`~gdgr_bench.harness.evaluate.check_seeds`).
    """
    from gdgr_bench.files import atomic_write

    _, _, sequences = suite_sequences(suite, seeds, split, progress)
    lines: list[str] = []
    for sequence in sequences:
        lines.extend(json.dumps(row, allow_nan=False) for row in problem_rows(sequence, labels))
    target = Path(path)
    atomic_write(target, ("\n".join(lines) + "\n").encode("utf-8"))
    return target
