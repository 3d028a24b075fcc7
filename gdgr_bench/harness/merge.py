"""Merge the results files of one run split over seeds.

Each seed's GDGR sequence is run by its own fresh recognizer (see
:func:`~gdgr_bench.harness.evaluate.evaluate`), so the records of a run over
seeds ``(0, 1, 2)`` are exactly the records of three runs over ``(0,)``,
``(1,)`` and ``(2,)``. A long run can therefore be split into one job per seed
(other machines, other days) and merged afterwards:

>>> from gdgr_bench.harness.merge import merge_results
>>> merged = merge_results(["s0.json", "s1.json", "s2.json"])  # doctest: +SKIP
>>> merged.save("all.json")  # doctest: +SKIP

The merged file is the file a joint run would have written (records ordered
by seed, aggregates recomputed from them), except for provenance: when the
parts come from git revisions that hold different files (those under
``leaderboard/`` aside), ``package.git_revision`` is ``null``, and
``merged_from`` keeps every part's package and run details.

A merge is refused, with the reason, unless every part is a valid results
file of the same suite (id, content hash, split), the same recognizer (name,
target, config, overrides, view; a config ``seed`` that is each part's own run
seed aside) and package version, the same hardware
(costs are read against one hardware record, and the thread count and
floating-point settings, ``hardware.numerics``, decide bit-for-bit
reproducibility) and problem time-out, with no seed in two parts.
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Sequence
from typing import Any

from gdgr_bench.harness.aggregates import compute_aggregates
from gdgr_bench.harness.results import Results, combined_package, validate_results

__all__ = ["merge_results"]

#: Top-level fields (dotted paths) that every part must share, with why.
_SHARED_FIELDS: tuple[tuple[str, str], ...] = (
    ("format", "another file format"),
    ("schema_version", "another schema version"),
    ("package.name", "another package"),
    ("package.version", "another gdgr-bench version"),
    ("suite", "another suite, suite version or split"),
    ("recognizer", "another recognizer, config or overrides"),
    ("hardware", "other hardware, torch thread count or floating-point settings"),
    ("run.problem_timeout", "another per-problem time-out"),
    ("aggregates.bootstrap", "other bootstrap settings"),
)

Part = str | os.PathLike[str] | dict[str, Any] | Results


def _get(doc: dict[str, Any], dotted: str) -> Any:
    value: Any = doc
    for key in dotted.split("."):
        value = value[key]
    if dotted == "recognizer":
        return _without_run_seed(value, doc["seeds"])
    if dotted == "suite":  # a part made before files recorded the actor has none
        return {k: v for k, v in value.items() if k != "actor"}
    return value


def _without_run_seed(recognizer: dict[str, Any], seeds: Sequence[int]) -> dict[str, Any]:
    """The recognizer block, less a config ``seed`` that is the part's first run seed.

    A results file records the config as built for its first seed, and
    recognizers that seed themselves from the run (GRAQL, R&G, Meta-AURA)
    copy it into ``config.seed``: one job a seed gives each part another.
    The merged file keeps the lowest seed's, as a joint run would record.
    """
    config = recognizer.get("config")
    if isinstance(config, dict) and seeds and config.get("seed") == seeds[0]:
        return {**recognizer, "config": {k: v for k, v in config.items() if k != "seed"}}
    return recognizer


def _load_part(part: Part, label: str, check_suite: bool) -> dict[str, Any]:
    doc = Results.of(part).data
    errors = validate_results(doc, check_suite=check_suite)
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise ValueError(f"{label}: not a valid results file: {errors[0]}{more}")
    return doc


def _label(part: Part, i: int) -> str:
    if isinstance(part, str | os.PathLike):
        return os.fspath(part)
    return f"part {i}"


def _merged_run(docs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    def when(text: str) -> _dt.datetime:
        return _dt.datetime.fromisoformat(text)

    runs = [d["run"] for d in docs]
    return {
        "started_at": min((r["started_at"] for r in runs), key=when),
        "finished_at": max((r["finished_at"] for r in runs), key=when),
        "workers": max(int(r["workers"]) for r in runs),
        "problem_timeout": runs[0]["problem_timeout"],
        "resumed": any(bool(r["resumed"]) for r in runs),
    }


def merge_results(parts: Sequence[Part], *, check_suite: bool = True) -> Results:
    """One results document from runs of the same recognizer on disjoint seeds.

    Args:
        parts: Results files (paths), loaded documents or :class:`Results`,
            in any order; none is modified.
        check_suite: Also check each part's suite hash against the installed
            suite (as :func:`~gdgr_bench.harness.results.validate_results`).

    Returns:
        The merged results: seeds ascending, records ordered by ``(seed,
        index)``, aggregates recomputed, ``merged_from`` listing each part's
        seeds, package and run details. It passes ``validate_results``.

    Raises:
        ValueError: If there are no parts, a part is not a valid results file,
            the parts differ in a shared field (the message names the field
            and the two files), or a seed appears in two parts.
    """
    if not parts:
        raise ValueError("merge_results needs at least one results file")
    labels = [_label(p, i) for i, p in enumerate(parts)]
    docs = [_load_part(p, label, check_suite) for p, label in zip(parts, labels, strict=True)]
    for dotted, why in _SHARED_FIELDS:
        first = _get(docs[0], dotted)
        for doc, label in zip(docs[1:], labels[1:], strict=True):
            if _get(doc, dotted) != first:
                raise ValueError(
                    f"{dotted}: {label} differs from {labels[0]} ({why}); only parts of "
                    "one run, split over seeds, can be merged"
                )
    actors = {doc["suite"]["actor"] for doc in docs if "actor" in doc["suite"]}
    if len(actors) > 1:
        raise ValueError(
            f"suite.actor: the parts observed other actors ({', '.join(sorted(actors))}); "
            "only parts of one run, split over seeds, can be merged"
        )
    owner: dict[int, str] = {}
    for doc, label in zip(docs, labels, strict=True):
        for seed in doc["seeds"]:
            if seed in owner:
                raise ValueError(f"seeds: seed {seed} is in both {owner[seed]} and {label}")
            owner[seed] = label

    order = sorted(range(len(docs)), key=lambda i: min(docs[i]["seeds"]))
    docs = [docs[i] for i in order]
    seeds = sorted(owner)
    records = sorted(
        (record for doc in docs for record in doc["records"]),
        key=lambda r: (r["seed"], r["index"]),
    )
    merged: dict[str, Any] = {
        "format": docs[0]["format"],
        "schema_version": docs[0]["schema_version"],
        "package": combined_package([d["package"] for d in docs]),
        "suite": {**docs[0]["suite"], **({"actor": actors.pop()} if actors else {})},
        "recognizer": docs[0]["recognizer"],
        "seeds": seeds,
        "hardware": docs[0]["hardware"],
        "run": _merged_run(docs),
        "merged_from": [
            {"seeds": list(doc["seeds"]), "package": doc["package"], "run": doc["run"]}
            for doc in docs
        ],
        "records": records,
        "aggregates": compute_aggregates(records, docs[0]["aggregates"]["bootstrap"]["seed"]),
    }
    return Results(merged)
