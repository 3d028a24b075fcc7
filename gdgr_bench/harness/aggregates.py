"""Aggregates of a results file, derived from its per-problem records only.

:func:`compute_aggregates` is the single definition used when a run finishes
and when :func:`gdgr_bench.harness.validate_results` re-derives the numbers of
a file, so the two agree bit for bit (the bootstrap RNG seed is fixed and
stored in the aggregates).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from gdgr_bench.harness import metrics as M

__all__ = [
    "PHASES",
    "BOOTSTRAP_SAMPLES",
    "compute_aggregates",
    "domain_scores",
    "group_key",
    "group_records",
    "group_tags",
    "guess_label",
]

#: Phases whose cost every record reports, in call order.
PHASES: tuple[str, ...] = (
    "init_memory",
    "adapt_domain",
    "adapt_goals",
    "reset_problem",
    "inference",
    "update_memory",
)
#: Phases whose cost is adaptation's: every one but inference. A recognizer
#: that trains in ``reset_problem`` pays there too.
ADAPTATION_PHASES: tuple[str, ...] = tuple(p for p in PHASES if p != "inference")

#: Bootstrap replicates per interval.
BOOTSTRAP_SAMPLES = 1000
#: Basic (reverse-percentile) intervals: macro F1's replicates are biased upward.
BOOTSTRAP_METHOD = "basic"

_GROUP_TAGS = ("observability", "goal_count", "noise")


def _num(x: float) -> float | None:
    """JSON-safe float: ``nan``/``inf`` become ``None``."""
    x = float(x)
    return x if math.isfinite(x) else None


def _interval(point: float, low: float, high: float) -> dict[str, float | None]:
    return {"mean": _num(point), "low": _num(low), "high": _num(high)}


def group_key(record: dict[str, Any]) -> str:
    """Group label of a record: ``"obs=0.1|goals=3|noise=0.0"``."""
    tags = record["tags"]
    return "|".join(
        f"{short}={tags.get(tag, '?')}"
        for short, tag in zip(("obs", "goals", "noise"), _GROUP_TAGS, strict=True)
    )


def group_tags(key: str) -> dict[str, str]:
    """The tags of a :func:`group_key` label: ``{"obs": "0.1", "goals": "3", "noise": "0.0"}``."""
    return dict(part.partition("=")[::2] for part in key.split("|"))


def _sort_key(key: str) -> tuple[Any, ...]:
    parts = []
    for part in key.split("|"):
        value = part.partition("=")[2]
        try:
            parts.append((0, float(value), value))
        except ValueError:
            parts.append((1, 0.0, value))
    return tuple(parts)


def guess_label(record: dict[str, Any]) -> Any:
    """The goal a record's final guess names; ``None`` for a failed problem (it is wrong)."""
    if record["status"] != "ok" or record["guess"] is None:
        return None
    return record["goals"][record["guess"]]


def group_records(records: Sequence[dict[str, Any]]) -> dict[str, list[int]]:
    """Row indices of each group, groups in numeric order of their tags."""
    groups: dict[str, list[int]] = {}
    for i, record in enumerate(records):
        groups.setdefault(group_key(record), []).append(i)
    return {k: groups[k] for k in sorted(groups, key=_sort_key)}


class _Table:
    """Column arrays of the records, built once per aggregation."""

    def __init__(self, records: Sequence[dict[str, Any]]) -> None:
        n = len(records)
        self.n = n
        self.ok = np.array([r["status"] == "ok" for r in records], dtype=bool)
        self.seed = np.array([r["seed"] for r in records], dtype=np.int64)
        true_names = [r["true_goal"] for r in records]
        guess_names = [guess_label(r) for r in records]
        self.t, self.g, self.num_labels = M.encode_labels(true_names, guess_names)
        self.true_index = np.array([r["true_index"] for r in records], dtype=np.int64)
        width = max((len(r["goals"]) for r in records), default=1)
        self.post = np.full((n, width), np.nan)
        self.p_true = np.zeros(n)
        for i, r in enumerate(records):
            if r["status"] == "ok" and r["final_posterior"] is not None:
                p = np.asarray(r["final_posterior"], dtype=np.float64)
                self.post[i, : p.size] = p
                self.p_true[i] = p[r["true_index"]]
        padded = []
        for r in records:
            m = int(r["n_observations"])
            # a failed problem is wrong at every fraction, the guesses it made
            # before it failed included, as it is wrong in the final scores
            seq = list(r["guesses"]) if r["status"] == "ok" else []
            padded.append(seq + [M.FAILED] * (m + 1 - len(seq)))
        self.at_fractions = M.guesses_at_fractions(padded, M.ONLINE_FRACTIONS)

    def scores(self, rows: np.ndarray) -> np.ndarray:
        """``[accuracy, precision, recall, f1]`` of each row of indices ``(B, n)``: ``(B, 4)``."""
        t, g = self.t[rows], self.g[rows]
        accuracy = M.accuracy_codes_batch(t, g)
        return np.column_stack([accuracy, M.macro_prf_codes_batch(t, g, self.num_labels)])


SCORE_NAMES = ("accuracy", "precision", "recall", "f1")


def point_scores(records: Sequence[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """The point values of :data:`SCORE_NAMES`, ``"overall"`` and per group, without a bootstrap.

    The means :func:`compute_aggregates` reports, from the same function, in
    milliseconds: what a quick check of a file's table compares.
    """
    table = _Table(records)
    blocks = {
        "overall": np.arange(table.n),
        **{k: np.asarray(v) for k, v in group_records(records).items()},
    }
    return {
        key: dict(zip(SCORE_NAMES, map(float, table.scores(rows[None, :])[0]), strict=True))
        for key, rows in blocks.items()
    }


def _scores_block(table: _Table, rows: np.ndarray, seed: int) -> dict[str, Any]:
    point, low, high = M.stratified_bootstrap_ci(
        lambda local: table.scores(rows[local]),  # bootstrap indices are local to ``rows``
        table.seed[rows],
        n_boot=BOOTSTRAP_SAMPLES,
        seed=seed,
        method=BOOTSTRAP_METHOD,
        bounds=(0.0, 1.0),
        batched=True,
    )
    out: dict[str, Any] = {"n": int(rows.size), "n_failed": int(np.sum(~table.ok[rows]))}
    for i, name in enumerate(SCORE_NAMES):
        out[name] = _interval(point[i], low[i], high[i])
    out["top2_accuracy"] = _num(M.top_k_accuracy(table.post[rows], table.true_index[rows], 2))
    out["log_loss"] = _num(M.log_loss(table.p_true[rows]))
    online = M.online_accuracy(table.at_fractions[rows], table.true_index[rows])
    out["online_accuracy"] = [_num(v) for v in online]
    return out


def _costs(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Adaptation cost per phase: totals per seed, averaged over seeds."""
    seeds = sorted({r["seed"] for r in records})
    num_seeds = max(len(seeds), 1)
    out: dict[str, Any] = {}
    for phase in PHASES:
        totals = {"wall_s": 0.0, "cpu_s": 0.0, "env_steps": 0.0}
        grads: float | None = None
        for r in records:
            cost = r["phases"].get(phase)
            if not cost:
                continue
            totals["wall_s"] += cost["wall_s"]
            totals["cpu_s"] += cost["cpu_s"]
            totals["env_steps"] += cost["env_steps"]
            if cost.get("grad_updates") is not None:
                grads = (grads or 0.0) + cost["grad_updates"]
        out[phase] = {k: v / num_seeds for k, v in totals.items()}
        out[phase]["grad_updates"] = None if grads is None else grads / num_seeds
    latencies = np.array([x for r in records for x in r["latency_s"]], dtype=np.float64)
    if latencies.size:
        out["latency_s"] = {
            "mean": float(latencies.mean()),
            "median": float(np.median(latencies)),
            "p95": float(np.quantile(latencies, 0.95)),
        }
    else:
        out["latency_s"] = {"mean": None, "median": None, "p95": None}
    return out


def compute_aggregates(
    records: Sequence[dict[str, Any]], bootstrap_seed: int = 0
) -> dict[str, Any]:
    """Every aggregate of a results file, from its per-problem records.

    Groups are the distinct ``(observability, goal_count, noise)`` tags. Each
    group (and ``overall``) reports accuracy and macro precision/recall/F1 (see
    :func:`gdgr_bench.harness.metrics.macro_prf`) with 95% stratified-bootstrap
    intervals (seeds as strata), top-2 accuracy, log-loss and online accuracy on
    :data:`~gdgr_bench.harness.metrics.ONLINE_FRACTIONS`. ``iqm_f1`` is the
    interquartile mean of the ``(seeds, groups)`` F1 matrix with a bootstrap
    over seeds per group. ``cost`` is the adaptation cost per phase.

    Args:
        records: Per-problem records (see the results schema).
        bootstrap_seed: Seed of every bootstrap RNG.

    Returns:
        The JSON-able ``aggregates`` object of a results file.
    """
    table = _Table(records)
    everything = np.arange(table.n)
    groups = group_records(records)
    out: dict[str, Any] = {
        "bootstrap": {
            "samples": BOOTSTRAP_SAMPLES,
            "seed": bootstrap_seed,
            "confidence": 0.95,
            "method": BOOTSTRAP_METHOD,
        },
        "online_fractions": list(M.ONLINE_FRACTIONS),
        "n_problems": table.n,
        "n_failed": int(np.sum(~table.ok)),
        "overall": _scores_block(table, everything, bootstrap_seed),
        "groups": {},
    }
    for key, rows in groups.items():
        block = _scores_block(table, np.asarray(rows, dtype=np.int64), bootstrap_seed)
        block["tags"] = {tag: records[rows[0]]["tags"].get(tag) for tag in _GROUP_TAGS}
        out["groups"][key] = block
    seeds = sorted(set(table.seed.tolist()))
    matrix = np.full((len(seeds), len(groups)), np.nan)
    for j, rows in enumerate(groups.values()):
        rows_arr = np.asarray(rows, dtype=np.int64)
        for i, s in enumerate(seeds):
            sel = rows_arr[table.seed[rows_arr] == s]
            if sel.size:
                matrix[i, j] = table.scores(sel[None, :])[0, 3]
    if matrix.size and not np.all(np.isnan(matrix)):
        # A (seed, group) cell with no problems stays NaN, which the IQM leaves
        # out: as 0 it would count a group a seed never ran as all wrong.
        point, low, high = M.bootstrap_iqm_ci(matrix, n_boot=BOOTSTRAP_SAMPLES, seed=bootstrap_seed)
        out["iqm_f1"] = _interval(point, low, high)
    else:
        out["iqm_f1"] = _interval(float("nan"), float("nan"), float("nan"))
    out["cost"] = _costs(records)
    return out


def domain_scores(
    records: Sequence[dict[str, Any]], bootstrap_seed: int = 0
) -> dict[tuple[str, str], dict[str, Any]]:
    """Per (domain, observability) of the records, a block like each of ``groups``.

    A GDGR stream changes domains, and a recognizer can do well on one and
    badly on another. This splits the records by ``domain_id`` (in order of
    first appearance) and observability tag, pooling goal counts and noise,
    and scores each part like a group of :func:`compute_aggregates` (same
    bootstrap). It is derived on demand: results files do not store it.

    Returns:
        ``{(domain_id, observability): block}``, each block as in ``groups``.
    """
    table = _Table(records)
    parts: dict[tuple[str, str], list[int]] = {}
    for i, record in enumerate(records):
        key = (record["domain_id"], str(record["tags"].get("observability", "?")))
        parts.setdefault(key, []).append(i)
    domains = list(dict.fromkeys(key[0] for key in parts))
    ordered = sorted(parts, key=lambda k: (domains.index(k[0]), _sort_key(f"obs={k[1]}")))
    return {
        key: _scores_block(table, np.asarray(parts[key], dtype=np.int64), bootstrap_seed)
        for key in ordered
    }
