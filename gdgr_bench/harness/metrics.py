"""Recognition metrics: pure functions over numpy arrays.

Every GR problem is one classification: the recognizer's guess ``g*`` (the
argmax of its final posterior) against the true goal. Metrics take per-problem
arrays; groups (observability x goal count x noise) are formed by the caller.

Conventions shared by every function:

* ``true`` and ``guess`` are arrays of shape ``(n,)`` of goal *labels* (goal
  names or any hashable ints). A failed problem has ``guess`` ``None`` (object
  arrays) or ``-1`` (int arrays): it is wrong, counts as a false negative of
  its true goal and as nobody's false positive.
* ``p_true`` is the probability the final posterior gave the true goal, shape
  ``(n,)``; a failed problem has ``0``.
* Interval estimates use a fixed-seed bootstrap so that recomputing the
  aggregates of a results file gives the same numbers bit for bit.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np

__all__ = [
    "METRIC_NAMES",
    "Metric",
    "ONLINE_FRACTIONS",
    "FAILED",
    "accuracy",
    "macro_prf",
    "macro_prf_codes",
    "macro_prf_codes_batch",
    "accuracy_codes_batch",
    "encode_labels",
    "encode_paired_labels",
    "top_k_accuracy",
    "log_loss",
    "guesses_at_fractions",
    "online_accuracy",
    "iqm",
    "paired_scores",
    "paired_scores_batch",
    "stratified_bootstrap_ci",
    "bootstrap_iqm_ci",
    "ranking_metric",
]

#: The two headline scores of a suite.
Metric = Literal["f1", "accuracy"]
#: How each headline score is named in tables and on axes.
METRIC_NAMES: dict[str, str] = {"f1": "macro F1", "accuracy": "accuracy"}

#: Fractions of the observation sequence at which online accuracy is reported.
ONLINE_FRACTIONS: tuple[float, ...] = tuple(round(0.1 * i, 1) for i in range(11))

#: Label code for the guess of a failed problem.
FAILED = -1

_EPS = 1e-6


def ranking_metric(suite_id: str) -> Metric:
    """A suite's headline score: ``"f1"`` for grid goals, ``"accuracy"`` for continuous.

    Where the goal space is continuous (PandaReach) a goal set is drawn per
    problem, so nearly every goal is a label of its own and macro F1 over
    labels says little (about 0.26 for the oracle at 81% accuracy) while its
    bootstrap interval is biased; accuracy is the paper's F-score there (one
    guess per problem: precision = recall = accuracy). A suite the registry
    does not know is scored by macro F1.
    """
    from gdgr_bench.domains import domain_class
    from gdgr_bench.suites import get_suite

    try:
        family = get_suite(suite_id).spec.family
    except KeyError:
        return "f1"
    return "f1" if domain_class(family).discrete_goals else "accuracy"


def encode_labels(true: Sequence[Any], guess: Sequence[Any]) -> tuple[np.ndarray, np.ndarray, int]:
    """Map labels to int codes ``0..L-1`` (failed guesses to ``-1``).

    Labels are the union of the true labels and the non-failed guesses, sorted
    by their string form.

    Returns:
        ``(t, g, L)``: codes of shape ``(n,)`` each, and the number of labels.
    """
    true_list = list(true)
    guess_list = list(guess)
    if len(true_list) != len(guess_list):
        raise ValueError(f"true has {len(true_list)} labels but guess has {len(guess_list)}")
    failed = [g is None or (isinstance(g, int | np.integer) and g == FAILED) for g in guess_list]
    labels = sorted(
        {str(t) for t in true_list}
        | {str(g) for g, f in zip(guess_list, failed, strict=True) if not f}
    )
    code = {label: i for i, label in enumerate(labels)}
    t = np.fromiter((code[str(x)] for x in true_list), dtype=np.int64, count=len(true_list))
    g = np.fromiter(
        (FAILED if f else code[str(x)] for x, f in zip(guess_list, failed, strict=True)),
        dtype=np.int64,
        count=len(guess_list),
    )
    return t, g, len(labels)


def encode_paired_labels(
    true: Sequence[Any], guess_a: Sequence[Any], guess_b: Sequence[Any]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Codes of two recognizers' guesses on the same problems, over one code book.

    Returns:
        ``(t, g_a, g_b, L)`` as :func:`encode_labels` gives them, for
        :func:`paired_scores`.
    """
    n = len(true)
    t, g, num_labels = encode_labels([*true, *true], [*guess_a, *guess_b])
    return t[:n], g[:n], g[n:], num_labels


def accuracy(true: Sequence[Any], guess: Sequence[Any]) -> float:
    """Fraction of problems whose guess is the true goal.

    Args:
        true: True goal labels, shape ``(n,)``.
        guess: Guessed labels, shape ``(n,)`` (failed: ``None`` or ``-1``).

    Returns:
        The accuracy in ``[0, 1]`` (``nan`` for ``n == 0``).
    """
    t, g, _ = encode_labels(true, guess)
    return float(np.mean(t == g)) if t.size else float("nan")


def macro_prf_codes(t: np.ndarray, g: np.ndarray, num_labels: int) -> tuple[float, float, float]:
    """Macro precision, recall and F1 from integer label codes (see :func:`macro_prf`).

    Args:
        t: True label codes in ``0..num_labels-1``, shape ``(n,)``.
        g: Guessed label codes, shape ``(n,)``, ``-1`` for failed problems.
        num_labels: Size of the code book; labels no row uses are ignored.

    Returns:
        ``(precision, recall, f1)``.
    """
    precision, recall, f1 = macro_prf_codes_batch(t[None, :], g[None, :], num_labels)[0]
    return float(precision), float(recall), float(f1)


#: Most label counts (replicates x labels) one pass of the batched metrics holds.
_BATCH_CELLS = 1 << 20


def macro_prf_codes_batch(t: np.ndarray, g: np.ndarray, num_labels: int) -> np.ndarray:
    """:func:`macro_prf_codes` of each row of ``B`` sets of codes, in one pass.

    A bootstrap scores a thousand resamples of the same problems; counting all
    of them with one ``bincount`` instead of a Python call each is what makes
    a results file's aggregates quick to derive. Row ``b`` of the result
    equals ``macro_prf_codes(t[b], g[b], num_labels)`` bit for bit: the
    per-label arithmetic is elementwise, and each row's means are taken over
    its own used labels, packed in order, as the single-row definition takes
    them (numpy sums a row of a C-ordered block as it sums that row alone).

    Args:
        t: True label codes, shape ``(B, n)``.
        g: Guessed label codes, shape ``(B, n)``, ``-1`` for failed problems.
        num_labels: Size of the code book.

    Returns:
        Float array of shape ``(B, 3)``: precision, recall and F1 per row
        (``nan`` for ``n == 0``).
    """
    t = np.asarray(t, dtype=np.int64)
    g = np.asarray(g, dtype=np.int64)
    if t.ndim != 2 or t.shape != g.shape:
        raise ValueError(f"t and g must have one shape (B, n), got {t.shape} and {g.shape}")
    out = np.full((t.shape[0], 3), np.nan)
    if t.shape[1] == 0 or num_labels == 0:
        return out
    step = max(1, _BATCH_CELLS // num_labels)
    for start in range(0, t.shape[0], step):
        block = slice(start, start + step)
        out[block] = _macro_prf_block(t[block], g[block], num_labels)
    return out


def _macro_prf_block(t: np.ndarray, g: np.ndarray, num_labels: int) -> np.ndarray:
    rows = t.shape[0]
    # Row b's codes move to b * L + code, so one bincount counts every row.
    offset = np.arange(rows, dtype=np.int64)[:, None] * num_labels
    size = rows * num_labels

    def counts(codes: np.ndarray) -> np.ndarray:
        return np.bincount(codes, minlength=size).reshape(rows, num_labels).astype(np.float64)

    t_off = t + offset
    tp = counts(t_off[t == g])
    support = counts(t_off.reshape(-1))
    predicted = counts((g + offset)[g >= 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        precision = np.where(predicted > 0, tp / predicted, 0.0)
        recall = np.where(support > 0, tp / support, 0.0)
        denom = precision + recall
        f1 = np.where(denom > 0, 2.0 * precision * recall / denom, 0.0)
    # average over the labels each row uses, so that a bootstrap replicate (a
    # subset of rows, same codes) is scored like a fresh group
    used = (support > 0) | (predicted > 0)
    width = used.sum(axis=1)
    out = np.empty((rows, 3))
    for m in np.unique(width).tolist():  # rows using as many labels pack into one block
        same = width == m
        mask = used[same]
        for j, per_label in enumerate((precision, recall, f1)):
            out[same, j] = per_label[same][mask].reshape(-1, m).mean(axis=1)
    return out


def accuracy_codes_batch(t: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Accuracy of each row of ``B`` sets of codes (shape ``(B, n)``), shape ``(B,)``.

    Equal bit for bit to ``np.mean(t[b] == g[b])``: a mean of 0s and 1s is
    the exact count over ``n``.
    """
    n = t.shape[1]
    if n == 0:
        return np.full(t.shape[0], np.nan)
    return np.count_nonzero(t == g, axis=1) / n


def macro_prf(true: Sequence[Any], guess: Sequence[Any]) -> tuple[float, float, float]:
    """Macro-averaged precision, recall and F1 over goal labels.

    The problems of one group (the paper's table cells: one observability x
    goal count, or one noise level) are ``n`` classifications ``(true_i,
    guess_i)``. The label set ``L`` is the union of the true goals and the
    (non-failed) guessed goals of those problems. For each label ``l``::

        TP_l = #{i : true_i = l and guess_i = l}
        precision_l = TP_l / #{i : guess_i = l}   (0 if never guessed)
        recall_l    = TP_l / #{i : true_i = l}    (0 if never true)
        F1_l        = 2 P_l R_l / (P_l + R_l)      (0 if both are 0)

    and the macro scores are the plain means over ``L`` (every goal weighs the
    same, whatever its number of problems). A failed problem counts against the
    recall of its true goal only. This equals scikit-learn's
    ``precision_recall_fscore_support(average="macro", zero_division=0)``
    given ``labels=L``: without it scikit-learn would count the failures'
    marker as a label of its own.

    Args:
        true: True goal labels, shape ``(n,)``.
        guess: Guessed labels, shape ``(n,)`` (failed: ``None`` or ``-1``).

    Returns:
        ``(precision, recall, f1)``, each in ``[0, 1]`` (``nan`` for ``n == 0``).
    """
    t, g, num_labels = encode_labels(true, guess)
    return macro_prf_codes(t, g, num_labels)


def top_k_accuracy(posteriors: np.ndarray, true_index: np.ndarray, k: int) -> float:
    """Fraction of problems whose true goal is among the ``k`` most probable.

    Ties are counted in expectation: with ``a`` goals strictly more probable
    than the true one and ``e`` goals (itself included) exactly as probable, a
    problem scores ``clip((k - a) / e, 0, 1)`` (the chance a uniformly random
    tie-break keeps it in the top ``k``). So a uniform posterior over ``m``
    goals scores ``min(k, m) / m``.

    Args:
        posteriors: Final posteriors, shape ``(n, K)``, padded with ``nan``
            where a problem has fewer than ``K`` goals; a failed problem's row
            is all ``nan``.
        true_index: Index of the true goal in each row, shape ``(n,)``.
        k: How many top goals count as a hit (``k >= 1``).

    Returns:
        Top-k accuracy in ``[0, 1]`` (``nan`` for ``n == 0``).
    """
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    post = np.asarray(posteriors, dtype=np.float64)
    idx = np.asarray(true_index, dtype=np.int64)
    if post.ndim != 2 or post.shape[0] != idx.shape[0]:
        raise ValueError(f"posteriors shape {post.shape} does not match true_index {idx.shape}")
    if idx.size == 0:
        return float("nan")
    p_true = post[np.arange(idx.size), idx][:, None]
    above = np.sum(post > p_true, axis=1)
    equal = np.sum(post == p_true, axis=1)  # nan rows give 0: a failed problem misses
    with np.errstate(divide="ignore", invalid="ignore"):
        score = np.where(equal > 0, np.clip((k - above) / np.maximum(equal, 1), 0.0, 1.0), 0.0)
    return float(score.mean())


def log_loss(p_true: np.ndarray, eps: float = _EPS) -> float:
    """Mean negative log-probability of the true goal, ``mean(-log(max(p, eps)))``.

    Args:
        p_true: Probability given to the true goal per problem, shape ``(n,)``
            (0 for failed problems, which then cost ``-log(eps)``).
        eps: Floor of the probability (``1e-6``: a sure wrong answer costs 13.8 nats).

    Returns:
        The log-loss in nats (``nan`` for ``n == 0``).
    """
    p = np.asarray(p_true, dtype=np.float64)
    if p.size == 0:
        return float("nan")
    return float(np.mean(-np.log(np.clip(p, eps, 1.0))))


def guesses_at_fractions(
    guesses: Sequence[Sequence[int]],
    fractions: Sequence[float] = ONLINE_FRACTIONS,
) -> np.ndarray:
    """The guess each problem held after a fraction of its observations.

    For ``m`` observations, fraction ``f`` takes the guess made after
    ``ceil(f * m)`` observations (``f = 0``: the guess before any). A problem
    whose recorded guesses stop early (it failed) has ``-1`` past its last one.

    Args:
        guesses: Per problem, the guesses before and after each observation,
            length ``m_i + 1``; a failed problem may be shorter (even empty) and
            then needs its intended length from ``m_i``: pass guesses padded to
            ``m_i + 1`` with ``-1``.
        fractions: The grid, shape ``(F,)``, values in ``[0, 1]``.

    Returns:
        Int array of shape ``(n, F)``.
    """
    grid = np.asarray(fractions, dtype=np.float64)
    out = np.full((len(guesses), grid.size), FAILED, dtype=np.int64)
    for i, seq in enumerate(guesses):
        m = len(seq) - 1
        if m < 0:
            continue
        # round first so that 0.3 * 10 is 3, not 4 after ceil(3.0000000000000004)
        steps = np.ceil(np.round(grid * m, 9)).astype(np.int64)
        out[i] = np.asarray(seq, dtype=np.int64)[steps]
    return out


def online_accuracy(at_fractions: np.ndarray, true_index: np.ndarray) -> np.ndarray:
    """Accuracy versus the fraction of the observation sequence seen.

    Args:
        at_fractions: Output of :func:`guesses_at_fractions`, shape ``(n, F)``.
        true_index: True goal index per problem, shape ``(n,)``.

    Returns:
        Float array of shape ``(F,)``.
    """
    a = np.asarray(at_fractions, dtype=np.int64)
    t = np.asarray(true_index, dtype=np.int64)
    if a.shape[0] == 0:
        return np.full(a.shape[1], np.nan)
    return np.mean(a == t[:, None], axis=0)


def paired_scores(t: np.ndarray, g_a: np.ndarray, g_b: np.ndarray, num_labels: int) -> np.ndarray:
    """Two recognizers' scores on the same problems, and their differences.

    Args:
        t: True label codes of the problems, shape ``(n,)``.
        g_a: Recognizer A's guessed codes on them (``-1``: failed), shape ``(n,)``.
        g_b: Recognizer B's, on the same problems in the same order.
        num_labels: Size of the one code book both use (:func:`encode_labels`).

    Returns:
        ``[accuracy A, accuracy B, A - B, macro F1 A, macro F1 B, A - B]``;
        the statistic of a paired bootstrap, which draws the same rows for both.
    """
    return paired_scores_batch(t[None, :], g_a[None, :], g_b[None, :], num_labels)[0]


def paired_scores_batch(
    t: np.ndarray, g_a: np.ndarray, g_b: np.ndarray, num_labels: int
) -> np.ndarray:
    """:func:`paired_scores` of each row of ``B`` sets of codes ``(B, n)``: shape ``(B, 6)``."""
    acc_a, acc_b = accuracy_codes_batch(t, g_a), accuracy_codes_batch(t, g_b)
    f1_a = macro_prf_codes_batch(t, g_a, num_labels)[:, 2]
    f1_b = macro_prf_codes_batch(t, g_b, num_labels)[:, 2]
    return np.stack([acc_a, acc_b, acc_a - acc_b, f1_a, f1_b, f1_a - f1_b], axis=1)


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% of all scores (rliable).

    Args:
        scores: Array of shape ``(runs, tasks)`` (any shape; it is flattened).

    Returns:
        The 25%-trimmed mean (``nan`` when empty).
    """
    x = np.sort(np.asarray(scores, dtype=np.float64).reshape(-1))
    x = x[~np.isnan(x)]
    n = x.size
    if n == 0:
        return float("nan")
    cut = int(np.floor(0.25 * n))
    return float(x[cut : n - cut].mean()) if n - 2 * cut > 0 else float(x.mean())


def _iqm_rows(block: np.ndarray) -> np.ndarray:
    """:func:`iqm` of each row of ``block``, bit for bit as one row at a time.

    Each row is sorted and trimmed as :func:`iqm` does, and its mean is the
    same pairwise sum over a contiguous stretch of the row. A row holding a
    NaN keeps fewer scores, so those rows go through :func:`iqm` itself.
    Rows hold at least one score (:func:`bootstrap_iqm_ci` returns before).
    """
    n = block.shape[1]
    cut = int(np.floor(0.25 * n))  # n - 2 cut >= n / 2 > 0
    values = np.sort(block, axis=1)[:, cut : n - cut].mean(axis=1)
    for b in np.flatnonzero(np.isnan(block).any(axis=1)):
        values[b] = iqm(block[b])
    return values


def stratified_bootstrap_ci(
    statistic: Callable[[np.ndarray], Any],
    strata: np.ndarray,
    n_boot: int = 1000,
    confidence: float = 0.95,
    seed: int = 0,
    method: str = "percentile",
    bounds: tuple[float, float] | None = None,
    batched: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point estimate and bootstrap interval of statistics over problems.

    Each replicate resamples the problems with replacement *within each
    stratum* (the strata are the seeds, so every replicate keeps each seed's
    number of problems: the stratified bootstrap of rliable with seeds as
    strata and problems as the units), then applies ``statistic`` to the row
    indices drawn.

    Args:
        statistic: Maps an int array of row indices (shape ``(n,)``, with
            repeats) to a float or to ``S`` floats (shape ``(S,)``). With
            ``batched``, it maps all replicates' indices at once (shape
            ``(B, n)``, one replicate a row) to shape ``(B,)`` or ``(B, S)``.
        strata: Stratum label of each row, shape ``(n,)``.
        n_boot: Number of replicates.
        confidence: Interval coverage.
        seed: Seed of the replicate RNG (fixed so results can be re-derived).
        method: ``"percentile"`` (the replicates' quantiles) or ``"basic"``
            (``2 * point - quantiles``), which corrects a statistic whose
            replicates are biased. Macro F1 is one: a replicate that misses a
            rarely-true goal drops that goal's (often zero) F1 from the macro
            mean, so percentile intervals of macro F1 sit above the estimate.
        bounds: Clip the interval to ``(low, high)`` (scores: ``(0, 1)``).
        batched: Call ``statistic`` once for all replicates (and once, on a
            single row, for the point). The replicates drawn are the same
            either way.

    Returns:
        ``(point, low, high)``, each of shape ``(S,)`` (``(1,)`` for a scalar
        statistic); all ``nan`` when there are no rows.
    """
    labels = np.asarray(strata)
    n = labels.size
    if n == 0:
        nan = np.full(1, np.nan)
        return nan, nan.copy(), nan.copy()
    everything = np.arange(n)
    if batched:
        point = np.asarray(statistic(everything[None, :]), dtype=np.float64).reshape(1, -1)[0]
    else:
        point = np.atleast_1d(np.asarray(statistic(everything), dtype=np.float64))
    draws = _stratified_draws(labels, n_boot, seed)
    values = np.empty((n_boot, point.size), dtype=np.float64)
    if batched:
        # Replicates go in chunks, so that what the statistic builds per row
        # index stays a few MB however many problems a file holds.
        step = max(1, _BATCH_CELLS // n)
        for start in range(0, n_boot, step):
            chunk = draws[start : start + step]
            values[start : start + step] = np.asarray(statistic(chunk)).reshape(len(chunk), -1)
    else:
        for b in range(n_boot):
            values[b] = statistic(draws[b])
    alpha = (1.0 - confidence) / 2.0
    with np.errstate(all="ignore"):
        q_low = np.quantile(values, alpha, axis=0)
        q_high = np.quantile(values, 1.0 - alpha, axis=0)
    if method == "percentile":
        low, high = q_low, q_high
    elif method == "basic":
        low, high = 2.0 * point - q_high, 2.0 * point - q_low
    else:
        raise ValueError(f"method must be 'percentile' or 'basic', got {method!r}")
    if bounds is not None:
        low, high = np.clip(low, *bounds), np.clip(high, *bounds)
    return point, low, high


#: Largest resample (replicates x rows) whose draws are kept for reuse.
_CACHED_DRAW_CELLS = 1 << 22


def _stratified_draws(strata: np.ndarray, n_boot: int, seed: int) -> np.ndarray:
    """Row indices of ``n_boot`` stratified resamples, shape ``(n_boot, n)``.

    The draws depend on the strata's sizes only, and a results file or a
    leaderboard has a few size patterns across hundreds of intervals, so
    those of up to :data:`_CACHED_DRAW_CELLS` indices are cached.
    """
    groups = [np.flatnonzero(strata == s) for s in np.unique(strata)]
    sizes = tuple(rows.size for rows in groups)
    draw = _cached_stratum_picks if n_boot * strata.size <= _CACHED_DRAW_CELLS else _stratum_picks
    return np.concatenate(groups)[draw(sizes, n_boot, seed)]


def _stratum_picks(sizes: tuple[int, ...], n_boot: int, seed: int) -> np.ndarray:
    """Where each replicate's rows lie in the strata's rows laid end to end.

    Replicate by replicate, stratum by stratum (strata in sorted order of
    their labels), one ``integers`` call each: the order every stored
    interval was drawn in, so recomputed aggregates agree with the files bit
    for bit.
    """
    rng = np.random.default_rng(seed)
    starts = np.cumsum((0, *sizes[:-1]))
    picks = np.empty((n_boot, sum(sizes)), dtype=np.int64)
    for b in range(n_boot):
        for start, size in zip(starts.tolist(), sizes, strict=True):
            picks[b, start : start + size] = rng.integers(0, size, size) + start
    return picks


@functools.lru_cache(maxsize=32)
def _cached_stratum_picks(sizes: tuple[int, ...], n_boot: int, seed: int) -> np.ndarray:
    """:func:`_stratum_picks`, kept (read-only) for the next interval of the same sizes."""
    picks = _stratum_picks(sizes, n_boot, seed)
    picks.setflags(write=False)
    return picks


def bootstrap_iqm_ci(
    scores: np.ndarray, n_boot: int = 1000, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """IQM of a ``(runs, tasks)`` score matrix with a stratified bootstrap interval.

    Each replicate resamples the runs (seeds) with replacement independently
    for every task (column), like rliable's ``StratifiedBootstrap``.

    Args:
        scores: Array of shape ``(runs, tasks)``; NaN where a run has no
            score for a task (left out, as :func:`iqm` leaves it).
        n_boot: Number of replicates.
        confidence: Interval coverage.
        seed: Seed of the replicate RNG.

    Returns:
        ``(iqm, low, high)``.
    """
    x = np.asarray(scores, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"scores must have shape (runs, tasks), got {x.shape}")
    runs, tasks = x.shape
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    # One draw call per replicate, as ever (a single call of all of them would
    # spend the generator's bits otherwise); the scoring is batched below.
    rows = np.stack([rng.integers(0, runs, size=(runs, tasks)) for _ in range(n_boot)])
    values = _iqm_rows(x[rows, np.arange(tasks)].reshape(n_boot, runs * tasks))
    alpha = (1.0 - confidence) / 2.0
    # A replicate that drew only missing (NaN) cells has no IQM; the others
    # make the interval (nanquantile equals quantile where none is NaN).
    low, high = np.nanquantile(values, [alpha, 1.0 - alpha])
    return iqm(x), float(low), float(high)
