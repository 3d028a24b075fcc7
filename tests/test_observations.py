from __future__ import annotations

import numpy as np
import pytest

from gdgr_bench.core import ObservationStep
from gdgr_bench.observations import observe, observed_count, observed_indices


@pytest.mark.parametrize(
    ("length", "p", "expected"),
    [
        (10, 0.1, 1),
        (10, 0.3, 3),
        (13, 0.1, 1),
        (100, 0.01, 1),
        (100, 0.03, 3),
        (5, 1.0, 5),
        (30, 0.05, 2),
        (45, 0.7, 32),  # 31.5 exactly, though 0.7 * 45 is 31.499999999999996 in floats
        (90, 0.35, 32),
        (15, 0.7, 11),  # 10.5
    ],
)
def test_observed_count(length: int, p: float, expected: int) -> None:
    assert observed_count(length, p) == expected


def test_observed_count_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="observability"):
        observed_count(10, 0.0)
    with pytest.raises(ValueError, match="at least one step"):
        observed_count(0, 0.5)
    # float() takes these; none is an observability (a TypeError came of the
    # string and None before)
    for bad in ("0.5", None, True, float("nan")):
        with pytest.raises(ValueError, match="observability must be a number"):
            observed_count(10, bad)


def test_a_float32_observability_counts_as_its_own_decimal() -> None:
    # float32 0.45 widens to 0.449999988..., whose exact half-up count of 10
    # steps is 4; it stands for 0.45, as the float 0.45 does
    assert observed_count(10, np.float32(0.45)) == observed_count(10, 0.45) == 5
    assert observed_count(45, np.float32(0.7)) == observed_count(45, 0.7) == 32


def test_indices_sorted_unique_and_seeded() -> None:
    a = observed_indices(50, 0.3, False, np.random.default_rng(3))
    b = observed_indices(50, 0.3, False, np.random.default_rng(3))
    assert np.array_equal(a, b)
    assert len(a) == 15 and np.all(np.diff(a) > 0) and a.max() < 50
    c = observed_indices(50, 0.3, False, np.random.default_rng(4))
    assert not np.array_equal(a, c)


def test_consecutive_is_prefix() -> None:
    assert observed_indices(20, 0.25, True, np.random.default_rng(0)).tolist() == [0, 1, 2, 3, 4]


def test_observe_keeps_steps_in_order() -> None:
    steps = [ObservationStep(t, np.zeros(2, np.float32), 0) for t in range(12)]
    kept = observe(steps, 0.5, False, np.random.default_rng(1))
    assert [s.t for s in kept] == sorted(s.t for s in kept) and len(kept) == 6
