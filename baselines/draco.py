r"""DRACO: goal recognition with one deep-RL policy per goal (Nageris et al., 2024).

Modified to TRPO like the AURA paper ("Baselines": DRACO's PPO swapped for
TRPO so that the RL algorithm does not confound the comparison).

GoalsAdaptation trains, for every candidate goal that is not in memory, one
TRPO policy **from scratch** in the goal's own env ``domain.make_env(goal)``
(observer view, the domain's task reward; every step is counted by the
domain). Trained policies are kept in a memory keyed by
``(domain.domain_id, goal.name)``: a returning goal costs 0 env steps.

RecognitionInference scores each goal ``g`` by a distance between the observed
steps ``O = ((s_1, a_1), ..., (s_N, a_N))`` and ``pi_g`` (the paper's "GR
Methods"), averaged over the steps seen so far:

* continuous actions (PointMaze, Panda): the Wasserstein distance
  ``W(O, pi_g) = E_{(s,a) in O} ||a - a~||_1``, ``a~ ~ pi_g(s)``, computed in
  closed form for TRPO's Gaussian *clipped to the action bounds* (what the
  policy executes), never as ``||a - mean||_1``;
* discrete actions (MiniGrid image view): ``D_KL(pi_g || pi_O)`` with a
  smoothed one-hot pseudo-policy ``pi_O`` of the observed actions. The
  paper's ``pi_g`` is "a goal-dependent softmax policy"; on the paper's
  surrogate TRPO drives it to a deterministic one, so the MiniGrid preset
  trains with an entropy bonus (``TRPOConfig.entropy_coeff``), whose fixed
  point is the Boltzmann policy ``pi_g ~ exp(A_g / c)`` (see the preset in
  :mod:`gdgr_bench.baselines.deep_common`).

The posterior is ``softmax(-d / temperature)``. The default temperature 0.1 is
in the distance's units: for continuous actions in ``[-1, 1]^k`` a goal whose
mean distance per step is 0.1 larger (about a twentieth of the range of one
action coordinate) is ``e`` times less likely; for KL it is 0.1 nat per step.
It changes log-loss and calibration, never the guess (the argmin).

Memory files: with ``memory="shipped"`` the policies are read from
``baselines/memories/draco/`` (files ``<domain_id>__g<goal>.pt`` + ``.json``,
see :mod:`gdgr_bench.baselines.deep_common`); a missing one is logged and
trained. ``memory_dir`` is read first and receives every policy trained.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import torch
from gdgr_bench.baselines.deep_common import (
    DistanceAccumulator,
    DistanceInference,
    EpisodeMonitor,
    MemoryFiles,
    PolicyScorer,
    cap_seconds,
    check_training_aids,
    goal_seed,
    observation_box,
    policy_from_state,
    shaped_env_factory,
    sidecar_config,
    train_policy,
    trimmed_state,
    trpo_config_from_state,
    validate_training_config,
    warn_training_mismatches,
)
from gdgr_bench.baselines.trpo import TRPOConfig

from gdgr_bench.core import Budget, Goal, ObservationStep

__all__ = ["DracoConfig", "DracoRecognizer"]

_LOG = logging.getLogger(__name__)


def _default_trpo() -> TRPOConfig:
    # The paper's TRPO settings (batch 20 episodes, max_kl 0.01, [100, 100] ReLU);
    # 10 env copies side by side instead of 20 keep simulator memory modest.
    return TRPOConfig(num_envs=10)


@dataclass
class DracoConfig:
    """Parameters of :class:`DracoRecognizer`.

    Attributes:
        iterations: Most TRPO iterations per goal (paper: ~350 MiniGrid,
            ~1000 PointMaze, 400 Panda).
        trpo: TRPO hyper-parameters; its ``seed`` is replaced per goal by a
            stable hash of (recognizer seed, domain, goal).
        temperature: ``T`` of ``softmax(-d / T)`` (see the module docstring).
        kl_smoothing: Smoothing of the pseudo-policy ``pi_O`` (discrete).
        kl_direction: ``"policy_to_observed"`` (the paper's ``KL(pi_g || pi_O)``)
            or ``"observed_to_policy"``.
        reward_shaping: Coefficient of potential-based shaping with the
            domain's distance (0: the domain's reward as is, DRACO's setting).
            A training aid for sparse rewards, recorded in results.
        action_cost: Control cost ``c * ||a||^2`` subtracted from the training
            reward at every step
            (:class:`~gdgr_bench.baselines.deep_common.ActionCost`;
            continuous actions only; 0: none, the paper's setting).
        exploring_starts: Share of training episodes that start from a
            uniformly random state instead of the domain's start
            (:class:`~gdgr_bench.baselines.deep_common.ExploringStarts`), so
            each policy is trained at the states an actor heading elsewhere
            passes through (MiniGrid, PointMaze; 0: none, DRACO's setting).
        success_target: Stop a goal's training once its training episodes
            succeed at this rate (``None``: run every iteration).
        success_window: Iterations averaged for ``success_target``.
        min_iterations: Never stop on success before this many iterations.
        max_minutes: Wall-clock cap of one policy's training (``None``: none).
            A cap makes the result depend on machine speed; the shipped
            memories were trained with one (see ``training_preset``).
        recall: Reuse a policy trained earlier in this run when its (domain,
            goal) returns (AURA's goal recall). Memory files
            (``memory="shipped"``, ``memory_dir``) are read whatever this
            says: a run that trains a goal anew each time it returns takes
            ``recall=False`` with ``memory="cold"`` and no ``memory_dir``.
        memory: ``"cold"`` (train everything) or ``"shipped"`` (load the
            package's memory files, train what is missing).
        memory_dir: Folder read before training and written after it.
        log_every: Training progress log period (iterations; INFO level).
        checkpoint_every: Save a training from scratch every this many
            iterations to ``memory_dir`` and resume it from there after an
            interruption, bit for bit (0: never;
            :mod:`~gdgr_bench.baselines.checkpoint`). Needs ``memory_dir``.
    """

    iterations: int = 300
    trpo: TRPOConfig = field(default_factory=_default_trpo)
    temperature: float = 0.1
    kl_smoothing: float = 1e-3
    kl_direction: Literal["policy_to_observed", "observed_to_policy"] = "policy_to_observed"
    reward_shaping: float = 0.0
    action_cost: float = 0.0
    exploring_starts: float = 0.0
    success_target: float | None = None
    success_window: int = 10
    min_iterations: int = 0
    max_minutes: float | None = None
    recall: bool = True
    memory: str = "cold"
    memory_dir: str | None = None
    log_every: int = 10
    checkpoint_every: int = 0

    def __post_init__(self) -> None:
        validate_training_config(self)


class DracoRecognizer(DistanceInference):
    """DRACO with TRPO: one policy per goal, Wasserstein / KL distances.

    Args:
        config: Parameters (defaults: :class:`DracoConfig`).
        seed: Seeds every goal's training (with the domain and goal).

    Attributes:
        grad_updates: TRPO policy updates (iterations) run so far, all goals.
        trained: ``(domain_id, goal name) -> TrainSummary`` dict of each
            policy trained by this instance (for reports).
        artifacts: Every stored memory read, as ``{"name", "sha256"}``
            (:attr:`MemoryFiles.loaded`); the harness writes them into the
            results records.
    """

    name = "draco"
    view = "observation"
    privileged = False

    def __init__(self, config: DracoConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else DracoConfig()
        self.seed = int(seed)
        self.grad_updates = 0
        self.trained: dict[tuple[str, str], dict[str, Any]] = {}
        self._files = MemoryFiles(self.name, self.config.memory, self.config.memory_dir, _LOG)
        self._memory: dict[tuple[str, str], PolicyScorer] = {}
        self._domain: Any = None
        self._goals: tuple[Goal, ...] = ()
        self._scorers: list[PolicyScorer] = []
        self._evidence = DistanceAccumulator()

    @property
    def artifacts(self) -> list[dict[str, str]]:
        """The stored memories read so far (see the class docstring)."""
        return self._files.loaded

    # ------------------------------------------------------------------ phases
    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """Nothing to learn before the goals are known."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Remember the domain; DRACO has no domain-level model.

        Raises:
            ValueError: If the config asks for exploring starts the domain lacks,
                or for a control cost on discrete actions.
        """
        check_training_aids(
            domain, self.name, self.config.exploring_starts, self.config.action_cost
        )
        self._domain = domain
        self._goals = ()
        self._scorers = []

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Recall, load or train (from scratch) one policy per goal.

        A phase budget (``Budget.env_steps`` / ``seconds``) is split evenly over
        the goals that must be trained.

        Raises:
            ValueError: If no domain was given first.
        """
        if self._domain is None:
            raise ValueError("adapt_goals called before adapt_domain")
        domain = self._domain
        goals = tuple(domain.validate_goal(g) for g in goals)
        missing = [g for g in goals if not self._recall(g)]
        share = max(len(missing), 1)
        steps = None if budget.env_steps is None else max(int(budget.env_steps) // share, 1)
        seconds = None if budget.seconds is None else float(budget.seconds) / share
        for goal in missing:
            self._memory[(domain.domain_id, goal.name)] = self._train(goal, steps, seconds)
        self._goals = goals
        self._scorers = [self._memory[(domain.domain_id, g.name)] for g in goals]
        self.reset_problem()

    def observe(self, step: ObservationStep) -> None:
        """Add the step's distance to every goal's policy."""
        obs = np.asarray(step.observation, np.float32).reshape(1, -1)
        self._evidence.add(
            np.array([float(s.distances(obs, [step.action])[0]) for s in self._scorers])
        )

    # ----------------------------------------------------------------- memory
    def scorer(self, goal: Goal | str) -> PolicyScorer:
        """The policy (and its distance) of a goal learned in the adapted domain.

        Raises:
            KeyError: If that goal has no policy in memory.
        """
        name = goal if isinstance(goal, str) else goal.name
        key = (self._domain.domain_id, name)
        if key not in self._memory:
            raise KeyError(f"no DRACO policy for goal {name!r} in {key[0]}")
        return self._memory[key]

    def action_distribution(
        self, observations: np.ndarray, goal: Goal | str
    ) -> torch.distributions.Distribution:
        """The goal's policy at observer-view observations ``(N, ...)`` (a diagnostic).

        Raises:
            KeyError: If that goal has no policy in memory.
        """
        views = np.asarray(observations, np.float32).reshape(len(observations), -1)
        with torch.no_grad():
            return self.scorer(goal).trainer.action_distribution(views)

    def memory_keys(self) -> list[tuple[str, str]]:
        """``(domain_id, goal name)`` of every policy in memory."""
        return sorted(self._memory)

    def _recall(self, goal: Goal) -> bool:
        key = (self._domain.domain_id, goal.name)
        if self.config.recall and key in self._memory:
            return True
        found = self._files.find(*key, bill=self._domain.bill_env_steps)
        if found is None:
            return False
        state, meta, source = found
        warn_training_mismatches(meta, self.config, source, "draco")
        self._memory[key] = self._scorer(state)
        _LOG.info("draco: goal %s of %s loaded from %s", goal.name, key[0], source)
        return True

    def _scorer(self, state: dict[str, Any]) -> PolicyScorer:
        domain = self._domain
        trainer = policy_from_state(
            state, observation_box(domain), domain.action_space, trpo_config_from_state(state)
        )
        return PolicyScorer(trainer, self.config.kl_smoothing, self.config.kl_direction)

    def _train(self, goal: Goal, max_steps: int | None, max_seconds: float | None) -> PolicyScorer:
        cfg = self.config
        domain = self._domain
        trpo = _with_seed(cfg.trpo, goal_seed(self.seed, domain.domain_id, goal.name))

        make = shaped_env_factory(
            domain, cfg.reward_shaping, trpo.gamma, cfg.exploring_starts, cfg.action_cost
        )

        def env_fn(log: list[bool]) -> Any:
            return EpisodeMonitor(make(goal), log)

        trainer, summary = train_policy(
            env_fn,
            trpo,
            cfg.iterations,
            max_env_steps=max_steps,
            max_seconds=cap_seconds(max_seconds, cfg.max_minutes),
            success_target=cfg.success_target,
            success_window=cfg.success_window,
            min_iterations=cfg.min_iterations,
            logger=_LOG,
            label=f"draco {goal.name}",
            log_every=cfg.log_every,
            checkpoint=self._files.checkpoint(domain, goal.name, trpo, cfg),
        )
        self.grad_updates += summary.iterations
        self.trained[(domain.domain_id, goal.name)] = summary.as_dict()
        state = trimmed_state(trainer)
        meta = {
            "recognizer": self.name,
            "kind": "goal-directed",
            "domain_id": domain.domain_id,
            "domain_spec": domain.spec,
            "goal": goal.name,
            "seed": self.seed,
            "trpo_seed": trpo.seed,
            "recognizer_config": sidecar_config(cfg),
            "training": summary.as_dict(),
        }
        self._files.keep(domain.domain_id, goal.name, state, meta, trpo.seed)
        return self._scorer(state)

    def __repr__(self) -> str:
        return f"DracoRecognizer(seed={self.seed}, policies={len(self._memory)})"


def _with_seed(config: TRPOConfig, seed: int) -> TRPOConfig:
    from dataclasses import replace

    return replace(config, seed=int(seed))
