"""Scores of the leaderboard, recomputed from the per-problem records at every build.

Nothing here is read from a file's ``aggregates``: the harness has already
checked that they follow from the records, and the table is derived from the
records again with the harness's own metrics (:mod:`gdgr_bench.harness.metrics`),
so a number on the page can always be traced to the problems behind it.

Each suite is ranked by one score (:func:`ranking_metric`): macro F1 over
goals where the goals are grid cells that recur from problem to problem, and
accuracy (the paper's F-score: one guess per problem, so precision = recall =
accuracy) where the goal space is continuous. There nearly every goal is a
label of its own, so macro F1 over labels says little (PandaReach: about 0.26
for the oracle at 81% accuracy) and its bootstrap interval is biased.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from gdgr_bench.harness.metrics import (
    Metric,
    accuracy,
    accuracy_codes_batch,
    encode_labels,
    encode_paired_labels,
    macro_prf_codes_batch,
    paired_scores_batch,
    ranking_metric,
    stratified_bootstrap_ci,
)
from gdgr_bench.leaderboard.checks import FLOOR_RECOGNIZERS
from gdgr_bench.leaderboard.fields import Provenance, Record, provenance, records

__all__ = [
    "METRIC_LABELS",
    "Interval",
    "Metric",
    "N_BOOT",
    "Row",
    "SuiteBoard",
    "build_boards",
    "ranking_metric",
    "score_submission",
]

#: Bootstrap replicates per interval; fixed seed so a rebuild is byte-identical.
N_BOOT = 1000
BOOT_SEED = 0
#: Same interval method as the harness's aggregates (see its BOOTSTRAP_METHOD).
BOOTSTRAP_METHOD = "basic"

RowKind = Literal["ranked", "floor", "ceiling"]
#: Column label of each ranking score.
METRIC_LABELS: dict[str, str] = {"f1": "F1", "accuracy": "Accuracy"}


@dataclass(frozen=True)
class Interval:
    """A point estimate with its 95% stratified-bootstrap interval."""

    point: float
    low: float
    high: float

    def fmt(self, digits: int = 3, signed: bool = False) -> str:
        """``"0.812 [0.790, 0.835]"`` (``"–"`` when undefined); ``signed``: ``"-0.05 [...]"``."""
        if math.isnan(self.point):
            return "–"
        spec = f"+.{digits}f" if signed else f".{digits}f"
        return f"{self.point:{spec}} [{self.low:{spec}}, {self.high:{spec}}]"


@dataclass(frozen=True)
class Row:
    """One submission's line in a suite table.

    Attributes:
        name: Submission file stem (unique).
        kind: ``"ranked"``, ``"floor"`` (ranked, marked) or ``"ceiling"`` (privileged, unranked).
        rank: 1-based rank among non-privileged rows (``None`` for a ceiling).
        metric: What ``score`` is (:func:`ranking_metric` of the suite).
        score: The ranking score over all problems, with its interval.
        accuracy: Fraction of correct final guesses.
        per_observability: Observability ``p`` -> the score over its problems.
        adapt_env_steps: Mean over seeds of the env steps spent adapting over the
            sequence; NaN for a row replayed from a predictions file, whose cost
            the harness did not measure.
        adapt_seconds: Mean over seeds of the wall seconds spent adapting (NaN likewise).
        num_problems: Records scored (problems x seeds).
        failures: Records where the recognizer failed.
        status: ``"verified"``, ``"self-reported"`` or ``"verification failed"``.
        provenance: Who ran what.
        content_hash: SHA-256 of the submission's canonical JSON.
        verification: The stored verification report, if any.
        gap_to_ceiling: The score less the suite ceiling's on the problems
            both rows hold, with a paired interval (:func:`build_boards`;
            ``None`` for a ceiling or where there is none).
        unranked: Why a non-privileged row has no rank, or ``None``: it does
            not hold every problem of the suite's ceiling (the protocol's
            seeds), so its score is not over the problems the ranked rows
            share (:func:`build_boards`).
        records: The scored records (kept to pair rows on their problems).
    """

    name: str
    kind: RowKind
    rank: int | None
    metric: Metric
    score: Interval
    accuracy: float
    per_observability: dict[float, Interval]
    adapt_env_steps: float
    adapt_seconds: float
    num_problems: int
    failures: int
    status: str
    provenance: Provenance
    content_hash: str
    verification: dict[str, Any] | None = field(default=None, repr=False)
    gap_to_ceiling: Interval | None = None
    unranked: str | None = None
    records: tuple[Record, ...] = field(default=(), repr=False, compare=False)

    @property
    def status_label(self) -> str:
        """The status as the page shows it: with how many problems a verification reran.

        ``verify`` reruns a sample by default and every problem with ``--all``;
        a reader should see which backs the word.
        """
        if self.verification is None or "sampled" not in self.verification:
            return self.status
        sampled = self.verification["sampled"]
        # verify --min-agreement below 1 can pass a row some reruns disagree with:
        # the word alone would hide them.
        differing = sampled - self.verification.get("agreed", sampled)
        apart = f", {differing} differing" if differing > 0 else ""
        return f"{self.status} ({sampled} of {self.num_problems} rerun{apart})"


@dataclass(frozen=True)
class SuiteBoard:
    """Everything the page shows for one suite.

    Attributes:
        suite_id: Versioned suite id.
        suite_hash: Its content hash.
        observabilities: Observability levels present, ascending.
        rows: Ceiling rows first, then ranked/floor rows by rank, then the
            unranked ones (:attr:`Row.unranked`) by score.
    """

    suite_id: str
    suite_hash: str
    observabilities: tuple[float, ...]
    rows: tuple[Row, ...]

    @property
    def metric(self) -> Metric:
        """The ranking score of every row (one suite: one metric)."""
        return self.rows[0].metric if self.rows else "f1"

    @property
    def metric_label(self) -> str:
        """``"F1"`` or ``"Accuracy"``."""
        return METRIC_LABELS[self.metric]

    @property
    def floor(self) -> Row | None:
        """The best floor row (``uniform``/``proximity``), if submitted."""
        floors = [r for r in self.rows if r.kind == "floor"]
        return max(floors, key=lambda r: r.score.point) if floors else None

    @property
    def ceiling(self) -> Row | None:
        """The best privileged row, if submitted."""
        return _best_ceiling(self.rows)


def _best_ceiling(rows: Sequence[Row]) -> Row | None:
    """The best-scoring privileged row of ``rows`` (a tie: the first by name), if any.

    A verified one comes before any self-reported one: the ceiling's problems
    are those every row must hold to be ranked, so a rerun should stand
    behind them.
    """
    ceilings = [r for r in rows if r.kind == "ceiling"]
    return (
        min(ceilings, key=lambda r: (r.status != "verified", -r.score.point, r.name))
        if ceilings
        else None
    )


def _first_interval(ci: tuple[np.ndarray, np.ndarray, np.ndarray]) -> Interval:
    """The :class:`Interval` of a scalar statistic's ``(point, low, high)`` arrays."""
    return Interval(*(float(np.asarray(x).reshape(-1)[0]) for x in ci))


def _interval(recs: Sequence[Record], metric: Metric) -> Interval:
    """Macro F1 or accuracy of the records; stratified bootstrap interval (seeds as strata)."""
    t, g, num_labels = encode_labels([r.true_goal for r in recs], [r.guess_goal for r in recs])
    seeds = np.array([r.seed for r in recs], dtype=np.int64)

    def stat(rows: np.ndarray) -> np.ndarray:
        if metric == "accuracy":
            return accuracy_codes_batch(t[rows], g[rows])
        return macro_prf_codes_batch(t[rows], g[rows], num_labels)[:, 2]

    return _first_interval(
        stratified_bootstrap_ci(
            stat,
            seeds,
            n_boot=N_BOOT,
            seed=BOOT_SEED,
            method=BOOTSTRAP_METHOD,
            bounds=(0.0, 1.0),
            batched=True,
        )
    )


def score_submission(
    name: str, doc: dict[str, Any], digest: str, verification: dict[str, Any] | None = None
) -> Row:
    """Score one validated results document (rank filled in by :func:`build_boards`)."""
    prov = provenance(doc)
    recs = records(doc)
    metric = ranking_metric(prov.suite_id)
    levels = sorted({r.observability for r in recs})
    per_obs = {p: _interval([r for r in recs if r.observability == p], metric) for p in levels}
    by_seed: dict[int, list[Record]] = {}
    for r in recs:
        by_seed.setdefault(r.seed, []).append(r)
    if prov.replayed:  # the replay's zeros are not the recognizer's cost
        steps = secs = math.nan
    else:
        steps = float(np.mean([sum(r.adapt_env_steps for r in rs) for rs in by_seed.values()]))
        secs = float(np.mean([sum(r.adapt_seconds for r in rs) for rs in by_seed.values()]))
    if prov.privileged:
        kind: RowKind = "ceiling"
    elif prov.recognizer in FLOOR_RECOGNIZERS:
        kind = "floor"
    else:
        kind = "ranked"
    if verification is None:
        status = "self-reported"
    else:
        status = "verified" if verification.get("verified") else "verification failed"
    return Row(
        name=name,
        kind=kind,
        rank=None,
        metric=metric,
        score=_interval(recs, metric),
        accuracy=accuracy([r.true_goal for r in recs], [r.guess_goal for r in recs]),
        per_observability=per_obs,
        adapt_env_steps=steps,
        adapt_seconds=secs,
        num_problems=len(recs),
        failures=sum(r.failed for r in recs),
        status=status,
        provenance=prov,
        content_hash=digest,
        verification=verification,
        records=tuple(recs),
    )


def _rank(rows: list[Row]) -> list[Row]:
    """Ceiling rows first (unranked), then the rest by score, competition ranking (1, 2, 2, 4).

    Rows that are ``unranked`` (see :func:`_coverage`) come last, by score, with no rank.
    """
    ceilings = sorted(
        (r for r in rows if r.kind == "ceiling"), key=lambda r: (-r.score.point, r.name)
    )

    def by_score(r: Row) -> tuple[float, float, str]:
        return (-r.score.point, -r.score.low, r.name)

    others = sorted((r for r in rows if r.kind != "ceiling" and r.unranked is None), key=by_score)
    left_out = [
        replace(r, rank=None)
        for r in sorted((r for r in rows if r.kind != "ceiling" and r.unranked), key=by_score)
    ]
    ranked: list[Row] = []
    for i, row in enumerate(others):
        same = ranked and ranked[-1].score.point == row.score.point
        rank = ranked[-1].rank if same else i + 1
        ranked.append(replace(row, rank=rank))
    return ceilings + ranked + left_out


#: Why no row of a suite without a ceiling row is ranked (see :func:`_coverage`).
_NO_CEILING = (
    "unranked: the suite has no ceiling row (oracle) yet, whose problems a ranked row must hold"
)


def _problem_keys(recs: Sequence[Record]) -> dict[tuple[int, int], tuple[tuple[str, ...], int]]:
    return {(r.seed, r.index): (r.goals, r.true_index) for r in recs}


def _coverage(
    row: Row, ceiling: Row, theirs: dict[tuple[int, int], tuple[tuple[str, ...], int]]
) -> str | None:
    """Why ``row`` cannot be ranked beside the others: the ceiling's problems it lacks.

    ``theirs`` is :func:`_problem_keys` of the ceiling's records, made once per suite.

    A ranked row must hold every problem the ceiling holds (the seeds the
    suite's reference rows are run on), so that every ranked score covers
    those problems, and each pair of ranked rows can be compared on them: a
    row on one seed of three, or on other seeds, would otherwise be ranked
    on a draw of its own (a lucky seed can rank first). A row may hold more
    (more seeds); its score is then over all it holds.
    """
    mine = _problem_keys(row.records)
    held = sum(mine.get(key) == value for key, value in theirs.items())
    if held == len(theirs):
        return None
    seeds = " ".join(map(str, row.provenance.seeds))
    protocol = " ".join(map(str, ceiling.provenance.seeds))
    return (
        f"unranked: holds {held} of the ceiling's {len(theirs)} problems "
        f"(seeds {seeds}; the ceiling's {protocol})"
    )


def _paired_gap(a: Sequence[Record], b: Sequence[Record], metric: Metric) -> Interval:
    """``a``'s score less ``b``'s on the problems both hold, with a paired interval.

    Each bootstrap replicate draws the same problems for both (seeds as
    strata), so what the problems share cancels; the difference is unbounded
    (no clipping to ``[0, 1]``). Undefined (``nan``) without a shared problem.
    """
    theirs = {(r.seed, r.index): r for r in b}
    pairs = []
    for mine in a:
        other = theirs.get((mine.seed, mine.index))
        if other is not None and (other.goals, other.true_index) == (mine.goals, mine.true_index):
            pairs.append((mine, other))
    if not pairs:
        return Interval(math.nan, math.nan, math.nan)
    t, g_a, g_b, num_labels = encode_paired_labels(
        [mine.true_goal for mine, _ in pairs],
        [mine.guess_goal for mine, _ in pairs],
        [other.guess_goal for _, other in pairs],
    )
    column = 2 if metric == "accuracy" else 5  # the difference (see paired_scores_batch)
    return _first_interval(
        stratified_bootstrap_ci(
            lambda rows: paired_scores_batch(t[rows], g_a[rows], g_b[rows], num_labels)[:, column],
            np.array([mine.seed for mine, _ in pairs], dtype=np.int64),
            n_boot=N_BOOT,
            seed=BOOT_SEED,
            method=BOOTSTRAP_METHOD,
            batched=True,
        )
    )


def build_boards(rows: Sequence[Row]) -> list[SuiteBoard]:
    """Group scored rows by suite (id and hash), rank each group, pair each row with the ceiling.

    Where a suite has a ceiling, a row that lacks some of its problems is
    shown but not ranked (:func:`_coverage`). Where it has none, no row is
    ranked: nothing says which problems a ranked row must hold.
    """
    groups: dict[tuple[str, str], list[Row]] = {}
    for row in rows:
        groups.setdefault((row.provenance.suite_id, row.provenance.suite_hash), []).append(row)
    boards = []
    for (suite_id, suite_hash), group in sorted(groups.items()):
        levels = sorted({p for r in group for p in r.per_observability})
        ceiling = _best_ceiling(group)
        if ceiling is not None:
            theirs = _problem_keys(ceiling.records)
            group = [
                row
                if row.kind == "ceiling"
                else replace(
                    row,
                    gap_to_ceiling=_paired_gap(row.records, ceiling.records, row.metric),
                    unranked=_coverage(row, ceiling, theirs),
                )
                for row in group
            ]
        else:
            group = [replace(row, unranked=_NO_CEILING) for row in group]
        boards.append(SuiteBoard(suite_id, suite_hash, tuple(levels), tuple(_rank(group))))
    return boards
