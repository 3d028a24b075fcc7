"""MAML-TRPO (Finn et al., 2017) on the TRPO trainer of :mod:`gdgr_bench.baselines.trpo`.

learn2learn (the paper's library) is not installable here, so this module writes
its ``maml_trpo`` recipe directly with :func:`torch.func.functional_call`:

* **Tasks.** A task is a zero-argument env factory drawn by a user-given
  ``task_fn(rng)`` (Meta-AURA: a prior domain and a random goal of it). Every
  task shares the observation and action spaces.
* **Inner loop** (per task, ``adapt_steps`` times): collect ``adapt_bsz``
  episodes with the current adapted parameters, then one vanilla
  policy-gradient step ``theta' = theta - adapt_lr * grad L_A2C(theta)`` with
  ``L_A2C = -mean(log pi(a|s) * A)``. Advantages come from GAE (``tau``) on a
  linear feature baseline refit on each batch (the paper's value function).
  After the last step ``adapt_bsz`` validation episodes are collected.
  ``entropy_coeff`` (default 0, the paper's) adds the policy's mean entropy,
  in reward units, to this objective and to the outer surrogate.
* **Outer loop** (TRPO on the meta-surrogate). The adaptation is replayed on
  the stored batches from the meta-parameters with ``create_graph=True``
  (second-order MAML), the surrogate
  ``L = -mean_tasks mean(exp(log pi_theta'(a|s) - log pi_old(a|s)) * A_valid)``
  and the mean ``KL(pi_old || pi_theta')`` over the validation states are
  differentiated *through the inner steps*; the step direction solves
  ``F x = grad L`` by :func:`~gdgr_bench.baselines.trpo.conjugate_gradient`
  with Fisher-vector products of that KL, scaled to ``max_kl``; a
  backtracking line search (``backtrack_factor``, ``ls_max_steps``, first
  step ``meta_lr``) accepts the first step that lowers ``L`` and keeps the KL
  below ``max_kl``.

Collection reuses :meth:`TRPO.collect` (batched env stepping, private seeded
RNGs): each task gets a :class:`TRPO` whose policy weights are overwritten with
the (detached) adapted parameters before each batch. The meta-policy *is* a
:class:`TRPO` policy (:attr:`MAMLTRPO.policy`, same module and state-dict
keys), so ``TRPO(...).policy.load_state_dict(maml.policy.state_dict())``
starts a fine-tune from it.

Determinism: task draws, per-task seeds and collection all derive from
``config.seed``; same config, same result bit for bit on CPU.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import torch
from gdgr_bench.baselines.trpo import TRPO, TRPOConfig, conjugate_gradient
from gdgr_bench.baselines.wall_clock import warn_wall_clock_stop
from tensordict import TensorDict
from torch import nn
from torch.func import functional_call

__all__ = [
    "MAMLConfig",
    "MAMLTRPO",
    "Replay",
    "TaskFn",
    "linear_baseline_advantages",
]

#: Below this advantage std a batch counts as carrying no reward signal.
_MIN_ADVANTAGE_STD = 1e-6

#: ``task_fn(rng) -> env_fn``: draws a task, returns a zero-argument env factory.
TaskFn = Callable[[np.random.Generator], Callable[[], gym.Env]]
Params = dict[str, torch.Tensor]


@dataclass(frozen=True)
class MAMLConfig:
    """Every parameter of :class:`MAMLTRPO`; defaults are the paper's MiniGrid values.

    Attributes:
        adapt_bsz: Episodes per inner-loop batch (``adapt_bsz``).
        adapt_lr: Inner-loop SGD step size (``adapt_lr``).
        adapt_steps: Inner-loop gradient steps (``adapt_steps``).
        meta_bsz: Tasks per meta-iteration (``meta_bsz``).
        gamma: Discount factor.
        tau: GAE lambda (learn2learn's ``tau``).
        max_kl: Trust region of the outer step.
        backtrack_factor: Line-search shrink factor.
        ls_max_steps: Line-search steps before the meta-step is rejected.
        meta_lr: First line-search step size (multiplies the natural step).
        cg_iterations: Conjugate-gradient iterations of the outer step.
        cg_damping: Damping added to the Fisher-vector product.
        first_order: Drop the second-order terms (FOMAML; for ablations only).
        entropy_coeff: Weight ``c`` of the policy's mean entropy, added to both
            the inner A2C objective and the outer surrogate, in reward units
            like :attr:`~gdgr_bench.baselines.trpo.TRPOConfig.entropy_coeff`
            (divided by each batch's advantage std, since advantages are
            normalised); 0: the paper's objectives. The inner steps then
            adapt toward softmax policies over the advantages, not toward
            deterministic ones, and the meta-policy is trained for that.
        baseline_reg: Ridge coefficient of the linear feature baseline.
        hidden: Hidden widths of the policy MLP (as :class:`TRPOConfig`).
        activation: Hidden activation.
        init_std: Initial Gaussian std (continuous actions).
        num_envs: Env copies per task during collection (capped at ``adapt_bsz``);
            1 is cheapest where building an env is slow (MuJoCo).
        max_episode_steps: Truncate meta-training episodes (``None``: the env's limit).
        iterations: Default meta-iterations of :meth:`MAMLTRPO.train`.
        seed: Seed of the weights, the task draws and every collection.
    """

    adapt_bsz: int = 5
    adapt_lr: float = 0.01
    adapt_steps: int = 3
    meta_bsz: int = 5
    gamma: float = 0.99
    tau: float = 1.0
    max_kl: float = 0.01
    backtrack_factor: float = 0.5
    ls_max_steps: int = 15
    meta_lr: float = 1.0
    cg_iterations: int = 10
    cg_damping: float = 1e-5
    first_order: bool = False
    entropy_coeff: float = 0.0
    baseline_reg: float = 1e-2
    hidden: tuple[int, ...] = (100, 100)
    activation: Literal["relu", "tanh"] = "relu"
    init_std: float = 1.0
    num_envs: int = 5
    max_episode_steps: int | None = None
    iterations: int = 150
    seed: int = 0

    def __post_init__(self) -> None:
        checks = [
            ("adapt_bsz", self.adapt_bsz >= 1),
            ("adapt_lr", self.adapt_lr >= 0),
            ("adapt_steps", self.adapt_steps >= 0),
            ("meta_bsz", self.meta_bsz >= 1),
            ("gamma", 0.0 <= self.gamma <= 1.0),
            ("tau", 0.0 <= self.tau <= 1.0),
            ("max_kl", self.max_kl > 0),
            ("backtrack_factor", 0.0 < self.backtrack_factor < 1.0),
            ("ls_max_steps", self.ls_max_steps >= 1),
            ("meta_lr", self.meta_lr > 0),
            ("cg_iterations", self.cg_iterations >= 1),
            ("cg_damping", self.cg_damping >= 0),
            ("entropy_coeff", self.entropy_coeff >= 0),
            ("baseline_reg", self.baseline_reg > 0),
            ("num_envs", self.num_envs >= 1),
            ("max_episode_steps", self.max_episode_steps is None or self.max_episode_steps >= 1),
            ("iterations", self.iterations >= 0),
        ]
        for name, ok in checks:
            if not ok:
                raise ValueError(f"MAMLConfig.{name} has an invalid value: {getattr(self, name)!r}")
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))

    @classmethod
    def minigrid(cls, **overrides: Any) -> MAMLConfig:
        """The paper's MiniGrid hyper-parameters (appendix "MAML-TRPO Hyperparameters")."""
        return cls(**{**dict(adapt_bsz=5, adapt_lr=0.01, meta_bsz=5, gamma=0.99), **overrides})

    @classmethod
    def pointmaze(cls, **overrides: Any) -> MAMLConfig:
        """The paper's PointMaze hyper-parameters (``num_envs=1``: MuJoCo envs build slowly)."""
        base = dict(adapt_bsz=10, adapt_lr=0.1, meta_bsz=10, gamma=0.95, num_envs=1)
        return cls(**{**base, **overrides})

    def to_dict(self) -> dict[str, Any]:
        """The config as JSON-able data (:meth:`from_dict` rebuilds it)."""
        data = asdict(self)
        data["hidden"] = list(data["hidden"])
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MAMLConfig:
        """Rebuild from :meth:`to_dict` (or `asdict`) output; unknown keys are rejected."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown MAMLConfig fields: {sorted(unknown)}")
        return cls(**data)


@dataclass(frozen=True)
class Replay:
    """One collected batch, ready for the losses.

    Attributes:
        observation: Flat observations, float32 ``(N, d)``.
        action: Actions, int64 ``(N,)`` or float32 ``(N, action_dim)``.
        advantage: Normalised GAE advantages, float32 ``(N,)`` (no grad).
        mean_return: Mean undiscounted episode return of the batch.
        advantage_scale: The std the advantages were divided by, so an
            entropy weight in reward units can follow them (1: a batch of one
            step, or of constant advantages).
    """

    observation: torch.Tensor
    action: torch.Tensor
    advantage: torch.Tensor
    mean_return: float
    advantage_scale: float = 1.0


# ------------------------------------------------------------------ baseline
def _episode_time(done: np.ndarray) -> np.ndarray:
    """Step index within its episode for back-to-back episodes, ``(N,)``."""
    t = np.zeros(done.shape[0], dtype=np.float64)
    for i in range(1, done.shape[0]):
        t[i] = 0.0 if done[i - 1] else t[i - 1] + 1.0
    return t


def _features(obs: np.ndarray, t: np.ndarray) -> np.ndarray:
    # rllab's LinearFeatureBaseline features: clipped obs, its square, a cubic in time.
    o = np.clip(obs.astype(np.float64), -10.0, 10.0)
    s = t[:, None] / 100.0
    return np.concatenate([o, o * o, s, s * s, s**3, np.ones_like(s)], axis=1)


def linear_baseline_advantages(
    batch: TensorDict, gamma: float, tau: float, reg: float = 1e-2
) -> np.ndarray:
    """GAE advantages under a linear feature baseline fit on the batch itself.

    The baseline (the paper's "linear state-value function ... polynomial
    features", rllab's ``LinearFeatureBaseline``) is fit by ridge regression of
    the discounted returns on ``[clip(s), clip(s)^2, t, t^2, t^3, 1]``.
    Truncated episodes bootstrap from the baseline's value of the final state;
    terminated ones do not.

    Args:
        batch: Output of :meth:`TRPO.collect` (episodes back to back).
        gamma: Discount factor.
        tau: GAE lambda.
        reg: Ridge coefficient (scaled by the feature Gram matrix's mean diagonal).

    Returns:
        Advantages, float64 ``(N,)``.
    """
    obs = batch["observation"].numpy()
    nxt = batch["next", "observation"].numpy()
    reward = batch["next", "reward"].numpy().reshape(-1).astype(np.float64)
    done = batch["next", "done"].numpy().reshape(-1)
    term = batch["next", "terminated"].numpy().reshape(-1)
    n = obs.shape[0]
    t = _episode_time(done)
    returns = np.zeros(n)
    running = 0.0
    for i in range(n - 1, -1, -1):
        running = reward[i] + gamma * (0.0 if done[i] else running)
        returns[i] = running
    x = _features(obs, t)
    gram = x.T @ x
    ridge = reg * max(float(np.mean(np.diag(gram))), 1e-8)
    weights = np.linalg.solve(gram + ridge * np.eye(x.shape[1]), x.T @ returns)
    values = x @ weights
    next_values = _features(nxt, t + 1.0) @ weights
    next_values = np.where(term, 0.0, next_values)
    delta = reward + gamma * next_values - values
    adv = np.zeros(n)
    running = 0.0
    for i in range(n - 1, -1, -1):
        running = delta[i] + gamma * tau * (0.0 if done[i] else running)
        adv[i] = running
    return adv


# -------------------------------------------------------------------- MAML
class MAMLTRPO:
    """MAML-TRPO meta-training of a TRPO-shaped policy over a task distribution.

    Args:
        task_fn: ``task_fn(rng) -> env_fn`` draws one task (see :data:`TaskFn`);
            it is also called once at construction to read the spaces.
        config: Hyper-parameters (defaults: the paper's MiniGrid values).

    Attributes:
        policy: The meta-policy, a :class:`torchrl.modules.ProbabilisticActor`
            with exactly the keys of :attr:`TRPO.policy` for the same spaces.
        net: Its parameter-holding ``nn.Module`` (``policy.module[0].module``).
        discrete: Whether actions are Discrete.
        iteration: Meta-iterations done.
        total_frames: Env steps taken by meta-training so far.
        history: Per-iteration stats (see :meth:`meta_iteration`).
        resumed_at: The iteration :meth:`load_state_dict` resumed at (0: none).
        resumed_env_steps: The env steps of those iterations, taken by an
            earlier process.
        resumed_seconds: The seconds those iterations took (their history's).
    """

    def __init__(self, task_fn: TaskFn, config: MAMLConfig | None = None) -> None:
        self.config = config if config is not None else MAMLConfig()
        self._task_fn = task_fn
        self._rng = np.random.default_rng([self.config.seed, 7])
        # The meta-policy is built by TRPO itself (one env, closed at once), so
        # its architecture and state-dict keys are TRPO's by construction.
        first_env = task_fn(np.random.default_rng([self.config.seed, 8]))
        template = TRPO(first_env, self._trpo_config(1, 1, self.config.seed))
        template.close()
        self._template = template
        self.policy = template.policy
        self.net: nn.Module = template.policy.module[0].module
        self.discrete = template.discrete
        self.obs_dim = template.obs_dim
        self.action_dim = template.action_dim
        self.action_low, self.action_high = template.action_low, template.action_high
        self.iteration = 0
        self.total_frames = 0
        self.history: list[dict[str, float]] = []
        self.resumed_at = 0
        self.resumed_env_steps = 0
        self.resumed_seconds = 0.0

    # ------------------------------------------------------------ pieces
    def _trpo_config(self, batch: int, num_envs: int, seed: int) -> TRPOConfig:
        cfg = self.config
        return TRPOConfig(
            batch_episodes=batch,
            num_envs=num_envs,
            gamma=cfg.gamma,
            gae_lambda=cfg.tau,
            hidden=cfg.hidden,
            activation=cfg.activation,
            init_std=cfg.init_std,
            max_episode_steps=cfg.max_episode_steps,
            value_epochs=0,
            seed=seed,
        )

    def parameters_dict(self) -> Params:
        """The meta-parameters by name (live tensors, ``requires_grad``)."""
        return dict(self.net.named_parameters())

    def distribution(self, params: Params, obs: torch.Tensor) -> torch.distributions.Distribution:
        """The policy's action distribution under ``params`` for observations ``(N, d)``.

        A ``Categorical`` (discrete) or a diagonal ``Normal`` wrapped in
        ``Independent`` (continuous, before clipping), like :class:`TRPO`'s.
        """
        out = functional_call(self.net, params, (obs,))
        if self.discrete:
            return torch.distributions.Categorical(logits=out)
        loc, scale = out
        return torch.distributions.Independent(torch.distributions.Normal(loc, scale), 1)

    def _entropy_weight(self, replay: Replay) -> float:
        # c is in reward units; the batch's advantages were divided by their std.
        return self.config.entropy_coeff / replay.advantage_scale

    def inner_loss(self, params: Params, replay: Replay) -> torch.Tensor:
        """The inner-loop (A2C) loss ``-mean(log pi(a|s) * A)`` of one batch.

        With ``entropy_coeff`` the policy's mean entropy, weighted in the
        advantages' units, is subtracted.
        """
        dist = self.distribution(params, replay.observation)
        loss = -(dist.log_prob(replay.action) * replay.advantage).mean()
        if self.config.entropy_coeff > 0:
            loss = loss - self._entropy_weight(replay) * dist.entropy().mean()
        return loss

    def adapt(self, params: Params, replay: Replay, create_graph: bool) -> Params:
        """One inner SGD step ``theta - adapt_lr * grad inner_loss``.

        With ``create_graph=True`` the result stays differentiable in ``params``
        (second-order MAML).
        """
        names = list(params)
        grads = torch.autograd.grad(
            self.inner_loss(params, replay),
            [params[k] for k in names],
            create_graph=create_graph,
            retain_graph=create_graph,
        )
        lr = self.config.adapt_lr
        return {k: params[k] - lr * g for k, g in zip(names, grads, strict=True)}

    def _collect(self, trainer: TRPO, params: Params) -> tuple[Replay, int]:
        with torch.no_grad():
            live = dict(trainer.policy.module[0].module.named_parameters())
            for name, value in params.items():
                live[name].copy_(value.detach())
        batch, returns, _ = trainer.collect()
        adv = linear_baseline_advantages(
            batch, self.config.gamma, self.config.tau, self.config.baseline_reg
        )
        scale = 1.0
        if adv.size > 1:
            std = adv.std()
            adv = (adv - adv.mean()) / (std + 1e-8)
            # A batch with no reward signal (constant advantages) has no scale
            # for an entropy weight to follow; dividing c by ~1e-8 would blow
            # up the inner SGD step, which no trust region bounds.
            scale = float(std + 1e-8) if std > _MIN_ADVANTAGE_STD else 1.0
        action = batch["action"]
        replay = Replay(
            observation=batch["observation"],
            action=action.long() if self.discrete else action.float(),
            advantage=torch.as_tensor(adv, dtype=torch.float32),
            mean_return=float(np.mean(returns)),
            advantage_scale=scale,
        )
        return replay, int(batch.shape[0])

    def sample_task(self, env_fn: Callable[[], gym.Env], seed: int) -> tuple[list[Replay], Params]:
        """Run the inner loop on one task.

        Returns:
            ``(replays, adapted)``: the ``adapt_steps`` training batches then the
            validation batch, and the detached adapted parameters that
            collected the validation batch.
        """
        cfg = self.config
        trainer = TRPO(env_fn, self._trpo_config(cfg.adapt_bsz, cfg.num_envs, seed))
        try:
            params = {k: v.detach() for k, v in self.parameters_dict().items()}
            replays = []
            for _ in range(cfg.adapt_steps):
                replay, frames = self._collect(trainer, params)
                self.total_frames += frames
                replays.append(replay)
                params = {k: v.requires_grad_(True) for k, v in params.items()}
                params = {k: v.detach() for k, v in self.adapt(params, replay, False).items()}
            replay, frames = self._collect(trainer, params)
            self.total_frames += frames
            replays.append(replay)
        finally:
            trainer.close()
        return replays, params

    def meta_surrogate(
        self,
        params: Params,
        tasks: list[tuple[list[Replay], Params]],
        create_graph: bool,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean over tasks of the TRPO surrogate loss and ``KL(old || adapted)``.

        The adaptation is replayed from ``params`` on each task's stored
        training batches; with ``create_graph`` both outputs are differentiable
        through the inner steps.
        """
        loss = torch.zeros(())
        kl = torch.zeros(())
        for replays, old_params in tasks:
            adapted = params
            for replay in replays[:-1]:
                adapted = self.adapt(adapted, replay, create_graph)
            valid = replays[-1]
            with torch.no_grad():
                old = self.distribution(old_params, valid.observation)
                old_logp = old.log_prob(valid.action)
            new = self.distribution(adapted, valid.observation)
            ratio = torch.exp(new.log_prob(valid.action) - old_logp)
            loss = loss - (ratio * valid.advantage).mean()
            if self.config.entropy_coeff > 0:
                loss = loss - self._entropy_weight(valid) * new.entropy().mean()
            kl = kl + torch.distributions.kl_divergence(old, new).mean()
        return loss / len(tasks), kl / len(tasks)

    # ---------------------------------------------------------------- train
    def sample_tasks(self) -> list[tuple[list[Replay], Params]]:
        """Draw ``meta_bsz`` tasks and run the inner loop on each (:meth:`sample_task`)."""
        tasks = []
        for _ in range(self.config.meta_bsz):
            env_fn = self._task_fn(self._rng)
            seed = int(self._rng.integers(0, 2**31 - 1))
            tasks.append(self.sample_task(env_fn, seed))
        return tasks

    def meta_step(self, tasks: list[tuple[list[Replay], Params]]) -> dict[str, float]:
        """One TRPO step of the meta-parameters on the meta-surrogate of ``tasks``.

        Returns:
            Stats: ``loss_before`` / ``loss_after`` (meta-surrogate), ``kl``
            (mean ``KL(old || adapted)`` after the step), ``accepted`` (1.0 /
            0.0), ``step_fraction`` (accepted multiple of the natural step).
        """
        cfg = self.config
        params = self.parameters_dict()
        names = list(params)
        plist = [params[k] for k in names]
        loss, kl = self.meta_surrogate(params, tasks, create_graph=not cfg.first_order)
        grad = torch.cat(
            [g.reshape(-1) for g in torch.autograd.grad(loss, plist, retain_graph=True)]
        ).detach()
        # The Fisher of the adapted policies w.r.t. the meta-parameters: the
        # Hessian of the KL, differentiated through the inner steps.
        grad_kl = torch.cat(
            [g.reshape(-1) for g in torch.autograd.grad(kl, plist, create_graph=True)]
        )

        def fvp(v: torch.Tensor) -> torch.Tensor:
            hv = torch.autograd.grad(torch.dot(grad_kl, v), plist, retain_graph=True)
            return torch.cat([h.reshape(-1) for h in hv]) + cfg.cg_damping * v

        step = conjugate_gradient(fvp, grad, iterations=cfg.cg_iterations)
        shs = 0.5 * torch.dot(step, fvp(step)).detach()
        old_loss = float(loss.detach())
        del loss, kl
        stats = {
            "loss_before": old_loss,
            "loss_after": old_loss,
            "kl": 0.0,
            "accepted": 0.0,
            "step_fraction": 0.0,
        }
        if not torch.isfinite(shs) or shs <= 0:
            return stats
        step = step.detach() / torch.sqrt(shs / cfg.max_kl)
        old_vec = torch.nn.utils.parameters_to_vector(plist).detach().clone()
        fraction = cfg.meta_lr
        for _ in range(cfg.ls_max_steps):
            candidate_vec = old_vec - fraction * step
            offset, candidate = 0, {}
            for k in names:
                n = params[k].numel()
                chunk = candidate_vec[offset : offset + n].clone().view_as(params[k])
                candidate[k] = chunk.requires_grad_(True)
                offset += n
            new_loss, new_kl = self.meta_surrogate(candidate, tasks, create_graph=False)
            new_loss_f, new_kl_f = float(new_loss.detach()), float(new_kl.detach())
            if new_loss_f < old_loss and math.isfinite(new_kl_f) and new_kl_f < cfg.max_kl:
                with torch.no_grad():
                    torch.nn.utils.vector_to_parameters(candidate_vec, plist)
                stats.update(
                    accepted=1.0, step_fraction=fraction, kl=new_kl_f, loss_after=new_loss_f
                )
                return stats
            fraction *= cfg.backtrack_factor
        return stats

    def meta_iteration(self) -> dict[str, float]:
        """Sample ``meta_bsz`` tasks, adapt on each, take one TRPO meta-step.

        Returns:
            Stats: ``iteration``, ``pre_return`` (mean return before adaptation),
            ``post_return`` (validation batches, after adaptation), ``frames``,
            ``total_frames``, the :meth:`meta_step` stats and ``seconds``.
        """
        t0 = time.perf_counter()
        frames0 = self.total_frames
        tasks = self.sample_tasks()
        stats = self.meta_step(tasks)
        self.iteration += 1
        out = {
            "iteration": float(self.iteration),
            "pre_return": float(np.mean([r[0].mean_return for r, _ in tasks])),
            "post_return": float(np.mean([r[-1].mean_return for r, _ in tasks])),
            "frames": float(self.total_frames - frames0),
            "total_frames": float(self.total_frames),
            **stats,
            "seconds": time.perf_counter() - t0,
        }
        self.history.append(out)
        return out

    def train(
        self,
        iterations: int | None = None,
        callback: Callable[[dict[str, float]], bool | None] | None = None,
        seconds: float | None = None,
        env_steps: int | None = None,
    ) -> list[dict[str, float]]:
        """Run meta-iterations until ``iterations``, ``seconds`` or ``env_steps`` is spent.

        Args:
            iterations: Most meta-iterations (default ``config.iterations``).
            callback: Called with each iteration's stats; ``True`` stops.
            seconds: Wall-clock cap, checked between iterations.
            env_steps: Env-step cap, checked between iterations.

        Returns:
            The stats of the iterations run now.
        """
        n = self.config.iterations if iterations is None else int(iterations)
        if n < 0:
            raise ValueError(f"iterations must be >= 0, got {n}")
        start, frames0 = time.perf_counter(), self.total_frames
        out: list[dict[str, float]] = []
        for _ in range(n):
            if seconds is not None and time.perf_counter() - start >= seconds:
                warn_wall_clock_stop(
                    logging.getLogger(__name__),
                    "MAML meta-training",
                    seconds,
                    f"{len(out)} of {n} meta-iterations",
                    "meta_seconds, or InitMemory's time budget",
                )
                break
            if env_steps is not None and self.total_frames - frames0 >= env_steps:
                break
            stats = self.meta_iteration()
            out.append(stats)
            if callback is not None and callback(stats):
                break
        return out

    # ------------------------------------------------------------ persistence
    def policy_state_dict(self) -> dict[str, torch.Tensor]:
        """The meta-policy's weights, keyed exactly like :attr:`TRPO.policy`'s."""
        return {k: v.detach().clone() for k, v in self.policy.state_dict().items()}

    def load_policy_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        """Load weights saved by :meth:`policy_state_dict`."""
        self.policy.load_state_dict(state)

    def state_dict(self) -> dict[str, Any]:
        """Everything a resumed meta-training needs (for a training checkpoint).

        The meta-policy, the task generator's state, the counters and the
        history. Each task's inner loop starts from a seed drawn from that
        generator, so nothing else carries over between meta-iterations.
        """
        return {
            "policy": self.policy_state_dict(),
            "rng": self._rng.bit_generator.state,
            "iteration": self.iteration,
            "total_frames": self.total_frames,
            "history": [dict(stats) for stats in self.history],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Resume from :meth:`state_dict` output; sets the three ``resumed_*`` counters."""
        self.load_policy_state_dict(state["policy"])
        self._rng.bit_generator.state = state["rng"]
        self.iteration = self.resumed_at = int(state["iteration"])
        self.total_frames = self.resumed_env_steps = int(state["total_frames"])
        self.history = [dict(stats) for stats in state["history"]]
        self.resumed_seconds = sum(float(stats["seconds"]) for stats in self.history)
