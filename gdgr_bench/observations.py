"""Observability sampling: which steps of a full trajectory the observer sees.

Noise lives with the actor (``Domain.generate_trajectory(goal, noise, seed)``:
with probability ``noise`` an action is uniformly random); this module decides
which of the resulting steps are observed. Everything is a pure function of
its seed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gdgr_bench.core import ObservationStep

__all__ = ["observed_count", "observed_indices", "observe"]


def observed_count(length: int, observability: float) -> int:
    """Number of steps kept: ``max(1, round(p * length))``, at most ``length``.

    Raises:
        ValueError: If ``length < 1`` or ``observability`` is not in ``(0, 1]``.
    """
    if length < 1:
        raise ValueError(f"a trajectory needs at least one step, got length {length}")
    if not 0.0 < observability <= 1.0:
        raise ValueError(f"observability must be in (0, 1], got {observability}")
    # Python's round() is banker's rounding; the paper's "p% of the steps" reads
    # as half-up, which also keeps 5% of 30 steps at 2 rather than 1.
    return int(min(length, max(1, np.floor(observability * length + 0.5))))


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
