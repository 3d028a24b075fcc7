"""The shipped PointMaze actor: a goal-conditioned TorchRL TanhNormal policy.

The actor is map-agnostic. :meth:`gdgr_bench.domains.pointmaze.MazePlanner.features`
turns an observer-view observation ``(x, y, vx, vy)``, the goal cell and the maze
layout into 8 features (the next two cell centres on the shortest path and the goal,
relative to the ball, plus the velocity); a small MLP maps them to the mean of a
pre-tanh Gaussian whose standard deviation is one learned, state-independent
parameter per action dimension. Actions are ``tanh(u)``, ``u ~ N(loc, scale)``.

The weights (``weights/pointmaze.pt``) come from ``scripts/train_actor_pointmaze.py``:
behaviour cloning of :func:`expert_action`, a velocity-tracking controller along the
planner's path, with DAgger rounds on the states the clone visits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import ProbabilisticActor, TanhNormal

from gdgr_bench.actors import load_into, load_weights, read_weights
from gdgr_bench.core import Goal

if TYPE_CHECKING:
    from gdgr_bench.domains.pointmaze import PointMazeDomain

__all__ = [
    "ACTION_EPS",
    "NUM_FEATURES",
    "PointMazeActor",
    "PointMazePolicyNet",
    "evaluate_actor",
    "expert_action",
]

#: Number of planner features the actor reads.
NUM_FEATURES = 8
#: Actor actions are kept within ``[-1 + ACTION_EPS, 1 - ACTION_EPS]`` so that float32
#: recording never rounds them onto the boundary, where the TanhNormal density is 0.
ACTION_EPS = 1e-6
#: Bound on the pre-tanh mean: tanh(3) = 0.995, near full force, while keeping
#: ``atanh`` of recorded float32 actions accurate.
LOC_BOUND = 3.0
#: Smallest standard deviation (pre-tanh) the learned scale can take.
MIN_SCALE = 0.05
HIDDEN = 64
#: Top speed (m/s) of the expert; gymnasium-robotics clips the ball's speed at 5.
EXPERT_TOP_SPEED = 4.5

WEIGHTS_PATH = Path(__file__).parent / "weights" / "pointmaze.pt"


# --------------------------------------------------------------------- expert
def expert_action(features: np.ndarray, cruise_speed: float | None = None) -> np.ndarray:
    """The controller the actor imitates, a function of the planner features alone.

    It tracks a desired velocity pointing at the next waypoint, bent toward the one
    after as the ball nears the first (to round corners), with a speed that grows
    with the remaining straight run.

    Args:
        features: ``(N, 8)`` from ``MazePlanner.features``.
        cruise_speed: A constant desired speed (m/s) instead of the actor's
            profile (``None``); ``benchmarks/distance_ceiling.py`` uses it for a
            controller on the same path at another speed.

    Returns:
        ``(N, 2)`` force in ``[-1, 1]``.
    """
    f = np.asarray(features, dtype=np.float64).reshape(-1, NUM_FEATURES)
    w1, w2, vel = f[:, 0:2], f[:, 2:4], f[:, 4:6] * 2.0
    d1 = np.linalg.norm(w1, axis=1, keepdims=True)
    blend = np.clip(1.0 - d1, 0.0, 1.0) * 0.6
    aim = w1 + blend * (w2 - w1)
    aim_norm = np.maximum(np.linalg.norm(aim, axis=1, keepdims=True), 1e-6)
    run = d1 + np.linalg.norm(w2 - w1, axis=1, keepdims=True)
    if cruise_speed is None:
        speed = np.minimum(EXPERT_TOP_SPEED, 1.0 + 2.0 * run)
    else:
        speed = np.full_like(run, float(cruise_speed))
    v_des = aim / aim_norm * speed
    return np.clip(1.5 * (v_des - vel), -1.0, 1.0)


# ---------------------------------------------------------------------- model
class PointMazePolicyNet(nn.Module):
    """Features ``(..., 8)`` -> ``(loc, scale)``, each ``(..., 2)`` (pre-tanh)."""

    def __init__(self, hidden: int = HIDDEN) -> None:
        super().__init__()
        self.mlp = nn.Sequential(
            nn.Linear(NUM_FEATURES, hidden),
            nn.Tanh(),
            nn.Linear(hidden, hidden),
            nn.Tanh(),
            nn.Linear(hidden, 2),
        )
        # State-independent: one parameter per action dimension.
        self.scale_param = nn.Parameter(torch.full((2,), -1.0))

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Return the pre-tanh mean and standard deviation."""
        loc = LOC_BOUND * torch.tanh(self.mlp(features) / LOC_BOUND)
        scale = MIN_SCALE + nn.functional.softplus(self.scale_param)
        return loc, scale.expand_as(loc)


def _build_module(net: PointMazePolicyNet) -> ProbabilisticActor:
    return ProbabilisticActor(
        TensorDictModule(net, in_keys=["features"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        out_keys=["action"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0, "tanh_loc": False},
        return_log_prob=True,
    )


class PointMazeActor:
    """The PointMaze actor: a TorchRL ``ProbabilisticActor`` plus a numpy fast path.

    ``module`` reads ``"features"`` (``(..., 8)``, see ``MazePlanner.features``) from a
    TensorDict and writes ``"loc"``, ``"scale"``, ``"action"`` and
    ``"action_log_prob"``. The numpy methods use the same weights.

    Args:
        net: The policy network (fresh, untrained weights if None).
    """

    _shipped: PointMazeActor | None = None

    def __init__(self, net: PointMazePolicyNet | None = None) -> None:
        self.net = net if net is not None else PointMazePolicyNet()
        self.module = _build_module(self.net)
        self.refresh()

    @classmethod
    def from_shipped(cls, path: str | Path | None = None) -> PointMazeActor:
        """Load the shipped weights (or a file at ``path``; ``weights_only=True``)."""
        net = PointMazePolicyNet()
        state = load_weights("pointmaze") if path is None else read_weights(path)
        load_into(net, state, WEIGHTS_PATH if path is None else path)
        return cls(net)

    @classmethod
    def shipped(cls) -> PointMazeActor:
        """The shipped actor, loaded once per process (the domains' rollouts use it)."""
        if cls._shipped is None:
            cls._shipped = cls.from_shipped()
        return cls._shipped

    def refresh(self) -> None:
        """Copy the network's weights into the numpy fast path (after training)."""
        with torch.no_grad():
            layers = [m for m in self.net.mlp if isinstance(m, nn.Linear)]
            self._weights = [
                (m.weight.detach().double().numpy().T.copy(), m.bias.detach().double().numpy())
                for m in layers
            ]
            scale = MIN_SCALE + nn.functional.softplus(self.net.scale_param.detach().double())
            self._scale = scale.numpy().copy()

    # ----------------------------------------------------------- fast path
    @staticmethod
    def features(domain: PointMazeDomain, observations: np.ndarray, goal: Goal) -> np.ndarray:
        """Planner features ``(N, 8)`` of observations ``(N, 4)`` toward ``goal``."""
        return domain.planner.features(observations, (int(goal.coords[0]), int(goal.coords[1])))

    def distribution_from_features(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pre-tanh ``(mean, std)``, each ``(N, 2)`` float64, from features ``(N, 8)``."""
        h = np.asarray(features, dtype=np.float64)
        (w0, b0), (w1, b1), (w2, b2) = self._weights
        h = np.tanh(h @ w0 + b0)
        h = np.tanh(h @ w1 + b1)
        loc = LOC_BOUND * np.tanh((h @ w2 + b2) / LOC_BOUND)
        return loc, np.broadcast_to(self._scale, loc.shape).copy()

    def action_distribution(
        self, domain: PointMazeDomain, observations: np.ndarray, goal: Goal
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pre-tanh Gaussian ``(mean (N, 2), std (N, 2))`` for observations ``(N, 4)``.

        The action is ``tanh(u)`` with ``u ~ N(mean, std)``.
        """
        return self.distribution_from_features(self.features(domain, observations, goal))

    @staticmethod
    def squash(u: np.ndarray) -> np.ndarray:
        """Action ``tanh(u)`` as float32, kept inside ``(-1, 1)`` by :data:`ACTION_EPS`."""
        return np.clip(np.tanh(u), -1.0 + ACTION_EPS, 1.0 - ACTION_EPS).astype(np.float32)

    def log_prob(
        self, domain: PointMazeDomain, observations: np.ndarray, goal: Goal, actions: np.ndarray
    ) -> np.ndarray:
        """TanhNormal log-density ``(N,)`` of actions ``(N, 2)`` at observations ``(N, 4)``.

        ``log N(atanh(a); mean, std) - log(1 - a^2)`` summed over both dimensions;
        actions on or beyond the boundary get ``-inf``.
        """
        a = np.asarray(actions, dtype=np.float64).reshape(-1, 2)
        mean, std = self.action_distribution(domain, observations, goal)
        inside = np.all(np.abs(a) < 1.0, axis=1)
        a_safe = np.where(np.abs(a) < 1.0, a, 0.0)
        u = np.arctanh(a_safe)
        z = (u - mean) / std
        lp = -0.5 * z**2 - np.log(std) - 0.5 * math.log(2 * math.pi) - np.log1p(-(a_safe**2))
        return np.where(inside, lp.sum(axis=1), -np.inf)

    def act(
        self,
        domain: PointMazeDomain,
        observation: np.ndarray,
        goal: Goal,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """One action ``(2,)`` float32: a sample, or ``tanh(mean)`` when ``rng`` is None."""
        mean, std = self.action_distribution(domain, np.asarray(observation)[None], goal)
        u = mean[0] if rng is None else mean[0] + std[0] * rng.standard_normal(2)
        return self.squash(u)


# ---------------------------------------------------------------- evaluation
def evaluate_actor(
    domain: PointMazeDomain,
    seeds: Sequence[int] = (0,),
    goals: Sequence[Goal | str] | None = None,
    noise: float = 0.0,
) -> dict[str, Any]:
    """Success rate and episode lengths of the shipped actor in ``domain``.

    Args:
        domain: The maze.
        seeds: One rollout per goal and seed.
        goals: Goals to try (default: every goal of the domain).
        noise: Action noise of the rollouts.

    Returns:
        ``{"success_rate", "episodes", "mean_length", "per_goal": {name: {"success_rate",
        "mean_length"}}, "seconds_per_episode"}``; lengths count successful episodes.
    """
    chosen = domain.all_goals() if goals is None else [domain.validate_goal(g) for g in goals]
    per_goal: dict[str, dict[str, float]] = {}
    successes, lengths, episodes = 0, [], 0
    start = time.perf_counter()
    for goal in chosen:
        ok, lens = 0, []
        for seed in seeds:
            traj = domain.generate_trajectory(goal, noise, int(seed))
            ok += int(traj.success)
            if traj.success:
                lens.append(len(traj))
        episodes += len(seeds)
        successes += ok
        lengths += lens
        per_goal[goal.name] = {
            "success_rate": ok / len(seeds),
            "mean_length": float(np.mean(lens)) if lens else float("nan"),
        }
    elapsed = time.perf_counter() - start
    return {
        "success_rate": successes / max(episodes, 1),
        "episodes": episodes,
        "mean_length": float(np.mean(lengths)) if lengths else float("nan"),
        "per_goal": per_goal,
        "seconds_per_episode": elapsed / max(episodes, 1),
    }
