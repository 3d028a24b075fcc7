"""The shipped MiniGrid actor: a goal-conditioned TorchRL policy over 3 actions.

The policy scores each action from layout-aware features (the BFS cost-to-go
after the action, whether it steps into lava or a wall), so one set of weights
works on every lava layout and the oracle can evaluate it exactly. It is a
:class:`tensordict.nn.TensorDictModule` (``"features" -> "logits"``) inside a
:class:`torchrl.modules.ProbabilisticActor` with a Categorical distribution
(``"logits" -> "action"``). Trained by behaviour cloning of the stochastic
shortest-path expert (uniform over optimal actions) in
``scripts/train_actor_minigrid.py``.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Categorical as CategoricalSpec
from torchrl.modules import MLP, ProbabilisticActor

from gdgr_bench.actors import WEIGHTS_DIR, load_into, load_weights
from gdgr_bench.core import Goal

if TYPE_CHECKING:
    from gdgr_bench.domains.minigrid import MiniGridDomain

__all__ = [
    "FEATURE_NAMES",
    "ActionScorer",
    "MiniGridActor",
    "actor_features",
    "evaluate_actor",
    "shipped_actor",
]

#: Per-action features, in order (the last one is shared by the three actions).
FEATURE_NAMES = ("delta_cost", "cost_after", "into_lava", "blocked", "cost_now")
NUM_FEATURES = len(FEATURE_NAMES)
NUM_ACTIONS = 3
WEIGHTS_NAME = "minigrid"


def actor_features(
    domain: MiniGridDomain, states: np.ndarray, goal: Goal | str | Sequence[float]
) -> np.ndarray:
    """The actor's input features for states of a domain and a goal.

    Per action ``a`` from state ``s`` (``D`` = BFS actions-to-goal, ``S = 4 * size``):
    ``delta_cost = clip(D(s') - D(s), -1, 2)`` (optimal actions have -1),
    ``cost_after = min(D(s'), S) / S``, ``into_lava``, ``blocked`` (forward
    into a wall), and ``cost_now = min(D(s), S) / S``.

    Args:
        domain: The MiniGrid domain (its layout gives ``D`` and ``s'``).
        states: Int array ``(N, 3)`` of ``(x, y, direction)``.
        goal: The goal cell.

    Returns:
        Float32 array ``(N, 3, 5)``.
    """
    s = np.asarray(states, dtype=np.int64).reshape(-1, 3)
    nxt = domain.next_states(s)  # (N, 3, 3)
    scale = 4.0 * domain.size
    d_now = domain.distance_table(goal)[s[:, 0], s[:, 1], s[:, 2]]
    d_next = domain.distances_after(s, goal)
    # inf (lava, unreachable) becomes the scale so the features stay finite.
    d_now = np.where(np.isfinite(d_now), d_now, scale)
    d_next = np.where(np.isfinite(d_next), d_next, scale)
    lava = domain.lava_mask[nxt[..., 0], nxt[..., 1]]
    blocked = np.all(nxt == s[:, None, :], axis=-1)
    feats = np.empty((len(s), NUM_ACTIONS, NUM_FEATURES), dtype=np.float32)
    feats[..., 0] = np.clip(d_next - d_now[:, None], -1.0, 2.0)
    feats[..., 1] = np.minimum(d_next, scale) / scale
    feats[..., 2] = lava
    feats[..., 3] = blocked
    feats[..., 4] = (np.minimum(d_now, scale) / scale)[:, None]
    return feats


class ActionScorer(nn.Module):
    """One small MLP shared by the 3 actions: features ``(..., 3, F)`` -> logits ``(..., 3)``.

    Sharing the weights makes equally good actions (ties of the shortest-path
    expert) get exactly equal logits.

    Args:
        hidden: Hidden layer widths.
    """

    def __init__(self, hidden: Sequence[int] = (32, 32)) -> None:
        super().__init__()
        self.hidden = tuple(int(h) for h in hidden)
        self.mlp = MLP(
            in_features=NUM_FEATURES,
            out_features=1,
            num_cells=list(self.hidden),
            activation_class=nn.Tanh,
        )

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """Logits ``(..., 3)`` from features ``(..., 3, F)``."""
        return self.mlp(features).squeeze(-1)


class MiniGridActor:
    """The goal-conditioned MiniGrid actor.

    Args:
        hidden: Hidden layer widths of the shared action scorer.

    Attributes:
        net: The :class:`ActionScorer` (the weights).
        module: The :class:`torchrl.modules.ProbabilisticActor`: reads
            ``"features"`` ``(..., 3, 5)`` and writes ``"logits"``, ``"action"``
            (int index) and ``"action_log_prob"``.
    """

    def __init__(self, hidden: Sequence[int] = (32, 32)) -> None:
        self.net = ActionScorer(hidden)
        self.module = ProbabilisticActor(
            TensorDictModule(self.net, in_keys=["features"], out_keys=["logits"]),
            in_keys=["logits"],
            out_keys=["action"],
            distribution_class=torch.distributions.Categorical,
            spec=CategoricalSpec(NUM_ACTIONS),
            return_log_prob=True,
        )

    @classmethod
    def from_shipped(cls) -> MiniGridActor:
        """The actor with the shipped weights (``weights/minigrid.pt``)."""
        data = load_weights(WEIGHTS_NAME)
        source = WEIGHTS_DIR / f"{WEIGHTS_NAME}.pt"
        try:
            hidden = [int(h) for h in data["hidden"]]
            state = data["state_dict"]
        except (KeyError, TypeError, ValueError):
            raise ValueError(
                f"actor weights {source} hold no 'hidden' sizes and 'state_dict' "
                f"(keys: {sorted(map(str, data))})"
            ) from None
        actor = cls(hidden=hidden)
        load_into(actor.net, state, source)
        actor.net.eval()
        return actor

    def weights(self) -> dict[str, Any]:
        """What ``weights/minigrid.pt`` holds: ``{"state_dict", "hidden", "features"}``."""
        return {
            "state_dict": {k: v.detach().clone() for k, v in self.net.state_dict().items()},
            "hidden": list(self.net.hidden),
            "features": list(FEATURE_NAMES),
        }

    def tensordict(
        self, domain: MiniGridDomain, states: np.ndarray, goal: Goal | str | Sequence[float]
    ) -> TensorDict:
        """A TensorDict ``{"features": (N, 3, 5)}`` ready for :attr:`module`."""
        feats = torch.from_numpy(actor_features(domain, states, goal))
        return TensorDict({"features": feats}, batch_size=[feats.shape[0]])

    def action_probs(
        self, domain: MiniGridDomain, states: np.ndarray, goal: Goal | str | Sequence[float]
    ) -> np.ndarray:
        """Action probabilities for a batch of states (the numpy fast path).

        Args:
            domain: The MiniGrid domain.
            states: Int array ``(N, 3)`` of ``(x, y, direction)``.
            goal: The goal cell.

        Returns:
            Float64 array ``(N, 3)``, rows summing to 1.
        """
        feats = torch.from_numpy(actor_features(domain, states, goal))
        with torch.no_grad():
            logits = self.net(feats).double()
        return torch.softmax(logits, dim=-1).numpy()


@functools.lru_cache(maxsize=1)
def shipped_actor() -> MiniGridActor:
    """The process-wide shipped actor (loaded once)."""
    return MiniGridActor.from_shipped()


def evaluate_actor(
    domain: MiniGridDomain, seeds: Sequence[int], actor: MiniGridActor | None = None
) -> dict[str, float]:
    """Success and path length of an actor over every goal of a domain, noise 0.

    Args:
        domain: The MiniGrid domain.
        seeds: Rollout seeds; one episode per goal and seed.
        actor: The actor (default: the shipped one, through the domain's cache).

    Returns:
        ``success_rate`` (fraction of episodes reaching the goal),
        ``mean_path_ratio`` (episode length / shortest path, over successes),
        ``max_path_ratio``, ``mean_length`` and ``episodes``.
    """
    start = domain.start_state
    lengths, ratios, successes = [], [], []
    for goal in domain.all_goals():
        if actor is None:
            table = domain.policy_table(goal)
        else:
            n = domain.size
            grid = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(4), indexing="ij"))
            table = actor.action_probs(domain, grid.reshape(3, -1).T, goal).reshape(n, n, 4, 3)
        shortest = float(domain.distance_table(goal)[start])
        for seed in seeds:
            traj = domain.rollout(goal, 0.0, int(seed), table)
            successes.append(traj.success)
            lengths.append(len(traj))
            if traj.success:
                ratios.append(len(traj) / shortest)
    return {
        "success_rate": float(np.mean(successes)),
        "mean_path_ratio": float(np.mean(ratios)) if ratios else float("inf"),
        "max_path_ratio": float(np.max(ratios)) if ratios else float("inf"),
        "mean_length": float(np.mean(lengths)),
        "episodes": float(len(successes)),
    }
