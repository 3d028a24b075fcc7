"""What the paper's distance reaches with a *perfect* policy: the actor's own.

DRACO, GC-AURA and Meta-AURA score a candidate goal by the paper's distance
between the observed actions and their learned policy ``pi_g`` for that goal:
the Wasserstein ``mean_i E ||a_i - a~_i||_1``, ``a~_i ~ pi_g(s_i)``
(continuous actions) or ``mean_i D_KL(pi_g(s_i) || pi_O(s_i))`` (discrete).
On the continuous domains their accuracy is bounded twice: by how closely
the learned ``pi_g`` matches the actor, and by what the distance itself throws
away against the likelihood. This script measures both with privileged
policies, which train nothing; the shipped recognizers beside them run from
their shipped memories (GRAQL, which ships none, learns its Q-tables: most of
the MiniGrid run's minutes).

* ``actor-distance`` (privileged: it reads the actor) uses the paper's
  distance with the suite's **own actor** as ``pi_g``, noise-free (an observer
  does not know the noise). Its gap to the ``oracle`` -- the exact likelihood
  of the same actor, with the problem's noise -- is the distance's own loss.
  On PointMaze and PandaReach a recognizer built on the Wasserstein distance
  reaches at best about this. Not on MiniGrid: the KL against a one-hot
  pseudo-policy rewards a policy that spreads its mass, so the near-
  deterministic actor scores below the softmax policies that follow (0.54
  against 0.93 in docs/results.md).
* On PandaReach, ``reward-greedy-distance`` uses the controller that is
  optimal for the domain's own reward (:func:`reward_greedy_pre_tanh`): what a
  goal-conditioned policy trained to convergence on that reward would do.
* On MiniGrid, ``shortest-uniform-distance`` uses the reward-optimal policy
  that breaks no tie (uniform over the shortest-path actions,
  :func:`shortest_uniform_probs`), and ``boltzmann-<gamma>-<T>-distance`` the
  paper's "goal-dependent softmax policy" over exact values,
  ``softmax(gamma^d / T)`` with ``d`` the steps to go after each action
  (:func:`boltzmann_probs`; by default GRAQL's ``gamma = 0.9, T = 0.05``;
  ``--boltzmann GAMMA,T`` adds others): what a policy trained to the
  Boltzmann fixed point of an entropy bonus would reach.
  ``pg-entropy-<gamma>-<c>-distance`` is the fixed point that DRACO's own
  objective heads for instead, TRPO's surrogate with an entropy bonus ``c``
  (:func:`pg_entropy_fixed_point`; by default DRACO's MiniGrid ``gamma = 0.9,
  c = 0.2``; ``--pg-entropy GAMMA,C`` adds others): ``pi = softmax(Q^pi /
  c)``, the values those of ``pi`` itself, not the optimal ones. What a
  DRACO policy trained to convergence, with no error of its network, would
  reach.
* On PointMaze, ``actor-wide-distance`` keeps the actor's mean force but
  draws around it with the spread of DRACO's learned policies
  (:data:`LEARNED_STD`): what their exploration noise alone costs. Two more
  privileged policies follow the actor's planner path with the controller the
  actor clones, changed in one respect only (:func:`controller_pre_tanh`):
  ``cruise-<v>-distance`` cruises at a constant ``v`` m/s (by default 4.5, the
  actor's top speed; ``--cruise-speeds`` adds others),
  ``velocity-blind-distance`` pushes at full force along the path whatever
  the ball's speed. Their drop from ``actor-distance`` is what matching the
  actor's *path* without its *speed control* costs: what a goal-optimal policy
  trained on the domain's reward, which has no reason to move at the actor's
  speed, can expect.

They run through the harness on the same problems as the shipped recognizers
(GC-AURA, DRACO, GRAQL where they apply) and the floors, and the script prints
top-1 accuracy (the paper's F-score) per cell, one column each:

    python benchmarks/distance_ceiling.py --suites pointmaze panda minigrid --seeds 0 1 2
    python benchmarks/distance_ceiling.py --suites pointmaze --seeds 10 11 12 13 \
        --cruise-speeds 1.5 2.5 3.5 4.5
    python benchmarks/distance_ceiling.py --suites minigrid --seeds 0 1 2 \
        --boltzmann 0.9,0.05 0.99,0.01 0.99,0.003
    python benchmarks/distance_ceiling.py --suites minigrid --seeds 0 1 2 \
        --pg-entropy 0.9,0.2 0.9,0.05
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

torch.set_num_threads(1)
sys.path.insert(0, str(Path(__file__).resolve().parent))

from gdgr_bench.baselines.deep_common import DistanceAccumulator, training_preset  # noqa: E402
from gdgr_bench.baselines.distances import kl_divergence, wasserstein_l1  # noqa: E402

from gdgr_bench.actors.pointmaze import (  # noqa: E402
    EXPERT_TOP_SPEED,
    PointMazeActor,
    expert_action,
)
from gdgr_bench.core import Budget, Goal, GRProblem, ObservationStep, ProblemOutcome  # noqa: E402
from gdgr_bench.domains.minigrid import MiniGridDomain  # noqa: E402
from gdgr_bench.domains.panda import PandaReachDomain  # noqa: E402
from gdgr_bench.domains.pointmaze import PointMazeDomain  # noqa: E402
from gdgr_bench.harness import evaluate  # noqa: E402
from gdgr_bench.harness.aggregates import group_tags  # noqa: E402
from gdgr_bench.suites import get_suite  # noqa: E402

SUITES = {
    "pointmaze": "gdgr/pointmaze-aura-v0",
    "pointmaze-v1": "gdgr/pointmaze-aura-v1",  # the paper's authors' Four-Rooms
    "panda": "gdgr/panda-reach-aura-v0",
    "minigrid": "gdgr/minigrid-aura-v0",
}
#: Shipped recognizers and floors run beside the privileged policies.
_POINTMAZE = ("oracle", "gc-aura", "draco", "proximity", "uniform")
BASELINES = {
    "pointmaze": list(_POINTMAZE),
    "pointmaze-v1": list(_POINTMAZE),  # v0's problems on the authors' map
    "panda": ["oracle", "gc-aura", "proximity", "uniform"],
    "minigrid": ["oracle", "draco", "gc-aura", "graql", "proximity", "uniform"],
}
#: Monte-Carlo draws of the policy's action per observed step (a TanhNormal has
#: no closed-form expected L1 distance). The per-step estimate's std is at most
#: 0.006 on a PointMaze trajectory, and all goals share the draws.
NUM_SAMPLES = 2000
#: Pre-tanh mean of a full-force push: tanh(3) = 0.995, the actor's own bound.
FULL_FORCE = 3.0
#: Action std of DRACO's learned PointMaze policies at the actor's states
#: (0.7-1.0 on 10 held-out actor trajectories per goal; the actor's is 0.22).
LEARNED_STD = 0.8

PreTanh = Callable[[Any, np.ndarray, Goal], tuple[np.ndarray, np.ndarray]]


def actor_pre_tanh(
    domain: Any, observations: np.ndarray, goal: Goal
) -> tuple[np.ndarray, np.ndarray]:
    """The shipped actor's pre-tanh Gaussian ``(mean, std)`` at observations ``(N, obs)``."""
    if isinstance(domain, PointMazeDomain):
        return PointMazeActor.shipped().action_distribution(domain, observations, goal)
    if isinstance(domain, PandaReachDomain):
        goals = np.broadcast_to(goal.as_array(), (observations.shape[0], 3))
        return domain.actor().action_distribution(observations, goals)
    raise TypeError(f"no TanhNormal actor for a {type(domain).__name__}")


def actor_wide_pre_tanh(
    domain: Any, observations: np.ndarray, goal: Goal
) -> tuple[np.ndarray, np.ndarray]:
    """The actor's pre-tanh mean with the learned policies' spread, :data:`LEARNED_STD`."""
    mean, std = actor_pre_tanh(domain, observations, goal)
    return mean, np.full_like(std, LEARNED_STD)


def controller_pre_tanh(
    domain: PointMazeDomain,
    observations: np.ndarray,
    goal: Goal,
    *,
    cruise_speed: float | None = None,
    velocity_blind: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """The actor's controller changed in one respect, with the actor's noise (PointMaze).

    :func:`expert_action` (what the actor clones) with a constant
    ``cruise_speed``, or fed zero velocity (``velocity_blind``: it then wants
    at least 1.5x full force along its aim and saturates, pointing where the
    actor heads whatever the ball's speed). The path is the actor's in both.
    """
    if not isinstance(domain, PointMazeDomain):
        raise TypeError(f"the controller variants are PointMaze's, not {type(domain).__name__}'s")
    features = PointMazeActor.features(domain, observations, goal)
    if velocity_blind:
        features[:, 4:6] = 0.0
    force = expert_action(features, cruise_speed)
    _, std = actor_pre_tanh(domain, observations, goal)
    bound = np.tanh(FULL_FORCE)
    return np.arctanh(np.clip(force, -bound, bound)), std


#: End-effector displacement (m) of one unit of PandaReach action (panda-gym's
#: ``ee_displacement * 0.05``).
PANDA_EE_STEP = 0.05


def reward_greedy_pre_tanh(
    domain: PandaReachDomain, observations: np.ndarray, goal: Goal
) -> tuple[np.ndarray, np.ndarray]:
    """PandaReach's reward-optimal controller, with the actor's noise.

    The domain pays minus the distance to the goal every step and moves the
    effector by :data:`PANDA_EE_STEP` per unit action, so
    ``clip((goal - ee) / 0.05, -1, 1)`` -- the step that lands closest to the
    goal -- reaches it as fast as the action box allows: what a policy trained
    on the domain's reward converges to. The actor it replaces pushes
    ``tanh(clip(10 (goal - ee), -2.5, 2.5))`` instead: half the gain, and a
    smooth saturation that keeps pointing at the goal where the hard clip
    pushes every far goal of one octant the same way.
    """
    if not isinstance(domain, PandaReachDomain):
        raise TypeError(f"the reward-greedy controller is Panda's, not {type(domain).__name__}'s")
    delta = goal.as_array()[None] - observations[:, :3]
    bound = np.tanh(FULL_FORCE)
    force = np.clip(delta / PANDA_EE_STEP, -bound, bound)
    _, std = actor_pre_tanh(domain, observations, goal)
    return np.arctanh(force), std


def shortest_uniform_probs(domain: MiniGridDomain, states: np.ndarray, goal: Goal) -> np.ndarray:
    """MiniGrid: uniform over the shortest-path actions at ``states`` ``(N, 3)``, ``(N, 3)``.

    The optimal policy of the domain's reward with the most entropy: every
    shortest route to the goal is as likely (the actor breaks ties its own way).
    """
    cost = domain.distances_after(states, goal)
    best = cost == cost.min(axis=1, keepdims=True)
    return best / best.sum(axis=1, keepdims=True)


def boltzmann_probs(
    domain: MiniGridDomain, states: np.ndarray, goal: Goal, gamma: float, temperature: float
) -> np.ndarray:
    """MiniGrid: ``softmax(gamma^d / T)`` at ``states`` ``(N, 3)``, ``(N, 3)``.

    ``gamma^d`` is the discounted value of arriving ``d`` steps after each
    action (the shortest path's length then), so a wasted step costs a near
    goal more value than a far one, as in GRAQL's softmax over its Q-table.
    """
    logits = gamma ** domain.distances_after(states, goal).astype(np.float64) / temperature
    weights = np.exp(logits - logits.max(axis=1, keepdims=True))
    return weights / weights.sum(axis=1, keepdims=True)


def pg_entropy_fixed_point(
    domain: MiniGridDomain,
    goal: Goal,
    gamma: float,
    coeff: float,
    step: float = 0.5,
    tol: float = 1e-10,
    max_iterations: int = 20_000,
) -> np.ndarray:
    """MiniGrid: the policy ``pi = softmax(Q^pi / c)`` at every state, ``(size, size, 4, 3)``.

    Where TRPO's surrogate plus ``c`` times the policy's entropy stops moving
    a tabular policy: at each state ``sum_a pi(a) A^pi(a) + c H(pi)`` is
    largest at ``pi ~ exp(Q^pi / c)``. ``Q^pi`` is the value of ``pi`` itself
    (the bonus is in the surrogate, not in the return, as in
    :class:`~gdgr_bench.baselines.trpo.TRPO`), for a reward of 1 on reaching
    the goal (MiniGrid pays ``1 - 0.9 t / T``, a little less) and 0 in lava,
    both of which end the episode. Found by damped iteration from the
    uniform policy (each step moves ``step`` of the way to
    ``softmax(Q^pi / c)``, ``Q^pi`` solved exactly), to ``tol``.

    Raises:
        ValueError: If ``gamma`` is not below 1 (a policy's undiscounted
            values need not be finite where it may never stop).
        RuntimeError: If it does not settle within ``max_iterations``.
    """
    if not 0 < gamma < 1:
        raise ValueError(f"pg-entropy needs 0 < gamma < 1, got {gamma}")
    dist = domain.distance_table(goal)
    shape = dist.shape
    nxt = domain.next_states(domain.all_states())
    flat_next = np.ravel_multi_index(tuple(nxt[..., i] for i in range(len(shape))), shape)
    n, num_actions = flat_next.shape
    d_next = dist.reshape(-1)[flat_next]
    reward = (d_next == 0).astype(np.float64)
    # Lava (inf: walls are never entered) and the goal end the episode.
    goes_on = np.isfinite(d_next) & (d_next > 0)
    rows = np.repeat(np.arange(n), num_actions)
    pi = np.full((n, num_actions), 1.0 / num_actions)
    for _ in range(max_iterations):
        transition = np.zeros((n, n))
        np.add.at(transition, (rows, flat_next.reshape(-1)), (pi * goes_on).reshape(-1))
        value = np.linalg.solve(np.eye(n) - gamma * transition, (pi * reward).sum(axis=1))
        q = reward + gamma * goes_on * value[flat_next]
        z = (q - q.max(axis=1, keepdims=True)) / coeff
        target = np.exp(z) / np.exp(z).sum(axis=1, keepdims=True)
        moved = (1.0 - step) * pi + step * target
        if np.max(np.abs(moved - pi)) < tol:
            return moved.reshape(*shape, num_actions)
        pi = moved
    raise RuntimeError(f"pi = softmax(Q^pi / {coeff:g}) did not settle in {max_iterations} steps")


#: The continuous policies the privileged recognizer can score with.
POLICIES: dict[str, PreTanh] = {
    "actor": actor_pre_tanh,
    "actor-wide": actor_wide_pre_tanh,
    "velocity-blind": partial(controller_pre_tanh, velocity_blind=True),
    "reward-greedy": reward_greedy_pre_tanh,
}
#: The privileged policies of each domain family.
FAMILY_POLICIES = {
    "pointmaze": ["actor", "actor-wide", "cruise", "velocity-blind"],
    "panda-reach": ["actor", "reward-greedy"],
    "minigrid": ["actor", "shortest-uniform", "boltzmann", "pg-entropy"],
}
#: ``(gamma, T)`` of the default ``"boltzmann"`` policy: GRAQL's defaults.
BOLTZMANN_DEFAULT = (0.9, 0.05)
#: ``(gamma, c)`` of the default ``"pg-entropy"`` policy: DRACO's MiniGrid preset's.
PG_ENTROPY_DEFAULT = (
    training_preset("draco", "minigrid")["trpo"].gamma,
    training_preset("draco", "minigrid")["trpo"].entropy_coeff,
)


@dataclass
class PolicyDistanceConfig:
    """Attributes:
    policy: A key of :data:`POLICIES`: ``"actor"`` (every domain; on
        MiniGrid the actor's action table), on PointMaze ``"actor-wide"``
        (:func:`actor_wide_pre_tanh`), ``"cruise"`` / ``"velocity-blind"``
        (:func:`controller_pre_tanh`), on PandaReach ``"reward-greedy"``
        (:func:`reward_greedy_pre_tanh`), on MiniGrid ``"shortest-uniform"``
        (:func:`shortest_uniform_probs`), ``"boltzmann"``
        (:func:`boltzmann_probs`) and ``"pg-entropy"``
        (:func:`pg_entropy_fixed_point`).
    cruise_speed: The constant speed (m/s) of ``"cruise"``.
    boltzmann: ``(gamma, T)`` of ``"boltzmann"``.
    pg_entropy: ``(gamma, c)`` of ``"pg-entropy"``.
    temperature: ``T`` of ``softmax(-d / T)``, DRACO's and GC-AURA's default.
    kl_smoothing: Pseudo-policy smoothing of the KL, DRACO's default.
    num_samples: Monte-Carlo draws per step for the Wasserstein distance.
    """

    policy: Literal[
        "actor",
        "actor-wide",
        "cruise",
        "velocity-blind",
        "reward-greedy",
        "shortest-uniform",
        "boltzmann",
        "pg-entropy",
    ] = "actor"
    cruise_speed: float = EXPERT_TOP_SPEED
    boltzmann: tuple[float, float] = BOLTZMANN_DEFAULT
    pg_entropy: tuple[float, float] = PG_ENTROPY_DEFAULT
    temperature: float = 0.1
    kl_smoothing: float = 1e-3
    num_samples: int = NUM_SAMPLES


def policy_label(config: PolicyDistanceConfig) -> str:
    """The policy's name in tables: its key, with its speed or its (gamma, T or c)."""
    if config.policy == "cruise":
        return f"cruise-{config.cruise_speed:g}"
    if config.policy in ("boltzmann", "pg-entropy"):
        gamma, temperature = config.boltzmann if config.policy == "boltzmann" else config.pg_entropy
        return f"{config.policy}-{gamma:g}-{temperature:g}"
    return config.policy


class PolicyDistanceRecognizer:
    """The paper's distance to a privileged policy, accumulated as DRACO does.

    Each observed step adds, for every candidate goal ``g``, the Wasserstein
    ``E ||a - tanh(u)||_1`` with ``u ~ N(mean_g(s), std_g(s))`` (Monte-Carlo,
    the draws seeded by the step index and shared by every goal, so the result
    is deterministic and the goals are compared on the same draws), or on
    MiniGrid the KL from the actor's action probabilities at ``step.state``.
    The posterior is ``softmax(-mean distance / T)``.
    """

    view = "observation"
    privileged = True

    def __init__(self, config: PolicyDistanceConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else PolicyDistanceConfig()
        self.seed = seed
        self.name = policy_label(self.config) + "-distance"
        # MiniGrid's policies are action tables, read in _distance.
        self._policy = POLICIES.get(self.config.policy)
        if self.config.policy == "cruise":
            self._policy = partial(controller_pre_tanh, cruise_speed=self.config.cruise_speed)
        self._domain: Any = None
        self._goals: tuple[Goal, ...] = ()
        # "pg-entropy" tables, solved once per goal of the adapted domain.
        self._tables: dict[str, np.ndarray] = {}
        self._evidence = DistanceAccumulator()

    def bind_problem(self, problem: GRProblem) -> None:
        """Privileged hook: nothing of the problem is read (the noise stays unknown)."""

    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """Nothing to learn."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Keep the domain: it holds the actor.

        Raises:
            ValueError: For a policy not among the domain family's
                (:data:`FAMILY_POLICIES`; other families have ``"actor"`` only).
        """
        allowed = FAMILY_POLICIES.get(domain.family, ["actor"])
        if self.config.policy not in allowed:
            raise ValueError(
                f"policy {self.config.policy!r} is not one of {domain.family}'s: {allowed}"
            )
        self._domain = domain
        self._tables = {}

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Keep the candidate goals."""
        self._goals = tuple(goals)
        self.reset_problem()

    def reset_problem(self) -> None:
        """Forget the distances so far."""
        self._evidence.reset(len(self._goals))

    def observe(self, step: ObservationStep) -> None:
        """Add this step's distance to the policy of every candidate goal."""
        self._evidence.add(np.array([self._distance(step, goal) for goal in self._goals]))

    def _distance(self, step: ObservationStep, goal: Goal) -> float:
        if isinstance(self._domain, MiniGridDomain):
            x, y, d = self._domain.step_state(step)
            if self.config.policy == "shortest-uniform":
                probs = shortest_uniform_probs(self._domain, np.array([[x, y, d]]), goal)
            elif self.config.policy == "boltzmann":
                gamma, temperature = self.config.boltzmann
                probs = boltzmann_probs(
                    self._domain, np.array([[x, y, d]]), goal, gamma, temperature
                )
            elif self.config.policy == "pg-entropy":
                table = self._tables.get(goal.name)
                if table is None:
                    gamma, coeff = self.config.pg_entropy
                    table = pg_entropy_fixed_point(self._domain, goal, gamma, coeff)
                    self._tables[goal.name] = table
                probs = table[x, y, d][None]
            else:
                probs = self._domain.policy_table(goal)[x, y, d][None]
            return kl_divergence(probs, [int(step.action)], self.config.kl_smoothing)
        assert self._policy is not None  # adapt_domain checked the family's policies
        obs = np.asarray(step.observation, dtype=np.float64)[None]
        mean, std = self._policy(self._domain, obs, goal)

        def sampler(n: int, generator: torch.Generator) -> np.ndarray:
            z = torch.randn((n, *mean.shape), generator=generator, dtype=torch.float64)
            return np.tanh(mean + std * z.numpy())

        return wasserstein_l1(
            np.asarray(step.action, dtype=np.float64).reshape(1, -1),
            sampler=sampler,
            num_samples=self.config.num_samples,
            seed=int(step.t),
        )

    def posterior(self) -> np.ndarray:
        """``softmax(-d / T)`` of the mean distance; uniform before any observation."""
        return self._evidence.posterior(self.config.temperature)

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """No memory."""


def cell_accuracy(results: Any, suite_key: str) -> dict[tuple[float, ...], float]:
    """``cell -> mean top-1 accuracy``; a cell is ``(noise,)`` (Panda) or ``(obs, goals)``."""
    out = {}
    for key, block in results.aggregates["groups"].items():
        parts = group_tags(key)
        if suite_key == "panda":
            cell: tuple[float, ...] = (float(parts["noise"]),)
        else:
            cell = (float(parts["obs"]), float(parts["goals"]))
        out[cell] = block["accuracy"]["mean"]
    return out


def _label(cell: tuple[float, ...]) -> str:
    if len(cell) == 1:
        return f"noise {cell[0]:g}"
    return f"{cell[0]:.0%} / {cell[1]:.0f} goals"


def run_suite(
    suite_key: str,
    seeds: list[int],
    workers: int,
    cruise_speeds: Sequence[float] = (),
    boltzmann: Sequence[tuple[float, float]] = (),
    pg_entropy: Sequence[tuple[float, float]] = (),
) -> dict[str, dict]:
    """Accuracy per cell of every recognizer on one suite, each on the same problems.

    ``cruise_speeds``: the speeds of the PointMaze ``"cruise"`` policy (default: the actor's top).
    ``boltzmann``: the ``(gamma, T)`` of the MiniGrid ``"boltzmann"`` policy (default GRAQL's).
    ``pg_entropy``: the ``(gamma, c)`` of its ``"pg-entropy"`` policy (default DRACO's).
    """
    table = {}
    family = get_suite(SUITES[suite_key]).spec.family
    configs = []
    for policy in FAMILY_POLICIES[family]:
        if policy == "cruise":
            configs += [
                PolicyDistanceConfig(policy="cruise", cruise_speed=v)
                for v in (cruise_speeds or [EXPERT_TOP_SPEED])
            ]
        elif policy == "boltzmann":
            configs += [
                PolicyDistanceConfig(policy="boltzmann", boltzmann=pair)
                for pair in (boltzmann or [BOLTZMANN_DEFAULT])
            ]
        elif policy == "pg-entropy":
            configs += [
                PolicyDistanceConfig(policy="pg-entropy", pg_entropy=pair)
                for pair in (pg_entropy or [PG_ENTROPY_DEFAULT])
            ]
        else:
            configs.append(PolicyDistanceConfig(policy=policy))  # type: ignore[arg-type]
    runs: list[tuple[str, Any]] = [
        (policy_label(c) + "-distance", partial(PolicyDistanceRecognizer, c)) for c in configs
    ]
    runs += [(name, name) for name in BASELINES[suite_key]]
    for name, recognizer in runs:
        start = time.perf_counter()
        shipped = name in ("gc-aura", "draco")
        results = evaluate(
            recognizer,
            SUITES[suite_key],
            seeds=seeds,
            workers=workers,
            progress=False,
            config_overrides={"memory": "shipped"} if shipped else None,
            preset=isinstance(recognizer, str),
        )
        table[name] = cell_accuracy(results, suite_key)
        print(f"  {name}: {time.perf_counter() - start:.0f} s", flush=True)
    return table


def print_table(suite_key: str, table: dict[str, dict]) -> None:
    """One row per cell, one column per recognizer, and the headline mean."""
    names = list(table)
    cells = sorted(table[names[0]])
    print(f"\n{SUITES[suite_key]}: top-1 accuracy per cell")
    print("| cell | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for cell in cells:
        print(f"| {_label(cell)} | " + " | ".join(f"{table[n][cell]:.2f}" for n in names) + " |")
    # Panda's headline is the mean over noise 0.0-0.5 (the target).
    headline = [c for c in cells if suite_key != "panda" or c[0] <= 0.5]
    title = "mean noise 0.0-0.5" if suite_key == "panda" else "mean"
    means = [np.mean([table[n][c] for c in headline]) for n in names]
    print(f"| {title} | " + " | ".join(f"{m:.3f}" for m in means) + " |", flush=True)


def _gamma_temperature(text: str) -> tuple[float, float]:
    """``"GAMMA,T"`` -> ``(gamma, T)``, with gamma in (0, 1] and T > 0."""
    try:
        gamma, temperature = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected GAMMA,T such as 0.9,0.05, got {text!r}"
        ) from None
    if not (0 < gamma <= 1 and temperature > 0):
        raise argparse.ArgumentTypeError(f"need 0 < GAMMA <= 1 and T > 0, got {text!r}")
    return gamma, temperature


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suites", nargs="+", choices=sorted(SUITES), default=["pointmaze"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--cruise-speeds",
        nargs="+",
        type=float,
        default=[],
        help=f"PointMaze: speeds (m/s) of the cruise policy (default {EXPERT_TOP_SPEED:g})",
    )
    parser.add_argument(
        "--boltzmann",
        nargs="+",
        type=_gamma_temperature,
        default=[],
        metavar="GAMMA,T",
        help="MiniGrid: (gamma, T) of the Boltzmann policy, softmax(gamma^d / T) "
        f"(default {BOLTZMANN_DEFAULT[0]:g},{BOLTZMANN_DEFAULT[1]:g})",
    )
    parser.add_argument(
        "--pg-entropy",
        nargs="+",
        type=_gamma_temperature,
        default=[],
        metavar="GAMMA,C",
        help="MiniGrid: (gamma, c) of the fixed point pi = softmax(Q^pi / c) "
        f"(default {PG_ENTROPY_DEFAULT[0]:g},{PG_ENTROPY_DEFAULT[1]:g}, DRACO's)",
    )
    args = parser.parse_args()
    for suite_key in args.suites:
        print(f"{SUITES[suite_key]}, seeds {args.seeds}", flush=True)
        table = run_suite(
            suite_key,
            args.seeds,
            args.workers,
            args.cruise_speeds,
            args.boltzmann,
            args.pg_entropy,
        )
        print_table(suite_key, table)


if __name__ == "__main__":
    main()
