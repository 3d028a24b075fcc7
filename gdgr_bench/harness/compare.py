"""Paired comparison of two recognizers on the same problems (``gdgr-bench compare``).

Two results files of one suite (same id, content hash and split) hold records
of the same GR problems, keyed by ``(seed, problem index)``. Their scores on the
problems both hold are compared as a *paired* difference, ``A - B``: every
bootstrap replicate draws the same problems for both recognizers, so the
problems' own difficulty, which both share, does not widen the interval. A
side-by-side table of two 95% intervals cannot say as much: two intervals that
overlap can still hold a difference that is clear of zero.

The scores are accuracy and, where goals are grid cells that recur (the
suites ranked by macro F1, :func:`~gdgr_bench.harness.metrics.ranking_metric`),
macro F1; the intervals are basic bootstrap intervals, as in results files.
Two resampling schemes:

* ``"problems"`` (default), the scheme of every interval in a results file
  (:func:`~gdgr_bench.harness.metrics.stratified_bootstrap_ci`): seeds are
  strata, problems are resampled within each. It asks how sure the difference
  is *on these seeds' problems*.
* ``"seeds"``: whole seeds are resampled (a cluster bootstrap). It asks whether
  the difference holds *on other seeds of the suite*, and it is wider where
  seeds differ in difficulty for one recognizer more than for the other. It
  needs many seeds (ten or more) to mean anything.

``within`` reads the interval against a margin, as the issues' targets are
phrased ("within 0.05 of the oracle"): ``A - B >= -within`` holds when the
whole interval is above ``-within``, fails when the whole interval is below
it, and is undecided otherwise.

>>> from gdgr_bench.harness.compare import compare_results, render_comparison
>>> comparison = compare_results("gc.json", "oracle.json", where=["noise<=0.5"])  # doctest: +SKIP
>>> print(render_comparison(comparison, within=0.05))  # doctest: +SKIP
"""

from __future__ import annotations

import io
import math
import operator
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from gdgr_bench.harness import metrics as M
from gdgr_bench.harness.aggregates import (
    BOOTSTRAP_METHOD,
    BOOTSTRAP_SAMPLES,
    group_records,
    group_tags,
    guess_label,
)
from gdgr_bench.harness.results import Results, actors_agree, quick_check

__all__ = [
    "Comparison",
    "ComparisonRow",
    "Difference",
    "SeedRow",
    "compare_results",
    "parse_condition",
    "plot_comparison",
    "render_comparison",
]

Resample = Literal["problems", "seeds"]

#: Record tags a condition may name, with the short names of the table's cells.
_TAG_NAMES = {
    "observability": "observability",
    "obs": "observability",
    "goals": "goal_count",
    "goal_count": "goal_count",
    "noise": "noise",
    "episode": "episode",
}
#: The tags whose values are always numbers (the harness writes them).
_NUMERIC_TAGS = ("observability", "goal_count", "noise")
_OPERATORS: dict[str, Callable[[Any, Any], bool]] = {
    "<=": operator.le,
    ">=": operator.ge,
    "!=": operator.ne,
    "==": operator.eq,
    "=": operator.eq,
    "<": operator.lt,
    ">": operator.gt,
}
_CONDITION = re.compile(r"^\s*([A-Za-z_]+)\s*(<=|>=|!=|==|=|<|>)\s*(\S+)\s*$")

Condition = Callable[[dict[str, Any]], bool]


def parse_condition(text: str) -> Condition:
    """A record filter from ``"tag OP value"``: ``"noise<=0.5"``, ``"goals=3"``.

    Tags: ``observability`` (or ``obs``), ``goals`` (or ``goal_count``),
    ``noise``, ``episode``; operators ``< <= = == != >= >``. Numbers compare
    as numbers, anything else as text (``=`` and ``!=`` only, and only for
    ``episode``: the other tags are numbers).

    Raises:
        ValueError: For a condition that is not of that form, naming it.
    """
    match = _CONDITION.match(text)
    if match is None:
        raise ValueError(f"condition {text!r} is not 'tag OP value' (e.g. 'noise<=0.5')")
    name, op, raw = match.groups()
    tag = _TAG_NAMES.get(name)
    if tag is None:
        raise ValueError(
            f"condition {text!r} names the tag {name!r}; the tags are {sorted(_TAG_NAMES)}"
        )
    compare = _OPERATORS[op]
    try:
        value: float | str = float(raw)
    except ValueError:
        if op not in ("=", "==", "!="):
            raise ValueError(f"condition {text!r} orders {raw!r}, which is not a number") from None
        if tag in _NUMERIC_TAGS:  # 'noise!=O.5' would keep every problem, silently
            raise ValueError(
                f"condition {text!r} compares {name}, a number, with {raw!r}, which is not one"
            ) from None
        value = raw

    def holds(record: dict[str, Any]) -> bool:
        recorded = record["tags"].get(tag)
        if recorded is None:
            return False
        if isinstance(value, float):
            try:
                return bool(compare(float(recorded), value))
            except ValueError:
                return False
        return bool(compare(str(recorded), value))

    return holds


@dataclass(frozen=True)
class Difference:
    """``A - B`` of one score over a set of problems, with its bootstrap interval.

    ``a_low`` and ``a_high`` bound A's own score, from the same replicates,
    clipped to ``[0, 1]`` as the results files' intervals are.
    """

    a: float
    b: float
    mean: float
    low: float
    high: float
    a_low: float = math.nan
    a_high: float = math.nan

    def verdict(self, within: float) -> str:
        """``"yes"``, ``"no"`` or ``"undecided"``: is ``A - B >= -within``?"""
        if self.low >= -within:
            return "yes"
        if self.high < -within:
            return "no"
        return "undecided"


@dataclass(frozen=True)
class ComparisonRow:
    """One cell (or all problems, ``cell == "all"``): its size and a difference a score."""

    cell: str
    n: int
    scores: dict[str, Difference]


@dataclass(frozen=True)
class SeedRow:
    """One seed's accuracies over the compared problems (no interval: a seed is one draw)."""

    seed: int
    n: int
    a: float
    b: float


@dataclass
class Comparison:
    """What :func:`compare_results` found; :func:`render_comparison` prints it."""

    suite: str
    split: str
    a_name: str
    b_name: str
    metrics: tuple[M.Metric, ...]
    resample: Resample
    conditions: tuple[str, ...]
    rows: list[ComparisonRow]
    seeds: list[SeedRow]
    left_out: dict[str, int] = field(default_factory=dict)
    confidence: float = 0.95


class _Pairs:
    """The paired problems' codes, for both recognizers, over one code book."""

    def __init__(self, a: Sequence[dict[str, Any]], b: Sequence[dict[str, Any]]) -> None:
        self.t, self.ga, self.gb, self.num_labels = M.encode_paired_labels(
            [r["true_goal"] for r in a], [guess_label(r) for r in a], [guess_label(r) for r in b]
        )
        self.seed = np.array([r["seed"] for r in a], dtype=np.int64)

    def scores(self, rows: np.ndarray) -> np.ndarray:
        """:func:`~gdgr_bench.harness.metrics.paired_scores` over ``rows``."""
        return M.paired_scores(self.t[rows], self.ga[rows], self.gb[rows], self.num_labels)

    def scores_batch(self, rows: np.ndarray) -> np.ndarray:
        """:meth:`scores` of each row of indices ``(B, n)``, shape ``(B, 6)``."""
        return M.paired_scores_batch(self.t[rows], self.ga[rows], self.gb[rows], self.num_labels)


def _pair_records(
    a: Results, b: Results
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[str, int]]:
    """The records of the problems both files hold, in ``a``'s order; counts of the rest."""
    suite_a, suite_b = a.data["suite"], b.data["suite"]
    for key, what in (("id", "suites"), ("content_hash", "suite versions"), ("split", "splits")):
        if suite_a.get(key) != suite_b.get(key):
            raise ValueError(
                f"the files are of other {what}: {suite_a.get(key)!r} and {suite_b.get(key)!r}; "
                "a paired comparison needs the same problems"
            )
    if not actors_agree(suite_a.get("actor"), suite_b.get("actor")):
        raise ValueError(
            f"the files observed other actors: {suite_a['actor']!r} and {suite_b['actor']!r}; "
            "a paired comparison needs the same trajectories"
        )
    by_key = {(r["seed"], r["index"]): r for r in b.records}
    first, second = [], []
    for record in a.records:
        other = by_key.pop((record["seed"], record["index"]), None)
        if other is None:
            continue
        if (record["goals"], record["true_goal"]) != (other["goals"], other["true_goal"]):
            raise ValueError(
                f"seed {record['seed']} problem {record['index']} has other goals or another "
                "true goal in the two files, though their suite hashes agree"
            )
        first.append(record)
        second.append(other)
    left_out = {"only in A": len(a.records) - len(first), "only in B": len(by_key)}
    if not first:
        seeds_a = sorted({r["seed"] for r in a.records})
        seeds_b = sorted({r["seed"] for r in b.records})
        raise ValueError(f"the files share no problem (seeds {seeds_a} and {seeds_b})")
    return first, second, left_out


def _interval(
    pairs: _Pairs, rows: np.ndarray, resample: Resample, n_boot: int, seed: int, confidence: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point, low, high of :meth:`_Pairs.scores` over ``rows``."""
    if resample == "problems":
        return M.stratified_bootstrap_ci(
            lambda local: pairs.scores_batch(rows[local]),
            pairs.seed[rows],
            n_boot=n_boot,
            confidence=confidence,
            seed=seed,
            method=BOOTSTRAP_METHOD,
            batched=True,
        )
    # Whole seeds: the units are the seeds' blocks of rows, all in one stratum.
    seeds = pairs.seed[rows]
    blocks = [rows[seeds == s] for s in np.unique(seeds)]
    sizes = np.array([block.size for block in blocks])

    def scores(picked: np.ndarray) -> np.ndarray:
        # Seeds can hold other numbers of problems, so replicates are scored
        # in batches of one length.
        lengths = sizes[picked].sum(axis=1)
        out = np.empty((picked.shape[0], 6))
        for length in np.unique(lengths):
            which = np.flatnonzero(lengths == length)
            replicate_rows = [np.concatenate([blocks[j] for j in picked[b]]) for b in which]
            out[which] = pairs.scores_batch(np.stack(replicate_rows))
        return out

    return M.stratified_bootstrap_ci(
        scores,
        np.zeros(len(blocks), dtype=np.int64),
        n_boot=n_boot,
        confidence=confidence,
        seed=seed,
        method=BOOTSTRAP_METHOD,
        batched=True,
    )


def compare_results(
    a: str | os.PathLike[str] | dict[str, Any] | Results,
    b: str | os.PathLike[str] | dict[str, Any] | Results,
    where: Sequence[str] = (),
    resample: Resample = "problems",
    n_boot: int = BOOTSTRAP_SAMPLES,
    seed: int = 0,
    confidence: float = 0.95,
) -> Comparison:
    """Compare recognizer A with B on the problems both results files hold.

    Args:
        a: Results file (path, dict or :class:`Results`) of recognizer A.
        b: The same for B, on the same suite, suite version and split.
        where: Conditions a problem must meet to count (:func:`parse_condition`),
            all of them: ``["noise<=0.5"]`` for the PandaReach target's cells.
        resample: ``"problems"`` or ``"seeds"`` (see the module docstring).
        n_boot: Bootstrap replicates.
        seed: Seed of the replicate RNG (fixed: the same figures every time).
        confidence: Interval coverage.

    Raises:
        ValueError: For files of other suites, versions or splits, files that
            share no problem (or none that meets ``where``), a record lacking
            a field, or a bad condition; each names the problem.
    """
    if resample not in ("problems", "seeds"):
        raise ValueError(f"resample must be 'problems' or 'seeds', got {resample!r}")
    conditions = [parse_condition(c) for c in where]
    first, second = Results.of(a), Results.of(b)
    for name, results in (("first", first), ("second", second)):
        faults = quick_check(results.data)
        if faults:
            raise ValueError(
                f"the {name} results file is not valid: {faults[0]}; run 'validate' on it"
            )
    try:
        rec_a, rec_b, left_out = _pair_records(first, second)
        kept = [i for i, r in enumerate(rec_a) if all(c(r) for c in conditions)]
        if not kept:
            raise ValueError(f"no shared problem meets {' and '.join(where)}")
        left_out["not meeting the conditions"] = len(rec_a) - len(kept)
        rec_a, rec_b = [rec_a[i] for i in kept], [rec_b[i] for i in kept]
        pairs = _Pairs(rec_a, rec_b)
        from gdgr_bench.harness.report import run_labels

        names = run_labels([first, second], roles=False)
    except KeyError as exc:
        raise ValueError(f"a results file lacks the field {exc}; run 'validate' on it") from None

    # Macro F1 is read only where goals are grid cells that recur: each
    # PandaReach problem draws its own goal points, so there it says little.
    suite_id = str(first.data["suite"]["id"])
    metrics: tuple[M.Metric, ...] = ("accuracy",)
    if M.ranking_metric(suite_id) == "f1":
        metrics = ("accuracy", "f1")
    rows = []
    cells = {"all": list(range(len(rec_a)))} | group_records(rec_a)
    for index, (cell, members) in enumerate(cells.items()):
        point, low, high = _interval(
            pairs, np.asarray(members), resample, n_boot, seed + index, confidence
        )
        own_low, own_high = np.clip(low, 0.0, 1.0), np.clip(high, 0.0, 1.0)
        diffs: dict[str, Difference] = {
            metric: Difference(
                a=float(point[k]),
                b=float(point[k + 1]),
                mean=float(point[k + 2]),
                low=float(low[k + 2]),
                high=float(high[k + 2]),
                a_low=float(own_low[k]),
                a_high=float(own_high[k]),
            )
            for metric, k in (("accuracy", 0), ("f1", 3))
            if metric in metrics
        }
        rows.append(ComparisonRow(cell, len(members), diffs))
    seeds = []
    for s in sorted(set(pairs.seed.tolist())):
        of_seed = np.flatnonzero(pairs.seed == s)
        score = pairs.scores(of_seed)
        seeds.append(SeedRow(int(s), int(of_seed.size), float(score[0]), float(score[1])))
    return Comparison(
        suite=suite_id,
        split=str(first.data["suite"].get("split")),
        a_name=names[0],
        b_name=names[1],
        metrics=metrics,
        resample=resample,
        conditions=tuple(where),
        rows=rows,
        seeds=seeds,
        left_out={k: v for k, v in left_out.items() if v},
        confidence=confidence,
    )


_SHORT = {"accuracy": "acc", "f1": "F1"}


def _cell_label(cell: str) -> str:
    if cell == "all":
        return "all"
    tags = group_tags(cell)
    return f"{tags.get('obs')} / {tags.get('goals')} / {tags.get('noise')}"


def _signed(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:+.3f}"


def render_comparison(
    comparison: Comparison, within: float | None = None, by_seed: bool = False, width: int = 160
) -> str:
    """The comparison as text: a row per cell, ``all`` first; with ``by_seed``, a row per seed."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    c = comparison
    level = f"{round(100 * c.confidence)}%"
    title = (
        f"{c.suite} [{c.split}]: A = {c.a_name}, B = {c.b_name}; A - B, paired, "
        f"{level} bootstrap over {c.resample}"
    )
    if c.conditions:
        title += f"; where {' and '.join(c.conditions)}"
    table = Table(title=escape(title))
    table.add_column("obs / goals / noise", justify="right")
    table.add_column("n", justify="right")
    for metric in c.metrics:
        short = _SHORT[metric]
        for name in (f"{short} A", f"{short} B", f"{short} A - B"):
            table.add_column(name, justify="right", no_wrap=True)
        if within is not None:
            table.add_column(f">= -{within:g}?", justify="right")
    for row in c.rows:
        cells = [_cell_label(row.cell), str(row.n)]
        for metric in c.metrics:
            d = row.scores[metric]
            cells += [f"{d.a:.3f}", f"{d.b:.3f}"]
            cells.append(f"{_signed(d.mean)} [{_signed(d.low)}, {_signed(d.high)}]")
            if within is not None:
                cells.append(d.verdict(within))
        table.add_row(*cells, end_section=row.cell == "all")

    buffer = io.StringIO()
    console = Console(file=buffer, width=width, color_system=None)
    console.print(table)
    if by_seed:
        seeds = Table(title="accuracy per seed")
        for name in ("seed", "n", "acc A", "acc B", "A - B"):
            seeds.add_column(name, justify="right")
        for s in c.seeds:
            seeds.add_row(str(s.seed), str(s.n), f"{s.a:.3f}", f"{s.b:.3f}", _signed(s.a - s.b))
        console.print(seeds)
    if c.left_out:
        console.print(
            "left out: " + ", ".join(f"{v} {k}" for k, v in c.left_out.items()), markup=False
        )
    if c.resample == "seeds" and len(c.seeds) < 10:
        console.print(
            f"note: {len(c.seeds)} seeds; a bootstrap over seeds needs ten or more to mean much"
        )
    return buffer.getvalue()


def plot_comparison(comparison: Comparison, path: str | Path, within: float | None = None) -> Path:
    """A forest plot of ``A - B`` per cell (``all`` on top), a panel a score, as a PNG.

    Each row is the paired difference with its interval; the solid line is no
    difference, the dashed one ``-within`` when given.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gdgr_bench.harness.report import save_figure

    c = comparison
    labels = [_cell_label(row.cell) for row in c.rows]
    y = np.arange(len(c.rows))[::-1]
    fig, axes = plt.subplots(
        1, len(c.metrics), figsize=(4.2 * len(c.metrics) + 1.0, 0.45 * len(c.rows) + 1.6)
    )
    for ax, metric in zip(np.atleast_1d(axes), c.metrics, strict=True):
        diffs = [row.scores[metric] for row in c.rows]
        means = np.array([d.mean for d in diffs])
        errors = np.array([[d.mean - d.low, d.high - d.mean] for d in diffs]).T
        ax.errorbar(means, y, xerr=errors, fmt="o", color="tab:blue", capsize=3)
        ax.axvline(0.0, color="black", linewidth=0.8)
        if within is not None:
            ax.axvline(-within, color="tab:red", linestyle="--", linewidth=0.8)
            ax.text(-within, y.max() + 0.6, f"-{within:g}", color="tab:red", ha="center")
        ax.set_yticks(y, labels)
        ax.set_ylim(-0.7, y.max() + 1.0)
        ax.set_xlabel(f"{M.METRIC_NAMES[metric]}, A - B")
    np.atleast_1d(axes)[0].set_ylabel("obs / goals / noise")
    level = f"{round(100 * c.confidence)}%"
    fig.suptitle(
        f"{c.suite}: {c.a_name} - {c.b_name}, paired, {level} over {c.resample}", fontsize=10
    )
    return save_figure(fig, Path(path))
