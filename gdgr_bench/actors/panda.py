"""The shipped PandaReach actor: a goal-conditioned TorchRL TanhNormal policy.

The policy reads the observer view (end-effector position and velocity, ``(6,)``)
and the goal ``(3,)``, and outputs a diagonal Gaussian ``N(loc, scale)`` over a
pre-squash action ``u``; the action is ``tanh(u)``, so it lies in ``(-1, 1)^3``
without clipping and its density is exact (see :meth:`PandaActor.log_density`).
``scale`` is a learned, state-independent parameter.

It was trained by behaviour cloning with DAgger from a proportional expert
(``scripts/train_actor_panda.py``); its weights ship in ``weights/panda.pt``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict.nn import InteractionType, TensorDictModule
from torch import nn
from torchrl.modules import ProbabilisticActor, TanhNormal

from gdgr_bench.actors import load_into, read_weights

__all__ = [
    "EXPERT_GAIN",
    "EXPERT_LOC_BOUND",
    "PandaActor",
    "PandaActorNet",
    "evaluate_actor",
    "expert_loc",
]

WEIGHTS_PATH = Path(__file__).parent / "weights" / "panda.pt"
#: Expert: ``u* = clip(EXPERT_GAIN * (goal - ee), -EXPERT_LOC_BOUND, EXPERT_LOC_BOUND)``,
#: action ``tanh(u*)``: a proportional controller with smooth saturation.
EXPERT_GAIN = 10.0
EXPERT_LOC_BOUND = 2.5
_LOC_BOUND = 3.0  # |loc| < 3 keeps tanh(u) away from float32 1.0
_FEATURE_SCALE = 10.0  # goal - ee is ~0.1 m; bring it to ~1
_LOG_STD_MIN, _LOG_STD_MAX = -5.0, 1.0
_HIDDEN = (64, 64)
# Recorded float32 actions are pulled this far inside (-1, 1) before atanh.
_ACTION_EPS = 1e-6


def expert_loc(observations: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """The expert's pre-squash action for a batch, float64 ``(N, 3)``.

    Args:
        observations: Observer views, ``(N, 6)``.
        goals: Goals, ``(N, 3)``.
    """
    delta = np.asarray(goals, np.float64) - np.asarray(observations, np.float64)[:, :3]
    return np.clip(EXPERT_GAIN * delta, -EXPERT_LOC_BOUND, EXPERT_LOC_BOUND)


class PandaActorNet(nn.Module):
    """MLP ``(observation (.., 6), goal (.., 3)) -> (loc (.., 3), scale (.., 3))``.

    Features: ``10 * (goal - ee_position)`` and the end-effector velocity.
    """

    def __init__(self, hidden: tuple[int, ...] = _HIDDEN) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = 6
        for size in hidden:
            layers += [nn.Linear(width, size), nn.Tanh()]
            width = size
        layers.append(nn.Linear(width, 3))
        self.mlp = nn.Sequential(*layers)
        self.log_std = nn.Parameter(torch.full((3,), -1.0))

    def forward(
        self, observation: torch.Tensor, goal: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Return ``(loc, scale)`` of the pre-squash Gaussian."""
        features = torch.cat(
            [_FEATURE_SCALE * (goal - observation[..., :3]), observation[..., 3:6]], dim=-1
        )
        loc = _LOC_BOUND * torch.tanh(self.mlp(features) / _LOC_BOUND)
        log_std = self.log_std.clamp(_LOG_STD_MIN, _LOG_STD_MAX)
        return loc, log_std.exp().expand_as(loc)


def build_module(net: PandaActorNet) -> ProbabilisticActor:
    """Wrap ``net`` as a TorchRL actor: keys ``observation``, ``goal`` -> ``action``."""
    params = TensorDictModule(net, in_keys=["observation", "goal"], out_keys=["loc", "scale"])
    return ProbabilisticActor(
        params,
        in_keys=["loc", "scale"],
        out_keys=["action"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        default_interaction_type=InteractionType.RANDOM,
        return_log_prob=False,
    )


class PandaActor:
    """The PandaReach actor: a TorchRL module plus a NumPy fast path on the same weights.

    Attributes:
        net: The :class:`PandaActorNet` holding the weights.
        module: The TorchRL :class:`~torchrl.modules.ProbabilisticActor`
            (TensorDict keys ``"observation"`` ``(.., 6)``, ``"goal"`` ``(.., 3)``
            -> ``"loc"``, ``"scale"``, ``"action"`` ``(.., 3)``).
    """

    def __init__(self, net: PandaActorNet) -> None:
        self.net = net.eval()
        self.module = build_module(self.net)
        # float64 copies for the fast path: a step costs microseconds, not a torch call.
        linears = [m for m in net.mlp if isinstance(m, nn.Linear)]
        self._weights = [
            (m.weight.detach().double().numpy().T.copy(), m.bias.detach().double().numpy().copy())
            for m in linears
        ]
        log_std = net.log_std.detach().double().clamp(_LOG_STD_MIN, _LOG_STD_MAX)
        self._scale = log_std.exp().numpy().copy()

    @classmethod
    def from_shipped(cls) -> PandaActor:
        """Load the weights shipped in ``gdgr_bench/actors/weights/panda.pt``."""
        return cls.from_file(WEIGHTS_PATH)

    @classmethod
    def from_file(cls, path: str | Path) -> PandaActor:
        """Load a ``PandaActorNet`` state dict (``weights_only=True``).

        Raises:
            ValueError: Naming the file, if it is missing, damaged or another
                network's (:func:`~gdgr_bench.actors.read_weights`).
        """
        net = PandaActorNet()
        load_into(net, read_weights(path), path)
        return cls(net)

    def action_distribution(
        self, observations: np.ndarray, goals: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pre-squash Gaussian of a batch: the action is ``tanh(u)``, ``u ~ N(loc, scale)``.

        Args:
            observations: Observer views, ``(N, 6)``.
            goals: Goals, ``(N, 3)``.

        Returns:
            ``(loc, scale)``, float64 arrays of shape ``(N, 3)``.
        """
        obs = np.asarray(observations, np.float64)
        goal = np.asarray(goals, np.float64)
        if obs.ndim != 2 or obs.shape[1] != 6 or goal.shape != (obs.shape[0], 3):
            raise ValueError(
                f"expected observations (N, 6) and goals (N, 3), got {obs.shape} and {goal.shape}"
            )
        hidden = np.concatenate([_FEATURE_SCALE * (goal - obs[:, :3]), obs[:, 3:6]], axis=1)
        for weight, bias in self._weights[:-1]:
            hidden = np.tanh(hidden @ weight + bias)
        weight, bias = self._weights[-1]
        loc = _LOC_BOUND * np.tanh((hidden @ weight + bias) / _LOC_BOUND)
        return loc, np.broadcast_to(self._scale, loc.shape).copy()

    def log_density(
        self, actions: np.ndarray, observations: np.ndarray, goals: np.ndarray
    ) -> np.ndarray:
        """Log-density of actions under the TanhNormal policy, float64 ``(N,)``.

        ``sum_i [log N(atanh(a_i); loc_i, scale_i) - log(1 - a_i^2)]``, the
        change of variables of ``a = tanh(u)``. Actions are first pulled
        ``1e-6`` inside ``(-1, 1)`` so that a float32 action that rounded to
        ``+-1`` (or a uniform noise action on the boundary) stays finite.

        Args:
            actions: Actions, ``(N, 3)``.
            observations: Observer views, ``(N, 6)``.
            goals: Goals, ``(N, 3)``.
        """
        loc, scale = self.action_distribution(observations, goals)
        a = np.clip(np.asarray(actions, np.float64), -1.0 + _ACTION_EPS, 1.0 - _ACTION_EPS)
        u = np.arctanh(a)
        z = (u - loc) / scale
        log_normal = -0.5 * z**2 - np.log(scale) - 0.5 * np.log(2.0 * np.pi)
        return np.sum(log_normal - np.log1p(-(a**2)), axis=1)


def evaluate_actor(
    domain: Any, n_goals: int = 100, seed: int = 0, noise: float = 0.0
) -> dict[str, float]:
    """Roll the shipped actor out toward ``n_goals`` random goals of ``domain``.

    Args:
        domain: A :class:`~gdgr_bench.domains.panda.PandaReachDomain`.
        n_goals: Number of goals, drawn with ``numpy.random.default_rng(seed)``.
        seed: Seed of the goals; episode ``i`` uses seed ``seed * 100_000 + i``.
        noise: Action noise of the rollouts.

    Returns:
        ``success_rate``, ``mean_length``, ``mean_length_success``, ``n_goals``,
        ``noise``, ``seconds``, ``seconds_per_episode``, ``steps_per_second``.
    """
    rng = np.random.default_rng(seed)
    goals = [domain.sample_goal(rng) for _ in range(n_goals)]
    start = time.perf_counter()
    trajectories = [
        domain.generate_trajectory(goal, noise=noise, seed=seed * 100_000 + i)
        for i, goal in enumerate(goals)
    ]
    seconds = time.perf_counter() - start
    lengths = np.array([len(t) for t in trajectories], dtype=np.float64)
    success = np.array([t.success for t in trajectories])
    return {
        "success_rate": float(success.mean()),
        "mean_length": float(lengths.mean()),
        "mean_length_success": float(lengths[success].mean()) if success.any() else float("nan"),
        "n_goals": float(n_goals),
        "noise": float(noise),
        "seconds": seconds,
        "seconds_per_episode": seconds / n_goals,
        "steps_per_second": float(lengths.sum() / seconds),
    }
