"""Meta-AURA: a MAML-TRPO meta-policy over the prior's domains, fine-tuned per goal.

The AURA paper's Meta-RL implementation ("Meta-AURA"), on this package's phases:

* **InitMemory.** Meta-train a goal-blind policy ``pi_theta(a|s)`` by MAML-TRPO
  (:class:`~gdgr_bench.baselines.maml.MAMLTRPO`) over tasks ``(D, g)``: ``D``
  uniform over the prior domains ``p_D``, ``g`` uniform over ``D``'s goal space.
  Tasks share the observer view and the action space and differ in transitions
  (lava, maze walls) and rewards (the goal). The goal is never an input: the
  few-shot adaptation has to find it, as in the paper. Every env is built by
  ``domain.make_env(goal)``, so meta-training steps count as the phase's cost.
  With ``memory="shipped"`` the meta-policy trained by
  ``scripts/train_meta_aura.py`` is loaded from ``baselines/memories/meta-aura/``
  instead (torch ``state_dict`` read with ``weights_only=True`` + a JSON sidecar
  with the config, the prior's hash and the seed) and the phase costs nothing.
* **DomainAdaptation.** Nothing (the paper: constant; the meta-policy covers it).
* **GoalsAdaptation.** Per candidate goal: fine-tune a copy of the meta-policy
  with TRPO (:class:`~gdgr_bench.baselines.trpo.TRPO`, the paper's fine-tuning
  hyper-parameters) in ``domain.make_env(goal)``. Options:
  ``goal_conditioned=True`` fine-tunes *one* policy over all candidate goals
  (its first layer widened by the goal, the new columns initialised at zero, so
  it starts as the meta-policy); ``recall=True`` reuses a policy fine-tuned
  earlier for the same ``(domain_id, goal name)`` (or goal set) with 0 env steps.
* **RecognitionInference.** The distance between the observed steps and each
  goal's policy -- :func:`~gdgr_bench.baselines.distances.kl_divergence` for
  discrete actions, :func:`~gdgr_bench.baselines.distances.wasserstein_l1` (the
  clipped Gaussian the TRPO policy executes) for continuous ones -- then
  :func:`~gdgr_bench.baselines.distances.posterior_from_distances`.
* **UpdateMemory.** Nothing beyond the recall memory filled when learning.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
import warnings
import zlib
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import torch
from gdgr_bench.baselines.checkpoint import TrainingCheckpoint
from gdgr_bench.baselines.deep_common import (
    CHECKPOINT_SUFFIX,
    DistanceAccumulator,
    DistanceInference,
    EpisodeMonitor,
    MemoryMismatchWarning,
    PolicyScorer,
    SuccessWindow,
    check_training_aids,
    loaded_file,
    memory_source,
    shaped_env_factory,
)
from gdgr_bench.baselines.deep_common import load_memory as load_memory_file
from gdgr_bench.baselines.deep_common import save_memory as save_memory_file
from gdgr_bench.baselines.maml import MAMLTRPO, MAMLConfig
from gdgr_bench.baselines.trpo import TRPO, TRPOConfig
from gdgr_bench.baselines.wall_clock import warn_wall_clock_stop

from gdgr_bench.core import Budget, Goal, ObservationStep
from gdgr_bench.domains.minigrid import random_lava_domains
from gdgr_bench.domains.pointmaze import random_maze_domains
from gdgr_bench.status import report_status
from gdgr_bench.suites import get_suite

__all__ = [
    "MEMORY_DIR",
    "MEMORY_FORMAT",
    "MetaAuraConfig",
    "MetaAuraRecognizer",
    "CandidateGoalEnv",
    "draw_task",
    "finetune_config",
    "load_memory",
    "maml_config_for",
    "meta_training_checkpoint",
    "memory_config_differences",
    "meta_policy_sidecar",
    "meta_train",
    "meta_training_aids",
    "prior_hash",
    "save_memory",
]

_LOG = logging.getLogger(__name__)

#: Where the shipped meta-policies live (``<family>.pt`` + ``<family>.json``).
MEMORY_DIR = Path(__file__).resolve().parent / "memories" / "meta-aura"
MEMORY_FORMAT = "gdgr_bench.meta-aura/1"

#: Meta-iterations per family when the config does not say (the paper: 150 / 50).
_META_ITERATIONS = {"minigrid": 150, "pointmaze": 50}


@dataclass(frozen=True)
class MetaAuraConfig:
    """Parameters of :class:`MetaAuraRecognizer`.

    Attributes:
        memory: ``"cold"`` meta-trains in InitMemory (everything measured);
            ``"shipped"`` loads the meta-policy from ``memory_dir``.
        memory_dir: Directory of shipped memories (``None``: :data:`MEMORY_DIR`);
            with ``checkpoint_every``, a cold InitMemory's checkpoint goes there.
        strict_prior: With ``memory="shipped"``, raise ``ValueError`` when the
            suite's prior differs from the one the memory was trained on
            (otherwise the family's meta-policy is used and the mismatch noted
            in :attr:`MetaAuraRecognizer.stats`).
        meta_prior: Id of the suite whose prior ``p_D`` InitMemory meta-trains
            on (and a shipped memory is checked against) in place of the prior
            of the suite being run; ``None``: the run's own. The paper's suites
            hold only their test domain in the prior, while Meta-AURA's protocol
            meta-trains on other domains (MiniGrid lava layouts, 6x6-9x9 mazes)
            and adapts to the held-out test domain; the family presets point
            here at the dynamic suites, whose priors the shipped meta-policies
            were trained on.
        meta_random_mazes: PointMaze: InitMemory meta-trains on this many
            random 6x6-9x9 mazes drawn from ``seed``
            (:func:`~gdgr_bench.domains.pointmaze.random_maze_domains`) in place
            of the run's prior or ``meta_prior``, and a shipped memory is
            checked against that prior. Like the meta-policy's init, the draw
            follows the run's seed: a cold run at seed ``S`` meta-trains what
            ``scripts/train_meta_aura.py --random-mazes N --seed S`` does. The
            paper's prior is a distribution of such mazes, of which the dynamic
            suite's prior holds 8; using more of it is a recognizer's choice,
            outside the suite's ``p_D``. 0: the prior as given.
        meta_random_layouts: MiniGrid: the same with this many random 9x9
            layouts of 0-4 lava tiles drawn from ``seed``
            (:func:`~gdgr_bench.domains.minigrid.random_lava_domains`, the
            issue's "random goal locations and 0-4 lava tiles"), never one of
            the held-out test layouts of ``gdgr/minigrid-dynamic-v0``
            (:data:`HELD_OUT_SUITE`). Empty 9x9, the test domain of
            ``gdgr/minigrid-aura-v0``, is one of these layouts (0 tiles), as
            in the paper's prior; the dynamic suite's 8 prior layouts hold
            1-4 tiles. 0: the prior as given.
        meta_iterations: MAML-TRPO meta-iterations (``None``: 150 MiniGrid, 50 PointMaze).
        meta_seconds: Wall-clock cap of meta-training (``None``: none).
        meta_overrides: ``MAMLConfig`` fields overriding the paper's per-family values.
            Like every ``meta_*`` field it shapes a cold InitMemory; a shipped
            memory keeps the config it was trained with (its sidecar's
            ``maml_config``), and loading it warns of every setting that
            differs (:func:`memory_config_differences`).
        finetune_iterations: TRPO fine-tuning iterations per goal (or per goal set).
        finetune_batch_episodes: Episodes per fine-tuning iteration (paper: 20).
        finetune_gamma: Discount of fine-tuning (paper: 0.99).
        finetune_tau: GAE lambda of fine-tuning (paper: 1.0).
        finetune_max_kl: Trust region of fine-tuning (paper: 0.01).
        finetune_num_envs: Env copies stepped side by side while fine-tuning.
        finetune_success_target: Stop a fine-tune before ``finetune_iterations``
            once its training episodes of the last ``finetune_success_window``
            iterations reach the goal at this rate (DRACO's stopping rule);
            ``None``: always run ``finetune_iterations``.
        finetune_success_window: Iterations averaged for ``finetune_success_target``.
        finetune_min_iterations: Never stop on success before this many
            iterations (nor before the window is full).
        finetune_init_temperature: Each fine-tune starts from the meta-policy
            widened by this factor (:meth:`~baselines.trpo.TRPO.soften_policy`:
            logits divided by it, or the Gaussian std multiplied by it); 1: the
            meta-policy as meta-trained. Meant to keep a short fine-tune from
            inheriting the meta-policy's certainty on the routes to other
            goals, where recognition compares it with an actor heading
            elsewhere. On MiniGrid it lowered the accuracy from the unshaped
            meta-policy and raised it from the shaped one of the preset before
            stop 36, which set 4; the preset since then (an entropy bonus in
            meta-training) fine-tunes undivided, at 1, where dividing by 4
            scored lower (see the MiniGrid preset's comment in
            ``deep_common``).
        finetune_entropy_coeff: Weight of the policy's mean entropy in each
            fine-tune's TRPO surrogate, in reward units
            (:attr:`~baselines.trpo.TRPOConfig.entropy_coeff`): the fine-tune
            then heads for a Boltzmann policy over its advantages instead of a
            deterministic one. 0: the paper's surrogate.
        goal_conditioned: Fine-tune one goal-conditioned policy over the goal set.
        recall: Reuse policies fine-tuned earlier in this run when the same
            domain and goal(s) return (fine-tunes are kept in memory only, never
            in files).
        reward_shaping: Potential-based shaping (steps per unit of the domain's
            distance, :class:`~gdgr_bench.baselines.deep_common.PotentialShaping`)
            of every fine-tuning env; 0: the domain's reward as is. A training
            aid for PointMaze's sparse reward.
        meta_reward_shaping: The same for the meta-training envs of
            InitMemory (the shipped PointMaze meta-policy was trained unshaped).
        exploring_starts: Share of the episodes of every fine-tuning env that
            start from a uniformly random state
            (:class:`~gdgr_bench.baselines.deep_common.ExploringStarts`), so a
            goal's fine-tuned policy is trained where an actor heading for
            another goal passes (0: the domain's start, the paper's setting).
        meta_exploring_starts: The same share for the meta-training envs of
            InitMemory: from random starts the meta-policy cannot settle on
            one sweep from the domain's start (see the MiniGrid preset).
        action_cost: Control cost ``c * ||a||^2`` subtracted from the reward
            of every fine-tuning env
            (:class:`~gdgr_bench.baselines.deep_common.ActionCost`, GC-AURA's
            PointMaze aid: the domain's reward spares no force, and the paper's
            distance compares the force with the actor's); continuous actions
            only. 0: the domain's reward.
        meta_action_cost: The same for the meta-training envs of InitMemory,
            so that the init the fine-tunes start from pushes as the
            fine-tunes' reward asks.
        temperature: Posterior temperature ``T`` of ``softmax(-d / T)``.
        kl_smoothing: Smoothing of the observation pseudo-policy (discrete).
        kl_direction: ``"policy_to_observed"`` (the paper's) or ``"observed_to_policy"``.
        seed: Seed of meta-training and of every fine-tune.
        checkpoint_every: A cold InitMemory saves its meta-training every this
            many meta-iterations and at its end, to
            ``<memory_dir>/<family>.s<seed>.checkpoint.pt``, and resumes from it: an
            interrupted one where it stopped, a finished one at its end
            (billing its env steps, not meta-training again), to the
            uninterrupted meta-policy bit for bit
            (:mod:`~gdgr_bench.baselines.checkpoint`). 0: never. Needs
            ``memory_dir``.
    """

    memory: Literal["cold", "shipped"] = "cold"
    memory_dir: str | None = None
    strict_prior: bool = False
    meta_prior: str | None = None
    meta_random_mazes: int = 0
    meta_random_layouts: int = 0
    meta_iterations: int | None = None
    meta_seconds: float | None = None
    meta_overrides: dict[str, Any] = field(default_factory=dict)
    finetune_iterations: int = 10
    finetune_batch_episodes: int = 20
    finetune_gamma: float = 0.99
    finetune_tau: float = 1.0
    finetune_max_kl: float = 0.01
    finetune_num_envs: int = 20
    finetune_success_target: float | None = None
    finetune_success_window: int = 10
    finetune_min_iterations: int = 0
    finetune_init_temperature: float = 1.0
    finetune_entropy_coeff: float = 0.0
    goal_conditioned: bool = False
    recall: bool = True
    reward_shaping: float = 0.0
    exploring_starts: float = 0.0
    meta_exploring_starts: float = 0.0
    meta_reward_shaping: float = 0.0
    action_cost: float = 0.0
    meta_action_cost: float = 0.0
    temperature: float = 0.1
    kl_smoothing: float = 1e-3
    kl_direction: Literal["policy_to_observed", "observed_to_policy"] = "policy_to_observed"
    seed: int = 0
    checkpoint_every: int = 0

    def __post_init__(self) -> None:
        if self.memory not in ("cold", "shipped"):
            raise ValueError(f"memory must be 'cold' or 'shipped', got {self.memory!r}")
        every = self.checkpoint_every
        if isinstance(every, bool) or not isinstance(every, int) or every < 0:
            raise ValueError(f"checkpoint_every must be an integer >= 0, got {every!r}")
        if every and self.memory_dir is None:
            raise ValueError(
                f"checkpoint_every={every} needs a memory_dir to keep the checkpoint in"
            )
        for name in ("meta_random_mazes", "meta_random_layouts"):
            count = getattr(self, name)
            if isinstance(count, bool) or not isinstance(count, int) or count < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {count!r}")
        if self.meta_random_mazes and self.meta_random_layouts:
            raise ValueError(
                "meta_random_mazes (PointMaze) and meta_random_layouts (MiniGrid) "
                "exclude each other"
            )
        if self.meta_iterations is not None and self.meta_iterations < 0:
            raise ValueError(f"meta_iterations must be >= 0, got {self.meta_iterations}")
        if self.meta_seconds is not None and not self.meta_seconds > 0:  # NaN too
            raise ValueError(f"meta_seconds must be positive, got {self.meta_seconds}")
        for name in ("finetune_iterations", "finetune_min_iterations"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        target = self.finetune_success_target
        if target is not None and not 0 < target <= 1:
            raise ValueError(f"finetune_success_target must lie in (0, 1], got {target!r}")
        for name in ("finetune_batch_episodes", "finetune_num_envs", "finetune_success_window"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.finetune_gamma <= 1.0 or not 0.0 <= self.finetune_tau <= 1.0:
            raise ValueError("finetune_gamma and finetune_tau must lie in [0, 1]")
        if not self.finetune_max_kl > 0:  # NaN too
            raise ValueError(f"finetune_max_kl must be positive, got {self.finetune_max_kl}")
        if not self.finetune_entropy_coeff >= 0:
            raise ValueError(
                f"finetune_entropy_coeff must be >= 0, got {self.finetune_entropy_coeff}"
            )
        for name in ("reward_shaping", "meta_reward_shaping", "action_cost", "meta_action_cost"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("exploring_starts", "meta_exploring_starts"):
            share = getattr(self, name)
            if isinstance(share, bool) or not 0 <= share <= 1:
                raise ValueError(f"{name} must lie in [0, 1], got {share!r}")
        if not self.temperature > 0:
            raise ValueError(f"temperature must be positive, got {self.temperature}")
        if not self.finetune_init_temperature > 0:
            raise ValueError(
                "finetune_init_temperature must be positive, "
                f"got {self.finetune_init_temperature!r}"
            )
        if not 0.0 < self.kl_smoothing <= 1.0:
            raise ValueError(f"kl_smoothing must be in (0, 1], got {self.kl_smoothing}")
        if self.kl_direction not in ("policy_to_observed", "observed_to_policy"):
            raise ValueError(f"unknown kl_direction {self.kl_direction!r}")
        if self.meta_prior is not None:
            try:
                get_suite(self.meta_prior)
            except KeyError as exc:
                raise ValueError(f"meta_prior: {exc.args[0]}") from None
        unknown = set(self.meta_overrides) - set(MAMLConfig.__dataclass_fields__)
        if unknown:
            raise ValueError(f"meta_overrides has unknown MAMLConfig fields: {sorted(unknown)}")


# ------------------------------------------------------------------ helpers
def prior_hash(prior_domains: Sequence[Any]) -> str:
    """Order-free hash (16 hex digits) of the prior domains' specs."""
    specs = sorted(json.dumps(d.spec, sort_keys=True) for d in prior_domains)
    return hashlib.sha256(json.dumps(specs).encode()).hexdigest()[:16]


#: The suite whose held-out test layouts ``meta_random_layouts`` never draws.
HELD_OUT_SUITE = "gdgr/minigrid-dynamic-v0"


def random_prior(config: MetaAuraConfig) -> tuple[tuple[Any, ...], str] | None:
    """The random prior ``meta_random_mazes`` or ``meta_random_layouts`` asks for.

    Returns:
        The drawn domains and the family they are of, or ``None`` when the
        config asks for neither (the suite's or ``meta_prior``'s prior stands).
    """
    if config.meta_random_mazes:
        return random_maze_domains(config.meta_random_mazes, config.seed), "pointmaze"
    if config.meta_random_layouts:
        held_out = [spec.domain["lava"] for spec in get_suite(HELD_OUT_SUITE).problem_specs("test")]
        return random_lava_domains(config.meta_random_layouts, config.seed, held_out), "minigrid"
    return None


def _family(domains: Sequence[Any]) -> str:
    if not domains:
        raise ValueError("Meta-AURA needs at least one prior domain")
    families = {d.family for d in domains}
    shapes = {tuple(d.observation_shape) for d in domains}
    if len(families) != 1 or len(shapes) != 1:
        raise ValueError(
            "Meta-AURA's tasks must share state and action spaces: prior domains have "
            f"families {sorted(families)} and observation shapes {sorted(shapes)}"
        )
    return families.pop()


def maml_config_for(family: str, config: MetaAuraConfig, seed: int) -> MAMLConfig:
    """The paper's MAML-TRPO hyper-parameters for ``family`` plus the config's overrides."""
    iterations = config.meta_iterations
    if iterations is None:
        iterations = _META_ITERATIONS.get(family, 100)
    overrides = {"iterations": iterations, "seed": seed, **config.meta_overrides}
    if family == "pointmaze" or family == "panda-reach":
        return MAMLConfig.pointmaze(**overrides)
    return MAMLConfig.minigrid(**overrides)


#: The meta-training envs' aids: a memory's sidecar records them, and a config
#: that asks other values of a shipped memory is warned (absent: 0, none).
META_TRAINING_AIDS = ("meta_reward_shaping", "meta_exploring_starts", "meta_action_cost")


def meta_policy_sidecar(
    maml_config: MAMLConfig,
    *,
    seed: int,
    prior_hash: str,
    aids: dict[str, Any],
    iterations: int,
    env_steps: int,
    seconds: float,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The sidecar of a meta-policy memory (see :func:`save_memory`).

    It holds what loading the memory checks a config against (the MAML-TRPO
    config, the prior's hash, the :data:`META_TRAINING_AIDS` ``aids``), the
    seed, and InitMemory's cost; ``extra`` keys are added as they are.
    """
    return {
        "maml_config": maml_config.to_dict(),
        "seed": seed,
        "prior_hash": prior_hash,
        "meta_iterations": int(iterations),
        "meta_env_steps": int(env_steps),
        "meta_seconds": round(float(seconds), 1),
        **aids,
        **(extra or {}),
    }


def memory_config_differences(
    config: MetaAuraConfig, family: str, sidecar: dict[str, Any]
) -> dict[str, tuple[Any, Any]]:
    """The InitMemory settings ``config`` asks for that a memory was not trained with.

    A shipped memory is loaded as trained, so these settings do nothing in a
    shipped run. Compared: the MAML-TRPO config (:func:`maml_config_for`, its
    seed aside: the memory's own is used), the meta-iterations the memory ran,
    and its meta-training shaping, exploring starts and control cost. A
    sidecar without one of these predates the field (the shipped PointMaze
    memory records none of them): its memory was meta-trained at the field's
    default, as :func:`~gdgr_bench.baselines.deep_common.warn_training_mismatches`
    reads DRACO's and GC-AURA's sidecars.

    Returns:
        ``{setting: (the memory's value, the config's)}``; MAML fields are
        named ``meta_overrides.<field>``. Empty when they agree.
    """
    asked = asdict(maml_config_for(family, config, int(sidecar.get("seed", 0))))
    trained = asdict(MAMLConfig.from_dict(sidecar["maml_config"]))
    # "iterations" is the count planned; the sidecar's meta_iterations is the count run.
    out = {
        f"meta_overrides.{name}": (trained[name], value)
        for name, value in asked.items()
        if name not in ("seed", "iterations") and value != trained[name]
    }
    if "meta_iterations" in sidecar and int(sidecar["meta_iterations"]) != asked["iterations"]:
        out["meta_iterations"] = (int(sidecar["meta_iterations"]), asked["iterations"])
    for name, trained_with in meta_training_aids(sidecar).items():
        if trained_with != float(getattr(config, name)):
            out[name] = (trained_with, getattr(config, name))
    return out


def meta_training_aids(sidecar: dict[str, Any]) -> dict[str, float]:
    """The :data:`META_TRAINING_AIDS` a memory was meta-trained with, by its sidecar.

    A sidecar written before a field existed counts as that field's default.
    """
    defaults = MetaAuraConfig()
    return {name: float(sidecar.get(name, getattr(defaults, name))) for name in META_TRAINING_AIDS}


def finetune_config(config: MetaAuraConfig, maml: MAMLConfig, seed: int) -> TRPOConfig:
    """The TRPO fine-tuning config (the paper's "Hyperparameters for TRPO Training").

    Episodes are cut where meta-training cut them (``maml.max_episode_steps``):
    the meta-policy learned to adapt from episodes of that length, and the
    DRACO arm it is compared with trains on the same (PointMaze: 300 steps of
    the env's 600).
    """
    return TRPOConfig(
        batch_episodes=config.finetune_batch_episodes,
        num_envs=config.finetune_num_envs,
        gamma=config.finetune_gamma,
        gae_lambda=config.finetune_tau,
        max_kl=config.finetune_max_kl,
        entropy_coeff=config.finetune_entropy_coeff,
        backtrack_ratio=0.5,
        line_search_steps=15,
        hidden=maml.hidden,
        activation=maml.activation,
        init_std=maml.init_std,
        iterations=config.finetune_iterations,
        max_episode_steps=maml.max_episode_steps,
        seed=seed,
    )


def _stable_seed(*parts: object) -> int:
    # crc32 of text, not hash(): stable across processes (PYTHONHASHSEED).
    return zlib.crc32("|".join(str(p) for p in parts).encode()) % (2**31 - 1)


def draw_task(domains: Sequence[Any], rng: np.random.Generator) -> tuple[int, Goal]:
    """One meta-training task ``(D, g)``: ``D`` uniform over ``domains``, then ``g ~ U(D)``.

    Returns:
        The domain's index in ``domains`` and the goal.
    """
    index = int(rng.integers(len(domains)))
    return index, domains[index].sample_goal(rng)


def meta_training_checkpoint(
    directory: str | Path,
    family: str,
    prior: str,
    maml_config: MAMLConfig,
    config: MetaAuraConfig,
    every: int,
    bill: Callable[[int], None] | None = None,
) -> TrainingCheckpoint:
    """The checkpoint ``<directory>/<family>.s<seed>.checkpoint.pt`` of one meta-training.

    Its fingerprint: the family, the prior's hash (:func:`prior_hash`), the
    MAML-TRPO config but its iteration cap (a larger cap goes on with the
    same run) and the meta-training aids of ``config``. ``bill``: see
    :attr:`TrainingCheckpoint.bill`.
    """
    maml = maml_config.to_dict()
    maml.pop("iterations")
    fingerprint = {
        "recognizer": "meta-aura",
        "family": family,
        "prior_hash": prior,
        "maml": maml,
        "training_aids": {name: float(getattr(config, name)) for name in META_TRAINING_AIDS},
    }
    # The seed in the name: the cold runs of two suite seeds meta-train
    # apart, each to its own checkpoint, which stays once finished.
    path = Path(directory) / f"{family}.s{maml_config.seed}{CHECKPOINT_SUFFIX}"
    return TrainingCheckpoint(path, every, fingerprint, bill=bill)


def meta_train(
    prior_domains: Sequence[Any],
    maml_config: MAMLConfig,
    seconds: float | None = None,
    env_steps: int | None = None,
    callback: Callable[[MAMLTRPO, dict[str, float]], bool | None] | None = None,
    reward_shaping: float = 0.0,
    exploring_starts: float = 0.0,
    action_cost: float = 0.0,
    checkpoint: TrainingCheckpoint | None = None,
) -> MAMLTRPO:
    """MAML-TRPO over tasks ``(D ~ U(prior), g ~ U(goals of D))``.

    Args:
        prior_domains: The prior ``p_D`` (domain handles of one family).
        maml_config: Hyper-parameters (see :func:`maml_config_for`).
        seconds: Wall-clock cap.
        env_steps: Env-step cap.
        callback: Called with the trainer and each meta-iteration's stats
            (e.g. to checkpoint); ``True`` stops.
        reward_shaping: See :attr:`MetaAuraConfig.meta_reward_shaping` (discounted
            with the meta-training ``gamma``).
        exploring_starts: See :attr:`MetaAuraConfig.meta_exploring_starts`.
        action_cost: See :attr:`MetaAuraConfig.meta_action_cost`.
        checkpoint: Save the meta-training every ``checkpoint.every``
            meta-iterations and at its end, and resume from the checkpoint
            stored there, if any (:mod:`~gdgr_bench.baselines.checkpoint`):
            to the uninterrupted meta-policy, bit for bit. The caps count the
            iterations, env steps and seconds trained before it.

    Returns:
        The trained :class:`MAMLTRPO` (its ``policy`` is the meta-policy;
        ``resumed_env_steps`` are the steps an earlier process took, billed
        through ``checkpoint.bill``).

    Raises:
        ValueError: If ``checkpoint`` holds another run's or an unreadable checkpoint.
    """
    _family(prior_domains)
    domains = list(prior_domains)
    for domain in domains:
        check_training_aids(domain, "meta-aura", exploring_starts, action_cost)
    factories = [
        shaped_env_factory(d, reward_shaping, maml_config.gamma, exploring_starts, action_cost)
        for d in domains
    ]

    def task_fn(rng: np.random.Generator) -> Callable[[], gym.Env]:
        index, goal = draw_task(domains, rng)
        make = factories[index]
        return lambda: make(goal)

    maml = MAMLTRPO(task_fn, maml_config)
    saved = checkpoint.load(maml_config.iterations) if checkpoint is not None else None
    if checkpoint is not None and saved is not None:
        maml.load_state_dict(saved["trainer"])
        checkpoint.resumed(maml.resumed_env_steps)
        _LOG.warning(
            "meta-aura: meta-training resumed at iteration %d from %s "
            "(%d env steps and %.0f s trained before)",
            maml.iteration,
            checkpoint.path,
            maml.total_frames,
            maml.resumed_seconds,
        )

    def hook(stats: dict[str, float]) -> bool | None:
        report_status(f"it {maml.iteration}/{maml_config.iterations} meta-training")
        if checkpoint is not None and maml.iteration % checkpoint.every == 0:
            checkpoint.save(maml.state_dict(), {})
        return None if callback is None else callback(maml, stats)

    maml.train(
        iterations=max(maml_config.iterations - maml.iteration, 0),
        callback=hook,
        seconds=None if seconds is None else seconds - maml.resumed_seconds,
        env_steps=None if env_steps is None else env_steps - maml.resumed_env_steps,
    )
    if checkpoint is not None:
        checkpoint.save(maml.state_dict(), {})
    return maml


def save_memory(
    directory: str | Path,
    family: str,
    policy_state: dict[str, torch.Tensor],
    sidecar: dict[str, Any],
) -> tuple[Path, Path]:
    """Write ``<family>.pt`` (tensors only) and ``<family>.json`` into ``directory``.

    The sidecar records the weights' SHA-256, as DRACO's and GC-AURA's
    memories do (:func:`~gdgr_bench.baselines.deep_common.save_memory`).

    Returns:
        The two paths.
    """
    tensors = {k: v.detach().clone().contiguous() for k, v in policy_state.items()}
    meta = {"family": family, **sidecar}
    weights = save_memory_file(directory, family, tensors, meta, file_format=MEMORY_FORMAT)
    return weights, weights.with_suffix(".json")


def load_memory(
    directory: str | Path, family: str
) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Read a memory written by :func:`save_memory` (SHA-256 checked, ``weights_only=True``).

    Raises:
        ValueError: If a file is missing, the sidecar has another format or
            family, or the weights do not match the digest it records.
    """
    directory = Path(directory)
    found = load_memory_file(directory, family, file_format=MEMORY_FORMAT)
    if found is None:
        raise ValueError(
            f"no shipped Meta-AURA memory for family {family!r} in {directory} "
            f"(expected {family}.pt and {family}.json); run scripts/train_meta_aura.py "
            "or use memory='cold'"
        )
    state, data = found
    if data.get("family") != family:
        raise ValueError(
            f"{directory / (family + '.json')} is not a {MEMORY_FORMAT} memory of family "
            f"{family!r} (it names {data.get('family')!r})"
        )
    if not isinstance(state, dict) or not all(torch.is_tensor(v) for v in state.values()):
        raise ValueError(f"{directory / (family + '.pt')} does not hold a state_dict of tensors")
    return state, data


class CandidateGoalEnv(gym.Env):
    """A goal-conditioned env over a *given* goal set (not the whole goal space).

    Each reset draws a goal uniformly from ``goals`` with the env's seeded
    ``np_random`` and continues in that goal's ``domain.make_env(goal)`` (so its
    steps count in the domain). Observation: ``{"observation", "desired_goal"}``
    like :meth:`Domain.make_goal_conditioned_env`.

    Args:
        domain: The domain handle.
        goals: Candidate goals, at least one.
        make_env: ``goal -> env`` (default ``domain.make_env``; e.g. a shaped one).
    """

    def __init__(
        self,
        domain: Any,
        goals: Sequence[Goal],
        make_env: Callable[[Goal], gym.Env] | None = None,
    ) -> None:
        if not goals:
            raise ValueError("CandidateGoalEnv needs at least one goal")
        self._goals = tuple(goals)
        make_env = make_env if make_env is not None else domain.make_env
        self._envs = [make_env(g) for g in self._goals]
        inner = self._envs[0].observation_space
        dim = len(self._goals[0].coords)
        self.observation_space = gym.spaces.Dict(
            {
                "observation": inner,
                "desired_goal": gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32),
            }
        )
        self.action_space = self._envs[0].action_space
        self._current = 0

    def _wrap(self, obs: Any) -> dict[str, np.ndarray]:
        goal = self._goals[self._current].as_array()
        return {"observation": np.asarray(obs, dtype=np.float32), "desired_goal": goal}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Draw a goal, reset its env."""
        super().reset(seed=seed)
        self._current = int(self.np_random.integers(len(self._goals)))
        obs, info = self._envs[self._current].reset(seed=int(self.np_random.integers(2**31 - 1)))
        return self._wrap(obs), info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        """Step the current goal's env."""
        obs, reward, terminated, truncated, info = self._envs[self._current].step(action)
        return self._wrap(obs), float(reward), terminated, truncated, info

    def close(self) -> None:
        """Close every goal's env."""
        for env in self._envs:
            env.close()


def _widen_first_layer(
    meta_state: dict[str, torch.Tensor], target: dict[str, torch.Tensor]
) -> dict[str, torch.Tensor]:
    """Meta-policy weights for a policy whose first layer also reads the goal.

    The extra input columns start at zero, so the widened policy computes the
    meta-policy's output for any goal until fine-tuning teaches it otherwise.
    """
    out = {}
    for key, value in target.items():
        src = meta_state[key]
        if src.shape == value.shape:
            out[key] = src.clone()
        elif src.ndim == 2 and src.shape[0] == value.shape[0] and src.shape[1] < value.shape[1]:
            wide = torch.zeros_like(value)
            wide[:, : src.shape[1]] = src
            out[key] = wide
        else:
            raise ValueError(
                f"cannot fit meta-policy weight {key} {tuple(src.shape)} into {tuple(value.shape)}"
            )
    return out


def start_from_meta_policy(
    trainer: TRPO, meta_state: dict[str, torch.Tensor], init_temperature: float = 1.0
) -> None:
    """Start ``trainer``'s policy where GoalsAdaptation starts every fine-tune.

    That is the meta-policy, its first layer widened with zero columns where
    the trainer also reads the goal (:func:`_widen_first_layer`; a no-op for
    a per-goal fine-tune), then its action distribution widened by
    ``init_temperature`` (:meth:`TRPO.soften_policy`; 1: as meta-trained).
    ``benchmarks/adaptation_curves.py`` starts its meta arm here too.
    """
    trainer.policy.load_state_dict(_widen_first_layer(meta_state, trainer.policy.state_dict()))
    if init_temperature != 1.0:
        trainer.soften_policy(init_temperature)


# --------------------------------------------------------------- recognizer
class MetaAuraRecognizer(DistanceInference):
    """Meta-AURA: MAML-TRPO meta-policy, per-goal TRPO fine-tuning, distance inference.

    Satisfies :class:`gdgr_bench.recognizers.protocol.Recognizer` with
    ``view="observation"``.

    Args:
        config: Parameters (defaults: :class:`MetaAuraConfig`).
        seed: Overrides ``config.seed`` (``None``: keep it).

    Attributes:
        grad_updates: Policy updates made so far (MAML-TRPO meta-steps plus
            TRPO fine-tuning iterations); 0 for a shipped memory before GoalsAdaptation.
        stats: ``meta_iterations``, ``meta_env_steps``, ``meta_seconds``,
            ``finetune_iterations``, ``finetune_env_steps``, ``goals_learned``,
            ``goals_recalled``, ``memory_prior_match`` and ``memory_config_match``
            (shipped: 1.0 / 0.0; see :func:`memory_config_differences`).
        meta_history: Per-iteration MAML stats of a cold InitMemory.
        artifacts: The stored meta-policy read, if any, as ``{"name", "sha256"}``
            (:func:`~gdgr_bench.baselines.deep_common.loaded_file`); the
            harness writes it into the results record.
        finetune_histories: ``(domain_id, key) -> per-iteration TRPO stats``.
    """

    name = "meta-aura"
    view = "observation"
    privileged = False

    def __init__(self, config: MetaAuraConfig | None = None, seed: int | None = None) -> None:
        config = config if config is not None else MetaAuraConfig()
        if seed is not None:  # the run's seed, 0 included, as GRAQL's and R&G's
            config = replace(config, seed=int(seed))
        self.config = config
        self.grad_updates = 0
        self.stats: dict[str, float] = {
            "meta_iterations": 0,
            "meta_env_steps": 0,
            "meta_seconds": 0.0,
            "finetune_iterations": 0,
            "finetune_env_steps": 0,
            "goals_learned": 0,
            "goals_recalled": 0,
        }
        self.meta_history: list[dict[str, float]] = []
        self.artifacts: list[dict[str, str]] = []
        self.finetune_histories: dict[tuple[str, str], list[dict[str, float]]] = {}
        self._family: str | None = None
        self._prior_hash: str | None = None
        self._maml_config: MAMLConfig | None = None
        self._meta_state: dict[str, torch.Tensor] | None = None
        # META_TRAINING_AIDS the meta-policy was trained with, for its sidecar.
        self._meta_aids: dict[str, float] = {}
        self._memory: dict[tuple[str, str], TRPO] = {}
        self._domain: Any = None
        self._goals: tuple[Goal, ...] = ()
        self._policies: list[TRPO] = []
        self._gc_policy: TRPO | None = None
        self._scorers: list[PolicyScorer] = []
        self._evidence = DistanceAccumulator()

    # ------------------------------------------------------------ InitMemory
    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """Meta-train over the prior (cold) or load the shipped meta-policy.

        Cold: ``budget.env_steps`` / ``budget.seconds`` (or ``config.meta_seconds``)
        cap meta-training.

        Raises:
            ValueError: For an empty or mixed prior, a ``meta_prior`` or
                random prior of another family, a missing shipped memory, or
                (``strict_prior``) a shipped memory of another prior.
        """
        cfg = self.config
        prior_domains = self._training_prior(prior_domains)
        family = _family(prior_domains)
        self._prior_hash = prior_hash(prior_domains)
        if cfg.memory == "shipped":
            self._load_shipped(family, self._prior_hash)
            return
        self._maml_config = maml_config_for(family, cfg, cfg.seed)
        seconds = budget.seconds if budget.seconds is not None else cfg.meta_seconds
        start = time.perf_counter()
        maml = meta_train(
            prior_domains,
            self._maml_config,
            seconds,
            budget.env_steps,
            reward_shaping=self.config.meta_reward_shaping,
            exploring_starts=self.config.meta_exploring_starts,
            action_cost=self.config.meta_action_cost,
            checkpoint=self._checkpoint(prior_domains[0]),
        )
        self.meta_history = list(maml.history)
        self._family = family
        self._meta_state = maml.policy_state_dict()
        self._meta_aids = {name: float(getattr(cfg, name)) for name in META_TRAINING_AIDS}
        self.stats["meta_iterations"] += maml.iteration
        self.stats["meta_env_steps"] += maml.total_frames
        self.stats["meta_seconds"] += time.perf_counter() - start
        self.grad_updates += maml.iteration

    def _checkpoint(self, prior_domain: Any) -> TrainingCheckpoint | None:
        """Where a cold InitMemory saves itself (``None`` without ``checkpoint_every``).

        ``prior_domain``, any of the prior's (they share one family), names the
        family, and a resume bills the earlier process's env steps to it (the
        harness meters them process-wide, so any prior domain will do).
        """
        cfg = self.config
        if not cfg.checkpoint_every or cfg.memory_dir is None:
            return None
        assert self._maml_config is not None and self._prior_hash is not None
        return meta_training_checkpoint(
            cfg.memory_dir,
            prior_domain.family,
            self._prior_hash,
            self._maml_config,
            cfg,
            cfg.checkpoint_every,
            bill=prior_domain.bill_env_steps,
        )

    def _training_prior(self, run_prior: Sequence[Any]) -> Sequence[Any]:
        """The prior to meta-train on: :func:`random_prior`, ``meta_prior``'s or the run's.

        A replacement must be of the run's family. An empty run prior is checked
        later: adapt_domain compares every domain's family with the memory's.
        """
        cfg = self.config
        drawn = random_prior(cfg)
        if drawn is not None:
            prior, family = drawn
            field_name = "meta_random_mazes" if family == "pointmaze" else "meta_random_layouts"
            replaced_by = f"{field_name} draws {family} domains"
        elif cfg.meta_prior is not None:
            prior = get_suite(str(cfg.meta_prior)).prior()
            replaced_by = f"meta_prior {cfg.meta_prior!r} is a {_family(prior)} prior"
        else:
            return run_prior
        if run_prior and _family(run_prior) != _family(prior):
            raise ValueError(f"{replaced_by}; this suite's domains are {_family(run_prior)}")
        return prior

    def _load_shipped(self, family: str, expected_hash: str | None) -> None:
        directory = self.config.memory_dir or MEMORY_DIR
        state, meta = load_memory(directory, family)
        self.artifacts.append(loaded_file(memory_source(self.name, directory, family), meta))
        match = expected_hash is None or meta.get("prior_hash") == expected_hash
        if not match and self.config.strict_prior:
            raise ValueError(
                f"shipped {family} memory was trained on prior {meta.get('prior_hash')}, "
                f"this run's prior (the suite's, meta_prior's or the random one's) is "
                f"{expected_hash} (strict_prior=True)"
            )
        differences = memory_config_differences(self.config, family, meta)
        if differences:
            listed = "; ".join(f"{k}: {a!r} there, {b!r} here" for k, (a, b) in differences.items())
            warnings.warn(
                f"the shipped Meta-AURA {family} memory in {directory} was meta-trained "
                f"otherwise than this config asks ({listed}). A shipped memory is used "
                "as trained: the meta_* settings shape a cold InitMemory only "
                "(memory='cold' meta-trains with them).",
                MemoryMismatchWarning,
                stacklevel=2,
            )
        self._family = family
        self._maml_config = MAMLConfig.from_dict(meta["maml_config"])
        self._meta_state = state
        self._meta_aids = meta_training_aids(meta)
        self.stats["memory_prior_match"] = 1.0 if match else 0.0
        self.stats["memory_config_match"] = 0.0 if differences else 1.0

    # --------------------------------------------------------- DomainAdaptation
    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Keep the domain handle (the meta-policy needs no per-domain step).

        Raises:
            ValueError: If no meta-policy exists (cold memory without
                InitMemory), the domain's family differs from the memory's, or
                exploring starts are asked of a domain without them.
        """
        if self._meta_state is None:
            if self.config.memory != "shipped":
                raise ValueError("adapt_domain called before init_memory (memory='cold')")
            self._load_shipped(domain.family, None)
        if domain.family != self._family:
            raise ValueError(
                f"Meta-AURA memory is for {self._family!r} domains, got {domain.family!r}"
            )
        check_training_aids(
            domain, self.name, self.config.exploring_starts, self.config.action_cost
        )
        self._domain = domain
        self._goals = ()
        self._policies = []
        self._gc_policy = None

    # ---------------------------------------------------------- GoalsAdaptation
    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Fine-tune (or recall) a policy per goal, or one goal-conditioned policy.

        ``budget.env_steps`` / ``budget.seconds`` are split evenly over the
        fine-tunes to run; each also stops after ``finetune_iterations``.

        Raises:
            ValueError: If no domain was adapted or the goal list is empty.
        """
        if self._domain is None:
            raise ValueError("adapt_goals called before adapt_domain")
        goals = tuple(self._domain.validate_goal(g) for g in goals)
        if not goals:
            raise ValueError("adapt_goals needs at least one goal")
        domain_id = self._domain.domain_id
        if self.config.goal_conditioned:
            key = (domain_id, "gc:" + "|".join(sorted(g.name for g in goals)))
            if not (self.config.recall and key in self._memory):
                # In the key's order: the env draws goals by position, and a goal
                # set given in another order is the same fine-tune (and recall).
                ordered = tuple(sorted(goals, key=lambda g: g.name))
                self._memory[key] = self._finetune(key, ordered, budget.env_steps, budget.seconds)
            else:
                self.stats["goals_recalled"] += len(goals)
            self._gc_policy = self._memory[key]
            self._policies = []
        else:
            keys = [(domain_id, g.name) for g in goals]
            recall = self.config.recall
            missing = [k for k in dict.fromkeys(keys) if not (recall and k in self._memory)]
            steps = secs = None
            if missing and budget.env_steps is not None:
                steps = budget.env_steps // len(missing)
            if missing and budget.seconds is not None:
                secs = budget.seconds / len(missing)
            for goal, key in zip(goals, keys, strict=True):
                if key in missing:
                    self._memory[key] = self._finetune(key, (goal,), steps, secs)
                    missing.remove(key)
                else:
                    self.stats["goals_recalled"] += 1
            self._policies = [self._memory[k] for k in keys]
            self._gc_policy = None
        self._goals = goals
        gc = self._gc_policy
        trainers = [gc] * len(goals) if gc is not None else self._policies
        self._scorers = [
            PolicyScorer(t, self.config.kl_smoothing, self.config.kl_direction) for t in trainers
        ]
        self.reset_problem()

    def _finetune(
        self,
        key: tuple[str, str],
        goals: tuple[Goal, ...],
        env_steps: int | None,
        seconds: float | None,
    ) -> TRPO:
        assert self._meta_state is not None and self._maml_config is not None
        domain = self._domain
        seed = _stable_seed(self.config.seed, *key)
        cfg = finetune_config(self.config, self._maml_config, seed)
        make = shaped_env_factory(
            domain,
            self.config.reward_shaping,
            cfg.gamma,
            self.config.exploring_starts,
            self.config.action_cost,
        )
        successes: list[bool] = []

        def logged(goal: Goal) -> gym.Env:
            return EpisodeMonitor(make(goal), successes)

        if len(goals) == 1 and not self.config.goal_conditioned:
            trainer = TRPO(lambda: logged(goals[0]), cfg)
        else:
            trainer = TRPO(lambda: CandidateGoalEnv(domain, goals, logged), cfg)
        start_from_meta_policy(trainer, self._meta_state, self.config.finetune_init_temperature)
        window = SuccessWindow(self.config.finetune_success_window)
        start = time.perf_counter()
        history: list[dict[str, float]] = []
        for _ in range(cfg.iterations):
            if env_steps is not None and trainer.total_frames >= env_steps:
                break
            if seconds is not None and time.perf_counter() - start >= seconds:
                warn_wall_clock_stop(
                    _LOG,
                    f"meta-aura fine-tune of {key[1]}",
                    seconds,
                    f"{len(history)} of {cfg.iterations} iterations",
                    "GoalsAdaptation's time budget",
                )
                break
            before = len(successes)
            stats = trainer.train_iteration()
            rate = window.add(sum(successes[before:]), int(stats["episodes"]))
            history.append({**stats, "success": rate})
            report_status(f"it {len(history)}/{cfg.iterations} fine-tune {key[1]}")
            if window.reached(
                self.config.finetune_success_target, self.config.finetune_min_iterations
            ):
                break
        trainer.close()
        self.finetune_histories[key] = history
        self.grad_updates += len(history)
        self.stats["finetune_iterations"] += len(history)
        self.stats["finetune_env_steps"] += trainer.total_frames
        self.stats["goals_learned"] += len(goals)
        return trainer

    # ------------------------------------------------------------- inference
    def observe(self, step: ObservationStep) -> None:
        """Score one observed ``(observation, action)`` under each goal's policy.

        Distances are the shared ones of :class:`PolicyScorer` (KL for discrete
        actions, closed-form Wasserstein for continuous ones); a goal-conditioned
        fine-tune gets the candidate goal appended to the observation.

        Raises:
            ValueError: If goals were not adapted or the observation has the wrong size.
        """
        if not self._goals:
            raise ValueError("observe called before adapt_goals")
        obs = np.asarray(step.observation, dtype=np.float32).reshape(-1)
        expected = int(np.prod(self._domain.observation_shape))
        if obs.size != expected:
            raise ValueError(f"observation has {obs.size} values, expected {expected}")
        step_distances = np.empty(len(self._goals))
        for k, (goal, scorer) in enumerate(zip(self._goals, self._scorers, strict=True)):
            x = obs if self._gc_policy is None else np.concatenate([obs, goal.as_array()])
            step_distances[k] = scorer.distances(x.reshape(1, -1), [step.action])[0]
        self._evidence.add(step_distances)

    def action_distribution(
        self, observations: np.ndarray, goal: Goal | str
    ) -> torch.distributions.Distribution:
        """The goal's fine-tuned policy at observer-view observations ``(N, ...)`` (a diagnostic).

        Raises:
            RuntimeError: Before ``adapt_domain``.
            KeyError: If that goal has no per-goal policy in this domain (a
                goal-conditioned fine-tune keeps none).
        """
        if self._domain is None:
            raise RuntimeError("action_distribution needs adapt_domain first")
        name = goal if isinstance(goal, str) else goal.name
        key = (self._domain.domain_id, name)
        if key not in self._memory:
            raise KeyError(f"no fine-tuned Meta-AURA policy for goal {name!r} in {key[0]}")
        views = np.asarray(observations, np.float32).reshape(len(observations), -1)
        with torch.no_grad():
            return self._memory[key].action_distribution(views)

    # ---------------------------------------------------------------- memory
    @property
    def meta_policy_state(self) -> dict[str, torch.Tensor] | None:
        """The meta-policy's weights (TRPO policy keys), ``None`` before InitMemory."""
        return self._meta_state

    def memory_keys(self) -> list[tuple[str, str]]:
        """Keys of the fine-tuned policies kept for recall."""
        return sorted(self._memory)

    def save_meta_policy(
        self, directory: str | Path, extra: dict[str, Any] | None = None
    ) -> tuple[Path, Path]:
        """Write the meta-policy as a shippable memory (see :func:`save_memory`).

        The sidecar (:func:`meta_policy_sidecar`, ``extra`` added) records the
        aids it was meta-trained with (:data:`META_TRAINING_AIDS`: the config's
        after a cold InitMemory, the loaded sidecar's after a shipped one), so
        that loading it warns of a config that asks for others, as for the
        shipped memories.

        Raises:
            ValueError: Before InitMemory.
        """
        if (
            self._meta_state is None
            or self._maml_config is None
            or self._family is None
            or self._prior_hash is None
        ):
            raise ValueError("no meta-policy yet: call init_memory first")
        sidecar = meta_policy_sidecar(
            self._maml_config,
            seed=self.config.seed,
            prior_hash=self._prior_hash,
            aids=self._meta_aids,
            iterations=int(self.stats["meta_iterations"]),
            env_steps=int(self.stats["meta_env_steps"]),
            seconds=float(self.stats["meta_seconds"]),
            extra=extra,
        )
        return save_memory(directory, self._family, self._meta_state, sidecar)

    def __repr__(self) -> str:
        return f"MetaAuraRecognizer(memory={self.config.memory!r}, seed={self.config.seed})"
