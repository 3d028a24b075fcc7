r"""GC-AURA: AURA with one goal-conditioned TRPO policy per domain (the AURA paper).

* **DomainAdaptation** trains ONE goal-conditioned policy ``pi(a | s, g)`` over
  the domain's whole goal space, in ``domain.make_goal_conditioned_env()``
  (a new goal is drawn at every episode; the policy input is
  ``concat(observation, desired_goal)``). The policy is the AURA memory ``M``
  of the domain: a domain that returns is recalled with 0 env steps.
* **GoalsAdaptation** is zero-shot by default: any candidate goal is served by
  the goal-conditioned policy, 0 env steps. Two options of the paper:
  *few-shot* fine-tuning (``fine_tune_iterations = k > 0``: ``k`` TRPO
  iterations in ``domain.make_env(goal)``, starting from the goal-conditioned
  weights, the goal still fed to the input) and *goal recall* (``recall``: a
  goal fine-tuned before is reused, 0 env steps). With ``relative_goal`` the
  goal input is ``concat(g, g - p)``, ``p`` the actor's position in goal
  coordinates (PointMaze, Panda; not MiniGrid's egocentric image).
* **RecognitionInference** scores each candidate goal ``g`` by feeding **that
  goal** into the policy with each observed state, ``pi(. | s_i, g)``, and
  measuring the paper's distance to the observed actions, averaged over the
  steps: the Wasserstein ``E ||a - a~||_1`` (closed form, clipped Gaussian) for
  continuous actions, ``D_KL(pi_g || pi_O)`` for discrete ones. The posterior
  is ``softmax(-d / temperature)`` (0.1 by default, in the distance's units;
  see :mod:`gdgr_bench.baselines.draco`).

Memory files (see :mod:`gdgr_bench.baselines.deep_common`): the domain policy
is ``<domain_id>__gc.pt`` + ``.json``, a fine-tuned goal policy
``<domain_id>__g<goal>.pt``. ``memory="shipped"`` reads
``baselines/memories/gc-aura/`` (missing files are logged and trained);
``memory_dir`` is read first and receives what is trained.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import torch
from gdgr_bench.baselines.deep_common import (
    DistanceAccumulator,
    DistanceInference,
    EpisodeMonitor,
    FixedGoalObservation,
    MemoryFiles,
    PolicyScorer,
    RelativeGoalObservation,
    cap_seconds,
    check_relative_goal,
    check_training_aids,
    goal_conditioned_space,
    goal_inputs,
    goal_seed,
    policy_from_state,
    shaped_env_factory,
    sidecar_config,
    train_policy,
    training_env,
    trimmed_state,
    trpo_config_from_state,
    validate_training_config,
    warn_training_mismatches,
)
from gdgr_bench.baselines.trpo import TRPOConfig

from gdgr_bench.core import Budget, Goal, ObservationStep

__all__ = ["GCAuraConfig", "GCAuraRecognizer"]

_LOG = logging.getLogger(__name__)


def _default_trpo() -> TRPOConfig:
    return TRPOConfig(num_envs=10)


@dataclass
class GCAuraConfig:
    """Parameters of :class:`GCAuraRecognizer`.

    Attributes:
        iterations: Most TRPO iterations of the goal-conditioned training
            (the paper: perfect PandaReach F1 after ~600).
        trpo: TRPO hyper-parameters; ``seed`` is replaced by a stable hash of
            (recognizer seed, domain).
        temperature: ``T`` of ``softmax(-d / T)``.
        kl_smoothing: Pseudo-policy smoothing (discrete actions).
        kl_direction: ``"policy_to_observed"`` (paper) or ``"observed_to_policy"``.
        reward_shaping: Potential-based shaping coefficient with the domain's
            distance (0: the domain's reward as is). A training aid only.
        action_cost: Control cost ``c * ||a||^2`` subtracted from the training
            reward at every step
            (:class:`~gdgr_bench.baselines.deep_common.ActionCost`;
            continuous actions only; 0: none, the paper's setting).
        exploring_starts: Share of training episodes (fine-tunes too) that
            start from a uniformly random state
            (:class:`~gdgr_bench.baselines.deep_common.ExploringStarts`;
            MiniGrid, PointMaze; 0: none).
        success_target: Stop training once training episodes succeed at this
            rate (``None``: run every iteration).
        success_window: Iterations averaged for ``success_target``.
        min_iterations: Never stop on success before this many iterations.
        max_minutes: Wall-clock cap of one policy's training (``None``: none).
            A cap makes the result depend on machine speed; the shipped
            memories were trained with one (see ``training_preset``).
        fine_tune_iterations: Few-shot adaptation: TRPO iterations per new goal
            in ``make_env(goal)`` from the goal-conditioned policy (0: zero-shot).
        recall: Reuse a goal's fine-tuned policy when the goal returns later
            in this run. Memory files
            (``memory="shipped"``, ``memory_dir``) are read whatever this
            says: a run that trains a goal anew each time it returns takes
            ``recall=False`` with ``memory="cold"`` and no ``memory_dir``.
        relative_goal: Feed the policy ``concat(g, g - p)`` instead of ``g``,
            ``p`` the actor's position in goal coordinates
            (:func:`~gdgr_bench.baselines.deep_common.goal_inputs`). Needs a
            domain whose observation holds the position (not MiniGrid).
        memory: ``"cold"`` or ``"shipped"`` (load the package's memories).
        memory_dir: Folder read before training and written after it.
        log_every: Training progress log period (iterations; INFO level).
        checkpoint_every: Save a training from scratch every this many
            iterations to ``memory_dir`` and resume it from there after an
            interruption, bit for bit (0: never;
            :mod:`~gdgr_bench.baselines.checkpoint`). Needs ``memory_dir``.
    """

    iterations: int = 600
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
    fine_tune_iterations: int = 0
    recall: bool = True
    relative_goal: bool = False
    memory: str = "cold"
    memory_dir: str | None = None
    log_every: int = 10
    checkpoint_every: int = 0

    def __post_init__(self) -> None:
        validate_training_config(self, [("fine_tune_iterations", self.fine_tune_iterations >= 0)])


class GCAuraRecognizer(DistanceInference):
    """GC-AURA: a goal-conditioned TRPO policy, zero-shot over new goals.

    Args:
        config: Parameters (defaults: :class:`GCAuraConfig`).
        seed: Seeds the training (with the domain / goal).

    Attributes:
        grad_updates: TRPO policy updates (iterations) run so far.
        trained: ``(domain_id, goal name or None) -> TrainSummary`` dict of
            every policy this instance trained.
        artifacts: Every stored memory read, as ``{"name", "sha256"}``
            (:attr:`MemoryFiles.loaded`); the harness writes them into the
            results records.
    """

    name = "gc-aura"
    view = "observation"
    privileged = False

    def __init__(self, config: GCAuraConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else GCAuraConfig()
        self.seed = int(seed)
        self.grad_updates = 0
        self.trained: dict[tuple[str, str | None], dict[str, Any]] = {}
        self._files = MemoryFiles(self.name, self.config.memory, self.config.memory_dir, _LOG)
        self._domain_memory: dict[str, tuple[PolicyScorer, dict[str, Any]]] = {}
        self._goal_memory: dict[tuple[str, str], PolicyScorer] = {}
        self._domain: Any = None
        self._gc: PolicyScorer | None = None
        self._gc_state: dict[str, Any] | None = None
        self._goals: tuple[Goal, ...] = ()
        self._goal_array = np.zeros((0, 0), np.float32)
        self._scorers: list[PolicyScorer] = []
        self._evidence = DistanceAccumulator()

    @property
    def artifacts(self) -> list[dict[str, str]]:
        """The stored memories read so far (see the class docstring)."""
        return self._files.loaded

    # ------------------------------------------------------------------ phases
    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """Nothing before a domain arrives (policies are trained per domain)."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Recall, load or train the domain's goal-conditioned policy.

        Raises:
            ValueError: If the config asks for exploring starts or a relative
                goal input the domain lacks, or a control cost on discrete
                actions, or a stored policy reads the other goal input.
        """
        check_training_aids(
            domain, self.name, self.config.exploring_starts, self.config.action_cost
        )
        check_relative_goal(domain, self.config.relative_goal, self.name)
        key = domain.domain_id
        if key not in self._domain_memory:
            found = self._files.find(key, None, bill=domain.bill_env_steps)
            if found is not None:
                state, meta, source = found
                self._check_goal_input(meta, source)
                _LOG.info("gc-aura: goal-conditioned policy of %s loaded from %s", key, source)
            else:
                state = self._train_gc(domain, budget)
            self._domain_memory[key] = (self._scorer(state, domain), state)
        # Switch only now: a load or a training that raised leaves the recognizer
        # in its last domain, whole, as every other reference recognizer does.
        self._domain = domain
        self._goals = ()
        self._scorers = []
        self._gc, self._gc_state = self._domain_memory[key]

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Zero-shot (0 env steps), or few-shot fine-tuning per goal when configured.

        Raises:
            ValueError: If no domain was given first.
        """
        if self._domain is None or self._gc is None:
            raise ValueError("adapt_goals called before adapt_domain")
        domain = self._domain
        goals = tuple(domain.validate_goal(g) for g in goals)
        scorers: list[PolicyScorer] = []
        k = self.config.fine_tune_iterations
        if k > 0:
            missing = [g for g in goals if not self._recall_goal(g)]
            share = max(len(missing), 1)
            steps = None if budget.env_steps is None else max(int(budget.env_steps) // share, 1)
            seconds = None if budget.seconds is None else float(budget.seconds) / share
            for goal in missing:
                self._goal_memory[(domain.domain_id, goal.name)] = self._fine_tune(
                    goal, steps, seconds
                )
            scorers = [self._goal_memory[(domain.domain_id, g.name)] for g in goals]
        else:
            scorers = [self._gc] * len(goals)
        self._goals = goals
        self._scorers = scorers
        self._goal_array = np.stack([g.as_array() for g in goals]).astype(np.float32)
        self.reset_problem()

    def observe(self, step: ObservationStep) -> None:
        """Score the step under ``pi(. | s, g)`` for every candidate goal ``g``."""
        inputs = self._policy_inputs(step.observation, self._goal_array)
        if self._gc is not None and all(s is self._gc for s in self._scorers):
            # One batched forward pass: the same network, a different goal per row.
            step_distances = self._gc.distances(inputs, [step.action] * len(self._goals))
        else:
            step_distances = np.array(
                [
                    float(scorer.distances(inputs[i : i + 1], [step.action])[0])
                    for i, scorer in enumerate(self._scorers)
                ]
            )
        self._evidence.add(step_distances)

    def _policy_inputs(self, observation: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """``concat(view, goal part)`` of one observation, one row per goal of ``goals``."""
        view = np.asarray(observation, np.float32).reshape(1, -1)
        goal_part = goal_inputs(self._domain, observation, goals, self.config.relative_goal)
        return np.concatenate([np.repeat(view, len(goals), axis=0), goal_part], axis=1)

    def action_distribution(
        self, observations: np.ndarray, goal: Goal | str
    ) -> torch.distributions.Distribution:
        """``pi(. | s, goal)`` at observer-view observations ``(N, ...)`` (a diagnostic).

        The policy recognition scores ``goal`` with: its fine-tuned copy if one
        was made for the current goal set, else the domain's goal-conditioned one.

        Raises:
            RuntimeError: Before ``adapt_domain``.
        """
        if self._gc is None:
            raise RuntimeError("action_distribution needs adapt_domain first")
        target = self._domain.validate_goal(goal) if isinstance(goal, str) else goal
        current = {g.name: s for g, s in zip(self._goals, self._scorers, strict=True)}
        scorer = current.get(target.name, self._gc)
        goal_row = target.as_array()[None, :].astype(np.float32)
        inputs = np.concatenate([self._policy_inputs(view, goal_row) for view in observations])
        with torch.no_grad():
            return scorer.trainer.action_distribution(inputs)

    # ----------------------------------------------------------------- memory
    def memory_keys(self) -> list[tuple[str, str | None]]:
        """``(domain_id, None)`` for domain policies, ``(domain_id, goal)`` for fine-tuned ones."""
        keys: list[tuple[str, str | None]] = [(d, None) for d in self._domain_memory]
        return sorted(keys, key=str) + sorted(self._goal_memory)

    def _scorer(self, state: dict[str, Any], domain: Any) -> PolicyScorer:
        trainer = policy_from_state(
            state,
            goal_conditioned_space(domain, self.config.relative_goal),
            domain.action_space,
            trpo_config_from_state(state),
        )
        return PolicyScorer(trainer, self.config.kl_smoothing, self.config.kl_direction)

    def _meta(self, domain: Any, goal: Goal | None, trpo: TRPOConfig, summary: Any) -> dict:
        values = sidecar_config(self.config)
        meta: dict[str, Any] = {
            "recognizer": self.name,
            "kind": "goal-conditioned" if goal is None else "goal-conditioned-fine-tuned",
            "domain_id": domain.domain_id,
            "domain_spec": domain.spec,
            "seed": self.seed,
            "trpo_seed": trpo.seed,
            "recognizer_config": values,
            "training": summary.as_dict(),
        }
        if goal is None:
            meta["goal_space"] = _goal_space(domain)
        else:
            meta["goal"] = goal.name
        return meta

    def _train_gc(self, domain: Any, budget: Budget) -> dict[str, Any]:
        cfg = self.config
        trpo = replace(cfg.trpo, seed=goal_seed(self.seed, domain.domain_id, None))

        def env_fn(log: list[bool]) -> Any:
            env = training_env(
                domain.make_goal_conditioned_env(),
                domain,
                None,
                cfg.reward_shaping,
                trpo.gamma,
                cfg.exploring_starts,
                cfg.action_cost,
            )
            if cfg.relative_goal:
                env = RelativeGoalObservation(env, domain)
            return EpisodeMonitor(env, log)

        trainer, summary = train_policy(
            env_fn,
            trpo,
            cfg.iterations,
            max_env_steps=budget.env_steps,
            max_seconds=cap_seconds(budget.seconds, cfg.max_minutes),
            success_target=cfg.success_target,
            success_window=cfg.success_window,
            min_iterations=cfg.min_iterations,
            logger=_LOG,
            label=f"gc-aura {domain.family}",
            log_every=cfg.log_every,
            checkpoint=self._files.checkpoint(domain, None, trpo, cfg),
        )
        self.grad_updates += summary.iterations
        self.trained[(domain.domain_id, None)] = summary.as_dict()
        state = trimmed_state(trainer)
        meta = self._meta(domain, None, trpo, summary)
        self._files.keep(domain.domain_id, None, state, meta, trpo.seed)
        return state

    def _recall_goal(self, goal: Goal) -> bool:
        key = (self._domain.domain_id, goal.name)
        if self.config.recall and key in self._goal_memory:
            return True
        found = self._files.find(*key, bill=self._domain.bill_env_steps)
        if found is None:
            return False
        state, meta, source = found
        self._check_goal_input(meta, source, ("iterations", "fine_tune_iterations"))
        self._goal_memory[key] = self._scorer(state, self._domain)
        _LOG.info("gc-aura: fine-tuned goal %s of %s loaded from %s", goal.name, key[0], source)
        return True

    def _check_goal_input(
        self, meta: dict[str, Any], source: str, budgets: Sequence[str] = ("iterations",)
    ) -> None:
        """Raise ValueError if a stored policy reads another goal input than the config.

        Other training settings are only warned of (:func:`warn_training_mismatches`,
        with the iteration ``budgets`` that trained it: a fine-tune's its own too).
        """
        warn_training_mismatches(meta, self.config, source, "gc-aura", budgets)
        stored = bool(meta.get("recognizer_config", {}).get("relative_goal", False))
        if stored != self.config.relative_goal:
            raise ValueError(
                f"gc-aura: the policy in {source} was trained with relative_goal={stored}, "
                f"but this config has relative_goal={self.config.relative_goal}; set it to "
                f"{stored} or train a new policy (memory='cold')"
            )

    def _fine_tune(self, goal: Goal, max_steps: int | None, max_seconds: float | None) -> Any:
        cfg = self.config
        domain = self._domain
        assert self._gc_state is not None
        base = trpo_config_from_state(self._gc_state)
        trpo = replace(
            cfg.trpo,
            hidden=base.hidden,
            activation=base.activation,
            seed=goal_seed(self.seed, domain.domain_id, goal.name),
        )

        make = shaped_env_factory(
            domain, cfg.reward_shaping, trpo.gamma, cfg.exploring_starts, cfg.action_cost
        )

        def env_fn(log: list[bool]) -> Any:
            env: Any = FixedGoalObservation(make(goal), goal)
            if cfg.relative_goal:
                env = RelativeGoalObservation(env, domain)
            return EpisodeMonitor(env, log)

        trainer, summary = train_policy(
            env_fn,
            trpo,
            cfg.fine_tune_iterations,
            init_state=self._gc_state,
            max_env_steps=max_steps,
            max_seconds=cap_seconds(max_seconds, cfg.max_minutes),
            logger=_LOG,
            label=f"gc-aura fine-tune {goal.name}",
            log_every=cfg.log_every,
        )
        self.grad_updates += summary.iterations
        self.trained[(domain.domain_id, goal.name)] = summary.as_dict()
        state = trimmed_state(trainer)
        meta = self._meta(domain, goal, trpo, summary)
        self._files.keep(domain.domain_id, goal.name, state, meta, trpo.seed)
        return self._scorer(state, domain)

    def __repr__(self) -> str:
        return f"GCAuraRecognizer(seed={self.seed}, domains={len(self._domain_memory)})"


def _goal_space(domain: Any) -> dict[str, Any]:
    """JSON description of a domain's goal space for the memory sidecar."""
    if domain.discrete_goals:
        return {"discrete": True, "goals": [g.name for g in domain.all_goals()]}
    from gdgr_bench.domains.panda import GOAL_HIGH, GOAL_LOW

    if domain.family == "panda-reach":
        return {"discrete": False, "low": GOAL_LOW.tolist(), "high": GOAL_HIGH.tolist()}
    return {"discrete": False, "goal_dim": int(domain.goal_dim)}
