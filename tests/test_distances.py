"""Tests of the shared recognition distances (baselines/distances.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

try:
    from gdgr_bench.baselines.distances import (
        gaussian_expected_l1,
        kl_divergence,
        posterior_from_distances,
        pseudo_policy,
        wasserstein_l1,
    )
except ModuleNotFoundError:  # not pip-installed: run with PYTHONPATH=<repo root>
    from baselines.distances import (
        gaussian_expected_l1,
        kl_divergence,
        posterior_from_distances,
        pseudo_policy,
        wasserstein_l1,
    )


# ------------------------------------------------------------------------- KL
def test_pseudo_policy_rows():
    q = pseudo_policy([0, 2], num_actions=3, smoothing=0.3)
    np.testing.assert_allclose(q, [[0.8, 0.1, 0.1], [0.1, 0.1, 0.8]])
    np.testing.assert_allclose(q.sum(axis=1), 1.0)


def test_kl_hand_computed_single_step():
    p = np.array([[0.5, 0.5]])
    # smoothing 0.2, A=2: q = [0.9, 0.1] for observed action 0.
    expected = 0.5 * math.log(0.5 / 0.9) + 0.5 * math.log(0.5 / 0.1)
    assert kl_divergence(p, [0], smoothing=0.2) == pytest.approx(expected, abs=1e-12)
    # Reverse direction: KL(q || p).
    rev = 0.9 * math.log(0.9 / 0.5) + 0.1 * math.log(0.1 / 0.5)
    assert kl_divergence(p, [0], 0.2, direction="observed_to_policy") == pytest.approx(rev)


def test_kl_mean_and_sum_and_zero_terms():
    p = np.array([[1.0, 0.0, 0.0], [0.2, 0.3, 0.5]])
    a = [0, 2]
    s = 0.3  # q rows: [0.8, .1, .1] and [.1, .1, .8]
    d0 = 1.0 * math.log(1.0 / 0.8)  # zero-probability terms contribute 0
    d1 = 0.2 * math.log(0.2 / 0.1) + 0.3 * math.log(0.3 / 0.1) + 0.5 * math.log(0.5 / 0.8)
    assert kl_divergence(p, a, s) == pytest.approx((d0 + d1) / 2)
    assert kl_divergence(p, a, s, reduction="sum") == pytest.approx(d0 + d1)
    assert math.isinf(kl_divergence(p, [1, 2], s, direction="observed_to_policy"))


def test_kl_zero_iff_policy_matches_pseudo_policy_and_ranks_goals():
    q = pseudo_policy([1, 0, 1], 3, 0.1)
    assert kl_divergence(q, [1, 0, 1], 0.1) == pytest.approx(0.0, abs=1e-12)
    a = [1, 1, 1]
    confident = np.tile([0.02, 0.96, 0.02], (3, 1))
    middling = np.tile([0.315, 0.37, 0.315], (3, 1))
    wrong = np.tile([0.96, 0.02, 0.02], (3, 1))
    d = [kl_divergence(x, a, 0.05) for x in (confident, middling, wrong)]
    assert d[0] < d[1] < d[2]
    # The literal paper summand p(a_i) log(p(a_i)/q(a_i)) would rank "middling" first.
    c = 1 - 0.05 + 0.05 / 3
    literal = [x[0, 1] * math.log(x[0, 1] / c) for x in (confident, middling)]
    assert literal[1] < literal[0]


def test_kl_accepts_torch_and_rejects_bad_input():
    p = torch.softmax(torch.randn(4, 3, generator=torch.Generator().manual_seed(0)), -1)
    val = kl_divergence(p, torch.tensor([0, 1, 2, 0]), 0.01)
    assert val == pytest.approx(kl_divergence(p.numpy(), [0, 1, 2, 0], 0.01))
    with pytest.raises(ValueError, match="range"):
        kl_divergence(p, [0, 1, 2, 3], 0.01)
    with pytest.raises(ValueError, match="observed actions for"):
        kl_divergence(p, [0, 1], 0.01)
    with pytest.raises(ValueError, match="sum to 1"):
        kl_divergence(p * 2, [0, 1, 2, 0], 0.01)
    with pytest.raises(ValueError, match="smoothing"):
        kl_divergence(p, [0, 1, 2, 0], 0.0)


# ---------------------------------------------------------------- Wasserstein
def _mc_expected_l1(a, mu, s, low=None, high=None, n=400_000, seed=0):
    g = np.random.default_rng(seed)
    x = mu + s * g.standard_normal((n, *np.shape(mu)))
    if low is not None:
        x = np.clip(x, low, high)
    return np.abs(a - x).mean(axis=0)


def test_gaussian_closed_form_matches_monte_carlo():
    a = np.array([[0.3, -1.0], [2.0, 0.0], [0.0, 0.0]])
    mu = np.array([[0.0, -0.5], [0.5, 1.0], [0.0, 0.0]])
    s = np.array([[1.0, 0.2], [0.7, 2.0], [0.5, 1e-3]])
    closed = gaussian_expected_l1(a, mu, s)
    np.testing.assert_allclose(closed, _mc_expected_l1(a, mu, s), atol=6e-3)
    # Folded-normal formula, written out.
    z = (a - mu) / s
    phi = np.exp(-0.5 * z**2) / math.sqrt(2 * math.pi)
    big_phi = 0.5 * (1 + np.vectorize(math.erf)(-z / math.sqrt(2)))
    np.testing.assert_allclose(closed, s * 2 * phi + (a - mu) * (1 - 2 * big_phi), rtol=1e-10)


def test_clipped_gaussian_matches_monte_carlo():
    a = np.array([[0.9, -1.0], [0.0, 1.0], [-0.2, 0.5]])
    mu = np.array([[1.5, -0.3], [0.0, 0.0], [-2.0, 3.0]])
    s = np.array([[1.0, 1.0], [2.0, 0.1], [1.5, 1.0]])
    closed = gaussian_expected_l1(a, mu, s, low=-1.0, high=1.0)
    np.testing.assert_allclose(closed, _mc_expected_l1(a, mu, s, -1.0, 1.0), atol=6e-3)
    # Unclipped differs noticeably where mass is clipped.
    assert np.abs(closed - gaussian_expected_l1(a, mu, s)).max() > 0.2


def test_wasserstein_is_not_abs_mean_difference():
    a = np.array([[0.1, -0.2]])
    mu = np.array([[0.1, -0.2]])
    std = np.array([0.5, 0.3])
    w = wasserstein_l1(a, mean=mu, std=std)
    assert np.abs(a - mu).sum() == 0.0
    assert w == pytest.approx((0.5 + 0.3) * math.sqrt(2 / math.pi))
    # Off the mean too: strictly above |a - mean| for std > 0.
    a2 = a + 0.4
    assert wasserstein_l1(a2, mean=mu, std=std) > np.abs(a2 - mu).sum() + 1e-3
    # std = 0 reduces to |a - mean|.
    assert wasserstein_l1(a2, mean=mu, std=0.0) == pytest.approx(np.abs(a2 - mu).sum())


def test_wasserstein_sampler_matches_closed_form_and_is_deterministic():
    a = np.array([[0.5, -0.5], [0.0, 0.9], [-0.7, 0.2]])
    mu = np.array([[0.2, 0.1], [-0.4, 0.8], [0.0, 0.0]])
    std = np.array([0.6, 0.4])

    def sampler(n, generator):
        eps = torch.randn((n, *mu.shape), generator=generator, dtype=torch.float64)
        return torch.clamp(torch.from_numpy(mu) + torch.from_numpy(std) * eps, -1, 1)

    mc = wasserstein_l1(a, sampler=sampler, num_samples=200_000, seed=3)
    closed = wasserstein_l1(a, mean=mu, std=std, low=-1.0, high=1.0)
    assert mc == pytest.approx(closed, abs=5e-3)
    assert mc == wasserstein_l1(a, sampler=sampler, num_samples=200_000, seed=3)
    total = wasserstein_l1(a, mean=mu, std=std, low=-1.0, high=1.0, reduction="sum")
    assert total == pytest.approx(3 * closed)


def test_wasserstein_bad_input():
    with pytest.raises(ValueError, match="exactly one"):
        wasserstein_l1(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="shape"):
        wasserstein_l1(np.zeros((2, 2)), mean=np.zeros((3, 2)), std=1.0)
    with pytest.raises(ValueError, match="std"):
        wasserstein_l1(np.zeros((2, 2)), mean=np.zeros((2, 2)), std=-1.0)


# ------------------------------------------------------------------ posterior
def test_posterior_from_distances():
    p = posterior_from_distances([1.0, 2.0, 3.0], temperature=1.0)
    e = np.exp([-1.0, -2.0, -3.0])
    np.testing.assert_allclose(p, e / e.sum())
    assert p.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(posterior_from_distances([5.0, 5.0]), [0.5, 0.5])
    sharp = posterior_from_distances([1.0, 1.1], temperature=1e-4)
    assert sharp[0] > 0.999
    np.testing.assert_allclose(posterior_from_distances([1.0, np.inf]), [1.0, 0.0])
    np.testing.assert_allclose(posterior_from_distances([np.inf, np.inf]), [0.5, 0.5])
    # Large distances do not underflow to NaN.
    np.testing.assert_allclose(posterior_from_distances([1e6, 1e6 + 1]).sum(), 1.0)
    with pytest.raises(ValueError, match="temperature"):
        posterior_from_distances([1.0], temperature=0.0)
    with pytest.raises(ValueError, match="NaN"):
        posterior_from_distances([np.nan, 1.0])
