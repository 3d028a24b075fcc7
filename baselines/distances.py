"""The recognition distances of the AURA paper, shared by every deep-RL recognizer.

DRACO, GC-AURA and Meta-AURA score a candidate goal ``g`` by a distance between
the observed steps ``O = ((s_1, a_1), ..., (s_N, a_N))`` and the goal's policy
``pi_g``, then turn the distances of all candidates into a posterior. This module
is the one implementation of those three pieces:

* :func:`kl_divergence` -- discrete actions (the paper's ``D_KL(pi_g || pi_O)``);
* :func:`wasserstein_l1` -- continuous actions (the paper's
  ``W(O, pi) = E_{(s,a) in O} ||a - a~||_1``, ``a~ ~ pi(s)``), computed for the
  policy's real distribution, never as ``||a - mean||_1``;
* :func:`posterior_from_distances` -- ``softmax(-d / T)``.

Both distances default to **averages over the observed steps**
(``reduction="mean"``, as in the DRACO / GRAQL reference code), so one
temperature serves any number of observations; ``reduction="sum"`` gives the
paper's literal sum over ``i``. DRACO, GC-AURA and Meta-AURA average; the
package's GRAQL sums (see its module docstring), so its posterior sharpens as
observations accumulate.

All functions are pure, take NumPy arrays or torch tensors, and compute in
float64.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
import torch

__all__ = [
    "pseudo_policy",
    "kl_divergence",
    "gaussian_expected_l1",
    "wasserstein_l1",
    "posterior_from_distances",
]

Reduction = Literal["mean", "sum"]


def _to_numpy(x: Any, name: str) -> np.ndarray:
    if torch.is_tensor(x):
        x = x.detach().cpu().numpy()
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} is not numeric: {exc}") from None


def _reduce(per_step: np.ndarray, reduction: Reduction) -> float:
    if reduction == "mean":
        return float(per_step.mean())
    if reduction == "sum":
        return float(per_step.sum())
    raise ValueError(f"unknown reduction {reduction!r}: expected 'mean' or 'sum'")


# ---------------------------------------------------------------- discrete: KL
def pseudo_policy(observed_actions: Any, num_actions: int, smoothing: float) -> np.ndarray:
    """The smoothed one-hot pseudo-policy ``pi_O`` of the observed actions.

    ``pi_O(a | s_i) = (1 - smoothing) * [a == a_i] + smoothing / A``: every row is
    a proper distribution and no action has zero probability when
    ``smoothing > 0``.

    Args:
        observed_actions: Integer actions ``a_i``, shape ``(N,)``, in ``range(A)``.
        num_actions: ``A``.
        smoothing: Mass spread uniformly over all actions, in ``(0, 1]``.

    Returns:
        Array of shape ``(N, A)``.

    Raises:
        ValueError: On an action outside ``range(A)`` or a smoothing outside ``(0, 1]``.
    """
    if not 0.0 < smoothing <= 1.0:
        raise ValueError(f"smoothing must be in (0, 1], got {smoothing}")
    actions = np.asarray(
        observed_actions.detach().cpu().numpy()
        if torch.is_tensor(observed_actions)
        else observed_actions
    ).reshape(-1)
    if actions.size and not np.all(np.equal(np.mod(actions, 1), 0)):
        raise ValueError(f"observed actions must be integers, got {actions[:5]}")
    actions = actions.astype(np.int64)
    if actions.size and (actions.min() < 0 or actions.max() >= num_actions):
        raise ValueError(
            f"observed actions must lie in range({num_actions}), got "
            f"min {actions.min()} max {actions.max()}"
        )
    q = np.full((actions.size, num_actions), smoothing / num_actions, dtype=np.float64)
    q[np.arange(actions.size), actions] += 1.0 - smoothing
    return q


def kl_divergence(
    policy_probs: Any,
    observed_actions: Any,
    smoothing: float = 1e-3,
    *,
    reduction: Reduction = "mean",
    direction: Literal["policy_to_observed", "observed_to_policy"] = "policy_to_observed",
) -> float:
    """KL distance between a goal's softmax policy and the observed actions.

    Implements, with ``p_i = pi_g(. | s_i)`` (row ``i`` of ``policy_probs``) and
    ``q_i = pi_O(. | s_i)`` from :func:`pseudo_policy`::

        d_i = sum_a p_i(a) * log(p_i(a) / q_i(a))          (direction="policy_to_observed")
        D   = mean_i d_i   (reduction="mean")   or   sum_i d_i   (reduction="sum")

    This is the paper's ``D_KL(pi_g || pi_O)``; the paper writes its summand at the
    observed action only (``pi_g(a_i|s_i) log(pi_g(a_i|s_i) / pi_O(a_i|s_i))``),
    which is not a divergence (``p log(p/c)`` is smallest at ``p = c/e``, so a
    policy giving the observed action probability 0.37 would beat one giving it
    1.0); the sum over the whole action set written here is the KL divergence the
    paper names, is >= 0, and is 0 exactly when ``pi_g`` equals ``pi_O``. Terms
    with ``p_i(a) = 0`` contribute 0. ``direction="observed_to_policy"`` gives
    ``KL(pi_O || pi_g)`` instead (DRACO / GRAQL reference code; it is, up to a
    constant, the negative log-likelihood of the observed actions, and is
    ``inf`` where the policy gives any action probability 0: the smoothed
    pseudo-policy has mass on every action, observed or not).

    Args:
        policy_probs: ``pi_g(a | s_i)``, shape ``(N, A)``; rows sum to 1.
        observed_actions: Observed actions ``a_i``, integers, shape ``(N,)``.
        smoothing: Pseudo-policy smoothing, in ``(0, 1]``.
        reduction: ``"mean"`` (default) or ``"sum"`` over the ``N`` steps.
        direction: Which KL (see above).

    Returns:
        The distance (>= 0).

    Raises:
        ValueError: On mismatched shapes, empty input, probabilities that are
            negative or whose rows do not sum to 1 (within 1e-4), or bad actions.
    """
    p = _to_numpy(policy_probs, "policy_probs")
    if p.ndim != 2 or p.shape[0] == 0 or p.shape[1] == 0:
        raise ValueError(f"policy_probs must have shape (N, A) with N, A >= 1, got {p.shape}")
    if not np.all(np.isfinite(p)) or np.any(p < 0):
        raise ValueError("policy_probs holds negative, NaN or inf values")
    if not np.allclose(p.sum(axis=1), 1.0, atol=1e-4):
        raise ValueError("policy_probs rows must sum to 1")
    q = pseudo_policy(observed_actions, p.shape[1], smoothing)
    if q.shape[0] != p.shape[0]:
        raise ValueError(f"{q.shape[0]} observed actions for {p.shape[0]} policy rows")
    if direction == "policy_to_observed":
        with np.errstate(divide="ignore", invalid="ignore"):
            terms = np.where(p > 0, p * (np.log(p) - np.log(q)), 0.0)
    elif direction == "observed_to_policy":
        with np.errstate(divide="ignore"):
            terms = q * (np.log(q) - np.log(p))
    else:
        raise ValueError(
            f"unknown direction {direction!r}: expected 'policy_to_observed' or "
            "'observed_to_policy'"
        )
    return _reduce(terms.sum(axis=1), reduction)


# ------------------------------------------------------- continuous: Wasserstein
def _ndtr(z: np.ndarray) -> np.ndarray:
    """Standard normal CDF (``+-inf`` handled)."""
    return torch.special.ndtr(torch.from_numpy(z)).numpy()


def _pdf(z: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)


def gaussian_expected_l1(
    actions: Any,
    mean: Any,
    std: Any,
    low: Any = None,
    high: Any = None,
) -> np.ndarray:
    """``E |a - Y|`` per dimension, ``Y = clip(X, low, high)``, ``X ~ N(mean, std^2)``.

    Without bounds this is the folded-normal mean
    ``s*sqrt(2/pi)*exp(-(a-mu)^2/(2 s^2)) + (a-mu)*(1 - 2*Phi(-(a-mu)/s))``.
    With bounds ``[l, h]`` the clipped mass sits on the bounds:
    ``E|a - Y| = |a-l| P(X<l) + |a-h| P(X>h) + int_l^h |a-x| dN(x)``; the last term
    splits at ``c = clip(a, l, h)`` and is evaluated with the partial moments
    ``F(x) = Phi(z)``, ``G(x) = int_{-inf}^x t dN = mu Phi(z) - s phi(z)``,
    ``z = (x - mu)/s``. ``std = 0`` gives ``|a - clip(mean)|``.

    Args:
        actions: Observed actions, shape ``(N, d)``.
        mean: Gaussian means, shape ``(N, d)`` (or broadcastable).
        std: Gaussian stds (>= 0), broadcastable to ``(N, d)``.
        low: Lower clip bounds, broadcastable to ``(N, d)``; ``None``: ``-inf``.
        high: Upper clip bounds; ``None``: ``+inf``.

    Returns:
        Array of shape ``(N, d)``.
    """
    a = _to_numpy(actions, "actions")
    mu = _to_numpy(mean, "mean")
    s = _to_numpy(std, "std")
    lo = np.full(1, -np.inf) if low is None else _to_numpy(low, "low")
    hi = np.full(1, np.inf) if high is None else _to_numpy(high, "high")
    a, mu, s, lo, hi = np.broadcast_arrays(a, mu, s, lo, hi)
    if np.any(s < 0) or not np.all(np.isfinite(s)):
        raise ValueError("std must be finite and >= 0")
    if np.any(lo > hi):
        raise ValueError("low must be <= high")
    safe_s = np.where(s > 0, s, 1.0)

    def z(x: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return (x - mu) / safe_s

    def cdf(x: np.ndarray) -> np.ndarray:
        return _ndtr(z(x))

    def partial_mean(x: np.ndarray) -> np.ndarray:
        # G(x) = E[X; X <= x]; mu*Phi - s*phi, with the 0*inf at x = +-inf removed.
        zx = z(x)
        phi = np.where(np.isfinite(zx), _pdf(np.where(np.isfinite(zx), zx, 0.0)), 0.0)
        return mu * _ndtr(zx) - safe_s * phi

    c = np.clip(a, lo, hi)
    f_lo, f_c, f_hi = cdf(lo), cdf(c), cdf(hi)
    g_lo, g_c, g_hi = partial_mean(lo), partial_mean(c), partial_mean(hi)
    inside = a * (f_c - f_lo) - (g_c - g_lo) + (g_hi - g_c) - a * (f_hi - f_c)
    with np.errstate(invalid="ignore"):
        below = np.where(f_lo > 0, np.abs(a - lo) * f_lo, 0.0)
        above = np.where(f_hi < 1, np.abs(a - hi) * (1.0 - f_hi), 0.0)
    result = below + above + inside
    degenerate = np.abs(a - np.clip(mu, lo, hi))
    # Rounding can leave -1e-17 for a == mu, tiny s.
    return np.where(s > 0, np.maximum(result, 0.0), degenerate)


def wasserstein_l1(
    observed_actions: Any,
    *,
    mean: Any = None,
    std: Any = None,
    low: Any = None,
    high: Any = None,
    sampler: Callable[[int, torch.Generator], Any] | None = None,
    num_samples: int = 1000,
    seed: int = 0,
    reduction: Reduction = "mean",
) -> float:
    """The paper's ``W(O, pi) = E_{(s,a) in O} ||a - a~||_1``, ``a~ ~ pi(s)``.

    Give either the policy's diagonal Gaussian (``mean``, ``std``, and the clip
    bounds ``low`` / ``high`` when executed actions are clipped, as with
    :class:`gdgr_bench.baselines.trpo.TRPO`) -- evaluated **in closed form** by
    :func:`gaussian_expected_l1`, summed over the action dimensions -- or a
    ``sampler`` for any other distribution (tanh-squashed, mixtures), evaluated
    by Monte-Carlo with ``num_samples`` draws from a generator seeded with
    ``seed`` (deterministic). Per step ``d_i = E ||a_i - a~_i||_1``; the result
    is ``mean_i d_i`` (or ``sum_i d_i``).

    Note this is *not* ``||a - mean||_1``: for ``std > 0`` the expected distance
    to a sample is larger (e.g. ``std * sqrt(2/pi)`` per dimension at ``a = mean``).

    Args:
        observed_actions: Observed actions ``a_i``, shape ``(N, d)`` (or ``(N,)``
            for ``d = 1``).
        mean: Policy means at the observed states, shape ``(N, d)``.
        std: Policy stds, broadcastable to ``(N, d)``.
        low: Clip lower bounds, broadcastable to ``(N, d)`` (``None``: unclipped).
        high: Clip upper bounds (``None``: unclipped).
        sampler: ``(num_samples, generator) -> samples`` of shape
            ``(num_samples, N, d)``; used when ``mean`` is ``None``.
        num_samples: Monte-Carlo draws (sampler only).
        seed: Seed of the Monte-Carlo generator.
        reduction: ``"mean"`` (default) or ``"sum"`` over the ``N`` steps.

    Returns:
        The distance (>= 0).

    Raises:
        ValueError: If neither or both of ``mean`` and ``sampler`` are given, or
            on mismatched shapes.
    """
    a = _to_numpy(observed_actions, "observed_actions")
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] == 0:
        raise ValueError(f"observed_actions must have shape (N, d) with N >= 1, got {a.shape}")
    if (mean is None) == (sampler is None):
        raise ValueError("give exactly one of mean/std (Gaussian) or sampler (Monte-Carlo)")
    if mean is not None:
        if std is None:
            raise ValueError("std is required with mean")
        mu = _to_numpy(mean, "mean")
        if mu.ndim == 1:
            mu = mu[:, None]
        if mu.shape != a.shape:
            raise ValueError(f"mean has shape {mu.shape}, expected {a.shape}")
        per_step = gaussian_expected_l1(a, mu, std, low, high).sum(axis=1)
        return _reduce(per_step, reduction)
    if num_samples < 1:
        raise ValueError(f"num_samples must be >= 1, got {num_samples}")
    assert sampler is not None
    generator = torch.Generator().manual_seed(seed)
    samples = _to_numpy(sampler(num_samples, generator), "sampler output")
    if samples.ndim == 2 and a.shape[1] == 1:
        samples = samples[..., None]
    if samples.shape != (num_samples, *a.shape):
        raise ValueError(
            f"sampler returned shape {samples.shape}, expected {(num_samples, *a.shape)}"
        )
    per_step = np.abs(samples - a[None]).sum(axis=2).mean(axis=0)
    return _reduce(per_step, reduction)


# -------------------------------------------------------------------- posterior
def posterior_from_distances(distances: Any, temperature: float = 1.0) -> np.ndarray:
    """Turn per-goal distances into a posterior: ``softmax(-d / T)``.

    The temperature ``T`` (> 0) is in the distances' units: a goal whose distance
    exceeds another's by ``T`` is ``e`` times less probable. Small ``T``
    approaches argmin (ties share the mass); large ``T`` approaches uniform.
    ``inf`` distances get probability 0 (all ``inf``: uniform).

    Args:
        distances: Shape ``(G,)``, finite or ``+inf``, not NaN.
        temperature: ``T`` > 0.

    Returns:
        Probabilities of shape ``(G,)`` summing to 1.

    Raises:
        ValueError: On an empty or non-1-D input, NaN or ``-inf``, or ``T <= 0``.
    """
    d = _to_numpy(distances, "distances")
    if d.ndim != 1 or d.size == 0:
        raise ValueError(f"distances must have shape (G,) with G >= 1, got {d.shape}")
    if not math.isfinite(temperature) or temperature <= 0:
        raise ValueError(f"temperature must be finite and > 0, got {temperature}")
    if np.any(np.isnan(d)) or np.any(d == -np.inf):
        raise ValueError(f"distances hold NaN or -inf: {d.tolist()}")
    finite = np.isfinite(d)
    if not finite.any():
        return np.full(d.size, 1.0 / d.size)
    logits = np.where(finite, -d / temperature, -np.inf)
    logits = logits - logits[finite].max()
    w = np.where(finite, np.exp(logits), 0.0)
    return w / w.sum()
