"""TRPO (and optionally PPO) on TorchRL's pieces, generic over Gymnasium envs.

TorchRL ships no TRPO, so this module assembles one from its building blocks:

* the policy is a :class:`torchrl.modules.ProbabilisticActor` over a
  :class:`tensordict.nn.TensorDictModule` MLP -- a ``Categorical`` for
  ``Discrete`` action spaces, a diagonal Gaussian (``IndependentNormal`` with a
  learned state-independent log-std, initialised at ``log(1)`` as in the paper)
  for ``Box`` action spaces;
* the critic is a :class:`torchrl.modules.ValueOperator` MLP;
* advantages come from :class:`torchrl.objectives.value.GAE`, its recursion
  run over the batch's episodes side by side (:meth:`TRPO._estimate_advantages`);
* the update is natural-gradient TRPO (Schulman et al., 2015): conjugate
  gradient on the Fisher-vector product (Hessian-vector products of the mean
  KL with :mod:`torch.autograd`), then a backtracking line search that accepts
  a step only if it improves the surrogate and keeps ``KL(old || new) <= max_kl``.

``TRPOConfig(algorithm="ppo")`` swaps the update for TorchRL's ``ClipPPOLoss``
(Adam on actor and critic, same collection, GAE and policy), for comparison.

Continuous actions: the Gaussian is **not** squashed. Samples are clipped to the
action-space bounds when they are sent to the env (the log-probabilities used in
the update are those of the unclipped sample), which is the paper's /
learn2learn's ``DiagNormalPolicy`` behaviour. Recognizers that need the
distribution of the *executed* action should therefore treat it as a clipped
Gaussian (:func:`gdgr_bench.baselines.distances.wasserstein_l1` takes ``low`` /
``high`` for exactly this; :attr:`TRPO.action_low` / :attr:`TRPO.action_high`).

Observations: a ``Box`` is flattened; a ``Discrete`` is one-hot encoded; a
``Dict`` (goal-conditioned training, e.g. ``Domain.make_goal_conditioned_env()``)
is flattened as ``concat(observation, desired_goal)`` -- in that order, with every
other key (``achieved_goal`` ...) ignored, so the input of a goal-conditioned
policy is exactly the observer view followed by the candidate goal.

Collection does not go through TorchRL's per-step ``GymEnv`` wrapper (about
0.5 ms per step here): ``num_envs`` raw Gymnasium env copies are stepped in a
plain loop, the policy's ``nn.Module`` is called once per loop on the stacked
observations of the still-running episodes, and only the finished batch is
packed into a :class:`tensordict.TensorDict` for GAE and the loss.

Value function: the paper uses a linear feature baseline fit by least squares;
here the critic is a ``[100, 100]`` MLP refit after every iteration by a few
epochs of Adam on GAE's lambda-return targets (``value_epochs``,
``value_minibatch``, ``value_lr``). This changes variance, not the algorithm.

Determinism: weights are initialised under ``torch.manual_seed(seed)`` inside a
forked RNG, actions are drawn from a private :class:`numpy.random.Generator`,
env resets get seeds from another, critic minibatches from a private
:class:`torch.Generator`. Two trainers with the same
config produce identical statistics on CPU regardless of the global RNG state.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Literal, cast

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import AddStateIndependentNormalScale, TensorDictModule
from torch import nn
from torchrl.modules import MLP, IndependentNormal, ProbabilisticActor, ValueOperator
from torchrl.objectives.value import GAE

if TYPE_CHECKING:  # imported where PPO is built: TRPO runs never load it
    from torchrl.objectives import ClipPPOLoss

__all__ = [
    "TRPOConfig",
    "TRPO",
    "conjugate_gradient",
    "flatten_observation",
    "observation_dim",
]

_ACTIVATIONS: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "tanh": nn.Tanh}


@dataclass
class TRPOConfig:
    """Every parameter of :class:`TRPO`; defaults follow the paper's appendix.

    The paper's ``lr`` (0.01 / 0.001) is a learn2learn knob with no role in
    plain TRPO (the step size is set by ``max_kl``), so it has no field here.
    Its "soft update coefficient" ``tau`` (1.0) is, in learn2learn's
    ``maml_trpo`` whose table the paper's follows, the GAE lambda: Meta-AURA
    uses 1.0 (``MAMLConfig.tau``, ``MetaAuraConfig.finetune_tau``), while
    ``gae_lambda`` here keeps 0.95 for DRACO and GC-AURA, a departure from the
    paper that their shipped memories were trained with: at 1.0 DRACO's first
    two PointMaze goals took 136 iterations to 95% success against 61
    (docs/results.md, "DRACO and GC-AURA on PointMaze").
    """

    batch_episodes: int = 20
    """Episodes collected per iteration (the paper's ``batch_size``)."""
    gamma: float = 0.99
    """Discount factor (paper: 0.99 for TRPO in every domain)."""
    gae_lambda: float = 0.95
    """GAE lambda (``tau`` in learn2learn's ``generalized_advantage``; paper: 1.0,
    see above)."""
    max_kl: float = 0.01
    """Trust region: largest accepted mean ``KL(old || new)`` over the batch."""
    cg_iterations: int = 10
    """Conjugate-gradient iterations to solve ``F x = g``."""
    cg_damping: float = 0.1
    """Tikhonov damping added to the Fisher-vector product (``F + damping I``)."""
    backtrack_ratio: float = 0.5
    """Step shrink factor per line-search step (paper's ``backtrack_factor``)."""
    line_search_steps: int = 15
    """Most line-search steps before the update is rejected (``ls_max_steps``)."""
    hidden: tuple[int, ...] = (100, 100)
    """Hidden layer widths of the policy and of the critic MLP."""
    activation: Literal["relu", "tanh"] = "relu"
    """Hidden activation of both MLPs (paper: ReLU)."""
    init_std: float = 1.0
    """Initial std of the Gaussian policy (paper: ``log_std = log(1)``)."""
    normalize_advantage: bool = True
    """Standardise advantages over the batch before the update."""
    entropy_coeff: float = 0.0
    """TRPO only: weight ``c`` of the policy's mean entropy in the surrogate,
    ``E[ratio A] + c E[H(pi(.|s))]``, in reward units (when advantages are
    normalised, ``c`` is divided by the same standard deviation). Its fixed
    point is a Boltzmann policy over the advantages, ``pi(a|s) ~ exp(A(s, a) / c)``,
    where the paper's surrogate (``c = 0``) converges to a deterministic one."""
    value_lr: float = 1e-3
    """Adam learning rate of the critic fit."""
    value_epochs: int = 5
    """Passes of Adam over the batch per iteration to fit the critic."""
    value_minibatch: int = 256
    """Minibatch size of the critic fit."""
    num_envs: int = 20
    """Env copies stepped side by side during collection (capped at ``batch_episodes``);
    more copies mean fewer, larger policy calls."""
    max_episode_steps: int | None = None
    """Truncate episodes after this many steps (``None``: rely on the env's TimeLimit)."""
    iterations: int = 100
    """Default number of iterations of :meth:`TRPO.train`."""
    seed: int = 0
    """Seed of weights, action sampling, env resets and critic minibatches."""
    algorithm: Literal["trpo", "ppo"] = "trpo"
    """``"trpo"`` (natural gradient + line search) or ``"ppo"`` (TorchRL ``ClipPPOLoss``)."""
    ppo_epochs: int = 10
    """PPO only: epochs over the batch per iteration."""
    ppo_minibatch: int = 256
    """PPO only: minibatch size."""
    ppo_lr: float = 3e-4
    """PPO only: Adam learning rate of actor and critic."""
    ppo_clip: float = 0.2
    """PPO only: clip epsilon of the ratio."""
    ppo_entropy_coeff: float = 0.0
    """PPO only: entropy bonus coefficient."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Free-form notes stored with the config (not read by the trainer)."""

    def validate(self) -> None:
        """Check the values.

        Raises:
            ValueError: Naming the first bad field.
        """
        checks = [
            ("batch_episodes", self.batch_episodes >= 1),
            ("gamma", 0.0 <= self.gamma <= 1.0),
            ("gae_lambda", 0.0 <= self.gae_lambda <= 1.0),
            ("max_kl", self.max_kl > 0),
            ("cg_iterations", self.cg_iterations >= 1),
            ("cg_damping", self.cg_damping >= 0),
            ("backtrack_ratio", 0.0 < self.backtrack_ratio < 1.0),
            ("line_search_steps", self.line_search_steps >= 1),
            ("hidden", len(self.hidden) >= 1 and all(int(h) >= 1 for h in self.hidden)),
            ("activation", self.activation in _ACTIVATIONS),
            ("init_std", self.init_std > 0),
            ("value_lr", self.value_lr > 0),
            ("value_epochs", self.value_epochs >= 0),
            ("value_minibatch", self.value_minibatch >= 1),
            ("num_envs", self.num_envs >= 1),
            ("max_episode_steps", self.max_episode_steps is None or self.max_episode_steps >= 1),
            ("iterations", self.iterations >= 0),
            # PPO has its own bonus (ppo_entropy_coeff); a TRPO-only field must
            # not be set there and silently do nothing.
            (
                "entropy_coeff",
                self.entropy_coeff == 0 or (self.entropy_coeff > 0 and self.algorithm == "trpo"),
            ),
            ("algorithm", self.algorithm in ("trpo", "ppo")),
        ]
        for name, ok in checks:
            if not ok:
                raise ValueError(f"TRPOConfig.{name} has an invalid value: {getattr(self, name)!r}")


# --------------------------------------------------------------------- helpers
def observation_dim(space: gym.Space) -> int:
    """Length of the flat vector :func:`flatten_observation` makes for ``space``.

    Raises:
        ValueError: For spaces other than Box, Discrete, or a Dict with an
            ``"observation"`` key.
    """
    if isinstance(space, gym.spaces.Box):
        return int(np.prod(space.shape))
    if isinstance(space, gym.spaces.Discrete):
        return int(space.n)
    if isinstance(space, gym.spaces.Dict):
        if "observation" not in space.spaces:
            raise ValueError(f"Dict observation space has no 'observation' key: {space}")
        dim = observation_dim(space["observation"])
        if "desired_goal" in space.spaces:
            dim += observation_dim(space["desired_goal"])
        return dim
    raise ValueError(f"unsupported observation space {space!r}")


def flatten_observation(obs: Any, space: gym.Space) -> np.ndarray:
    """One env observation as the policy's flat float32 input, shape ``(d,)``.

    Box: flattened. Discrete: one-hot. Dict: ``concat(observation, desired_goal)``
    (other keys ignored).
    """
    if isinstance(space, gym.spaces.Dict):
        parts = [flatten_observation(obs["observation"], space["observation"])]
        if "desired_goal" in space.spaces:
            parts.append(flatten_observation(obs["desired_goal"], space["desired_goal"]))
        return np.concatenate(parts)
    if isinstance(space, gym.spaces.Discrete):
        out = np.zeros(int(space.n), dtype=np.float32)
        out[int(obs) - int(space.start)] = 1.0
        return out
    # A copy: some envs hand back the same buffer every step.
    return np.array(obs, dtype=np.float32).reshape(-1)


def _make_flattener(space: gym.Space) -> Callable[[Any], np.ndarray]:
    """:func:`flatten_observation` specialised to ``space`` (no per-step dispatch)."""
    if isinstance(space, gym.spaces.Box):
        if len(space.shape) == 1:
            return lambda obs: np.array(obs, dtype=np.float32)
        return lambda obs: np.array(obs, dtype=np.float32).reshape(-1)
    return lambda obs: flatten_observation(obs, space)


def conjugate_gradient(
    matvec: Callable[[torch.Tensor], torch.Tensor],
    b: torch.Tensor,
    iterations: int = 10,
    tolerance: float = 1e-10,
) -> torch.Tensor:
    """Approximately solve ``A x = b`` for a symmetric positive-definite ``A``.

    Args:
        matvec: ``v -> A v`` for vectors of shape ``(n,)``.
        b: Right-hand side, shape ``(n,)``.
        iterations: Most CG iterations (exact after ``n`` in exact arithmetic).
        tolerance: Stop once the squared residual norm falls below it.

    Returns:
        ``x`` of shape ``(n,)``.
    """
    x = torch.zeros_like(b)
    r = b.clone()
    p = b.clone()
    rr = torch.dot(r, r)
    for _ in range(iterations):
        if rr < tolerance:
            break
        ap = matvec(p)
        alpha = rr / torch.dot(p, ap)
        x = x + alpha * p
        r = r - alpha * ap
        rr_new = torch.dot(r, r)
        p = r + (rr_new / rr) * p
        rr = rr_new
    return x


def _linear_op(layer: nn.Linear) -> Callable[[torch.Tensor], torch.Tensor]:
    """``layer``'s forward as a plain ``F.linear`` on its own (live) parameters."""
    return lambda h: torch.nn.functional.linear(h, layer.weight, layer.bias)


def _flat(tensors: Sequence[torch.Tensor]) -> torch.Tensor:
    return torch.cat([t.reshape(-1) for t in tensors])


# --------------------------------------------------------------------- trainer
class TRPO:
    """TRPO trainer for one Gymnasium env family.

    Args:
        env_fn: Zero-argument callable returning a fresh Gymnasium env; it is
            called ``min(num_envs, batch_episodes)`` times (plus once to read
            the spaces, that env being kept as the first copy).
        config: Hyper-parameters (defaults: the paper's).

    Attributes:
        policy: The :class:`~torchrl.modules.ProbabilisticActor`; reads
            ``"observation"`` (flat, ``(N, d)``), writes ``"action"``.
        critic: The :class:`~torchrl.modules.ValueOperator`; writes ``"state_value"``.
        discrete: Whether the action space is Discrete.
        obs_dim: Length ``d`` of the flat observation.
        action_dim: Number of actions (Discrete) or action dimension (Box).
        action_low / action_high: Box bounds as float32 arrays ``(action_dim,)``
            (``None`` for Discrete).
        action_start: The Discrete space's first label, the policy's column 0
            (0 for Box).
        iteration: Iterations trained so far.
        total_frames: Env steps taken by training so far.
    """

    def __init__(self, env_fn: Callable[[], gym.Env], config: TRPOConfig | None = None) -> None:
        self.config = config if config is not None else TRPOConfig()
        self.config.validate()
        cfg = self.config
        first = env_fn()
        self.observation_space = first.observation_space
        self.action_space = first.action_space
        n_envs = min(cfg.num_envs, cfg.batch_episodes)
        self._envs: list[gym.Env] = [first] + [env_fn() for _ in range(n_envs - 1)]
        self.obs_dim = observation_dim(self.observation_space)
        if isinstance(self.action_space, gym.spaces.Discrete):
            self.discrete = True
            self.action_dim = int(self.action_space.n)
            self.action_low = self.action_high = None
            self.action_start = int(self.action_space.start)
        elif isinstance(self.action_space, gym.spaces.Box) and len(self.action_space.shape) == 1:
            self.discrete = False
            self.action_dim = int(self.action_space.shape[0])
            self.action_low = self.action_space.low.astype(np.float32)
            self.action_high = self.action_space.high.astype(np.float32)
            self.action_start = 0
        else:
            raise ValueError(
                f"unsupported action space {self.action_space!r}: expected Discrete or 1-D Box"
            )

        activation = _ACTIVATIONS[cfg.activation]
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)
            self.policy, self._policy_net = self._build_policy(activation)
            self._critic_net = MLP(
                in_features=self.obs_dim,
                out_features=1,
                num_cells=list(cfg.hidden),
                activation_class=activation,
            )
            self.critic = ValueOperator(self._critic_net, in_keys=["observation"])
        # The recursion only: the values come from _estimate_advantages (see there).
        self._gae = GAE(
            gamma=cfg.gamma, lmbda=cfg.gae_lambda, value_network=None, average_gae=False
        )
        self._fast_forward = self._make_fast_forward()
        self._generator = torch.Generator().manual_seed(cfg.seed)
        self._np_rng = np.random.default_rng(cfg.seed)
        # Separate stream for actions so that env-reset seeds do not depend on
        # how many actions were drawn.
        self._action_rng = np.random.default_rng([cfg.seed, 1])
        self._value_optim = torch.optim.Adam(self.critic.parameters(), lr=cfg.value_lr)
        self._ppo_loss: ClipPPOLoss | None = None
        self._ppo_optim: torch.optim.Optimizer | None = None
        if cfg.algorithm == "ppo":
            self._setup_ppo()
        self.iteration = 0
        self.total_frames = 0

    # ------------------------------------------------------------ construction
    def _build_policy(
        self, activation: type[nn.Module]
    ) -> tuple[ProbabilisticActor, nn.Sequential]:
        cfg = self.config
        mlp = MLP(
            in_features=self.obs_dim,
            out_features=self.action_dim,
            num_cells=list(cfg.hidden),
            activation_class=activation,
        )
        if self.discrete:
            module = TensorDictModule(mlp, in_keys=["observation"], out_keys=["logits"])
            actor = ProbabilisticActor(
                module,
                in_keys=["logits"],
                out_keys=["action"],
                distribution_class=torch.distributions.Categorical,
                return_log_prob=False,
            )
            return actor, mlp
        net = nn.Sequential(
            mlp,
            AddStateIndependentNormalScale(
                self.action_dim, scale_mapping="exp", init_value=math.log(cfg.init_std)
            ),
        )
        module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
        actor = ProbabilisticActor(
            module,
            in_keys=["loc", "scale"],
            out_keys=["action"],
            distribution_class=IndependentNormal,
            return_log_prob=False,
        )
        return actor, net

    def _setup_ppo(self) -> None:
        from torchrl.objectives import ClipPPOLoss

        cfg = self.config
        self._ppo_loss = ClipPPOLoss(
            self.policy,
            self.critic,
            clip_epsilon=cfg.ppo_clip,
            entropy_bonus=cfg.ppo_entropy_coeff > 0,
            entropy_coeff=cfg.ppo_entropy_coeff if cfg.ppo_entropy_coeff > 0 else None,
            normalize_advantage=cfg.normalize_advantage,
            loss_critic_type="l2",
        )
        self._ppo_optim = torch.optim.Adam(self._ppo_loss.parameters(), lr=cfg.ppo_lr)

    # ------------------------------------------------------------ public helpers
    def soften_policy(self, temperature: float) -> None:
        """Widen the policy's action distribution in place by ``temperature``.

        Discrete: the logits are divided by ``temperature`` (the last layer's
        weights and bias), so the argmax stays and the entropy grows for
        ``temperature > 1``. Box: the state-independent std is multiplied by
        it, the mean kept. The collection forward reads the same parameters.

        Raises:
            ValueError: If ``temperature`` is not positive.
        """
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature!r}")
        with torch.no_grad():
            if self.discrete:
                last = [m for m in self._policy_net if isinstance(m, nn.Linear)][-1]
                last.weight.div_(temperature)
                last.bias.div_(temperature)
            else:
                # scale_mapping="exp": the parameter is the log-std.
                scale = cast(AddStateIndependentNormalScale, self._policy_net[1])
                scale.state_independent_scale.add_(math.log(temperature))

    def flatten(self, obs: Any) -> np.ndarray:
        """One raw env observation as the flat policy input, shape ``(obs_dim,)``."""
        return flatten_observation(obs, self.observation_space)

    def action_distribution(
        self, obs: torch.Tensor | np.ndarray
    ) -> torch.distributions.Distribution:
        """The policy's action distribution for a batch of flat observations.

        Args:
            obs: Flat observations, shape ``(N, obs_dim)``.

        Returns:
            A ``Categorical`` (``probs`` of shape ``(N, A)``) or an
            ``IndependentNormal`` (``loc`` / ``scale`` of shape ``(N, action_dim)``,
            before clipping to the action bounds).
        """
        x = self._as_obs_tensor(obs)
        td = TensorDict({"observation": x}, batch_size=[x.shape[0]])
        return self.policy.get_dist(td)

    def action_log_prob(
        self, obs: torch.Tensor | np.ndarray, actions: torch.Tensor | np.ndarray
    ) -> torch.Tensor:
        """Log-probability (log-density for Box) of ``actions`` under the policy.

        Args:
            obs: Flat observations, shape ``(N, obs_dim)``.
            actions: Integer actions ``(N,)`` (Discrete; the env's labels) or
                float actions ``(N, action_dim)`` (Box).

        Returns:
            Tensor of shape ``(N,)``.
        """
        dist = self.action_distribution(obs)
        a = torch.as_tensor(np.asarray(actions) if not torch.is_tensor(actions) else actions)
        if self.discrete:
            a = a.long().reshape(-1) - self.action_start
        else:
            a = a.to(torch.float32).reshape(-1, self.action_dim)
        if a.shape[0] != dist.batch_shape[0]:
            raise ValueError(f"{a.shape[0]} actions for {dist.batch_shape[0]} observations")
        return dist.log_prob(a)

    def _as_obs_tensor(self, obs: torch.Tensor | np.ndarray) -> torch.Tensor:
        x = torch.as_tensor(obs, dtype=torch.float32)
        if x.ndim == 1:
            x = x.unsqueeze(0)
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ValueError(
                f"observations must have shape (N, {self.obs_dim}), got {tuple(x.shape)}"
            )
        return x

    # --------------------------------------------------------------- collection
    def _make_fast_forward(self) -> Callable[[torch.Tensor], Any]:
        """The policy net's forward as plain tensor ops, for collection.

        Walks the MLP's ``Linear`` / ``ReLU`` / ``Tanh`` children with the very
        same parameters (so the output is identical, see the tests) but skips
        ``nn.Module.__call__``'s hook machinery, which costs more than a
        CartPole step at the batch sizes of collection. Falls back to the
        module call for any other layer.
        """
        mlp = self._policy_net if self.discrete else cast(nn.Sequential, self._policy_net[0])
        ops: list[Callable[[torch.Tensor], torch.Tensor]] = []
        for layer in mlp:
            if isinstance(layer, nn.Linear):
                ops.append(_linear_op(layer))
            elif isinstance(layer, nn.ReLU):
                ops.append(torch.relu)
            elif isinstance(layer, nn.Tanh):
                ops.append(torch.tanh)
            else:
                return self._policy_net

        def logits(x: torch.Tensor) -> torch.Tensor:
            for op in ops:
                x = op(x)
            return x

        if self.discrete:
            return logits
        scale_module = self._policy_net[1]

        def loc_scale(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            return scale_module(logits(x))

        return loc_scale

    def _sample(self, x: torch.Tensor) -> np.ndarray:
        """Draw actions for stacked flat observations ``(k, d)``; shape ``(k,)`` / ``(k, A)``.

        Called with grad disabled. The draw itself is done in NumPy with the
        trainer's private generator: for a batch of a few rows,
        ``torch.multinomial`` costs more than the env step it feeds.
        """
        rng = self._action_rng
        if self.discrete:
            logits = self._fast_forward(x).numpy().astype(np.float64)
            logits -= logits.max(axis=1, keepdims=True)
            cdf = np.cumsum(np.exp(logits), axis=1)
            u = rng.random((cdf.shape[0], 1)) * cdf[:, -1:]
            # Inverse-CDF draw; the min() guards the u == total rounding edge.
            return np.minimum((cdf <= u).sum(axis=1), cdf.shape[1] - 1)
        loc, scale = self._fast_forward(x)
        return (loc.numpy() + scale.numpy() * rng.standard_normal(loc.shape)).astype(np.float32)

    def collect(self) -> tuple[TensorDict, list[float], list[int]]:
        """Roll out ``batch_episodes`` episodes with the current policy.

        Up to ``num_envs`` episodes run side by side; each loop stacks the
        observations of the running ones, calls the policy net once, and steps
        each env. Episode ``j`` of the batch always starts from reset seed
        ``seeds[j]``, drawn from the trainer's generator.

        Returns:
            ``(batch, returns, lengths)``: the packed transitions as a
            TensorDict of batch size ``[N]`` (keys ``observation``, ``action``,
            ``("next", observation|reward|done|terminated|truncated)``; episodes
            back to back in episode order), each episode's undiscounted return,
            and each episode's length.
        """
        cfg = self.config
        n_eps = cfg.batch_episodes
        seeds = self._np_rng.integers(0, 2**31 - 1, size=n_eps)
        limit = cfg.max_episode_steps
        flatten = _make_flattener(self.observation_space)
        envs = self._envs
        ep_obs: list[list[np.ndarray]] = [[] for _ in range(n_eps)]
        ep_act: list[list[Any]] = [[] for _ in range(n_eps)]
        ep_rew: list[list[float]] = [[] for _ in range(n_eps)]
        ep_end: list[Any] = [None] * n_eps  # (final next obs, terminated, truncated)
        cur_rows: list[np.ndarray] = [np.zeros(0, np.float32)] * len(envs)  # obs per env
        ep_of = [-1] * len(envs)
        next_ep = 0
        active: list[int] = []
        for i in range(len(envs)):
            if next_ep >= n_eps:
                break
            obs, _ = envs[i].reset(seed=int(seeds[next_ep]))
            cur_rows[i] = flatten(obs)
            ep_of[i] = next_ep
            next_ep += 1
            active.append(i)

        discrete = self.discrete
        low, high, offset = self.action_low, self.action_high, self.action_start
        grad_was_enabled = torch.is_grad_enabled()
        torch.set_grad_enabled(False)  # once per batch: the context manager costs per step
        try:
            while active:
                x = torch.from_numpy(np.stack([cur_rows[i] for i in active]))
                actions = self._sample(x)
                # The env gets the action clipped to its bounds, the batch keeps the draw.
                # NumPy ints: Discrete.contains is several times slower on Python ints.
                if discrete:
                    env_actions = actions + offset if offset else actions
                else:
                    env_actions = np.clip(actions, low, high)
                still: list[int] = []
                for row, i in enumerate(active):
                    a = actions[row]
                    obs, reward, terminated, truncated, _ = envs[i].step(env_actions[row])
                    e = ep_of[i]
                    ep_obs[e].append(cur_rows[i])
                    ep_act[e].append(a)
                    ep_rew[e].append(float(reward))
                    nxt = flatten(obs)
                    if limit is not None and len(ep_rew[e]) >= limit:
                        truncated = True
                    if terminated or truncated:
                        ep_end[e] = (nxt, bool(terminated), bool(truncated) and not terminated)
                        if next_ep >= n_eps:
                            continue
                        obs, _ = envs[i].reset(seed=int(seeds[next_ep]))
                        nxt = flatten(obs)
                        ep_of[i] = next_ep
                        next_ep += 1
                    cur_rows[i] = nxt
                    still.append(i)
                active = still
        finally:
            torch.set_grad_enabled(grad_was_enabled)
        batch = self._pack(ep_obs, ep_act, ep_rew, ep_end)
        returns = [float(sum(r)) for r in ep_rew]
        lengths = [len(r) for r in ep_rew]
        return batch, returns, lengths

    def _pack(
        self,
        ep_obs: list[list[np.ndarray]],
        ep_act: list[list[np.ndarray]],
        ep_rew: list[list[float]],
        ep_end: list[tuple[np.ndarray, bool, bool]],
    ) -> TensorDict:
        obs = np.stack([o for ep in ep_obs for o in ep]).astype(np.float32)
        nxt_parts = []
        done_parts, term_parts, trunc_parts = [], [], []
        for ep, (last, term, trunc) in zip(ep_obs, ep_end, strict=True):
            nxt_parts.extend(ep[1:])
            nxt_parts.append(last)
            flags = np.zeros(len(ep), dtype=bool)
            d = flags.copy()
            d[-1] = True
            t = flags.copy()
            t[-1] = term
            u = flags.copy()
            u[-1] = trunc
            done_parts.append(d)
            term_parts.append(t)
            trunc_parts.append(u)
        n = obs.shape[0]
        acts = np.stack([a for ep in ep_act for a in ep])
        action = torch.from_numpy(acts).long() if self.discrete else torch.from_numpy(acts).float()
        rewards = np.asarray([r for ep in ep_rew for r in ep], dtype=np.float32)
        return TensorDict(
            {
                "observation": torch.from_numpy(obs),
                "action": action,
                "next": {
                    "observation": torch.from_numpy(np.stack(nxt_parts).astype(np.float32)),
                    "reward": torch.from_numpy(rewards).unsqueeze(-1),
                    "done": torch.from_numpy(np.concatenate(done_parts)).unsqueeze(-1),
                    "terminated": torch.from_numpy(np.concatenate(term_parts)).unsqueeze(-1),
                    "truncated": torch.from_numpy(np.concatenate(trunc_parts)).unsqueeze(-1),
                },
            },
            batch_size=[n],
        )

    # ------------------------------------------------------------------ update
    def _policy_params(self) -> list[nn.Parameter]:
        return [p for p in self.policy.parameters() if p.requires_grad]

    def _kl(
        self, old: torch.distributions.Distribution, new: torch.distributions.Distribution
    ) -> torch.Tensor:
        return torch.distributions.kl_divergence(old, new).mean()

    def _surrogate(
        self,
        dist: torch.distributions.Distribution,
        action: torch.Tensor,
        old_logp: torch.Tensor,
        adv: torch.Tensor,
        entropy_weight: float,
    ) -> torch.Tensor:
        surrogate = (torch.exp(dist.log_prob(action) - old_logp) * adv).mean()
        if entropy_weight > 0:
            # Only when asked, so the paper's surrogate stays bit for bit.
            surrogate = surrogate + entropy_weight * dist.entropy().mean()
        return surrogate

    def _detached(self, dist: Any) -> torch.distributions.Distribution:
        """The policy's ``dist`` cut from the graph: the old policy of an update."""
        if self.discrete:
            return torch.distributions.Categorical(logits=dist.logits.detach())
        return IndependentNormal(dist.base_dist.loc.detach(), dist.base_dist.scale.detach())

    def trpo_step(
        self, td: TensorDict, advantage: torch.Tensor, entropy_weight: float = 0.0
    ) -> dict[str, float]:
        """One natural-gradient step with backtracking line search.

        Args:
            td: Batch with ``observation`` ``(N, d)`` and ``action``.
            advantage: Advantages ``(N,)`` (already normalised if configured).
            entropy_weight: Weight of the mean entropy in the surrogate, in the
                units of ``advantage`` (``config.entropy_coeff`` over the
                normalising standard deviation).

        Returns:
            Stats: ``kl`` (mean KL old->new after the step, 0 if rejected),
            ``accepted`` (1.0 / 0.0), ``step_fraction`` (accepted fraction of the
            full step), ``surrogate_improvement`` and ``expected_improvement``.
        """
        cfg = self.config
        params = self._policy_params()
        obs_td = td.select("observation", "action")
        action = obs_td["action"]
        # One forward pass over the batch gives the old policy, the surrogate and
        # the KL: the values of a pass each, bit for bit, at a third of the cost.
        dist = self.policy.get_dist(obs_td)
        old = self._detached(dist)
        with torch.no_grad():
            old_logp = old.log_prob(action)

        surr = self._surrogate(dist, action, old_logp, advantage, entropy_weight)
        g = _flat(torch.autograd.grad(surr, params, retain_graph=True))
        kl = self._kl(old, dist)
        grad_kl = _flat(torch.autograd.grad(kl, params, create_graph=True))

        def fvp(v: torch.Tensor) -> torch.Tensor:
            hv = torch.autograd.grad(torch.dot(grad_kl, v), params, retain_graph=True)
            return _flat(hv) + cfg.cg_damping * v

        step_dir = conjugate_gradient(fvp, g, iterations=cfg.cg_iterations)
        shs = 0.5 * torch.dot(step_dir, fvp(step_dir))
        stats = {
            "kl": 0.0,
            "accepted": 0.0,
            "step_fraction": 0.0,
            "surrogate_improvement": 0.0,
            "expected_improvement": 0.0,
        }
        if not torch.isfinite(shs) or shs <= 0:
            return stats
        full_step = step_dir * torch.sqrt(2.0 * cfg.max_kl / (2.0 * shs))
        expected = float(torch.dot(g, full_step))
        stats["expected_improvement"] = expected
        old_params = torch.nn.utils.parameters_to_vector(params).detach().clone()
        base = float(surr.detach())
        fraction = 1.0
        with torch.no_grad():
            for _ in range(cfg.line_search_steps):
                torch.nn.utils.vector_to_parameters(old_params + fraction * full_step, params)
                dist = self.policy.get_dist(obs_td)
                new_surr = float(self._surrogate(dist, action, old_logp, advantage, entropy_weight))
                new_kl = float(self._kl(old, dist))
                improvement = new_surr - base
                if math.isfinite(new_kl) and new_kl <= cfg.max_kl and improvement > 0:
                    stats.update(
                        kl=new_kl,
                        accepted=1.0,
                        step_fraction=fraction,
                        surrogate_improvement=improvement,
                    )
                    return stats
                fraction *= cfg.backtrack_ratio
            torch.nn.utils.vector_to_parameters(old_params, params)
        return stats

    def _estimate_advantages(self, td: TensorDict) -> None:
        """GAE over the batch's episodes: writes ``advantage`` and ``value_target``.

        Also writes ``state_value`` and ``("next", "state_value")``, as TorchRL's
        GAE does. Its recursion is a Python loop over the time dimension, so on
        the flat batch, episodes back to back, it takes one step a frame: 0.3 s
        of a 3.5 s MiniGrid iteration, 0.4-0.7 s of a PointMaze one. Here it
        runs on the episodes side by side, ``[episodes, longest]`` (zero past
        each end, where the done flag cuts the recursion), so it loops over
        the longest episode. Each element meets the same float operations, and
        the values come from one critic call on the flat observations and next
        observations stacked, the rows TorchRL's GAE gives it (a matmul's bits
        depend on its rows). So advantages and targets are the flat GAE's bit
        for bit (tested), and so is every policy trained before this.
        """
        obs = td["observation"]
        n = obs.shape[0]
        done = td["next", "done"].reshape(-1)
        ends = torch.nonzero(done).reshape(-1)
        if ends.numel() == 0 or int(ends[-1]) != n - 1:
            raise ValueError("every episode of the batch must end with a done flag")
        lengths = torch.diff(ends, prepend=ends.new_tensor([-1]))
        episode = torch.repeat_interleave(torch.arange(lengths.numel()), lengths)
        step = torch.arange(n) - (torch.cumsum(lengths, 0) - lengths)[episode]
        shape = (lengths.numel(), int(lengths.max()))

        def side_by_side(x: torch.Tensor) -> torch.Tensor:
            out = x.new_zeros(shape + tuple(x.shape[1:]))
            out[episode, step] = x
            return out

        with torch.no_grad():
            values = self._critic_net(torch.cat([obs, td["next", "observation"]]))
        value, next_value = values[:n], values[n:]
        nxt = td["next"]
        padded = TensorDict(
            {
                "state_value": side_by_side(value),
                "next": {
                    "state_value": side_by_side(next_value),
                    "reward": side_by_side(nxt["reward"]),
                    "done": side_by_side(nxt["done"]),
                    "terminated": side_by_side(nxt["terminated"]),
                },
            },
            batch_size=list(shape),
        )
        self._gae(padded)
        td.set("state_value", value)
        td.set(("next", "state_value"), next_value)
        td.set("advantage", padded["advantage"][episode, step])
        td.set("value_target", padded["value_target"][episode, step])

    def _fit_critic(self, td: TensorDict) -> float:
        cfg = self.config
        obs = td["observation"]
        target = td["value_target"].detach()
        n = obs.shape[0]
        loss_sum, count = 0.0, 0
        for _ in range(cfg.value_epochs):
            perm = torch.randperm(n, generator=self._generator)
            for start in range(0, n, cfg.value_minibatch):
                idx = perm[start : start + cfg.value_minibatch]
                # The MLP itself: a TensorDict a minibatch costs 7% of the fit.
                value = self._critic_net(obs[idx])
                loss = torch.mean((value - target[idx]) ** 2)
                self._value_optim.zero_grad()
                loss.backward()
                self._value_optim.step()
                loss_sum += float(loss.detach())
                count += 1
        return loss_sum / max(count, 1)

    def _ppo_update(self, td: TensorDict) -> dict[str, float]:
        cfg = self.config
        assert self._ppo_loss is not None and self._ppo_optim is not None
        with torch.no_grad():
            old = self._detached(self.policy.get_dist(td))
            td.set(self._ppo_loss.tensor_keys.sample_log_prob, old.log_prob(td["action"]))
        n = td.shape[0]
        for _ in range(cfg.ppo_epochs):
            perm = torch.randperm(n, generator=self._generator)
            for start in range(0, n, cfg.ppo_minibatch):
                mb = td[perm[start : start + cfg.ppo_minibatch]]
                out = self._ppo_loss(mb)
                loss = sum(v for k, v in out.items() if k.startswith("loss_"))
                self._ppo_optim.zero_grad()
                loss.backward()
                self._ppo_optim.step()
        with torch.no_grad():
            kl = float(self._kl(old, self.policy.get_dist(td)))
        return {
            "kl": kl,
            "accepted": 1.0,
            "step_fraction": 1.0,
            "surrogate_improvement": 0.0,
            "expected_improvement": 0.0,
        }

    def train_iteration(self) -> dict[str, float]:
        """Collect one batch and update policy and critic once.

        Returns:
            Stats: ``iteration``, ``mean_return``, ``mean_length``, ``episodes``,
            ``frames`` (env steps this iteration), ``total_frames``, ``kl``,
            ``accepted``, ``step_fraction``, ``surrogate_improvement``,
            ``expected_improvement``, ``value_loss``, ``collect_seconds``,
            ``update_seconds``, ``seconds``.
        """
        t0 = time.perf_counter()
        td, returns, lengths = self.collect()
        t1 = time.perf_counter()
        self._estimate_advantages(td)
        adv = td["advantage"].squeeze(-1)
        if self.config.algorithm == "ppo":
            step = self._ppo_update(td)
            value_loss = float(
                torch.mean(
                    (self.critic(td.select("observation"))["state_value"] - td["value_target"]) ** 2
                ).detach()
            )
        else:
            entropy_weight = self.config.entropy_coeff
            if self.config.normalize_advantage and adv.numel() > 1:
                scale = adv.std() + 1e-8
                adv = (adv - adv.mean()) / scale
                # The same division keeps c a temperature in reward units.
                entropy_weight = entropy_weight / float(scale)
            step = self.trpo_step(td, adv.detach(), entropy_weight)
            value_loss = self._fit_critic(td)
        t2 = time.perf_counter()
        frames = int(td.shape[0])
        self.iteration += 1
        self.total_frames += frames
        return {
            "iteration": float(self.iteration),
            "mean_return": float(np.mean(returns)),
            "mean_length": float(np.mean(lengths)),
            "episodes": float(len(returns)),
            "frames": float(frames),
            "total_frames": float(self.total_frames),
            **step,
            "value_loss": value_loss,
            "collect_seconds": t1 - t0,
            "update_seconds": t2 - t1,
            "seconds": t2 - t0,
        }

    def train(
        self,
        iterations: int | None = None,
        callback: Callable[[dict[str, float]], bool | None] | None = None,
    ) -> list[dict[str, float]]:
        """Run ``iterations`` iterations (default: ``config.iterations``).

        Args:
            iterations: Number of iterations.
            callback: Called with each iteration's stats; returning ``True``
                stops training early.

        Returns:
            The per-iteration stats (see :meth:`train_iteration`).
        """
        n = self.config.iterations if iterations is None else int(iterations)
        if n < 0:
            raise ValueError(f"iterations must be >= 0, got {n}")
        history = []
        for _ in range(n):
            stats = self.train_iteration()
            history.append(stats)
            if callback is not None and callback(stats):
                break
        return history

    # ------------------------------------------------------------ persistence
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume or reuse the policy.

        Loadable with ``torch.load(..., weights_only=True)``: config, network
        sizes, policy, critic and optimiser weights, RNG states and counters.
        """
        state: dict[str, Any] = {
            "format": "gdgr_bench.trpo/1",
            "config": asdict(self.config),
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "discrete": self.discrete,
            "policy": self.policy.state_dict(),
            "critic": self.critic.state_dict(),
            "value_optim": self._value_optim.state_dict(),
            "generator": self._generator.get_state(),
            "np_rng": self._np_rng.bit_generator.state,
            "action_rng": self._action_rng.bit_generator.state,
            "iteration": self.iteration,
            "total_frames": self.total_frames,
        }
        if self._ppo_optim is not None:
            state["ppo_optim"] = self._ppo_optim.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output (policy, critic, RNGs, counters).

        Raises:
            ValueError: If the saved network sizes do not match this trainer's env.
        """
        for key in ("obs_dim", "action_dim", "discrete"):
            if state.get(key) != getattr(self, key):
                raise ValueError(
                    f"saved {key}={state.get(key)!r} does not match this env's "
                    f"{getattr(self, key)!r}"
                )
        self.policy.load_state_dict(state["policy"])
        self.critic.load_state_dict(state["critic"])
        if "value_optim" in state:
            self._value_optim.load_state_dict(state["value_optim"])
        if "ppo_optim" in state and self._ppo_optim is not None:
            self._ppo_optim.load_state_dict(state["ppo_optim"])
        if "generator" in state:
            self._generator.set_state(state["generator"])
        if "np_rng" in state:
            self._np_rng.bit_generator.state = state["np_rng"]
        if "action_rng" in state:
            self._action_rng.bit_generator.state = state["action_rng"]
        self.iteration = int(state.get("iteration", 0))
        self.total_frames = int(state.get("total_frames", 0))

    def close(self) -> None:
        """Close every env copy."""
        for env in self._envs:
            env.close()
