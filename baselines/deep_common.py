"""Shared pieces of the deep-RL recognizers (DRACO, GC-AURA).

* **AURA memory files** -- a trained TRPO policy saved as a torch ``state_dict``
  (``<stem>.pt``, loaded with ``torch.load(weights_only=True)``) plus a JSON
  sidecar (``<stem>.json``: domain spec, goal or goal space, configs, seed,
  training summary, SHA-256 of the ``.pt``). Files are keyed by
  ``(domain_id, goal name)`` (``goal=None``: a domain's goal-conditioned
  policy), see :func:`memory_stem`. Shipped memories live in
  ``baselines/memories/<recognizer>/``.
* **Env wrappers** applied *outside* the domain's step counter, so the harness
  still counts every env step: :class:`EpisodeMonitor` (success rate of the
  training episodes), :class:`PotentialShaping` (optional potential-based
  reward shaping), :class:`ActionCost` (an optional control cost),
  :class:`ExploringStarts` (optional random start states) and
  :class:`FixedGoalObservation` (a goal-directed env that also reports its
  goal, for fine-tuning a goal-conditioned policy) and
  :class:`RelativeGoalObservation` (the goal input with the goal's offset from
  the actor's position appended, :func:`goal_inputs`).
* :func:`train_policy` -- a TRPO run with env-step / time budgets, early stop
  on training success, progress logs and, optionally, a checkpoint to resume
  it from (:mod:`~gdgr_bench.baselines.checkpoint`).
* :class:`PolicyScorer` -- per-step recognition distances of one policy on
  observed steps: the paper's KL divergence (discrete actions) or Wasserstein
  ``E ||a - a~||_1`` in closed form for the clipped Gaussian (continuous).
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import math
import re
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, SupportsFloat

import gymnasium as gym
import numpy as np
import torch
from gdgr_bench.baselines.checkpoint import TrainingCheckpoint, save_atomically
from gdgr_bench.baselines.distances import (
    kl_divergence,
    posterior_from_distances,
    wasserstein_l1,
)
from gdgr_bench.baselines.trpo import TRPO, TRPOConfig
from gdgr_bench.baselines.wall_clock import warn_wall_clock_stop

from gdgr_bench.core import Goal, ObservationStep, ProblemOutcome
from gdgr_bench.files import atomic_write
from gdgr_bench.status import current_problem, report_status

__all__ = [
    "ActionCost",
    "DistanceAccumulator",
    "DistanceInference",
    "MEMORY_FORMAT",
    "PACKAGE_MEMORIES",
    "EpisodeMonitor",
    "ExploringStarts",
    "FixedGoalObservation",
    "PolicyScorer",
    "PotentialShaping",
    "RelativeGoalObservation",
    "SuccessWindow",
    "TrainSummary",
    "cap_seconds",
    "check_training_aids",
    "check_relative_goal",
    "goal_conditioned_space",
    "goal_inputs",
    "goal_seed",
    "load_memory",
    "loaded_file",
    "memory_source",
    "memory_stem",
    "observation_box",
    "policy_from_state",
    "reached_goal",
    "save_memory",
    "train_policy",
    "training_env",
    "training_fingerprint",
    "CHECKPOINT_SUFFIX",
    "checkpoint_path",
    "OPERATIONAL_FIELDS",
    "sidecar_config",
    "trimmed_state",
    "trpo_config_from_state",
    "MemoryMismatchWarning",
    "warn_training_mismatches",
    "MemoryFiles",
    "PRESET_MINUTES",
    "TRAINING_AIDS",
    "training_preset",
]

MEMORY_FORMAT = "gdgr_bench.aura-memory/1"
#: Where shipped memories live: ``<this dir>/memories/<recognizer>/``.
PACKAGE_MEMORIES = Path(__file__).resolve().parent / "memories"

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")


def goal_seed(seed: int, domain_id: str, goal_name: str | None) -> int:
    """A stable 31-bit seed for one (recognizer seed, domain, goal) policy."""
    text = json.dumps([int(seed), domain_id, goal_name])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little") & 0x7FFFFFFF


# ---------------------------------------------------------------- memory files
def memory_stem(domain_id: str, goal_name: str | None) -> str:
    """File stem of a memory: ``"<family>_<hash>__g<goal>"`` (``__gc`` for goal-conditioned).

    Characters outside ``[A-Za-z0-9._-]`` become ``_`` (``"0.10,-0.05,0.12"`` ->
    ``"0.10_-0.05_0.12"``), so the stem is a portable file name.
    """
    goal = "gc" if goal_name is None else "g" + goal_name
    return _UNSAFE.sub("_", domain_id) + "__" + _UNSAFE.sub("_", goal)


def trimmed_state(trainer: TRPO) -> dict[str, Any]:
    """The parts of :meth:`TRPO.state_dict` a memory needs (policy, critic, sizes).

    Optimiser and RNG states are dropped: a memory is reused for inference or as
    the start of a fine-tuning, never resumed mid-run; this keeps files small.
    """
    full = trainer.state_dict()
    keep = ("format", "config", "obs_dim", "action_dim", "discrete", "policy", "critic")
    state = {k: full[k] for k in keep}
    state["iteration"] = int(full["iteration"])
    state["total_frames"] = int(full["total_frames"])
    return state


def save_memory(
    directory: str | Path,
    stem: str,
    state: dict[str, Any],
    meta: dict[str, Any],
    file_format: str = MEMORY_FORMAT,
) -> Path:
    """Write ``<directory>/<stem>.pt`` (torch) and ``<stem>.json`` (sidecar).

    The sidecar records the weights' SHA-256, which :func:`load_memory` checks
    and a results file cites (:attr:`MemoryFiles.loaded`).

    Args:
        directory: Folder (created if missing).
        stem: From :func:`memory_stem`.
        state: Tensors and plain values only (:func:`trimmed_state`).
        meta: JSON-able description (domain spec, goal, configs, seed, summary).
        file_format: The sidecar's ``format`` (Meta-AURA's meta-policies have their own).

    Returns:
        The path of the ``.pt`` file.
    """
    folder = Path(directory)
    weights = folder / f"{stem}.pt"
    # Each file whole or not at all; the sidecar last, with the digest of the
    # bytes written (not of a file another writer may have replaced since).
    digest = save_atomically(state, weights)
    sidecar = {"format": file_format, **meta, "weights": weights.name, "sha256": digest}
    text = json.dumps(sidecar, indent=1, sort_keys=True) + "\n"
    atomic_write(folder / f"{stem}.json", text.encode("utf-8"))
    return weights


def load_memory(
    directory: str | Path, stem: str, file_format: str = MEMORY_FORMAT
) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """Read a memory written by :func:`save_memory`; ``None`` when it is absent.

    The weights are loaded with ``torch.load(weights_only=True)`` (no arbitrary
    unpickling) after their SHA-256 is checked against the sidecar.

    Returns:
        ``(state, meta)``, or ``None`` if either file is missing.

    Raises:
        ValueError: If the sidecar has another format, records no SHA-256, or
            the digest differs.
    """
    folder = Path(directory)
    sidecar, weights = folder / f"{stem}.json", folder / f"{stem}.pt"
    if not (sidecar.is_file() and weights.is_file()):
        return None
    try:
        meta = json.loads(sidecar.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(
            f"{sidecar} is not a memory sidecar (broken JSON: {exc}); delete it and "
            f"{weights.name} to train again"
        ) from None
    if not isinstance(meta, dict):
        raise ValueError(f"{sidecar} is not a memory sidecar (no JSON object)")
    if meta.get("format") != file_format:
        raise ValueError(f"{sidecar} has format {meta.get('format')!r}, expected {file_format}")
    if "sha256" not in meta:
        raise ValueError(
            f"{sidecar} records no 'sha256' of {weights.name} (written before memories were "
            "checked): retrain it, or add the digest of weights you trust "
            f'(`sha256sum {weights}`) to the sidecar as "sha256"'
        )
    blob = weights.read_bytes()
    if hashlib.sha256(blob).hexdigest() != meta["sha256"]:
        raise ValueError(f"{weights} does not match the SHA-256 recorded in {sidecar.name}")
    # From the bytes just checked: reading the file again could load other ones.
    state = torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    return state, meta


class _SpacesEnv(gym.Env):
    """An env that only carries spaces: lets :class:`TRPO` build its networks."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        raise RuntimeError("a spaces-only env cannot be reset (inference-only trainer)")

    def step(self, action: Any) -> Any:
        raise RuntimeError("a spaces-only env cannot be stepped (inference-only trainer)")


def policy_from_state(
    state: dict[str, Any],
    observation_space: gym.Space,
    action_space: gym.Space,
    config: TRPOConfig,
) -> TRPO:
    """An inference-only :class:`TRPO` holding ``state``'s weights (builds no real env).

    Raises:
        ValueError: If the saved sizes do not match the spaces.
    """
    trainer = TRPO(lambda: _SpacesEnv(observation_space, action_space), replace(config, num_envs=1))
    trainer.load_state_dict(state)
    return trainer


def goal_conditioned_space(domain: Any, relative_goal: bool = False) -> gym.spaces.Dict:
    """``Dict(observation, desired_goal)`` a goal-conditioned policy of ``domain`` reads.

    ``relative_goal``: the goal input is :func:`goal_inputs`'s
    ``concat(g, g - position)``, twice the goal's size.
    """
    goal_size = int(domain.goal_dim) * (2 if relative_goal else 1)
    return gym.spaces.Dict(
        {
            "observation": gym.spaces.Box(
                -np.inf, np.inf, shape=tuple(domain.observation_shape), dtype=np.float32
            ),
            "desired_goal": gym.spaces.Box(-np.inf, np.inf, shape=(goal_size,), dtype=np.float32),
        }
    )


def _observed_position(domain: Any, observation: np.ndarray) -> np.ndarray:
    """The actor's position in goal coordinates, read from an observer-view array."""
    step = ObservationStep(t=0, observation=np.asarray(observation, np.float32), action=0)
    return np.asarray(domain.state_position(step), np.float32)


def goal_inputs(
    domain: Any, observation: np.ndarray, goals: np.ndarray, relative_goal: bool
) -> np.ndarray:
    """The goal part of a goal-conditioned policy's input, one row per goal.

    ``goals`` is ``(G, goal_dim)``. Without ``relative_goal`` the rows are the
    goals; with it, ``concat(g, g - p)`` where ``p`` is the actor's position
    in goal coordinates (``domain.state_position``). The offset is what a
    policy heading for ``g`` acts on; giving it directly spares the network
    learning to subtract two inputs in different units (PointMaze: metres
    against cells) before it can generalise across goals.
    """
    goals = np.asarray(goals, np.float32)
    if not relative_goal:
        return goals
    offset = goals - _observed_position(domain, observation)[None, :]
    return np.concatenate([goals, offset], axis=1).astype(np.float32)


def check_relative_goal(domain: Any, relative_goal: bool, who: str) -> None:
    """Raise ValueError if ``relative_goal`` is asked of a domain without positions.

    The observer view must hold the actor's position (MiniGrid's egocentric
    image does not).
    """
    if not relative_goal:
        return
    try:
        _observed_position(domain, np.zeros(domain.observation_shape, np.float32))
    except ValueError as error:
        raise ValueError(
            f"{who}: relative_goal=True needs the actor's position in the observation, "
            f"and {domain.family} observations do not hold it ({error}); set relative_goal=False"
        ) from None


def observation_box(domain: Any) -> gym.spaces.Box:
    """The observer-view Box of ``domain`` (what its goal-directed env observes)."""
    return gym.spaces.Box(-np.inf, np.inf, shape=tuple(domain.observation_shape), dtype=np.float32)


# -------------------------------------------------------------------- wrappers
def reached_goal(info: dict[str, Any], terminated: bool) -> bool:
    """Whether an episode that just ended reached its goal.

    ``info["is_success"]`` / ``info["success"]`` where the env gives it, else
    ``terminated`` (the goal-directed envs terminate at the goal).
    """
    return bool(info.get("is_success", info.get("success", terminated)))


class EpisodeMonitor(gym.Wrapper):
    """Appends ``True``/``False`` (reached the goal) to ``log`` at each episode end.

    Success is :func:`reached_goal`. Episodes cut by ``TRPOConfig.max_episode_steps`` end
    inside the trainer and are not logged (:func:`train_policy` counts them as
    failures).
    """

    def __init__(self, env: gym.Env, log: list[bool]) -> None:
        super().__init__(env)
        self._log = log

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; log the episode's success when it ends."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self._log.append(reached_goal(info, terminated))
        return obs, reward, terminated, truncated, info


class PotentialShaping(gym.Wrapper):
    """Potential-based reward shaping ``r + gamma * phi(s') - phi(s)`` (Ng et al., 1999).

    ``phi(s) = -(1 - gamma^k) / (1 - gamma)`` with ``k = coef * d(s)``, ``d`` the
    domain's own metric (PointMaze: path length around the walls, in cells)
    on the observer view, and ``phi = 0`` at termination. This is the optimal
    discounted value of a ``-1``-per-step task that needs ``coef`` steps per
    unit of distance, so an on-path step is shaped to about ``0`` and a step
    that makes no progress still costs. The linear ``phi = -coef * d`` it
    approximates for small ``k`` is worse far from the goal: its shaped reward
    holds ``+coef * (1 - gamma) * d(s')``, a bonus for *staying* far that
    outweighs the ``-1`` step cost once ``d > 1 / (coef * (1 - gamma))`` (goal
    9x9 of Four-Rooms at ``coef = 20``: shaped returns of +470 to +520 per
    episode and no success in 20 iterations). Shaping leaves the optimal
    policies unchanged and only speeds learning; it changes the *training*
    reward only (the env steps are the same and still counted by the domain).

    Args:
        env: A goal-directed env (Box observations) or a goal-conditioned one
            (Dict with ``"desired_goal"``).
        domain: The domain that built ``env`` (its ``env_state`` gives the
            symbolic state where ``goal_distance`` needs one: MiniGrid).
        goal: The goal of a goal-directed env (``None`` for goal-conditioned).
        coef: Steps the task needs per unit of distance (PointMaze: about 20
            per cell; the shipped actor averages 23, 169 steps over 7.4 cells;
            MiniGrid: 1, its distance counts actions).
        gamma: Discount of the learner (``1``: the linear ``-coef * d``).
    """

    def __init__(
        self, env: gym.Env, domain: Any, goal: Goal | None, coef: float, gamma: float
    ) -> None:
        super().__init__(env)
        self._domain = domain
        self._goal = goal
        self._coef = float(coef)
        self._gamma = float(gamma)
        self._phi = 0.0
        self._goals: dict[tuple[float, ...], Goal] = {}

    def _potential(self, obs: Any) -> float:
        if isinstance(obs, dict):
            key = tuple(float(v) for v in obs["desired_goal"])
            goal = self._goals.get(key)
            if goal is None:
                goal = self._goals[key] = self._domain.validate_goal(key)
            view = obs["observation"]
        else:
            goal, view = self._goal, obs
        # MiniGrid measures distance on the symbolic state, which its egocentric
        # view does not carry: the env gives it (None for the other domains).
        state = self._domain.env_state(self.env)
        step = ObservationStep(t=0, observation=np.asarray(view, np.float32), action=0, state=state)
        distance = float(self._domain.goal_distance(step, goal))
        if not math.isfinite(distance):
            return 0.0
        if self._gamma >= 1.0:
            return -self._coef * distance
        return -(1.0 - self._gamma ** (self._coef * distance)) / (1.0 - self._gamma)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the potential."""
        obs, info = self.env.reset(**kwargs)
        self._phi = self._potential(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env; add ``gamma * phi(s') - phi(s)`` to the reward."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        phi = 0.0 if terminated else self._potential(obs)
        shaped = float(reward) + self._gamma * phi - self._phi
        self._phi = phi
        return obs, shaped, terminated, truncated, info


class ExploringStarts(gym.Wrapper):
    """Episodes start, with probability ``probability``, from a random state.

    A recognizer scores a goal's policy at the states the *actor* passed
    through, and an actor heading for another goal passes through states a
    policy trained from the domain's one start never visits; there its actions
    are untrained and say nothing about the goal. Exploring starts (Sutton &
    Barto, 5.3) train the policy over the whole state space. The start state
    is the env's own uniform draw over the states other than the goal
    (``reset(options={"random_start": True})``); whether an episode gets one is
    drawn from a generator seeded by the reset seed, so runs stay
    deterministic. The env steps are the same and still counted by the domain.

    Args:
        env: An env of a domain with ``supports_random_start``.
        probability: Share of episodes that start at random, in ``(0, 1]``
            (the rest start where the domain says).
    """

    def __init__(self, env: gym.Env, probability: float = 1.0) -> None:
        super().__init__(env)
        if not 0.0 < probability <= 1.0:
            raise ValueError(f"probability must be in (0, 1], got {probability}")
        self._probability = float(probability)
        self._draws = np.random.default_rng(0)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset, from a random start state with probability ``probability``."""
        if seed is not None:
            self._draws = np.random.default_rng([int(seed), 0xE5])
        options = dict(options or {})
        if self._draws.random() < self._probability:
            options["random_start"] = True
        return self.env.reset(seed=seed, options=options)


class ActionCost(gym.Wrapper):
    """Training reward minus ``coef * ||a||^2`` of the action the env applies.

    The control cost of Gymnasium's MuJoCo tasks (``ctrl_cost_weight``). A
    policy trained on a reward that only pays for arriving has no reason to
    spare force: PointMaze's ball cannot pass 5 m/s, so pushing on at full
    force costs nothing, and such a policy's actions (mean-force norm 1.1-1.35
    at the actor's states) are far from an actor that pushes only to correct
    its velocity. With a cost on force, the reward-optimal policy accelerates,
    cruises on the little force the damping takes, and turns. The action is
    clipped to the action box first, as the simulator clips it, so samples
    outside the box cost what they do. Like shaping, it changes the training
    reward only; the env steps are the same and still counted by the domain.

    Args:
        env: An env with a Box action space.
        coef: Cost per unit of squared action norm, ``> 0``.
    """

    def __init__(self, env: gym.Env, coef: float) -> None:
        super().__init__(env)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ValueError(f"a control cost needs Box actions, not {env.action_space}")
        if not coef > 0:
            raise ValueError(f"coef must be > 0, got {coef}")
        self._coef = float(coef)
        self._low = np.asarray(env.action_space.low, np.float64)
        self._high = np.asarray(env.action_space.high, np.float64)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step, and charge the applied action's squared norm."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        applied = np.clip(np.asarray(action, np.float64), self._low, self._high)
        cost = self._coef * float(np.sum(applied * applied))
        return obs, float(reward) - cost, terminated, truncated, info


#: Config fields that shape how a stored policy was trained but not what it reads.
TRAINING_AIDS = ("reward_shaping", "action_cost", "exploring_starts")
#: A training checkpoint's file name after its memory's stem (:meth:`MemoryFiles.checkpoint`).
CHECKPOINT_SUFFIX = ".checkpoint.pt"
#: Config fields that say where and how a training runs, not what it learns.
OPERATIONAL_FIELDS = ("memory_dir", "checkpoint_every")


def checkpoint_path(
    folder: str | Path, domain_id: str, goal_name: str | None, trpo_seed: int
) -> Path:
    """Where the training of ``(domain_id, goal_name)`` keeps its checkpoint in ``folder``.

    ``<stem>.s<trpo_seed>.checkpoint.pt``: the runs of two suite seeds train
    the same goal with other TRPO seeds, and side by side (``--workers``)
    they must not overwrite each other's checkpoint.
    """
    stem = memory_stem(domain_id, goal_name)
    return Path(folder) / f"{stem}.s{int(trpo_seed)}{CHECKPOINT_SUFFIX}"


def sidecar_config(config: Any) -> dict[str, Any]:
    """A DRACO / GC-AURA config as a memory's sidecar records it (no :data:`OPERATIONAL_FIELDS`).

    A local path or a checkpoint period is not part of what was learned, and
    a memory trained with a checkpoint is the one trained without.
    """
    values = asdict(config)
    for name in OPERATIONAL_FIELDS:
        values.pop(name, None)
    return values


class MemoryMismatchWarning(UserWarning):
    """A memory loaded as trained was trained otherwise than the config asks.

    A warning, not a log line, because the caller can remove it: by asking
    for what the memory was trained with, or by training cold
    (``memory="cold"``). Every recognizer that loads memories warns with it,
    so one filter silences (or raises) them all.
    """


#: Config fields besides the training aids that decide how a memory was trained:
#: the stopping rules (the iteration budgets are the caller's ``budget_fields``).
STOPPING_FIELDS = ("success_target", "success_window", "min_iterations")


def warn_training_mismatches(
    meta: dict[str, Any],
    config: Any,
    source: str,
    who: str,
    budget_fields: Sequence[str] = ("iterations",),
) -> None:
    """Warn (:class:`MemoryMismatchWarning`) where a stored policy was trained otherwise.

    A policy loaded from memory is used whatever the config asks of its
    training: the training aids (:data:`TRAINING_AIDS`), the iteration
    budgets (``budget_fields``: ``"iterations"``, and for a fine-tune also
    ``"fine_tune_iterations"``), the stopping rules (:data:`STOPPING_FIELDS`)
    and the TRPO settings, its seed aside (a folder serves every seed of a
    run). The results file records the config, so a mismatch is worth a
    warning: the scores come from a policy trained otherwise. Inference
    settings (temperature, KL smoothing) are not compared: they apply to the
    loaded policy as to a trained one. A sidecar written before a field
    existed counts as that field's default.
    """
    stored = meta.get("recognizer_config", {})
    defaults = type(config)()
    mismatches = []
    for name in (*TRAINING_AIDS, *budget_fields, *STOPPING_FIELDS):
        if not hasattr(config, name):
            continue
        was = stored.get(name, getattr(defaults, name))
        if was != getattr(config, name):
            mismatches.append(f"{name}: {was!r} -> {getattr(config, name)!r}")
    if hasattr(config, "trpo"):
        asked = asdict(config.trpo)
        kept = {**asdict(type(config.trpo)()), **stored.get("trpo", {})}
        for name in sorted(set(asked) - {"seed"}):
            was = kept.get(name)
            now = asked[name]
            if name == "hidden":  # a JSON list against the config's tuple
                was, now = list(was or ()), list(now)
            if was != now:
                mismatches.append(f"trpo.{name}: {was!r} -> {now!r}")
    if mismatches:
        warnings.warn(
            f"{who}: the policy in {source} was trained otherwise than this config asks "
            f"({'; '.join(mismatches)}); it is used as trained",
            MemoryMismatchWarning,
            stacklevel=2,
        )


def check_training_aids(
    domain: Any, who: str, exploring_starts: float = 0.0, action_cost: float = 0.0
) -> None:
    """Raise if ``domain`` cannot take the training aids asked of it.

    What each learner checks before it trains in a domain, so a bad config
    fails before any env step is spent: exploring starts need envs with
    random start states, a control cost needs continuous actions.

    Raises:
        ValueError: Naming the recognizer, the aid and the domain family.
    """
    if exploring_starts > 0 and not getattr(domain, "supports_random_start", False):
        raise ValueError(
            f"{who}: exploring_starts={exploring_starts}, but {domain.family} envs have no "
            "random start states (supports_random_start is False); set exploring_starts=0"
        )
    if action_cost > 0 and not isinstance(domain.action_space, gym.spaces.Box):
        raise ValueError(
            f"{who}: action_cost={action_cost}, but {domain.family} actions are "
            f"{domain.action_space}, not continuous; set action_cost=0"
        )


def training_env(
    env: gym.Env,
    domain: Any,
    goal: Goal | None,
    reward_shaping: float,
    gamma: float,
    exploring_starts: float,
    action_cost: float = 0.0,
) -> gym.Env:
    """``env`` with the training aids a config asks for.

    :class:`ExploringStarts` (``probability = exploring_starts``) when
    ``exploring_starts > 0``, then :class:`PotentialShaping` (``coef =
    reward_shaping``, the learner's ``gamma``) when ``reward_shaping > 0``,
    then :class:`ActionCost` (``coef = action_cost``) when ``action_cost > 0``.
    """
    if exploring_starts > 0:
        env = ExploringStarts(env, exploring_starts)
    if reward_shaping > 0:
        env = PotentialShaping(env, domain, goal, reward_shaping, gamma)
    if action_cost > 0:
        env = ActionCost(env, action_cost)
    return env


def shaped_env_factory(
    domain: Any,
    reward_shaping: float,
    gamma: float,
    exploring_starts: float = 0.0,
    action_cost: float = 0.0,
) -> Callable[[Goal], gym.Env]:
    """``goal -> domain.make_env(goal)`` with the training aids of :func:`training_env`."""

    def make(goal: Goal) -> gym.Env:
        return training_env(
            domain.make_env(goal),
            domain,
            goal,
            reward_shaping,
            gamma,
            exploring_starts,
            action_cost,
        )

    return make


class FixedGoalObservation(gym.ObservationWrapper):
    """A goal-directed env observed as ``{"observation": obs, "desired_goal": goal}``.

    Lets a goal-conditioned policy (input ``concat(observation, desired_goal)``)
    be fine-tuned in ``domain.make_env(goal)``.
    """

    def __init__(self, env: gym.Env, goal: Goal) -> None:
        super().__init__(env)
        self._goal = goal.as_array()
        self.observation_space = gym.spaces.Dict(
            {
                "observation": env.observation_space,
                "desired_goal": gym.spaces.Box(
                    -np.inf, np.inf, shape=self._goal.shape, dtype=np.float32
                ),
            }
        )

    def observation(self, observation: Any) -> dict[str, np.ndarray]:
        """The observer view with the fixed goal beside it."""
        return {
            "observation": np.asarray(observation, np.float32),
            "desired_goal": self._goal.copy(),
        }


class RelativeGoalObservation(gym.ObservationWrapper):
    """A goal-conditioned env whose goal input is ``concat(g, g - position)``.

    See :func:`goal_inputs`. Goes outside :class:`PotentialShaping`, which reads the plain goal.
    """

    def __init__(self, env: gym.Env, domain: Any) -> None:
        super().__init__(env)
        self._domain = domain
        self.observation_space = goal_conditioned_space(domain, relative_goal=True)

    def observation(self, observation: Any) -> dict[str, np.ndarray]:
        """The observation with the goal's offset appended to the goal."""
        goal = np.asarray(observation["desired_goal"], np.float32)[None, :]
        return {
            "observation": np.asarray(observation["observation"], np.float32),
            "desired_goal": goal_inputs(self._domain, observation["observation"], goal, True)[0],
        }


# -------------------------------------------------------------------- training
class SuccessWindow:
    """Success rate of the training episodes of the last ``window`` iterations.

    Episodes cut by ``TRPOConfig.max_episode_steps`` end inside the trainer,
    unseen by :class:`EpisodeMonitor`, so each iteration is added with the
    trainer's own episode count and its unlogged episodes count as failures.
    """

    def __init__(self, window: int) -> None:
        if window < 1:
            raise ValueError(f"success window must be >= 1, got {window}")
        self.window = int(window)
        self._iterations: list[tuple[int, int]] = []  # (successes, episodes)

    def add(self, successes: int, episodes: int) -> float:
        """Record one iteration; return the rate over the last ``window`` iterations."""
        self._iterations.append((int(successes), int(episodes)))
        return self.rate

    @property
    def rate(self) -> float:
        """The current rate (0 before any episode)."""
        recent = self._iterations[-self.window :]
        episodes = sum(n for _, n in recent)
        return sum(s for s, _ in recent) / episodes if episodes else 0.0

    def state(self) -> list[list[int]]:
        """The iterations recorded so far, for a checkpoint (:meth:`restore` reads it back)."""
        return [[s, n] for s, n in self._iterations]

    def restore(self, iterations: Sequence[Sequence[int]]) -> None:
        """Replace the recorded iterations with :meth:`state`'s output."""
        self._iterations = [(int(s), int(n)) for s, n in iterations]

    @property
    def filled(self) -> int:
        """Iterations in the window now (at most ``window``)."""
        return min(len(self._iterations), self.window)

    def reached(self, target: float | None, min_iterations: int = 0) -> bool:
        """Whether training may stop on success.

        True when there is a ``target``, the rate is at it, and at least
        ``min_iterations`` iterations were added (never before the window is full).
        """
        enough = len(self._iterations) >= max(min_iterations, self.window)
        return target is not None and enough and self.rate >= target


@dataclass
class TrainSummary:
    """What one :func:`train_policy` run did.

    Attributes:
        iterations: TRPO iterations run.
        env_steps: Env steps collected.
        seconds: Wall-clock seconds.
        success: Success rate of the training episodes of the last
            ``success_window`` iterations.
        mean_return: Mean (shaped) return of the last iteration.
        stopped: Why training stopped: ``"iterations"``, ``"success"``,
            ``"env_steps"`` or ``"seconds"``.
        curve: ``(iteration, success rate, mean return)`` every ``log_every`` iterations.
        resumed_at: The iteration a checkpoint resumed the run at (0: it ran
            from the start in this process). ``iterations``, ``env_steps``
            and ``seconds`` count the whole run.
        resumed_env_steps: The env steps of those first ``resumed_at``
            iterations, taken by an earlier process (billed on resume, see
            :attr:`TrainingCheckpoint.bill`).
    """

    iterations: int = 0
    env_steps: int = 0
    seconds: float = 0.0
    success: float = 0.0
    mean_return: float = 0.0
    stopped: str = "iterations"
    curve: list[tuple[int, float, float]] = field(default_factory=list)
    resumed_at: int = 0
    resumed_env_steps: int = 0

    def as_dict(self) -> dict[str, Any]:
        """JSON-able copy."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TrainSummary:
        """Inverse of :meth:`as_dict` (the curve's points back to tuples)."""
        known = {k: v for k, v in values.items() if k in cls.__dataclass_fields__}
        known["curve"] = [tuple(point) for point in known.get("curve", [])]
        return cls(**known)


def train_policy(
    env_fn: Callable[[list[bool]], gym.Env],
    config: TRPOConfig,
    iterations: int,
    *,
    init_state: dict[str, Any] | None = None,
    max_env_steps: int | None = None,
    max_seconds: float | None = None,
    success_target: float | None = None,
    success_window: int = 10,
    min_iterations: int = 0,
    logger: logging.Logger | None = None,
    label: str = "",
    log_every: int = 10,
    checkpoint: TrainingCheckpoint | None = None,
) -> tuple[TRPO, TrainSummary]:
    """Train a TRPO policy with budgets and early stopping.

    Args:
        env_fn: ``success_log -> env``; the env must append each finished
            episode's success to ``success_log`` (wrap it in :class:`EpisodeMonitor`).
        config: TRPO hyper-parameters (its ``seed`` seeds everything).
        iterations: Most TRPO iterations.
        init_state: Weights to start from (fine-tuning), else fresh.
        max_env_steps: Stop once this many env steps were collected.
        max_seconds: Stop once this many seconds passed.
        success_target: Stop once the success rate of the training episodes
            over the last ``success_window`` iterations reaches it.
        success_window: Iterations of the success average.
        min_iterations: Never stop on success before this many iterations.
        logger: Progress every ``log_every`` iterations (``None``: silent).
        label: Prefix of the log lines.
        log_every: Log period in iterations.
        checkpoint: Save the run every ``checkpoint.every`` iterations, and
            resume from the checkpoint stored there, if any (a training from
            scratch only: not with ``init_state``); a resume bills the steps
            trained before through ``checkpoint.bill``. The caller discards
            the checkpoint once the trained policy is kept.

    Returns:
        The trainer (envs closed) and a :class:`TrainSummary`.

    Raises:
        ValueError: If ``checkpoint`` holds another run's or an unreadable
            checkpoint (see :class:`TrainingCheckpoint`), or comes with ``init_state``.
    """
    if checkpoint is not None and init_state is not None:
        raise ValueError("a checkpoint resumes a training from scratch, not a fine-tune")
    saved = checkpoint.load(int(iterations)) if checkpoint is not None else None
    successes: list[bool] = []
    trainer = TRPO(lambda: env_fn(successes), config)
    if init_state is not None:
        trainer.load_state_dict(init_state)
        trainer.iteration = 0
        trainer.total_frames = 0
    summary = TrainSummary()
    window = SuccessWindow(success_window)
    if checkpoint is not None and saved is not None:
        trainer.load_state_dict(saved["trainer"])
        window.restore(saved["progress"]["window"])
        summary = TrainSummary.from_dict(saved["progress"]["summary"])
        summary.resumed_at = trainer.iteration
        summary.resumed_env_steps = trainer.total_frames
        checkpoint.resumed(trainer.total_frames)
        # A warning, silent logger or not: a resumed run's metered wall time
        # leaves out the part trained before (its env steps are billed).
        logging.getLogger(__name__).warning(
            "%s resumed at iteration %d from %s (%d env steps and %.0f s trained before)",
            label or "training",
            trainer.iteration,
            checkpoint.path,
            trainer.total_frames,
            summary.seconds,
        )
    seconds_before = summary.seconds
    start = time.perf_counter()
    try:
        while trainer.iteration < int(iterations):
            before = len(successes)
            stats = trainer.train_iteration()
            rate = window.add(sum(successes[before:]), int(stats["episodes"]))
            summary.iterations = trainer.iteration
            summary.env_steps = trainer.total_frames
            summary.seconds = seconds_before + time.perf_counter() - start
            summary.success = rate
            summary.mean_return = float(stats["mean_return"])
            report_status(
                f"it {trainer.iteration}/{int(iterations)} success {rate:.2f} {label}".rstrip()
            )
            if trainer.iteration % log_every == 0 or trainer.iteration == 1:
                point = (trainer.iteration, round(rate, 4), round(summary.mean_return, 4))
                summary.curve.append(point)
                if logger is not None:
                    logger.info(
                        "%s it %d  steps %d  %.0fs  success(last %d) %.2f  return %.3f  len %.1f",
                        label,
                        trainer.iteration,
                        trainer.total_frames,
                        summary.seconds,
                        window.filled,
                        rate,
                        stats["mean_return"],
                        stats["mean_length"],
                    )
            if window.reached(success_target, min_iterations):
                summary.stopped = "success"
                break
            if max_env_steps is not None and trainer.total_frames >= max_env_steps:
                summary.stopped = "env_steps"
                break
            if max_seconds is not None and summary.seconds >= max_seconds:
                summary.stopped = "seconds"
                break
            if checkpoint is not None and trainer.iteration % checkpoint.every == 0:
                progress = {"window": window.state(), "summary": summary.as_dict()}
                checkpoint.save(trainer.state_dict(), progress)
    finally:
        trainer.close()
    if summary.stopped == "seconds":
        assert max_seconds is not None
        warn_wall_clock_stop(
            logging.getLogger(__name__),
            label or "training",
            max_seconds,
            f"{summary.iterations} iterations (success {summary.success:.2f})",
            "the config's max_minutes, or the phase's time budget",
        )
    if logger is not None:
        logger.info(
            "%s done: %d iterations, %d env steps, %.0fs, success %.2f (stopped on %s)",
            label,
            summary.iterations,
            summary.env_steps,
            summary.seconds,
            summary.success,
            summary.stopped,
        )
    return trainer, summary


def training_fingerprint(
    recognizer: str, domain: Any, goal_name: str | None, trpo: TRPOConfig, config: Any
) -> dict[str, Any]:
    """What decides a training's course, for its :class:`TrainingCheckpoint`.

    The TRPO config (with its seed), the domain, the goal (``None``: the goal
    space) and the config's training aids and goal input. Budgets and stopping
    rules are left out, so a resumed run may be given a larger cap.
    """
    aids = {
        name: getattr(config, name)
        for name in (*TRAINING_AIDS, "relative_goal")
        if hasattr(config, name)
    }
    return {
        "recognizer": recognizer,
        "domain_spec": domain.spec,
        "goal": goal_name,
        "trpo": asdict(trpo),
        "training_aids": aids,
    }


def cap_seconds(seconds: float | None, minutes: float | None) -> float | None:
    """The tighter of a phase budget (seconds) and a config cap (minutes); ``None``: no cap."""
    caps = [c for c in (seconds, None if minutes is None else minutes * 60.0) if c is not None]
    return min(caps) if caps else None


# ------------------------------------------------------------------- inference
class PolicyScorer:
    """Per-step recognition distance of one trained policy.

    Discrete actions: ``d_i = KL(pi(.|s_i) || pi_O(.|s_i))`` via
    :func:`~gdgr_bench.baselines.distances.kl_divergence`. Continuous actions:
    ``d_i = E ||a_i - a~||_1``, ``a~ ~ clip(N(mu(s_i), sigma^2), low, high)`` --
    the executed-action law of :class:`TRPO`'s unsquashed Gaussian -- in closed
    form via :func:`~gdgr_bench.baselines.distances.wasserstein_l1`.

    Args:
        trainer: The policy (only its networks are used).
        kl_smoothing: Smoothing of the observation pseudo-policy (discrete).
        kl_direction: Which KL (see ``kl_divergence``).
    """

    def __init__(
        self,
        trainer: TRPO,
        kl_smoothing: float = 1e-3,
        kl_direction: Literal["policy_to_observed", "observed_to_policy"] = "policy_to_observed",
    ) -> None:
        self.trainer = trainer
        self.kl_smoothing = float(kl_smoothing)
        self.kl_direction = kl_direction

    def distances(self, inputs: np.ndarray, actions: Sequence[Any]) -> np.ndarray:
        """Distances of ``len(actions)`` observed steps.

        Args:
            inputs: Flat policy inputs ``(N, obs_dim)`` (observer view, with the
                candidate goal appended for a goal-conditioned policy).
            actions: The observed actions (ints, or float arrays ``(action_dim,)``).

        Returns:
            float64 ``(N,)``.
        """
        trainer = self.trainer
        with torch.no_grad():
            dist = trainer.action_distribution(np.asarray(inputs, np.float32))
        out = np.empty(len(actions))
        if trainer.discrete:
            if self.kl_direction == "observed_to_policy":
                # This KL takes log p: in float32 a logit gap over ~103 rounds
                # p to exactly 0, an infinite distance however sure the policy
                # was of the observed action, so the softmax runs in float64.
                probs = torch.softmax(dist.logits.double(), dim=-1).numpy()
            else:
                probs = dist.probs.double().numpy()
            probs = probs / probs.sum(axis=1, keepdims=True)
            for i, a in enumerate(actions):
                out[i] = kl_divergence(
                    probs[i : i + 1],
                    # The policy's columns count from the action space's start.
                    np.asarray([int(a) - trainer.action_start]),
                    smoothing=self.kl_smoothing,
                    direction=self.kl_direction,
                )
            return out
        mean = dist.base_dist.loc.numpy()
        std = dist.base_dist.scale.numpy()
        acts = np.stack([np.asarray(a, np.float64).reshape(-1) for a in actions])
        for i in range(len(actions)):
            out[i] = wasserstein_l1(
                acts[i : i + 1],
                mean=mean[i : i + 1],
                std=std[i : i + 1],
                low=trainer.action_low,
                high=trainer.action_high,
            )
        return out


class DistanceAccumulator:
    """Running mean of each candidate goal's per-step distance, and its posterior.

    The deep-RL recognizers score every observed step once, as it arrives,
    and keep only the sums: ``posterior()`` after each step then costs
    ``O(goals)``, not a rescoring of every step seen so far.
    """

    def __init__(self, num_goals: int = 0) -> None:
        self.reset(num_goals)

    def reset(self, num_goals: int) -> None:
        """Start a new problem with ``num_goals`` candidate goals."""
        self._sums = np.zeros(num_goals)
        self._count = 0

    def add(self, step_distances: np.ndarray) -> None:
        """Add one observed step's distance to every goal, shape ``(num_goals,)``."""
        self._sums += step_distances
        self._count += 1

    def mean(self) -> np.ndarray:
        """Mean distance per observed step, ``(num_goals,)`` (zeros before any step)."""
        if self._count == 0:
            return np.zeros_like(self._sums)
        return self._sums / self._count

    def posterior(self, temperature: float) -> np.ndarray:
        """``softmax(-mean / temperature)``; uniform before any step."""
        return posterior_from_distances(self.mean(), temperature)


class DistanceInference:
    """RecognitionInference and UpdateMemory shared by DRACO, GC-AURA and Meta-AURA.

    A recognizer that mixes this in keeps ``self._goals`` (the adapted
    candidate goals), ``self._evidence`` (a :class:`DistanceAccumulator`) and
    ``self.config.temperature``, and writes its own ``observe``: only how a
    step is scored under each goal's policy differs between them.
    """

    _goals: tuple[Goal, ...]
    _evidence: DistanceAccumulator
    config: Any

    def reset_problem(self) -> None:
        """Clear the accumulated distances."""
        self._evidence.reset(len(self._goals))

    def distances(self) -> np.ndarray:
        """Mean distance per observed step to each goal's policy, ``(len(goals),)``.

        Raises:
            ValueError: Before ``adapt_goals``.
        """
        if not self._goals:
            raise ValueError("distances called before adapt_goals")
        return self._evidence.mean()

    def posterior(self) -> np.ndarray:
        """``softmax(-distances / temperature)`` over the goals; uniform before any step.

        Raises:
            ValueError: Before ``adapt_goals``.
        """
        if not self._goals:
            raise ValueError("posterior called before adapt_goals")
        return self._evidence.posterior(self.config.temperature)

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """Nothing to learn: policies are stored when trained, the outcome has no true goal."""


# ------------------------------------------------------------ memory lookup
MemoryMode = Literal["cold", "shipped"]


def memory_source(recognizer: str, directory: str | Path, stem: str) -> str:
    """How results name a memory: ``"shipped:<recognizer>/<stem>"`` or its path.

    A file of the package's ``memories/<recognizer>/`` gets the portable name,
    whatever path reached it; any other is named by its path.
    """
    folder = Path(directory)
    if folder.resolve() == (PACKAGE_MEMORIES / recognizer).resolve():
        return f"shipped:{recognizer}/{stem}"
    return str(folder / stem)


def loaded_file(source: str, meta: dict[str, Any]) -> dict[str, str]:
    """A results record's entry for a memory read: ``{"name", "sha256"}`` of its weights.

    ``source`` is :func:`memory_source`'s name; ``sha256`` is the digest its
    sidecar records (checked on load), so a result names the exact weights it
    used.
    """
    return {"name": source, "sha256": str(meta["sha256"])}


class MemoryFiles:
    """Where a recognizer finds and keeps its memory files.

    Lookup order for ``(domain, goal)``: ``memory_dir`` (if set), then -- with
    ``mode="shipped"`` -- the package's ``memories/<recognizer>/``. A shipped
    memory that is missing is logged (WARNING) and the caller trains instead.

    Args:
        recognizer: Recognizer name (the shipped sub-folder).
        mode: ``"cold"`` (never read shipped files) or ``"shipped"``.
        memory_dir: Extra folder to read first and to write trained memories to.
        logger: Where the fallback line goes.

    Attributes:
        loaded: One :func:`loaded_file` entry per memory read so far, in order:
            the recognizer's ``artifacts``, which the harness writes into each
            problem's results record.
    """

    def __init__(
        self,
        recognizer: str,
        mode: str,
        memory_dir: str | None,
        logger: logging.Logger,
    ) -> None:
        if mode not in ("cold", "shipped"):
            raise ValueError(f"memory must be 'cold' or 'shipped', got {mode!r}")
        self.recognizer = recognizer
        self.mode = mode
        self.memory_dir = None if memory_dir is None else Path(memory_dir)
        self.shipped_dir = PACKAGE_MEMORIES / recognizer
        self.loaded: list[dict[str, str]] = []
        self._logger = logger

    def find(
        self,
        domain_id: str,
        goal_name: str | None,
        bill: Callable[[int], None] | None = None,
    ) -> tuple[dict[str, Any], dict[str, Any], str] | None:
        """``(state, meta, source)`` of a stored memory, or ``None``.

        A memory loaded costs nothing, but for one that this same run trained
        in this same problem (its sidecar's ``trained_in`` is the harness's
        :func:`~gdgr_bench.status.current_problem`): the problem was killed
        after it was saved, and is being run again. Its training's env steps
        are then billed (``bill``, the domain's
        :meth:`~gdgr_bench.domains.base.Domain.bill_env_steps`), so the
        problem's record bills what an uninterrupted run's does; its seconds
        cannot be, and a WARNING log line says so.
        """
        stem = memory_stem(domain_id, goal_name)
        what = "goal-conditioned policy" if goal_name is None else f"goal {goal_name!r}"
        if self.memory_dir is not None:
            found = self._load(self.memory_dir, stem, domain_id, goal_name)
            if found is not None:
                self._bill_if_trained_here(found[1], found[2], bill)
                return found
        if self.mode == "shipped":
            found = self._load(self.shipped_dir, stem, domain_id, goal_name)
            if found is not None:
                return found
            self._logger.warning(
                "%s: no shipped memory for %s in %s (%s); training it instead",
                self.recognizer,
                what,
                domain_id,
                self.shipped_dir / f"{stem}.pt",
            )
        return None

    def _load(
        self, folder: Path, stem: str, domain_id: str, goal_name: str | None
    ) -> tuple[dict[str, Any], dict[str, Any], str] | None:
        """``(state, meta, source)`` of ``folder``'s memory ``stem``, checked and recorded.

        Raises:
            ValueError: If the memory is another recognizer's, domain's or
                goal's (DRACO's goal policies and GC-AURA's fine-tuned ones
                share a file name, and two goal names can share a stem, ``a,b``
                and ``a_b``: a folder two recognizers write must not hand one
                the other's policy).
        """
        found = load_memory(folder, stem)
        if found is None:
            return None
        state, meta = found
        weights = folder / f"{stem}.pt"
        owner = meta.get("recognizer")
        if owner is not None and owner != self.recognizer:
            raise ValueError(
                f"{weights} is {owner}'s memory, not {self.recognizer}'s: give each "
                "recognizer a memory_dir of its own"
            )
        for key, wanted in (("domain_id", domain_id), ("goal", goal_name)):
            if key in meta and meta[key] != wanted:
                raise ValueError(
                    f"{weights} holds the memory of {key} {meta[key]!r}, not {wanted!r} "
                    "(another name that maps to the same file)"
                )
        source = memory_source(self.recognizer, folder, stem)
        self.loaded.append(loaded_file(source, meta))
        return state, meta, source

    def _bill_if_trained_here(
        self, meta: dict[str, Any], source: str, bill: Callable[[int], None] | None
    ) -> None:
        """Bill a memory this run trained in this problem (see :meth:`find`)."""
        stamp = current_problem()
        if bill is None or stamp is None or meta.get("trained_in") != stamp.as_dict():
            return
        if stamp.replay:  # a resume's replay: its costs are not kept, nothing to bill
            return
        training = meta.get("training", {})
        steps = int(training.get("env_steps", 0))
        bill(steps)
        # A warning, as a resumed checkpoint's: the metered wall time leaves it out.
        self._logger.warning(
            "%s: %s was trained in this problem of this same run before (a run resumed "
            "after a kill, or the same command run again); its %d env steps are billed, "
            "its %.0f s of training are not in the metered seconds",
            self.recognizer,
            source,
            steps,
            float(training.get("seconds", 0.0)),
        )

    def keep(
        self,
        domain_id: str,
        goal_name: str | None,
        state: dict[str, Any],
        meta: dict[str, Any],
        trpo_seed: int,
    ) -> Path | None:
        """Write a trained memory to ``memory_dir`` (no-op without one).

        In a harness run the sidecar records where it was trained
        (``trained_in``: :func:`~gdgr_bench.status.current_problem`), for
        :meth:`find`. The training's checkpoint (:meth:`checkpoint`, the one of
        ``trpo_seed``), if any, goes once the memory is written: it has nothing
        left to resume.
        """
        if self.memory_dir is None:
            return None
        stamp = current_problem()
        if stamp is not None:
            meta = {**meta, "trained_in": stamp.as_dict()}
        weights = save_memory(self.memory_dir, memory_stem(domain_id, goal_name), state, meta)
        checkpoint_path(self.memory_dir, domain_id, goal_name, trpo_seed).unlink(missing_ok=True)
        return weights

    def checkpoint(
        self, domain: Any, goal_name: str | None, trpo: TRPOConfig, config: Any
    ) -> TrainingCheckpoint | None:
        """Where the training of ``goal_name`` (``None``: the goal space) saves itself.

        ``<memory_dir>/<stem>.s<trpo seed>.checkpoint.pt`` beside the memory it will become,
        every ``config.checkpoint_every`` iterations, with the run's
        :func:`training_fingerprint`; a resume bills the domain. ``None`` (no
        checkpoint) when ``checkpoint_every`` is 0 or there is no ``memory_dir``.
        """
        if config.checkpoint_every == 0 or self.memory_dir is None:
            return None
        return TrainingCheckpoint(
            checkpoint_path(self.memory_dir, domain.domain_id, goal_name, trpo.seed),
            config.checkpoint_every,
            training_fingerprint(self.recognizer, domain, goal_name, trpo, config),
            bill=domain.bill_env_steps,
        )


def validate_training_config(config: Any, extra: Sequence[tuple[str, bool]] = ()) -> None:
    """Finish and check a DRACO / GC-AURA config in its ``__post_init__``.

    A ``trpo`` given as a dict (from ``asdict`` / JSON) becomes a
    :class:`TRPOConfig`; then the fields both configs share are checked, plus
    ``extra`` ``(field, ok)`` pairs, and the TRPO config itself.

    Raises:
        ValueError: Naming the first invalid field.
    """
    if isinstance(config.trpo, dict):
        values = dict(config.trpo)
        values["hidden"] = tuple(values.get("hidden", (100, 100)))
        config.trpo = TRPOConfig(**values)
    checks = [
        ("iterations", config.iterations >= 0),
        ("temperature", config.temperature > 0),
        ("kl_smoothing", 0 < config.kl_smoothing <= 1),
        ("kl_direction", config.kl_direction in ("policy_to_observed", "observed_to_policy")),
        ("reward_shaping", config.reward_shaping >= 0),
        ("action_cost", config.action_cost >= 0),
        (
            "exploring_starts",
            not isinstance(config.exploring_starts, bool) and 0 <= config.exploring_starts <= 1,
        ),
        ("success_target", config.success_target is None or 0 < config.success_target <= 1),
        ("success_window", config.success_window >= 1),
        ("max_minutes", config.max_minutes is None or config.max_minutes > 0),
        *extra,
        ("memory", config.memory in ("cold", "shipped")),
        ("log_every", config.log_every >= 1),
        (
            "checkpoint_every",
            type(config.checkpoint_every) is int and config.checkpoint_every >= 0,
        ),
    ]
    for name, ok in checks:
        if not ok:
            raise ValueError(
                f"{type(config).__name__}.{name} has an invalid value: {getattr(config, name)!r}"
            )
    if config.checkpoint_every and config.memory_dir is None:
        raise ValueError(
            f"{type(config).__name__}.checkpoint_every={config.checkpoint_every} needs a "
            "memory_dir to keep the checkpoint in"
        )
    if config.trpo.iterations != TRPOConfig.iterations:
        # train_policy runs the config's own iterations: this one would be ignored.
        raise ValueError(
            f"{type(config).__name__}.trpo.iterations={config.trpo.iterations} is not used: "
            f"set {type(config).__name__}.iterations (now {config.iterations}) instead"
        )
    config.trpo.validate()


def trpo_config_from_state(state: dict[str, Any]) -> TRPOConfig:
    """The :class:`TRPOConfig` stored in a memory's state (tuples restored)."""
    values = dict(state["config"])
    values["hidden"] = tuple(int(h) for h in values["hidden"])
    known = set(TRPOConfig.__dataclass_fields__)
    return TRPOConfig(**{k: v for k, v in values.items() if k in known})


# ----------------------------------------------------------------- presets
def training_preset(recognizer: str, family: str) -> dict[str, Any]:
    """Config overrides the shipped memories of ``recognizer`` on ``family`` were trained with.

    ``scripts/train_memories.py`` trains with these and
    ``benchmarks/reproduce_continuous.py`` evaluates with them, so a cold run
    retrains exactly what is shipped. PointMaze (sparse reward) uses
    potential-based shaping with the maze path distance
    (:class:`PotentialShaping`, :data:`POINTMAZE_STEPS_PER_CELL`) and 300-step
    training episodes: a training aid, recorded in every config and sidecar.

    Returns:
        ``{field: value}`` for :class:`DracoConfig` / :class:`GCAuraConfig` /
        :class:`MetaAuraConfig`
        (``{}`` where there is no preset); ``max_minutes`` is the training's
        wall-clock cap from :data:`PRESET_MINUTES` where there is one.
    """
    preset = _preset(recognizer, family)
    minutes = PRESET_MINUTES.get((recognizer, family))
    if preset and minutes is not None:
        preset["max_minutes"] = minutes
    return preset


#: Shaping coefficient of the PointMaze presets: steps per cell of an efficient
#: policy (the shipped actor averages 23: 169 steps over 7.4 cells on Four-Rooms).
POINTMAZE_STEPS_PER_CELL = 20.0


#: The suite whose prior Meta-AURA meta-trains on, per family: the shipped
#: meta-policies' (their sidecars name it). The paper's suites hold only their
#: test domain in the prior, so a cold run there would meta-train on the very
#: maze it is then tested in; the paper meta-trains on other domains.
_META_PRIORS = {"minigrid": "gdgr/minigrid-dynamic-v0", "pointmaze": "gdgr/pointmaze-dynamic-v0"}


def _preset(recognizer: str, family: str) -> dict[str, Any]:
    if recognizer == "draco" and family == "minigrid":
        # The paper's ~350 iterations per goal (Table 2's DRACO), from random
        # start states (ExploringStarts): trained from the one start, a goal's
        # policy is untrained at most states an actor heading elsewhere passes
        # through (optimal-action mass 0.44-0.87 there) and mostly says
        # "forward". Three held-out comparisons, each with its own training
        # seed, mean accuracy over the four cells: suite seeds 10-13 0.58 ->
        # 0.74, 14-17 0.60 -> 0.76, 18-21 0.57 -> 0.79 (exploring_starts 0.5:
        # 0.54 on 10-13). Potential-based shaping on top, with the BFS action
        # distance (reward_shaping=1.0: one unit a step), lowered it on 10-13
        # to 0.60 (0.60 / 0.48 / 0.68 / 0.65), so the domain's reward stays.
        #
        # The paper's pi_g is "a goal-dependent softmax policy", and its KL
        # needs one: with Boltzmann policies over exact values, softmax(gamma^d
        # / T), it reaches the oracle on seeds 0-2 (0.95 at (gamma, T) = (0.9,
        # 0.05), (0.99, 0.01) and (0.99, 0.003) alike), where uniform over the
        # shortest-path actions reaches 0.73 (benchmarks/distance_ceiling.py
        # --boltzmann). On the paper's surrogate TRPO converges to a
        # deterministic policy (entropy 0.02 / 0.04 nats on own / other
        # routes). With an entropy bonus c
        # (TRPOConfig.entropy_coeff, reward units) it heads for pi ~ exp(A / c)
        # instead. Mean accuracy on held-out suite seeds 10-13 / 14-17,
        # training seed 0 (python benchmarks/draco_training_seeds.py
        # --train-seeds 0 --gamma G --entropy-coeff C):
        #   gamma 0.99, c 0 (shipped before)      0.71 / 0.66
        #   gamma 0.99, c 0.01 / 0.2              0.76 / 0.74 and 0.83 / 0.86
        #   gamma 0.9,  c 0 / 0.05 / 0.1          0.66 / 0.72, 0.82 / 0.825, 0.82 / 0.88
        #   gamma 0.9,  c 0.2                     0.875 / 0.88
        #   gamma 0.9,  c 0.3                     0.79 / 0.81 (training success
        #                                          down to 0.755: it wanders)
        # The bonus does it; gamma 0.9 (GRAQL's) alone does not, but with the
        # bonus it scores above gamma 0.99: it makes a near goal's advantages
        # larger than a far one's, which breaks ties between goals whose
        # routes share the observed actions. Training seeds 1 / 2 at gamma
        # 0.9, c 0.2: 0.85 / 0.84 / 0.825 and 0.88 / 0.88 / 0.85 on 10-13 /
        # 14-17 / 18-21. The cost: episodes wander more, 3.7-3.8M env steps
        # for the 8 goals against 0.64M, 7.6-8.2 min here (two trainings side
        # by side).
        # Trained on to 700 iterations (draco_training_seeds.py --iterations
        # 700, training seed 0: the same runs continued, their first 350
        # iterations equal to the shipped policies' curves): 0.875 / 0.875
        # against 0.875 / 0.88, at 10% / 3 goals 0.775 / 0.80 against 0.725 /
        # 0.825, for 5.6M env steps against 3.7M. More iterations do not
        # bring them nearer their fixed point, so the paper's count stays.
        # A larger batch does: that fixed point, pi = softmax(Q^pi / c) over
        # the policy's own values, solved exactly on the symbolic grid
        # (benchmarks/distance_ceiling.py, its pg-entropy column), scores
        # 0.906 / 0.925 / 0.875 on 10-13 / 14-17 / 18-21, and at c = 0.2 its
        # preferences are so slight that the gradient noise of 20 episodes
        # turns them (policy_agreement.py --fixed-point: the trained
        # policies' likeliest action is the fixed point's on 84% of their
        # own routes' states). With 40 episodes an iteration
        # (draco_training_seeds.py --batch-episodes 40) training seeds 0 / 1
        # score 0.906 / 0.931 / 0.881 and 0.906 / 0.9125 / 0.881 there,
        # against 20 episodes' 0.875 / 0.88 / 0.844 and 0.85 / 0.84 / 0.825:
        # at the fixed point, for 6.6M env steps against 3.7M (the longest
        # goal, 1x7, 4.4-6.1 min here beside another training).
        # GC-AURA's one goal-conditioned policy does not gain from the bonus
        # (see its MiniGrid preset).
        return {
            "iterations": 350,
            "trpo": TRPOConfig(num_envs=10, gamma=0.9, entropy_coeff=0.2, batch_episodes=40),
            "exploring_starts": 1.0,
        }
    if recognizer == "draco" and family == "pointmaze":
        # No exploring starts: on suite seeds 10-13 they lowered accuracy from
        # 0.65 / 0.62 / 0.72 / 0.75 to 0.55 / 0.38 / 0.50 / 0.38 (share 1.0) and
        # 0.65 / 0.47 / 0.70 / 0.45 (share 0.5); the far goal 9x9 suffered most
        # (0.81 -> 0.27), its policy stopping at 95% success over random starts
        # with the region around the actor's start least trained.
        # With the value-shaped potential at 20 steps per cell, the farthest
        # goal (9x9) trains to 99% success in ~40 iterations at the paper's
        # max_kl 0.01 (linear shaping at 1 step per cell: 0% after 80).
        # Training on to the 8-minute cap (260-440 iterations, toward the
        # paper's ~1000) made recognition worse on held-out suite seeds 10-13
        # (accuracy 0.57 against 0.75 at 3% / 3 goals): the converged policies'
        # actions drift from the actor's. So training stops at 95% success.
        # A control cost (action_cost=0.1, GC-AURA's remedy) did not help
        # here: suite seeds 10-13 0.644 (0.625 / 0.475 / 0.725 / 0.75) against
        # the shipped policies' 0.688; these policies stop early, near their
        # initial spread, before the cost can shape them.
        return {
            "iterations": 1000,
            "trpo": TRPOConfig(num_envs=10, max_episode_steps=300),
            "reward_shaping": POINTMAZE_STEPS_PER_CELL,
            "success_target": 0.95,
            "success_window": 10,
            "min_iterations": 30,
        }
    if recognizer == "draco" and family == "panda-reach":
        # At most the paper's 400 iterations per goal, stopping at 97% training
        # success: a suite seed has 80 goals. Seed 0 took 100 iterations and
        # 33 s per goal on average (44 min in all); one goal run to all 400
        # took 91 s and was at 98% success after 100. No shipped memory.
        return {
            "iterations": 400,
            "trpo": TRPOConfig(num_envs=10),
            "success_target": 0.97,
            "success_window": 10,
            "min_iterations": 100,
        }
    if recognizer == "gc-aura" and family == "minigrid":
        # The config's own defaults: 600 iterations over all the room's goals
        # on the image view (about 1-2 min here). Mean accuracy over the four
        # cells on held-out suite seeds 10-13 / 14-17, training seeds 0 / 1 / 2
        # (benchmarks/gc_aura_training_seeds.py --suite minigrid):
        #   600 iterations (shipped)  0.62 / 0.50 / 0.71 and 0.62 / 0.57 / 0.68
        #     (training seeds 3 / 4: 0.54 / 0.69 and 0.58 / 0.73)
        #   exploring_starts=1.0      0.54 / 0.43 / 0.37 and 0.54 / 0.46 / 0.47
        #   2000 iterations           0.63 / 0.42 / 0.72 and 0.67 / 0.43 / 0.74
        #   gamma 0.9 and an entropy bonus of 0.2 (DRACO's preset; --gamma 0.9
        #   --entropy-coeff 0.2), training seed 0 only: 0.58 and 0.56
        # DRACO's per-goal policies on the paper's surrogate: 0.71 and 0.66
        # (with the bonus, shipped: 0.875 and 0.88). DRACO's remedy,
        # random starts, lowers this policy's score; training on does not
        # raise it (training seed 1 drifts, success 0.92 at iteration 120 to
        # 0.805 at 600 and 0.705 at 2000).
        return {"iterations": 600}
    if recognizer == "gc-aura" and family == "panda-reach":
        # Training success passes 0.97 after ~150 iterations; the paper's
        # recognition F1 peaks after 600, so train at least that long.
        # PointMaze's control cost (action_cost=0.1) did not help here: three
        # training seeds, mean accuracy over noise 0.0-0.5 0.840 against 0.863
        # on suite seeds 10-13 and 0.822 against 0.827 on 14-21 (nor did the
        # goal's offset; see the PointMaze preset).
        return {
            "iterations": 2000,
            "trpo": TRPOConfig(num_envs=10),
            "success_target": 0.97,
            "success_window": 20,
            "min_iterations": 600,
        }
    if recognizer == "gc-aura" and family == "pointmaze":
        # The goal fed as concat(g, g - p), its offset from the ball in cells
        # (relative_goal=True), and a control cost of 0.1 ||a||^2 a step
        # (action_cost=0.1). Mean accuracy on held-out suite seeds 10-17
        # (10-13 and 14-17 averaged; benchmarks/gc_aura_training_seeds.py
        # --suite pointmaze), per training seed 0 / 10 / 1:
        #   g alone (shipped before)         0.453 / 0.584
        #   offset                           0.475 / 0.566 / 0.588
        #   control cost                     0.403 (seed 0 only)
        #   offset and control cost          0.638 / 0.725 / 0.709 (seed 2: 0.494),
        #     at 1024 iterations (see below for 2048)
        # Either alone stays within the training seed's spread; together they
        # score higher on average (0.642 over four seeds), not on every seed.
        # A cost of 0.3 (seed 0): 0.553. The offset teaches the way (training success at 1024
        # iterations 41.5% / 59% -> 81% / 80%), but the policy pushes near
        # full force (mean-force norm 1.1-1.35 at the actor's states, the
        # actor's 0.5), which the paper's distance penalises: nothing in the
        # domain's reward spares force, since the ball cannot pass 5 m/s. The
        # cost alone lowers that norm to 0.67-0.86 and the action std from
        # 0.71 to 0.24 (the actor's 0.22), but without the offset the policy
        # does not learn the way (38.5% success).
        # On PandaReach, whose goal and position share units, the offset
        # alone changed nothing (three training seeds: 0.867 against 0.863
        # on suite seeds 10-13, 0.819 against 0.827 on 14-21).
        # Tried before with g alone, each against the policy then shipped:
        # exploring starts (share 0.5) slowed this training: 4% training
        # success after 170 iterations against 24.5% without. PPO
        # (trpo.algorithm="ppo") reached 72% training success in the same
        # 40 minutes (TRPO: 41%), but mean accuracy on held-out suite seeds
        # 10-13 only went from 0.46 to 0.53 (0.475 / 0.275 / 0.70 / 0.40 ->
        # 0.675 / 0.50 / 0.575 / 0.375; DRACO 0.69, oracle 0.96), so the
        # paper's TRPO stays. Few-shot fine-tuning of that policy
        # (fine_tune_iterations=10 per goal, shaped, 0.27M env steps a seed)
        # lowered it on the same seeds to 0.38 (0.45 / 0.15 / 0.60 / 0.325),
        # so goal adaptation stays zero-shot. A goal curriculum lowered it
        # to 0.38 (0.45 / 0.30 / 0.525 / 0.25): each episode's goal drawn
        # with weight 1.1 minus its success rate, a moving average over its
        # episodes shared by the 10 envs, for 1024 iterations (54 min with
        # other runs beside it). So goals stay uniform.
        # At most 2048 iterations, stopping at 95% training success. The cap
        # was 1024, what the first shipped policy's 40-minute wall clock ran
        # here, and training seed 0 was still at 73% success there. Raised to
        # 2048 (still a count, so a cold run trains the shipped policy on any
        # machine): seed 0 went on to 81% success and from 0.638 to 0.806
        # (0.75 / 0.8625 on suite seeds 10-13 / 14-17); seed 1 stopped at 95%
        # after 1860 iterations, 0.709 -> 0.697; seed 2 ran all 2048 (91.5%
        # success), 0.494 -> 0.709 (0.744 / 0.675); seed 10 stops at 643
        # either way. The first 1024 iterations are the same run.
        # On a later machine training seed 0 leaves the shipped run at
        # iteration 60: 74% success at 2048, 0.5625 / 0.6125 / 0.569 on suite
        # seeds 10-13 / 14-17 / 18-21 (shipped: 0.75 / 0.8625 / 0.769); seed
        # 2 stops at 95.5% after 725 iterations, 0.75 / 0.706; seed 1 runs all
        # 2048 (84.5% success), 0.631 / 0.65 / 0.631. Continued to 4096
        # iterations, seed 0 scores 0.644 / 0.669 / 0.637 (+0.07 on each set;
        # 2 h 4 min). On an AMD EPYC seed 1 stops at 95% after 1308
        # iterations: 0.694 / 0.6875 / 0.70; seed 0 runs all 2048 (50%
        # success): 0.475 / 0.4375 / 0.494, and continued to 4096 (56%
        # success, 4 h 0 min) 0.606 / 0.594 / 0.581 (+0.09 to +0.15); seed
        # 2 stops at 95.5% after 3363 iterations: 0.631 / 0.5875 / 0.644.
        # Continuing an unconverged run helps (2 of 2), but 2048 stays this
        # stop with the shipped policy: a 4096 cap means shipping a 4096-cap
        # policy, and seed 0's from the AMD machine scores 0.58-0.61 against
        # the shipped 0.75-0.86 (docs/results.md).
        # Few-shot fine-tuning of this shipped policy (fine_tune_iterations=10
        # per goal, with the same aids; 0.21M env steps a seed): 0.78 / 0.81
        # on suite seeds 10-13 / 14-17 (0.725 / 0.775 / 0.775 / 0.85 and
        # 0.775 / 0.775 / 0.85 / 0.85) against zero-shot's 0.75 / 0.8625, so
        # goal adaptation stays zero-shot.
        return {
            "relative_goal": True,
            "action_cost": 0.1,
            "iterations": 2048,
            "trpo": TRPOConfig(num_envs=10, max_episode_steps=300),
            "reward_shaping": POINTMAZE_STEPS_PER_CELL,
            "success_target": 0.95,
            "success_window": 10,
            "min_iterations": 50,
        }
    if recognizer == "meta-aura" and family == "pointmaze":
        # Fine-tuning in shaped envs, like the DRACO training it is compared
        # with; meta-training unshaped, as shipped (meta_reward_shaping 0):
        # meta-training with this shaping (gamma 0.99, 50 iterations) gave an
        # init from which fine-tuning never reached goal 1x9 in 30 iterations.
        # Rerun with the shaping at the current meta gamma (0.95) for the shipped
        # 41 iterations (scripts/train_meta_aura.py --iterations 41
        # --meta-reward-shaping 20; 23 min, 3.92M env steps): mean accuracy
        # 0.41 / 0.47 on held-out seeds 10-13 / 14-17 (shipped: 0.425 /
        # 0.475), and in adaptation_curves.py --iterations 30 --seeds 0 1 the
        # meta arm ends below scratch on all five goals (mean final return
        # -231 / -300 / -296 / -250 / -300 on 1x9 / 1x6 / 4x9 / 9x1 / 9x9,
        # scratch -161 / -273 / -160 / -232 / -269).
        # The shipped meta-policy's meta-training, as its sidecar records it:
        # 300-step episodes (as DRACO's) and 41 of the paper's 50 iterations,
        # where the 45-minute cap of its training run stopped it. Meta-trained
        # from random starts instead (meta_exploring_starts=1.0, 50 iterations,
        # 30 min), mean accuracy on held-out pointmaze-aura seeds 10-13 went
        # from 0.44 to 0.49 (0.575 / 0.35 / 0.55 / 0.275 -> 0.625 / 0.30 /
        # 0.65 / 0.40), 9 problems of 160, and its fine-tuning curves (seed 0)
        # reached 1x9, 1x6 and 9x9 where the shipped one reaches 4x9 and 9x9:
        # no clear gain on one held-out set, so the shipped one stays. (These
        # figures came from fine-tuning on the env's 600-step episodes; it
        # now stops where meta-training did, at 300: see finetune_config.
        # With 300, the shipped meta-policy's mean accuracy on seeds 10-13 is
        # 0.425 (0.60 / 0.30 / 0.525 / 0.275) at 279k env steps a seed. One
        # goal-conditioned fine-tune per goal set instead, goal_conditioned=
        # True: 0.44 (0.68 / 0.28 / 0.57 / 0.25), 414 s of adaptation a seed
        # against ~130 s: within noise, so per-goal fine-tunes stay.)
        # Meta-trained on to the paper's 50 iterations (the same run
        # continued: its first 41 iterations' returns equal the shipped
        # sidecar's; 18.7 min, 5.13M env steps), mean accuracy went from
        # 0.425 to 0.51 on held-out seeds 10-13 (0.625 / 0.45 / 0.575 /
        # 0.40) but from 0.475 (0.60 / 0.35 / 0.55 / 0.40) to 0.38 (0.50 /
        # 0.275 / 0.475 / 0.275) on 14-17: no gain, so 41 stays.
        # Each fine-tune from the meta-policy with its std doubled
        # (finetune_init_temperature=2, the MiniGrid remedy): 0.46 / 0.475 on
        # seeds 10-13 / 14-17 against 0.425 / 0.475, no clear gain, so 1 stays.
        # Its std divided by 4 instead (finetune_init_temperature=0.25, about
        # GC-AURA's spread): 0.41 on 10-13. Fine-tune batches of 40 episodes
        # instead of the paper's 20: 0.41 / 0.51 at 0.56M env steps a seed.
        # Fine-tuned to competence instead, as the paper's recognition table
        # (its policies after ~500 fine-tune iterations), with DRACO's rule:
        # until 95% of the last 10 iterations' training episodes reach the goal,
        # at most the paper's 100 (finetune_success_target=0.95; both arms
        # under that rule: benchmarks/reproduce_meta.py --suites pointmaze-aura
        # --recognizers meta-aura,draco --meta-iterations 100 --until-success
        # 0.95, 26 + 10 min for four seeds). On seeds 10-13 / 14-17 mean
        # accuracy 0.55 (0.70 / 0.45 / 0.525 / 0.525) / 0.49 (0.65 / 0.30 /
        # 0.575 / 0.425), against 10 iterations' 0.425 / 0.475, at 1.66M /
        # 1.58M env steps a seed against 0.28M. The meta init needs 2.1x /
        # 1.8x the TRPO iterations of scratch to get there (57.1 / 54.7 a
        # goal against 26.7 / 29.7), and DRACO under the same rule scores
        # 0.675 / 0.66 at 0.69M / 0.78M env steps. Not adopted: over the
        # issue's budget (<= 1/3 of DRACO's env steps; here 2.0-2.4x DRACO's)
        # and below DRACO either way.
        # Why (benchmarks/maml_inner_loop.py --family pointmaze, 8 seeds):
        # MAML's own 3-step adaptation from this meta-policy raises the share
        # of episodes reaching the goal from 0.22 to 0.34 on 20 prior tasks
        # (a fresh init: 0.25 to 0.29), but not on the 16 goals of the
        # held-out test mazes of the prior's sizes (0.15 to 0.13; fresh 0.06
        # to 0.08), and on Four-Rooms none of its episodes reaches 1x9, 1x6,
        # 9x1 or 9x9, before or after (4x9: 0.20 to 0.15): no reward there to
        # adapt from. The adaptation it learned stays on the 8 prior mazes.
        # Meta-trained on 400 random mazes of the same kind instead
        # (scripts/train_meta_aura.py --random-mazes 400 --iterations 41, 16
        # min): mean accuracy 0.5125 (0.65 / 0.375 / 0.55 / 0.475) / 0.50
        # (0.55 / 0.45 / 0.575 / 0.425) on seeds 10-13 / 14-17 against 0.425
        # / 0.475, 0.48 (0.525 / 0.475 / 0.525 / 0.40) on 18-21 against 0.38
        # (0.375 / 0.325 / 0.50 / 0.325), and Four-Rooms inner-loop success
        # 0.003 -> 0.045. A small gain (one training seed), far below DRACO,
        # from a prior outside the suite's p_D: not shipped. Training seeds 1
        # and 2 of that prior (meta_random_mazes=400; the mazes drawn from the
        # seed too): 0.4875 / 0.42 and 0.4375 / 0.47 (seed 2's meta-training
        # collapsed: no episode of its last 8 iterations reached a goal). The
        # suite's 8 mazes at training seed 1: 0.375 / 0.44. A fresh init
        # (train_meta_aura.py --iterations 0, the same fine-tune): 0.46 /
        # 0.44. So no meta-policy here recognizes better than no meta-training.
        # GC-AURA's control cost (0.1 ||a||^2 a step; scripts/train_meta_aura.py
        # --meta-action-cost 0.1, 41 iterations, 19 min) in meta-training
        # (meta_action_cost), the fine-tunes (action_cost) or both: mean
        # accuracy on seeds 10-13 0.45 (meta-training only) / 0.39 (both) /
        # 0.38 (fine-tunes only, from the shipped meta-policy) against 0.425,
        # training seed 0 (meta-training only, on 14-17: 0.46 against 0.475).
        # It narrows the meta-policy (std 1.0 -> 0.6) but does not turn its
        # fine-tuned copies toward the actor's force
        # (benchmarks/policy_force.py: median cosine 0.09 against 0.16), so
        # both stay 0.
        return {
            "reward_shaping": POINTMAZE_STEPS_PER_CELL,
            "meta_iterations": 41,
            "meta_overrides": {"max_episode_steps": 300},
            "meta_prior": _META_PRIORS["pointmaze"],
        }
    if recognizer == "meta-aura" and family == "minigrid":
        # Meta-trained from the domain's start, the meta-policy was nearly
        # deterministic (entropy 0.01-0.06 nats of 1.10 at actor states): one
        # sweep that reaches any goal in time, which each goal's fine-tuned
        # copy kept off its own route. Meta-trained from random starts (150
        # iterations, 13 min) its entropy is 0.28-0.40, and with fine-tuning
        # still from the start, mean accuracy over the four cells at 10
        # iterations went on held-out seeds from 0.36 to 0.54 (minigrid-aura
        # 10-13) and from 0.53 to 0.57 (minigrid-dynamic 10-12). Random starts
        # in fine-tuning instead (DRACO's remedy) split them: 0.48 and 0.45.
        # BFS-distance shaping: 0.44 on minigrid-aura. More fine-tuning of
        # the old meta-policy: 0.34 (30 iterations), 0.44 (100). The paper's
        # ~100 fine-tune iterations from the shipped (random-start)
        # meta-policy, on minigrid-aura 10-13: 0.45 from the start, 0.54
        # with exploring starts in fine-tuning, where DRACO's 100 iterations
        # from scratch with exploring starts give 0.61 (its 350: 0.74). So
        # the meta-policy is no head start for recognition here, and the
        # default stays at the 10 iterations. One goal-conditioned
        # fine-tune per goal set (goal_conditioned=True, 10 iterations): 0.46.
        # No meta-training at all (meta_iterations=0, a cold run: the same 10
        # fine-tune iterations from a fresh init) scores 0.69 / 0.71 on
        # minigrid-aura 10-13 / 14-17, against this meta-policy's 0.54 / 0.425.
        # Its fine-tuned copies stay unsure off their routes (entropy 0.86
        # nats) where the meta-policy's are sure and half wrong (0.29 nats,
        # shortest-path mass 0.54): benchmarks/policy_agreement.py
        # --recognizer meta-aura [--meta-iterations 0]. (Those figures, and
        # all above, were measured with the unshaped meta-training below and
        # the logits as they are: with this preset, rerun them with
        # finetune_init_temperature=1. On this stop's machine the fresh init
        # scores 0.68 / 0.72, and 0.61 on 18-21.)
        # Widening that meta-policy before each fine-tune does not help:
        # logits divided by 2 / 4 / 8 (finetune_init_temperature) score 0.47 /
        # 0.475 / 0.44 on minigrid-aura 10-13 and 0.42 / 0.41 (2 / 4) on
        # 14-17, against 0.54 / 0.48 undivided on the same machine: the
        # copies learn their own routes less well (top-1 agreement 0.74 ->
        # 0.65 at 4) and stay unsure off them.
        # Meta-training with BFS-distance shaping (meta_reward_shaping=1.0,
        # one step per unit of MiniGrid's distance; fine-tuning stays on the
        # domain's reward): over training seeds 0 / 1 / 2 mean accuracy on
        # minigrid-aura 10-13 is 0.68 / 0.54 / 0.51 (unshaped: 0.54 / 0.56 /
        # 0.51) and on 14-17 0.66 / 0.60 / 0.56 (unshaped: 0.48 / 0.44 /
        # 0.575): 0.59 on average against 0.52, higher or level for every
        # training seed, still below a fresh init's 0.70. Shaped fine-tuning
        # as well scores lower (0.47 / 0.50, training seed 0). The shipped
        # meta-policy is the shaped one of training seed 0, the best of the
        # three (scripts/train_meta_aura.py --suite gdgr/minigrid-dynamic-v0,
        # 6.6 min).
        # From the shaped meta-policies, though, logits divided by 4 before
        # each fine-tune (finetune_init_temperature=4.0) raise the accuracy:
        # training seeds 0 / 1 / 2 score 0.84 / 0.61 / 0.69 on minigrid-aura
        # 10-13 and 0.79 / 0.575 / 0.68 on 14-17, against 0.68 / 0.54 / 0.51
        # and 0.66 / 0.60 / 0.56 undivided. Found on those two sets, it was
        # confirmed on a third, 18-21: 0.76 / 0.52 / 0.67 against 0.675 /
        # 0.525 / 0.59 (a fresh init: 0.61). Over the three sets the mean over
        # training seeds is 0.68 against 0.59 undivided and a fresh init's
        # 0.67. Training seed 0 on 10-13 at 1 / 2 / 4 / 8: 0.68 / 0.81 / 0.84
        # / 0.72. Hence 4, the value tried first. At 2, training seeds 1 and 2
        # score 0.54 / 0.54 and 0.64 / 0.66 on 10-13 / 14-17, below 4 as well.
        # Fine-tune lengths 3 / 5 / 10 / 20 / 30 from this meta-policy score
        # 0.75 / 0.80 / 0.80 / 0.76 / 0.735 over 10-21 (a fresh init: at most
        # 0.68), so 10 stays (benchmarks/recognition_budget.py). On the
        # minigrid-dynamic test split's held-out lava layouts, though, a fresh
        # init scores above it at 3 / 5 / 10 / 20 iterations (0.855 against
        # 0.72 at 10, seeds 0-2): the preset keeps the meta-policy, which is
        # what Meta-AURA is, and docs/results.md reports the gap.
        # The wider prior, 400 random 9x9 layouts of 0-4 lava tiles
        # (meta_random_layouts=400, Empty 9x9 among them), training seeds 0 /
        # 1 / 2: 0.52 / 0.51 / 0.55 on average on minigrid-aura 10-13 / 14-17
        # / 18-21 (this prior: 0.71 / 0.68 / 0.65) and 0.61 on the dynamic
        # test split, seeds 0-2 (this prior: 0.74). Its meta-policies either
        # fine-tune to near-deterministic copies or to copies that do not know
        # the way (benchmarks/policy_agreement.py), so the prior stays.
        # One goal-conditioned fine-tune per goal set (goal_conditioned=True)
        # from this preset: 0.55 / 0.64 on minigrid-aura 10-13 / 14-17 at
        # 0.33M env steps a seed (per goal: 0.84 / 0.79 at 0.11M), 0.43 on the
        # dynamic test split, seeds 0-2 (per goal: 0.72).
        # DRACO's entropy bonus (finetune_entropy_coeff, with finetune_gamma
        # 0.9) does not carry over: its Boltzmann fixed point takes DRACO's 350
        # iterations, and a short fine-tune only wanders more. On 10-13: c 0.1
        # 0.71 (logits / 4) and 0.76 (undivided), c 0.2 over 30 iterations
        # (undivided) 0.60, against 0.84, at 0.19-0.72M env steps a seed
        # against 0.11M. DRACO's whole recipe for 100 iterations a goal
        # (finetune_gamma=0.9 finetune_entropy_coeff=0.2 exploring_starts=1.0
        # finetune_num_envs=10 finetune_iterations=100
        # finetune_init_temperature=1): 0.74 / 0.67 on 10-13 / 14-17 against
        # 0.84 / 0.79, at 2.1M env steps a seed; from a fresh init
        # (memory=cold meta_iterations=0) 0.71 on 10-13 at 1.8M.
        # Random starts in the fine-tunes alone (exploring_starts 0.5 / 1.0,
        # 10 iterations, logits / 4): 0.76 / 0.54 on 10-13 and 0.76 / 0.57 on
        # 14-17, against 0.84 / 0.79 without.
        # Fine-tune batches of 40 episodes instead of the paper's 20: 0.84 /
        # 0.85 / 0.77 on 10-13 / 14-17 / 18-21 (0.20M env steps a seed against
        # 0.11M), but training seeds 1 and 2 score 0.56 / 0.62 and 0.76 / 0.63
        # on 10-13 / 14-17 against 0.61 / 0.575 and 0.69 / 0.68: 0.71 against
        # 0.70 over the three, so the batch stays.
        # The bonus in meta-training instead (meta_overrides={"entropy_coeff":
        # 0.5}, MAML's inner and outer objectives, in the shaped reward's
        # units; scripts/train_meta_aura.py --override entropy_coeff=0.5, 11
        # min), each fine-tune from the undivided meta-policy
        # (finetune_init_temperature=1): training seeds 0 / 1 / 2 score 0.77 /
        # 0.78 / 0.77 on minigrid-aura 10-13, 0.74 / 0.80 / 0.76 on 14-17 and
        # 0.70 / 0.70 / 0.77 on 18-21 (0.75 on average, against this recipe's
        # 0.68 over its three training seeds and its seed 0's 0.80), and on
        # the minigrid-dynamic test split's held-out seeds 10-12 0.84 / 0.85
        # / 0.81 against this meta-policy's 0.79 (this recipe's training seeds
        # 1 / 2: 0.67 / 0.82; a fresh init: 0.83). Logits
        # divided by 4 as well: 0.72 / 0.72 / 0.66 on 10-13; c 2.0 (seed 0):
        # 0.47 undivided, 0.59 divided by 4; c 0.25 / 1.0 (seed 0,
        # undivided): 0.66 / 0.65 / 0.69 and 0.52 / 0.44 / 0.55 on 10-13 /
        # 14-17 / 18-21, 0.75 and 0.64 on the dynamic split. Training seed 0
        # on the rows' seeds 0-2: macro F1 0.60 / 0.76 on minigrid-aura (this
        # meta-policy: 0.64 / 0.75; accuracy 0.72 against 0.79) and 0.58 /
        # 0.70 on the dynamic split (0.42 / 0.51; accuracy 0.83 against 0.72;
        # DRACO-10: 0.61 / 0.70), at 0.18M and 0.42M env steps a seed.
        # Hence the bonus, undivided, is the preset since stop 36: a recipe
        # is chosen by its mean over training seeds on held-out suite seeds,
        # as the logits / 4 were, and by that the bonus is ahead on both
        # suites (0.75 against 0.68 on minigrid-aura 10-21, 0.83 against
        # 0.76 on the dynamic split 10-12). What kept the recipe before it was
        # its training seed 0, a favourable draw (the best of its three by
        # 0.12), and a recipe is not kept for a seed. The shipped meta-policy
        # is the new recipe's training seed 0, meta-trained on an AMD EPYC
        # (15.4 min, 1.25M env steps). There, against the earlier seed 0 on
        # the same machine: 0.66 / 0.79 / 0.77 on minigrid-aura 10-13 / 14-17
        # / 18-21 against 0.76 / 0.825 / 0.79, and 0.825 against 0.77 on the
        # dynamic split 10-12; on the rows' seeds 0-2 macro F1 0.60 / 0.71
        # (accuracy 0.72) and 0.55 / 0.61 (0.80) on the dynamic split
        # (docs/results.md). From it, fine-tune batches of 40 / 80 episodes
        # score 0.746 / 0.733 over minigrid-aura 10-21 against 0.740 at 20,
        # and the other KL (kl_direction=observed_to_policy) 0.735 against
        # 0.740; DRACO's 40-episode recipe for 60 iterations scored 0.59 on
        # seeds 10-11 (the preset 0.575) at 2.9M env steps a seed (stop 40).
        return {
            "meta_exploring_starts": 1.0,
            "meta_reward_shaping": 1.0,
            "meta_prior": _META_PRIORS["minigrid"],
            "meta_overrides": {"entropy_coeff": 0.5},
        }
    return {}


#: Wall-clock cap (minutes) of each shipped training (per goal for DRACO).
PRESET_MINUTES: dict[tuple[str, str], float] = {
    # A guard against a stall: about 3x the longest goal at 40 episodes an
    # iteration here (1x7, 6.1 min beside another training).
    ("draco", "minigrid"): 20.0,
    ("draco", "pointmaze"): 8.0,
    ("gc-aura", "panda-reach"): 35.0,
}
