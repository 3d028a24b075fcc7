r"""Plan recognition as planning: Ramirez & Geffner (2009, 2010) with Fast Downward.

The recognizer reads the domain's PDDL model (``domain.to_pddl(goal)``) and
compiles the observed actions into it
(:func:`gdgr_bench.domains.minigrid_pddl.compile_observations`). Each observed
step ``(s_i, a_i, t_i)`` becomes the grounded PDDL action that applies ``a_i``
in ``s_i`` (e.g. ``(move-forward c2x1 c3x1 east)``): the observed *state* pins
down the cell and heading, the *action* the operator; ``t_i`` is not used, so
the unobserved steps between two observations may be any number of actions.
A forward step into lava (which the model forbids) is skipped. Every cost is
the optimal cost Fast Downward returns (:mod:`gdgr_bench.baselines.planner`).

**2010 formulation** (default): with ``c(G, O)`` the optimal cost of reaching
``G`` by a plan that embeds ``O`` in order and ``c(G, \bar O)`` the optimal
cost of one that does not,

.. math::

    \Delta(G, O) = c(G, O) - c(G, \bar O), \qquad
    P(O \mid G) = \frac{e^{-\beta\, c(G, O)}}{e^{-\beta\, c(G, O)} + e^{-\beta\, c(G, \bar O)}}
               = \frac{1}{1 + e^{\beta \Delta(G, O)}},

    P(G \mid O) = \alpha\, P(O \mid G)\, P(G)

with a uniform prior ``P(G)`` and ``beta`` the Boltzmann rationality of the
actor (:attr:`RGConfig.beta`). An infinite cost gives probability 0.

**2009 formulation**: ``P(G | O)`` proportional to
``exp(-beta * (c(G, O) - c(G)))``, the Boltzmann reading of "the goals whose
optimal plans can embed O are the likely ones" (``c(G)`` is the cost with no
observation).

Before any observation (and when every goal has probability 0) the posterior is
uniform.

Speed. ``posterior()`` is lazy: it plans only when observations arrived since
its last call, and costs are cached by (domain, goal, observation prefix), so
each problem costs at most two planner calls per goal per observation. With
``use_plan_witnesses`` (default) a cost is taken without a new call when a plan
Fast Downward already returned for that goal *proves* it: both compiled costs
are bounded below by ``c(G)`` (and ``c(G, O_k) >= c(G, O_{k-1})``), so a
returned plan of that lower-bound cost that embeds ``O_k`` gives
``c(G, O_k)``, and one that does not gives ``c(G, \bar O_k)``. The figures
are therefore the planner's exact optimal costs either way; only calls whose
answer is already known are skipped. With Fast Downward's in-process backend
(the default) the observations are compiled into each goal's *translated*
task (:func:`gdgr_bench.baselines.sas.compile_observations_sas`), so Fast
Downward's Python translator runs once per goal, not once per call; it was
about 80% of a call's time on a 9x9 grid. The compiled task is the same, and
so are the costs (tested against the PDDL compilation, which
``compile_into="pddl"``, ``fd-driver`` and an observed action the translator
dropped still use).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from gdgr_bench.core import Budget, Goal, ObservationStep, ProblemOutcome
from gdgr_bench.domains.minigrid_pddl import compile_observations

try:  # installed: baselines/ is the package gdgr_bench.baselines
    from gdgr_bench.baselines import planner, sas
except ImportError:  # source checkout: baselines/ is a top-level package
    from baselines import planner, sas  # type: ignore[no-redef]

PlannerError = planner.PlannerError

__all__ = ["RGConfig", "RamirezGeffnerRecognizer", "PlannerError", "embeds"]


@dataclass(frozen=True)
class RGConfig:
    """Parameters of :class:`RamirezGeffnerRecognizer`.

    Attributes:
        beta: Boltzmann rationality: how sharply a cost difference of one
            action lowers a goal's likelihood (R&G 2010 use 1).
        formulation: ``2010`` (``c(G, O)`` vs ``c(G, not O)``) or ``2009``
            (``c(G, O)`` vs ``c(G)``).
        planner_time_limit: Wall seconds per planner call.
        search: Fast Downward search configuration (optimal; must support
            conditional effects, which ``lmcut`` does not).
        backend: Planner backend (see :func:`gdgr_bench.baselines.planner.plan`):
            Fast Downward's (``"fd"``, ``"fd-driver"``; ``"auto"`` is ``"fd"``).
            pyperplan, the planner module's fallback, plans no compiled task
            and is refused.
        use_plan_witnesses: Skip a planner call when a plan already returned
            proves the cost (exact; see the module docstring).
        compile_into: ``"sas"``: compile the observations into each goal's
            translated task (with the ``fd`` backend; the PDDL text where that
            cannot be, see the module docstring); ``"pddl"``: into the PDDL
            text on every call, translated anew each time. The costs are the
            same; ``"sas"`` is several times faster on a 9x9 grid (3.4x in
            docs/results.md; ``benchmarks/rg_inference.py`` measures it).
        seed: Unused (R&G is deterministic); kept for the common constructor.
    """

    beta: float = 1.0
    formulation: Literal[2009, 2010] = 2010
    planner_time_limit: float = 10.0
    search: str = "astar(blind())"
    backend: Literal["auto", "fd", "fd-driver", "pyperplan"] = "auto"
    use_plan_witnesses: bool = True
    compile_into: Literal["sas", "pddl"] = "sas"
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.beta > 0:
            raise ValueError(f"beta must be positive, got {self.beta}")
        if self.formulation not in (2009, 2010):
            raise ValueError(f"formulation must be 2009 or 2010, got {self.formulation!r}")
        if not 0 < self.planner_time_limit <= planner.MAX_TIME_LIMIT:
            raise ValueError(
                f"planner_time_limit must be a number of seconds in "
                f"(0, {planner.MAX_TIME_LIMIT:g}], got {self.planner_time_limit}"
            )
        if self.compile_into not in ("sas", "pddl"):
            raise ValueError(f"compile_into must be 'sas' or 'pddl', got {self.compile_into!r}")
        if self.backend == "pyperplan":
            raise ValueError(_NO_PYPERPLAN)


#: Why R&G cannot plan with pyperplan, the planner module's fallback.
_NO_PYPERPLAN = (
    "R&G cannot plan with pyperplan: the observations are compiled with conditional "
    "effects (and 2010's other task has a negated goal), which pyperplan's plain STRIPS "
    "does not take. Use backend 'auto', 'fd' or 'fd-driver': Fast Downward comes with "
    "up-fast-downward, a dependency of gdgr_bench"
)


def embeds(plan_steps: Sequence[str], observed: Sequence[str]) -> bool:
    """Whether ``observed`` is a subsequence of ``plan_steps`` (grounded PDDL actions).

    This is exactly when the compiled plan reaches ``obs_n``: each observed
    action, applied after the previous one was matched, advances the marker.
    """
    k = 0
    for step in plan_steps:
        if k < len(observed) and step == observed[k]:
            k += 1
    return k == len(observed)


def canonical_action(grounded_action: str) -> str:
    """A grounded PDDL action spelled as the planner's plan steps are.

    PDDL is case-insensitive and reads any whitespace as one space, so a domain
    may ground ``"(MOVE-FORWARD  c1x1 c2x1 east)"``; :func:`embeds` compares the
    observed actions with plan steps character by character, which needs one
    spelling: ``"(move-forward c1x1 c2x1 east)"``.
    """
    return f"({sas.operator_name(grounded_action)})"


@dataclass
class _GoalCosts:
    """What is known of one (domain, goal): base task, its cost and every plan seen."""

    domain_text: str
    problem_text: str
    base_cost: float
    plans: list[planner.PlanResult]
    # observation prefix -> (c(G, O), c(G, not O)); the latter is nan under 2009.
    by_prefix: dict[tuple[str, ...], tuple[float, float]]


class RamirezGeffnerRecognizer:
    """Ramirez & Geffner plan recognition as planning, with Fast Downward.

    Satisfies :class:`gdgr_bench.recognizers.protocol.Recognizer` with
    ``view="pddl"``: it needs ``domain.to_pddl(goal)`` and, to ground observed
    steps, ``domain.pddl_action(step)`` (a domain with ``supports_pddl``).

    Args:
        config: Parameters (defaults: :class:`RGConfig`).
        seed: Overrides ``config.seed`` when given (R&G itself is deterministic).

    Attributes:
        stats: Counters: ``planner_calls`` (calls that ran the planner),
            ``witness_hits`` (costs proven by an earlier plan), ``cache_hits``
            (prefixes already costed, or tasks the process-wide plan cache held),
            ``skipped_observations`` (steps into lava),
            ``planner_seconds`` (wall seconds spent in planner calls).
    """

    name = "rg"
    view = "pddl"
    privileged = False

    def __init__(self, config: RGConfig | None = None, seed: int | None = None) -> None:
        config = config if config is not None else RGConfig()
        if seed is not None:
            config = replace(config, seed=int(seed))
        if config.backend == "auto" and planner.available_backend() == "pyperplan":
            raise ValueError(f"Fast Downward is not installed. {_NO_PYPERPLAN}")
        self.config = config
        self.stats: dict[str, float] = {
            "planner_calls": 0,
            "witness_hits": 0,
            "cache_hits": 0,
            "skipped_observations": 0,
            "planner_seconds": 0.0,
        }
        self._domain: Any = None
        self._goals: tuple[Goal, ...] = ()
        self._known: dict[tuple[str, str], _GoalCosts] = {}
        self._observed: list[str] = []
        self._posterior: np.ndarray | None = None

    # ------------------------------------------------------------ adaptation
    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """R&G learns nothing before the first problem."""

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Keep the domain handle (its PDDL model is read per goal).

        Raises:
            ValueError: If the domain has no PDDL model.
        """
        if not getattr(domain, "supports_pddl", False):
            raise ValueError(f"R&G needs a PDDL model; {domain!r} has none (supports_pddl)")
        self._domain = domain
        self._goals = ()
        self.reset_problem()

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Build each goal's PDDL task and plan its observation-free cost ``c(G)``.

        Raises:
            ValueError: If no domain was adapted or the goal list is empty.
            PlannerError: If the planner fails on a goal's task.
        """
        if self._domain is None:
            raise ValueError("adapt_goals called before adapt_domain")
        goals = tuple(self._domain.validate_goal(g) for g in goals)
        if not goals:
            raise ValueError("adapt_goals needs at least one goal")
        for goal in goals:
            self._goal_costs(goal)
        self._goals = goals
        self.reset_problem()

    def _key(self, goal: Goal) -> tuple[str, str]:
        return (self._domain.domain_id, goal.name)

    def _plan(self, domain_text: str, problem_text: str) -> planner.PlanResult:
        return self._counted(
            lambda: planner.plan(
                domain_text,
                problem_text,
                time_limit=self.config.planner_time_limit,
                search=self.config.search,
                backend=self.config.backend,
            )
        )

    def _counted(self, call: Callable[[], planner.PlanResult]) -> planner.PlanResult:
        """``call()``, counted in :attr:`stats` as a planner call or a cache hit."""
        misses = planner.cache_info()["misses"]
        result = call()
        if planner.cache_info()["misses"] > misses:  # the planner ran (not the process cache)
            self.stats["planner_calls"] += 1
            self.stats["planner_seconds"] += result.seconds
        else:
            self.stats["cache_hits"] += 1
        return result

    def _goal_costs(self, goal: Goal) -> _GoalCosts:
        key = self._key(goal)
        known = self._known.get(key)
        if known is None:
            domain_text, problem_text = self._domain.to_pddl(goal)
            if self._compiles_into_sas():
                # Translated once here; the observations are compiled into it.
                base = self._plan_sas(self._translation(domain_text, problem_text))
            else:
                base = self._plan(domain_text, problem_text)
            known = _GoalCosts(domain_text, problem_text, base.cost, [base], {})
            self._known[key] = known
        return known

    # ------------------------------------------------------------- inference
    def reset_problem(self) -> None:
        """Forget the observations of the previous problem."""
        self._observed = []
        self._posterior = None

    def observe(self, step: ObservationStep) -> None:
        """Ground one observed step into a PDDL action (planning waits for ``posterior``).

        Raises:
            ValueError: If the step has no state or cannot be grounded.
        """
        if self._domain is None:
            raise ValueError("observe called before adapt_domain")
        grounded = self._domain.pddl_action(step)
        if grounded is None:
            self.stats["skipped_observations"] += 1
            return
        self._observed.append(canonical_action(grounded))
        self._posterior = None

    def costs(self, goal: Goal, observed: Sequence[str] | None = None) -> tuple[float, float]:
        """``(c(G, O), c(G, not O))`` for the current (or given) observations.

        Under the 2009 formulation the second entry is ``c(G)``.

        Raises:
            PlannerError: If the planner fails or times out.
        """
        obs = tuple(self._observed if observed is None else (canonical_action(a) for a in observed))
        known = self._goal_costs(goal)
        if not obs:
            return known.base_cost, known.base_cost
        return self._prefix_costs(known, obs)

    def _prefix_costs(self, known: _GoalCosts, obs: tuple[str, ...]) -> tuple[float, float]:
        # Each prefix's costs bound the next one's, so they are found shortest
        # first from the longest prefix already costed (usually obs[:-1]): in a
        # loop, so a posterior first asked after thousands of observations does
        # not recurse once an observation.
        done = len(obs)
        while done and obs[:done] not in known.by_prefix:
            done -= 1
        if done:
            self.stats["cache_hits"] += 1
            costs = known.by_prefix[obs[:done]]
        else:
            costs = (known.base_cost, known.base_cost)
        for end in range(done + 1, len(obs) + 1):
            costs = self._next_prefix_costs(known, costs, obs[:end])
        return costs

    def _next_prefix_costs(
        self, known: _GoalCosts, previous: tuple[float, float], obs: tuple[str, ...]
    ) -> tuple[float, float]:
        """The costs of ``obs``, given those of ``obs[:-1]`` (``previous``); cached."""
        base = known.base_cost
        # c(G, O_k): infeasible once a prefix is; else bounded below by c(G, O_{k-1}).
        c_obs: float | None
        c_not: float | None
        if not math.isfinite(previous[0]):
            c_obs = math.inf
        else:
            c_obs = self._witness(known, previous[0], obs, want_embed=True)
            if c_obs is None:
                c_obs = self._compiled_cost(known, obs, negate=False)
        if self.config.formulation == 2009:
            c_not = base
        elif not math.isfinite(base):
            c_not = math.inf
        else:
            c_not = self._witness(known, base, obs, want_embed=False)
            if c_not is None:
                c_not = self._compiled_cost(known, obs, negate=True)
        known.by_prefix[obs] = (c_obs, c_not)
        return c_obs, c_not

    def _witness(
        self, known: _GoalCosts, bound: float, obs: tuple[str, ...], want_embed: bool
    ) -> float | None:
        """``bound`` if a plan already returned for this goal proves it, else ``None``."""
        if not self.config.use_plan_witnesses:
            return None
        for seen in known.plans:
            if seen.solvable and seen.cost == bound and embeds(seen.plan, obs) == want_embed:
                self.stats["witness_hits"] += 1
                return bound
        return None

    def _compiled_cost(self, known: _GoalCosts, obs: tuple[str, ...], negate: bool) -> float:
        result = self._plan_compiled_sas(known, obs, negate)
        if result is None:
            domain_text, problem_text = compile_observations(
                known.domain_text, known.problem_text, obs, negate=negate
            )
            result = self._plan(domain_text, problem_text)
        if result.solvable:
            known.plans.append(result)
        return result.cost

    def _compiles_into_sas(self) -> bool:
        """Whether observations go into the goals' translated tasks (see ``compile_into``)."""
        backend = self.config.backend
        resolved = planner.available_backend() if backend == "auto" else backend
        return self.config.compile_into == "sas" and resolved == "fd"

    def _plan_compiled_sas(
        self, known: _GoalCosts, obs: tuple[str, ...], negate: bool
    ) -> planner.PlanResult | None:
        """The compiled task solved from the goal's translated task; ``None`` if it cannot be.

        Only Fast Downward's in-process backend has a translated task to compile
        into (``fd-driver`` and pyperplan compile the PDDL), and only observed
        actions the translation kept can be compiled there
        (:mod:`gdgr_bench.baselines.sas`).
        """
        if not self._compiles_into_sas():
            return None
        sas_text = self._translation(known.domain_text, known.problem_text)
        compiled = sas.compile_observations_sas(sas_text, obs, negate=negate)
        return None if compiled is None else self._plan_sas(compiled)

    def _translation(self, domain_text: str, problem_text: str) -> str:
        """The goal's translated task (the planner module caches it)."""
        return planner.translate(
            domain_text, problem_text, time_limit=self.config.planner_time_limit
        )

    def _plan_sas(self, sas_text: str) -> planner.PlanResult:
        return self._counted(
            lambda: planner.plan_sas(
                sas_text, time_limit=self.config.planner_time_limit, search=self.config.search
            )
        )

    def posterior(self) -> np.ndarray:
        """``P(G | O)`` over the goals, shape ``(len(goals),)`` (uniform before any step).

        Raises:
            ValueError: If goals were not adapted.
            PlannerError: If the planner fails or times out.
        """
        if not self._goals:
            raise ValueError("posterior called before adapt_goals")
        if self._posterior is None:
            self._posterior = self._compute_posterior()
        return self._posterior.copy()

    def _compute_posterior(self) -> np.ndarray:
        n = len(self._goals)
        if not self._observed:
            return np.full(n, 1.0 / n)
        beta = self.config.beta
        log_lik = np.full(n, -np.inf)
        for k, goal in enumerate(self._goals):
            c_obs, c_ref = self.costs(goal)
            if not math.isfinite(c_obs):
                continue  # no plan embeds O: likelihood 0
            if self.config.formulation == 2009:
                log_lik[k] = -beta * (c_obs - c_ref)
            elif not math.isfinite(c_ref):
                log_lik[k] = 0.0  # every plan embeds O: P(O | G) = 1
            else:
                # log(1 / (1 + exp(beta * delta))), computed stably.
                log_lik[k] = -np.logaddexp(0.0, beta * (c_obs - c_ref))
        if not np.any(np.isfinite(log_lik)):
            return np.full(n, 1.0 / n)
        z = log_lik - log_lik[np.isfinite(log_lik)].max()
        p = np.where(np.isfinite(z), np.exp(z), 0.0)
        return p / p.sum()

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """Nothing to learn; plans stay cached per (domain, goal, observations)."""

    def __repr__(self) -> str:
        return f"RamirezGeffnerRecognizer({self.config!r})"
