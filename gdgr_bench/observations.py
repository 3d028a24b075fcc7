"""Observability sampling: which steps of a full trajectory the observer sees.

Noise lives with the actor (``Domain.generate_trajectory(goal, noise, seed)``:
with probability ``noise`` an action is uniformly random); this module decides
which of the resulting steps are observed. Everything is a pure function of
its seed.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from fractions import Fraction

import numpy as np

from gdgr_bench.core import ObservationStep, is_real_number

__all__ = [
    "SAMPLING_VERSION",
    "Sampling",
    "length_evidence",
    "check_observability",
    "observed_count",
    "observed_indices",
    "observe",
]

#: Part of a cached sequence's stamp, not of a suite's content hash: bumped when
#: which steps are observed changes for some condition but for no problem of a
#: released suite (2: counts rounded half-up exactly, where ``p * length`` in
#: floats took 31.5 for 31.4999...), so that a cache made before is rolled out again.
SAMPLING_VERSION = 2

#: How a problem's steps were kept, for a domain's exact likelihood:
#: ``(observability, consecutive)``, or ``(observability, consecutive, count)``
#: with the problem's number of observed steps, of which the steps scored are
#: the first (:func:`length_evidence`).
Sampling = tuple[float, bool] | tuple[float, bool, int]


@functools.cache
def _decimal_ratio(observability: float) -> tuple[int, int]:
    """``p`` as the exact fraction of its shortest decimal: 0.7 is (7, 10).

    Cached by the value itself: ``np.float32(0.45)`` and ``0.45`` are other
    keys (they compare unequal), and each gets its own decimal.
    """
    exact = Fraction(_shortest_decimal(observability))
    return exact.numerator, exact.denominator


def _shortest_decimal(observability: float) -> str:
    """The shortest decimal that reads back as ``observability`` in its own precision.

    ``str()`` of a Python float; for a NumPy float32 the float32's own
    shortest form, so that ``np.float32(0.45)`` is 0.45, not the
    0.449999988... its float64 widening spells.
    """
    if isinstance(observability, np.floating) and not isinstance(observability, np.float64):
        return np.format_float_positional(observability, unique=True, trim="0")
    return str(float(observability))


def check_observability(observability: float) -> float:
    """``observability`` as a float, the share ``p`` of a trajectory's steps observed.

    Raises:
        ValueError: If it is not a number in ``(0, 1]`` (a bool or a string is
            none: ``float()`` would take ``True`` and ``"0.5"``).
    """
    value = float(observability) if is_real_number(observability) else math.nan
    if not 0.0 < value <= 1.0:
        raise ValueError(f"observability must be a number in (0, 1], got {observability!r}")
    return value


def observed_count(length: int, observability: float) -> int:
    """Number of steps kept: ``max(1, floor(p * length + 1/2))``, at most ``length``.

    ``p`` is taken as the shortest decimal of its float (0.7, not
    0.6999999999999999556), and half-up is exact in it.

    Raises:
        ValueError: If ``length < 1`` or ``observability`` is not a number in ``(0, 1]``.
    """
    if length < 1:
        raise ValueError(f"a trajectory needs at least one step, got length {length}")
    check_observability(observability)
    # Python's round() is banker's rounding; the paper's "p% of the steps" reads
    # as half-up, which also keeps 5% of 30 steps at 2 rather than 1. In exact
    # decimals: in floats 0.7 * 45 is 31.499999999999996, which rounds to 31.
    # Integers only (the oracle's length evidence asks once a candidate length).
    numerator, denominator = _decimal_ratio(observability)
    half_up = (2 * numerator * length + denominator) // (2 * denominator)
    return min(length, max(1, half_up))


def observed_indices(
    length: int, observability: float, consecutive: bool, rng: np.random.Generator
) -> np.ndarray:
    """Indices of the observed steps, sorted, int64 array of shape ``(k,)``.

    Args:
        length: Length of the full trajectory.
        observability: Fraction ``p`` of steps observed.
        consecutive: Keep the prefix ``0..k-1`` instead of a random subset.
        rng: Source of randomness (unused when ``consecutive``).
    """
    count = observed_count(length, observability)
    if consecutive:
        return np.arange(count, dtype=np.int64)
    return np.sort(rng.choice(length, size=count, replace=False)).astype(np.int64)


def observe(
    steps: Sequence[ObservationStep],
    observability: float,
    consecutive: bool,
    rng: np.random.Generator,
) -> tuple[ObservationStep, ...]:
    """The observed sub-sequence of ``steps`` (see :func:`observed_indices`)."""
    indices = observed_indices(len(steps), observability, consecutive, rng)
    return tuple(steps[int(i)] for i in indices)


def length_evidence(
    belief: np.ndarray,
    t: int,
    propagate: Callable[[np.ndarray], np.ndarray],
    max_steps: int,
    times: Sequence[int],
    observability: float,
    consecutive: bool,
    count: int | None = None,
) -> float:
    """``log sum_l P(L = l | O) P(indices | l)``: which steps were kept, as evidence.

    For an exact model of the actor (the ``oracle``'s, in a domain's
    :meth:`~gdgr_bench.domains.Domain.observation_log_likelihood`) run
    forward to just after the last observed step: ``belief`` is the
    (unnormalised) mass of the episodes still running at time ``t``, the
    mass that already ended (at length ``t``) is ``1 - belief.sum()``, and
    ``propagate`` takes it one unobserved step on, dropping the mass of
    episodes that end. ``P(indices | l)`` is ``1 / C(l, k)`` for a random
    subset (``1`` for the prefix) when ``k = observed_count(l, p)`` steps
    are observed, else 0. Episodes still running at ``max_steps`` are
    truncated there.

    Online, after the first ``j`` of ``count = k`` observed steps (the
    oracle knows ``k``), the evidence is that the first ``j`` kept indices
    are ``times``: ``C(l - t_j - 1, k - j) / C(l, k)`` for a random subset
    (the other ``k - j`` lie after ``t_j``), ``1`` for the prefix; at
    ``j = k`` both are the complete sequence's.

    Args:
        belief: The mass still running at time ``t``.
        t: The time after the last observed step.
        propagate: One step of the actor's chain with ending mass dropped.
        max_steps: The episode's step limit.
        times: The observed steps' times, sorted.
        observability: The problem's observability.
        consecutive: Whether the prefix was kept.
        count: How many steps the problem observes in all, ``times`` its
            first (``None``: ``len(times)``, the complete sequence).

    Returns:
        The log-evidence (``-inf`` where no length fits the observed count).
    """
    seen = len(times)
    k = seen if count is None else int(count)
    if not 1 <= seen <= k:
        raise ValueError(f"{seen} observed steps of a problem that observes {count}")
    if consecutive and list(times) != list(range(seen)):
        return float("-inf")
    later = k - seen  # kept steps still to come, all after the last seen one
    total = 0.0
    running = float(belief.sum())
    ended_now = 1.0 - running  # the last observed action ended the episode: L = t
    for length in range(t, max_steps + 1):
        if length == max_steps:
            ended_now += running  # truncation
        if ended_now > 0.0 and observed_count(length, observability) == k:
            if consecutive:
                total += ended_now
            elif later == 0:  # the complete sequence: its own expression, bit for bit
                total += ended_now * (1.0 / math.comb(length, k))
            else:
                room = math.comb(length - times[-1] - 1, later)  # 0 where they cannot fit
                total += ended_now * (room / math.comb(length, k))
        if length == max_steps or running < 1e-15:
            break
        belief = propagate(belief)
        new_running = float(belief.sum())
        ended_now, running = running - new_running, new_running
    return math.log(total) if total > 0.0 else float("-inf")
