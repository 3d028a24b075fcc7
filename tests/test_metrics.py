from __future__ import annotations

import math

import numpy as np
import pytest

from gdgr_bench.harness import metrics as M
from gdgr_bench.harness.aggregates import compute_aggregates


def test_accuracy_counts_failed_as_wrong():
    assert M.accuracy(["a", "b", "b"], ["a", "b", "a"]) == pytest.approx(2 / 3)
    assert M.accuracy(["a", "b"], ["a", None]) == 0.5
    assert math.isnan(M.accuracy([], []))


def test_macro_prf_hand_computed():
    # a: TP 1, guessed twice, true twice -> P .5 R .5 F1 .5
    # b: TP 1, guessed twice, true once  -> P .5 R 1  F1 2/3
    # c: never guessed, true once        -> P 0  R 0  F1 0
    p, r, f1 = M.macro_prf(["a", "a", "b", "c"], ["a", "b", "b", "a"])
    assert p == pytest.approx(1 / 3)
    assert r == pytest.approx(0.5)
    assert f1 == pytest.approx((0.5 + 2 / 3 + 0) / 3)


def test_macro_prf_failed_problem_is_false_negative_only():
    p, r, f1 = M.macro_prf(["a", "b"], ["a", None])
    assert (p, r, f1) == (0.5, 0.5, 0.5)
    assert M.macro_prf(["a", "b"], ["a", -1]) == (0.5, 0.5, 0.5)


def test_macro_prf_perfect_and_length_mismatch():
    assert M.macro_prf(["7x1", "1x7"], ["7x1", "1x7"]) == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="labels"):
        M.macro_prf(["a"], ["a", "b"])


def test_top_k_accuracy_ties_in_expectation_and_padding():
    post = np.array([[0.5, 0.3, 0.2], [0.2, 0.3, 0.5], [1 / 3, 1 / 3, 1 / 3]])
    true = np.array([0, 0, 0])
    assert M.top_k_accuracy(post, true, 1) == pytest.approx((1 + 0 + 1 / 3) / 3)
    assert M.top_k_accuracy(post, true, 2) == pytest.approx((1 + 0 + 2 / 3) / 3)
    padded = np.array([[0.6, 0.4, np.nan], [np.nan, np.nan, np.nan]])
    assert M.top_k_accuracy(padded, np.array([1, 0]), 2) == pytest.approx(0.5)
    assert M.top_k_accuracy(padded, np.array([1, 0]), 1) == 0.0
    with pytest.raises(ValueError):
        M.top_k_accuracy(post, true, 0)


def test_log_loss():
    value = M.log_loss(np.array([1.0, 0.5, 0.0]))
    assert value == pytest.approx((0 + math.log(2) + math.log(1e6)) / 3)


def test_guesses_at_fractions_and_online_accuracy():
    at = M.guesses_at_fractions([[0, 1, 1, 2], [1, 1, -1, -1]], (0.0, 0.5, 1.0))
    assert at.tolist() == [[0, 1, 2], [1, -1, -1]]
    ten = M.guesses_at_fractions([list(range(11))], (0.3,))
    assert ten.tolist() == [[3]]  # ceil(0.3 * 10) is 3, not 4
    acc = M.online_accuracy(at, np.array([2, 1]))
    assert acc.tolist() == [0.5, 0.0, 0.5]


def test_iqm():
    assert M.iqm(np.arange(1, 9, dtype=float).reshape(2, 4)) == pytest.approx(4.5)
    assert M.iqm(np.array([[2.0]])) == 2.0


def test_stratified_bootstrap_keeps_strata_sizes_and_is_seeded():
    strata = np.array([0, 0, 0, 1])
    values = np.array([1.0, 0.0, 1.0, 5.0])
    # every replicate keeps exactly one row of stratum 1
    point, low, high = M.stratified_bootstrap_ci(
        lambda rows: float(np.sum(strata[rows] == 1)), strata, n_boot=200
    )
    assert (point[0], low[0], high[0]) == (1.0, 1.0, 1.0)
    a = M.stratified_bootstrap_ci(lambda rows: values[rows].mean(), strata, n_boot=200, seed=3)
    b = M.stratified_bootstrap_ci(lambda rows: values[rows].mean(), strata, n_boot=200, seed=3)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert a[1][0] <= a[0][0] <= a[2][0]


def test_bootstrap_iqm_constant_matrix():
    assert M.bootstrap_iqm_ci(np.full((3, 4), 0.7), n_boot=50) == pytest.approx((0.7, 0.7, 0.7))


def _record(seed, index, goals, true, guess, obs="0.1", status="ok"):
    k = len(goals)
    post = [0.0] * k
    if guess is not None:
        post[guess] = 1.0
    return {
        "seed": seed,
        "index": index,
        "tags": {"observability": obs, "noise": "0", "goal_count": str(k)},
        "goals": goals,
        "true_goal": goals[true],
        "true_index": true,
        "status": status,
        "guess": guess,
        "final_posterior": post if status == "ok" else None,
        "guesses": [guess, guess] if status == "ok" else [],
        "n_observations": 1,
        "latency_s": [1e-5],
        "phases": {
            "inference": {"wall_s": 0.1, "cpu_s": 0.1, "env_steps": 0, "grad_updates": None}
        },
    }


def test_compute_aggregates_groups_and_counts():
    records = [
        _record(0, 0, ["a", "b"], 0, 0),
        _record(0, 1, ["a", "b"], 1, 0),
        _record(0, 2, ["a", "b", "c"], 2, 2, obs="0.3"),
        _record(1, 0, ["a", "b"], 0, None, status="failed"),
    ]
    agg = compute_aggregates(records)
    assert agg["n_problems"] == 4 and agg["n_failed"] == 1
    assert list(agg["groups"]) == ["obs=0.1|goals=2|noise=0", "obs=0.3|goals=3|noise=0"]
    g = agg["groups"]["obs=0.1|goals=2|noise=0"]
    assert g["accuracy"]["mean"] == pytest.approx(1 / 3)
    # labels a, b: a TP1 pred2 true2 -> F1 .5 ; b TP0 -> 0
    assert g["f1"]["mean"] == pytest.approx(0.25)
    assert agg["overall"]["accuracy"]["mean"] == pytest.approx(0.5)
    assert agg["cost"]["inference"]["wall_s"] == pytest.approx(0.3 / 2 + 0.1 / 2)
    assert compute_aggregates(records) == agg  # fixed bootstrap seed


def test_a_group_a_seed_never_ran_is_left_out_of_the_iqm_not_scored_zero() -> None:
    # Seed 1 has no problem of the 30% group (a partial or merged run, or a
    # suite whose goal counts vary by seed): its cell is missing, not all wrong.
    right = [_record(s, i, ["a", "b"], i % 2, i % 2) for s in (0, 1) for i in range(2)]
    records = [*right, _record(0, 2, ["a", "b"], 0, 0, obs="0.3")]
    agg = compute_aggregates(records)
    assert agg["iqm_f1"] == {"mean": 1.0, "low": 1.0, "high": 1.0}
    x = np.array([[1.0, np.nan], [0.5, 0.5]])
    point, low, high = M.bootstrap_iqm_ci(x, n_boot=200, seed=3)
    assert point == M.iqm(x) and 0.5 <= low <= high <= 1.0


def test_basic_bootstrap_reflects_percentile_around_the_point() -> None:
    from gdgr_bench.harness.metrics import stratified_bootstrap_ci

    values = np.array([0.0, 0.0, 1.0, 1.0, 1.0, 1.0])

    def stat(rows):
        return values[rows].mean()

    seeds = np.zeros(values.size, dtype=int)
    point, p_low, p_high = stratified_bootstrap_ci(stat, seeds, n_boot=200, seed=1)
    _, b_low, b_high = stratified_bootstrap_ci(
        stat, seeds, n_boot=200, seed=1, method="basic", bounds=(0.0, 1.0)
    )
    assert np.isclose(b_low[0], max(0.0, 2 * point[0] - p_high[0]))
    assert np.isclose(b_high[0], min(1.0, 2 * point[0] - p_low[0]))
    with pytest.raises(ValueError, match="method"):
        stratified_bootstrap_ci(stat, seeds, n_boot=10, method="bca")


def _macro_prf_of_one_row(t: np.ndarray, g: np.ndarray, num_labels: int) -> list[float]:
    """The definition of :func:`M.macro_prf` written out for one row, label by label."""
    precision, recall, f1 = [], [], []
    for label in np.union1d(t, g[g >= 0]):  # the labels this row uses, in code order
        assert 0 <= label < num_labels
        true = int(np.sum(t == label))
        guessed = int(np.sum(g == label))
        tp = float(np.sum((t == label) & (g == label)))
        p = tp / guessed if guessed else 0.0
        r = tp / true if true else 0.0
        precision.append(p)
        recall.append(r)
        f1.append(2.0 * p * r / (p + r) if p + r > 0 else 0.0)
    return [float(np.mean(precision)), float(np.mean(recall)), float(np.mean(f1))]


@pytest.mark.parametrize("num_labels", [2, 9, 40, 4000])
def test_batched_macro_scores_are_each_rows_own_bit_for_bit(num_labels: int) -> None:
    # 4000 labels x 300 rows is past one pass's cells, so the batch is split.
    rng = np.random.default_rng(num_labels)
    rows, n = 300, 23
    t = rng.integers(0, num_labels, (rows, n))
    g = np.where(rng.random((rows, n)) < 0.6, t, rng.integers(-1, num_labels, (rows, n)))
    batch = M.macro_prf_codes_batch(t, g, num_labels)
    widths = {len(np.union1d(t[b], g[b][g[b] >= 0])) for b in range(rows)}
    assert len(widths) > 1 or num_labels == 2  # rows of several label counts are packed
    for b in range(rows):
        expected = _macro_prf_of_one_row(t[b], g[b], num_labels)
        assert batch[b].tolist() == expected
        assert list(M.macro_prf_codes(t[b], g[b], num_labels)) == expected
    accuracy = M.accuracy_codes_batch(t, g)
    assert accuracy.tolist() == [float(np.mean(t[b] == g[b])) for b in range(rows)]
    paired = M.paired_scores_batch(t, g, t, num_labels)
    assert np.array_equal(paired[:, 3], batch[:, 2]) and np.all(paired[:, 4] == 1.0)
    assert np.array_equal(paired[:, 5], batch[:, 2] - 1.0)
    assert np.isnan(M.macro_prf_codes_batch(t[:, :0], g[:, :0], num_labels)).all()


@pytest.mark.parametrize("cells", [None, 100])
def test_a_batched_bootstrap_draws_and_scores_as_the_per_replicate_one(cells, monkeypatch) -> None:
    if cells is not None:  # replicates (and the metrics' rows) scored a few at a time
        monkeypatch.setattr(M, "_BATCH_CELLS", cells)
    rng = np.random.default_rng(5)
    strata = rng.permutation(np.repeat([3, 1, 7], [5, 8, 3]))  # odd, unequal, unsorted
    t = rng.integers(0, 4, strata.size)
    g = np.where(rng.random(strata.size) < 0.5, t, rng.integers(-1, 4, strata.size))
    one = M.stratified_bootstrap_ci(
        lambda rows: M.paired_scores(t[rows], g[rows], t[rows], 4), strata, n_boot=300, seed=2
    )
    batched = M.stratified_bootstrap_ci(
        lambda rows: M.paired_scores_batch(t[rows], g[rows], t[rows], 4),
        strata,
        n_boot=300,
        seed=2,
        batched=True,
    )
    for a, b in zip(one, batched, strict=True):
        assert a.shape == (6,) and np.array_equal(a, b)
    # every replicate keeps each stratum's size, and the draws are seeded
    sizes = M.stratified_bootstrap_ci(
        lambda rows: np.stack([np.sum(strata[rows] == s, axis=1) for s in (1, 3, 7)], axis=1),
        strata,
        n_boot=50,
        batched=True,
    )
    assert all(np.array_equal(x, [8, 5, 3]) for x in sizes)


def test_the_batched_iqm_bootstrap_is_the_replicate_by_replicate_one() -> None:
    # The definition it replaced: one replicate at a time through iqm().
    def one_at_a_time(x: np.ndarray, n_boot: int, seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        runs, tasks = x.shape
        cols = np.arange(tasks)[None, :]
        return np.array(
            [M.iqm(x[rng.integers(0, runs, size=(runs, tasks)), cols]) for _ in range(n_boot)]
        )

    rng = np.random.default_rng(5)
    for runs, tasks in [(1, 1), (3, 4), (5, 7), (2, 33)]:
        x = rng.random((runs, tasks))
        expected = one_at_a_time(x, 200, 11)
        alpha = (1.0 - 0.95) / 2.0  # as the function spells it: not quite 0.025
        low, high = np.quantile(expected, [alpha, 1.0 - alpha])
        assert M.bootstrap_iqm_ci(x, n_boot=200, seed=11) == (M.iqm(x), low, high)  # exact
    block = rng.random((6, 9))
    block[2, 3] = np.nan  # a row that keeps fewer scores
    assert M._iqm_rows(block).tolist() == [M.iqm(row) for row in block]
