r"""GRAQL: goal recognition as tabular Q-learning (Amado et al., 2022).

GoalsAdaptation learns one Q-table per candidate goal by tabular Q-learning in
the goal's own environment ``domain.make_env(goal, view="symbolic")`` (real
env steps; the domain counts them). A table is kept in a goal memory keyed by
``(domain.domain_id, goal.name)``, so a (domain, goal) pair that returns is
recalled with no env step.

RecognitionInference scores each goal ``g`` by the KL divergence of the paper
("GR Methods"), accumulated online over the observed steps ``(s_i, a_i)``:

.. math::

    D_{KL}(\pi_g \| \pi_O) = \sum_{i \in |O|} \pi_g(a_i|s_i)
        \log \frac{\pi_g(a_i|s_i)}{\pi_O(a_i|s_i)}

The sum over ``i`` runs over observations; at each observed state the
divergence is the full KL over the action set, ``sum_a pi_g(a|s_i)
log(pi_g(a|s_i) / pi_O(a|s_i))`` (the displayed formula leaves the action sum
implicit; read literally, one action's term alone is not a divergence: it can
be negative and is not monotone in ``pi_g(a_i|s_i)``). Here

* ``pi_g(.|s) = softmax(Q_g(s, .) / policy_temperature)``;
* ``pi_O(.|s_i)`` is the pseudo-policy of the observation,
  :func:`~gdgr_bench.baselines.distances.pseudo_policy`: the one-hot of the
  observed action with ``kl_smoothing`` spread uniformly over the ``|A|``
  actions (0.95 on the observed action, 0.025 on each other one by default; the
  smoothing keeps the logarithm finite);
* the posterior is ``softmax(-D_g / posterior_temperature)`` over the goals.

The divergence is :func:`~gdgr_bench.baselines.distances.kl_divergence`, the one
DRACO, GC-AURA and Meta-AURA score with, under the same option names.
``kl_direction="observed_to_policy"`` scores ``D_KL(pi_O || pi_g)`` instead (what
the original GRAQL code computes), which is the cross-entropy of the observed
action under ``pi_g`` up to a constant.

Defaults. MiniGrid pays ``1 - 0.9 t / T`` at the goal, so the reward depends
on the episode's elapsed time ``t``, which the state ``(x, y, dir)`` does not
hold: targets of one (state, action) vary with how long exploration took to get
there. With ``gamma = 0.99`` the gap between a good and a wasted action (about
1 % of the value) drowns in that noise; ``gamma = 0.9`` makes it about 10 %, and
``policy_temperature = 0.05`` turns such gaps (0.03 to 0.09 on a 9x9 grid) into
clear action preferences. 100k env steps per goal take 1.3-2.6 s of CPU.
On 216 seeded Empty-9x9 problems (lava at 3x3 and 5x5, 2-3 goals, noise 0 and
0.2) these settings, at 100k env steps a goal, ranked the true goal first in
0.73-0.81 (10 % observability) and 0.85-0.90 (30 %) of the problems; exact
tables ``Q* = gamma^distance`` give 0.75-0.77 and 0.92-0.98, so at 10 % the
limit is the KL rule, not learning. The default budget is now 300k (4-8 s a
goal here), which brings the tables closer to convergence (``env_steps`` below).

The divergence is the paper's literal **sum** over the observed steps
(``reduction="sum"``), where the deep-RL recognizers average
(:mod:`~gdgr_bench.baselines.distances`): GRAQL's posterior sharpens as
observations accumulate, theirs keeps one scale whatever their number.
Top-1 guesses do not depend on the choice; posteriors and log loss do.

The value scale has a bias worth knowing. With ``Q ~ gamma^steps``, the gap
between a good and a wasted action shrinks with the goal's distance, so a far
goal's policy is flatter and pays more divergence for the same optimal action:
among goals that all explain the observed actions, the nearer one wins.
``policy_scale="log"`` removes the bias (``softmax(log Q / T)`` prices one
wasted step the same at any distance). On ``gdgr/minigrid-aura-v0`` (seeds
0-2) it moved accuracy from 0.90 / 0.87 / 0.97 / 1.00 to 0.90 / 0.90 / 1.00 /
0.90 (10 % / 2 goals, 10 % / 3, 30 % / 2, 30 % / 3); its misses are exact ties
between goals whose optimal routes share every observed action, which the
value scale breaks by distance. Both figures sit above what action optimality
alone supports (``benchmarks/reproduce_minigrid.py`` prints that ceiling,
0.85 and 0.79 at 30 %), so the default stays the paper's softmax over ``Q``.
"""

from __future__ import annotations

import logging
import math
import time
import zlib
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any, Literal

import numpy as np
from gdgr_bench.baselines.distances import kl_divergence
from gdgr_bench.baselines.wall_clock import warn_wall_clock_stop

from gdgr_bench.core import Budget, Goal, ObservationStep, ProblemOutcome

__all__ = ["GRAQLConfig", "GRAQLRecognizer", "q_learning", "softmax_policy"]


@dataclass(frozen=True)
class GRAQLConfig:
    """Parameters of :class:`GRAQLRecognizer`.

    Attributes:
        env_steps: Env steps of Q-learning per goal when the phase budget does
            not say (a phase budget ``Budget.env_steps`` is split evenly over
            the goals that must be learned).
        alpha: Q-learning step size.
        gamma: Discount factor.
        epsilon_start: Exploration rate at the first step (epsilon-greedy).
        epsilon_end: Exploration rate after the decay.
        epsilon_decay_fraction: Fraction of the step budget over which epsilon
            decays linearly from ``epsilon_start`` to ``epsilon_end``.
        q_init: Initial Q-value of every (state, action).
        policy_temperature: Softmax temperature of ``pi_g`` over ``Q_g(s, .)``.
        policy_scale: ``"value"``: ``pi_g ~ exp(Q / T)``; ``"log"``:
            ``pi_g ~ exp(log Q / T) = Q^(1/T)``, a preference in steps-to-go
            that does not flatten with the goal's distance (module docstring).
        kl_smoothing: Mass of the observation pseudo-policy ``pi_O`` spread
            uniformly over the actions (as DRACO's, GC-AURA's and Meta-AURA's).
        posterior_temperature: Temperature of ``softmax(-D / T)`` over goals.
        kl_direction: ``"policy_to_observed"`` for the paper's
            ``D_KL(pi_g || pi_O)``, ``"observed_to_policy"`` for ``D_KL(pi_O || pi_g)``.
        recall: Reuse a Q-table learned earlier for the same (domain, goal).
        seed: Seed of exploration (each goal derives its own stream from it).
    """

    # 300k steps per goal (4-8 s of CPU here, inside the 20 s target) brings the
    # tables close to convergence: at 100k, 10%-observability F1 was 0.07 lower.
    # More does not help: on held-out suite seeds 10-17 (gdgr/minigrid-aura-v0,
    # 320 problems) mean accuracy was 0.906 at 300k and 0.900 at 1M, with or
    # without Q-learning episodes from random start states.
    env_steps: int = 300_000
    alpha: float = 0.2
    gamma: float = 0.9
    epsilon_start: float = 1.0
    epsilon_end: float = 0.05
    epsilon_decay_fraction: float = 0.5
    q_init: float = 0.0
    policy_temperature: float = 0.05
    policy_scale: Literal["value", "log"] = "value"
    # 0.075 over MiniGrid's 3 actions: pi_O gives the observed action 0.95 and
    # each other action 0.025, the pseudo-policy this recognizer scored with
    # before it shared distances.pseudo_policy, so its results stand.
    kl_smoothing: float = 0.075
    posterior_temperature: float = 1.0
    kl_direction: Literal["policy_to_observed", "observed_to_policy"] = "policy_to_observed"
    recall: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        if self.env_steps < 1:
            raise ValueError(f"env_steps must be >= 1, got {self.env_steps}")
        if not 0.0 < self.alpha <= 1.0:
            raise ValueError(f"alpha must be in (0, 1], got {self.alpha}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")
        for name in ("epsilon_start", "epsilon_end", "epsilon_decay_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        for name in ("policy_temperature", "posterior_temperature"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not 0.0 < self.kl_smoothing <= 1.0:
            raise ValueError(f"kl_smoothing must be in (0, 1], got {self.kl_smoothing}")
        if not math.isfinite(self.q_init):  # NaN would leave no greedy action
            raise ValueError(f"q_init must be a finite number, got {self.q_init}")
        if self.policy_scale not in ("value", "log"):
            raise ValueError(f"policy_scale {self.policy_scale!r} is not 'value' or 'log'")
        if self.kl_direction not in ("policy_to_observed", "observed_to_policy"):
            raise ValueError(
                f"kl_direction {self.kl_direction!r} is not 'policy_to_observed' or "
                "'observed_to_policy'"
            )


#: Floor of ``Q`` under ``policy_scale="log"`` (rewards here are >= 0).
_LOG_FLOOR = 1e-12


def _goal_seed(seed: int, domain_id: str, goal: Goal) -> int:
    # crc32, not hash(): str hashes change between processes (PYTHONHASHSEED).
    return (int(seed) * 1_000_003 + zlib.crc32(f"{domain_id}|{goal.name}".encode())) % 2**32


def q_learning(
    env: Any,
    table_shape: tuple[int, ...],
    num_actions: int,
    steps: int,
    config: GRAQLConfig,
    seed: int,
    seconds: float | None = None,
) -> tuple[np.ndarray, int]:
    """Tabular Q-learning with epsilon-greedy exploration in a symbolic env.

    Args:
        env: A Gymnasium env whose observation is an integer state vector that
            indexes the table (MiniGrid: ``(x, y, dir)``).
        table_shape: Shape of the state part of the table (``(size, size, 4)``).
        num_actions: Number of discrete actions.
        steps: Env steps to take.
        config: Learning parameters.
        seed: Seed of the exploration stream and of the first ``reset``.
        seconds: Optional wall-clock cap (checked every 1000 steps).

    Returns:
        The Q-table, float64 of shape ``(*table_shape, num_actions)``, and the
        number of env steps taken.
    """
    rng = np.random.default_rng(seed)
    # The table is rows of Python floats while it learns: the same IEEE double
    # arithmetic as a float64 array (the tables are equal bit for bit), without
    # a numpy call for every read of a three-action row.
    q = [[float(config.q_init)] * num_actions for _ in range(math.prod(table_shape))]
    strides = [math.prod(table_shape[i + 1 :]) for i in range(len(table_shape))]
    rows_of: dict[bytes, int] = {}  # state vector's bytes -> its row in the table

    def row_of(obs: Any) -> int:
        key = np.asarray(obs).tobytes()
        found = rows_of.get(key)
        if found is None:
            found = rows_of[key] = sum(int(v) * n for v, n in zip(obs, strides, strict=True))
        return found

    decay = max(1.0, config.epsilon_decay_fraction * steps)
    eps0, eps1 = config.epsilon_start, config.epsilon_end
    alpha, gamma = config.alpha, config.gamma
    actions = range(num_actions)
    # Draw the exploration coins in blocks: one numpy call per 4096 steps is
    # much cheaper than one per step, and the stream stays seed-determined.
    block = 4096
    obs, _ = env.reset(seed=int(seed))
    state = row_of(obs)
    start = time.perf_counter()
    taken = 0
    for step in range(steps):
        j = step % block
        if j == 0:
            coins = rng.random(block).tolist()
            randoms = rng.integers(num_actions, size=block).tolist()
            ties = rng.random(block).tolist()
        if seconds is not None and step % 1000 == 0 and time.perf_counter() - start > seconds:
            warn_wall_clock_stop(
                logging.getLogger(__name__),
                "Q-learning",
                seconds,
                f"{taken} of {steps} env steps",
                "GoalsAdaptation's time budget",
            )
            break
        eps = eps0 + (eps1 - eps0) * min(1.0, step / decay)
        row = q[state]
        if coins[j] < eps:
            action = randoms[j]
        else:
            top = max(row)
            best = [a for a in actions if row[a] == top]
            action = best[int(ties[j] * len(best))]
        obs, reward, terminated, truncated, _ = env.step(action)
        taken += 1
        nxt = row_of(obs)
        target = reward if terminated else reward + gamma * max(q[nxt])
        row[action] += alpha * (target - row[action])
        if terminated or truncated:
            obs, _ = env.reset()
            state = row_of(obs)
        else:
            state = nxt
    table = np.array(q, dtype=np.float64).reshape(*table_shape, num_actions)
    return table, taken


def softmax_policy(
    q_values: np.ndarray, temperature: float, scale: Literal["value", "log"] = "value"
) -> np.ndarray:
    """``softmax(q / temperature)`` along the last axis (stable), same shape as ``q``.

    With ``scale="log"`` the softmax runs over ``log q`` (``q`` floored at a
    tiny positive value, so an action never rewarded gets ~0 mass and a state
    never rewarded stays uniform).
    """
    q = np.asarray(q_values, dtype=np.float64)
    if scale == "log":
        q = np.log(np.maximum(q, _LOG_FLOOR))
    z = q / temperature
    z = z - z.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


class GRAQLRecognizer:
    """GRAQL: one tabular Q-table per goal, KL-divergence inference.

    Satisfies :class:`gdgr_bench.recognizers.protocol.Recognizer` with
    ``view="symbolic"`` (it reads :attr:`ObservationStep.state`).

    Args:
        config: Parameters (defaults: :class:`GRAQLConfig`).
        seed: Overrides ``config.seed`` when given.

    Attributes:
        stats: Counters for the harness: ``goals_learned``, ``goals_recalled``,
            ``env_steps`` (Q-learning steps taken) and ``train_cpu_seconds``.
    """

    name = "graql"
    view = "symbolic"
    privileged = False

    def __init__(self, config: GRAQLConfig | None = None, seed: int | None = None) -> None:
        config = config if config is not None else GRAQLConfig()
        if seed is not None:
            config = replace(config, seed=int(seed))
        self.config = config
        self.stats: dict[str, float] = {
            "goals_learned": 0,
            "goals_recalled": 0,
            "env_steps": 0,
            "train_cpu_seconds": 0.0,
        }
        self._memory: dict[tuple[str, str], np.ndarray] = {}
        self._domain: Any = None
        self._goals: tuple[Goal, ...] = ()
        self._policies: list[np.ndarray] = []
        self._divergence = np.zeros(0)

    # ------------------------------------------------------------ adaptation
    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """GRAQL learns nothing before the first problem."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Keep the domain handle; tables are learned per goal.

        Raises:
            ValueError: If the domain has no symbolic state or continuous actions.
        """
        if not getattr(domain, "has_symbolic_state", False):
            raise ValueError(f"GRAQL needs a symbolic state; {domain!r} has none")
        if not getattr(domain, "discrete_actions", False) or domain.num_actions < 2:
            raise ValueError(f"GRAQL needs >= 2 discrete actions; {domain!r} has none")
        self._domain = domain
        self._goals = ()
        self._policies = []

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Learn (or recall) one Q-table per goal.

        A phase budget of ``budget.env_steps`` steps (or ``budget.seconds``) is
        split evenly over the goals that are not recalled.

        Raises:
            ValueError: If no domain was adapted or the goal list is empty.
        """
        if self._domain is None:
            raise ValueError("adapt_goals called before adapt_domain")
        goals = tuple(self._domain.validate_goal(g) for g in goals)
        if not goals:
            raise ValueError("adapt_goals needs at least one goal")
        domain_id = self._domain.domain_id
        missing = [
            g for g in goals if not (self.config.recall and (domain_id, g.name) in self._memory)
        ]
        per_goal = self.config.env_steps
        if budget.env_steps is not None and missing:
            per_goal = max(1, int(budget.env_steps) // len(missing))
        per_seconds = None
        if budget.seconds is not None and missing:
            per_seconds = float(budget.seconds) / len(missing)
        tables: list[np.ndarray] = []
        for goal in goals:
            key = (domain_id, goal.name)
            if goal in missing:
                cpu = time.process_time()
                table = self.learn_table(self._domain, goal, per_goal, per_seconds)
                self.stats["train_cpu_seconds"] += time.process_time() - cpu
                self.stats["goals_learned"] += 1
                self._memory[key] = table
            else:
                table = self._memory[key]
                self.stats["goals_recalled"] += 1
            tables.append(table)
        self._goals = goals
        # pi_g for every state at once: inference is then a table look-up.
        self._policies = [
            softmax_policy(t, self.config.policy_temperature, self.config.policy_scale)
            for t in tables
        ]
        self.reset_problem()

    def learn_table(self, domain: Any, goal: Goal, steps: int, seconds: float | None) -> np.ndarray:
        """Learn one goal's Q-table by :func:`q_learning` in its env, billing its env steps.

        The one place a table comes from, so a subclass can score the same
        rule with other tables: ``benchmarks/minigrid_misses.py --exact``
        supplies the exact values ``gamma^d`` to tell the rule's misses from
        the learning's.

        Args:
            domain: The adapted domain.
            goal: One of its goals (validated).
            steps: Env steps of Q-learning.
            seconds: Optional wall-clock cap.

        Returns:
            The Q-table, shaped ``(*state_shape, num_actions)``.
        """
        env = domain.make_env(goal, view="symbolic")
        try:
            shape = tuple(int(n) for n in np.asarray(env.observation_space.nvec).reshape(-1))
        except AttributeError:
            raise ValueError(
                "GRAQL needs a MultiDiscrete symbolic observation space, got "
                f"{env.observation_space}"
            ) from None
        seed = _goal_seed(self.config.seed, domain.domain_id, goal)
        try:
            table, taken = q_learning(
                env, shape, int(domain.num_actions), steps, self.config, seed, seconds
            )
        finally:
            env.close()
        self.stats["env_steps"] += taken
        return table

    # ------------------------------------------------------------- inference
    def reset_problem(self) -> None:
        """Clear the accumulated divergences."""
        self._divergence = np.zeros(len(self._goals))

    def action_probabilities(self, state: Sequence[int]) -> np.ndarray:
        """``pi_g(. | state)`` of every candidate goal, ``(len(goals), num_actions)`` (a copy)."""
        if not self._policies:
            raise ValueError("action_probabilities called before adapt_goals")
        key = tuple(int(v) for v in state)
        return np.stack([policy[key] for policy in self._policies])

    def observe(self, step: ObservationStep) -> None:
        """Add one observed step's KL divergence to every goal's score.

        Raises:
            ValueError: If goals were not adapted or the step has no state.
        """
        if not self._policies:
            raise ValueError("observe called before adapt_goals")
        if step.state is None:
            raise ValueError(f"GRAQL needs ObservationStep.state; step t={step.t} has none")
        state = tuple(int(v) for v in step.state)
        action = int(np.asarray(step.action).reshape(-1)[0])
        for k, policy in enumerate(self._policies):
            if len(state) != policy.ndim - 1 or any(
                not 0 <= s < n for s, n in zip(state, policy.shape[:-1], strict=True)
            ):
                raise ValueError(f"state {state} is outside the Q-table {policy.shape[:-1]}")
            if not 0 <= action < policy.shape[-1]:
                raise ValueError(f"action {action} is outside 0..{policy.shape[-1] - 1}")
            # Floored at 1e-12, as this module's own KL was: a tabular softmax
            # can underflow to exactly 0 (policy_scale="log" on an unvisited
            # state), where observed_to_policy would be infinite for every goal.
            self._divergence[k] += kl_divergence(
                np.clip(policy[state], 1e-12, 1.0)[None, :],
                [action],
                self.config.kl_smoothing,
                reduction="sum",
                direction=self.config.kl_direction,
            )

    def posterior(self) -> np.ndarray:
        """``softmax(-D / posterior_temperature)`` over the goals, shape ``(len(goals),)``."""
        if len(self._goals) == 0:
            raise ValueError("posterior called before adapt_goals")
        z = -self._divergence / self.config.posterior_temperature
        z = z - z.max()
        p = np.exp(z)
        return p / p.sum()

    def divergences(self) -> np.ndarray:
        """The accumulated divergence of each goal, shape ``(len(goals),)`` (a copy)."""
        return self._divergence.copy()

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """Nothing to learn from an unlabelled outcome (tables are stored when learned)."""

    def memory_keys(self) -> list[tuple[str, str]]:
        """The ``(domain_id, goal_name)`` pairs whose Q-tables are stored."""
        return sorted(self._memory)

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in asdict(self.config).items() if k != "seed")
        return f"GRAQLRecognizer({fields}, seed={self.config.seed})"
