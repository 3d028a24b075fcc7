"""Ramirez & Geffner recognition with the real Fast Downward planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gdgr_bench.core import Budget, Goal, ObservationStep
from gdgr_bench.domains.minigrid import MiniGridDomain
from gdgr_bench.recognizers.protocol import Recognizer

try:
    from gdgr_bench.baselines import planner as planner_module
    from gdgr_bench.baselines.planner import PlannerError, clear_cache
    from gdgr_bench.baselines.rg import RamirezGeffnerRecognizer, RGConfig, embeds
except ImportError:  # source checkout, package not installed
    from baselines import planner as planner_module  # type: ignore[no-redef]
    from baselines.planner import PlannerError, clear_cache  # type: ignore[no-redef]
    from baselines.rg import RamirezGeffnerRecognizer, RGConfig, embeds  # type: ignore[no-redef]

GOALS = [Goal((7, 1)), Goal((1, 7)), Goal((7, 7))]


def step(t, x, y, d, action):
    return ObservationStep(
        t=t, observation=np.zeros(148, np.float32), action=action, state=(x, y, d)
    )


def adapted(**config):
    rec = RamirezGeffnerRecognizer(RGConfig(**config))
    domain = MiniGridDomain(lava=[[3, 3], [5, 5]])
    rec.adapt_domain(domain, Budget())
    rec.adapt_goals(GOALS, Budget())
    return rec, domain


def test_protocol_attributes():
    rec = RamirezGeffnerRecognizer(seed=2)
    assert isinstance(rec, Recognizer)
    assert (rec.name, rec.view, rec.privileged, rec.config.seed) == ("rg", "pddl", False, 2)


@pytest.mark.parametrize("formulation", [2010, 2009])
def test_posterior_follows_observations(formulation):
    rec, _ = adapted(formulation=formulation)
    assert np.allclose(rec.posterior(), 1 / 3)  # no observation yet
    # East along the top row, then a right turn at the east wall: 7x7.
    for s in (step(2, 3, 1, 0, 2), step(6, 7, 1, 0, 1), step(8, 7, 2, 1, 2)):
        rec.observe(s)
        p = rec.posterior()
        assert p.shape == (3,) and math.isclose(p.sum(), 1.0)
    assert np.argmax(p) == 2 and p[2] > 0.5, p
    rec.reset_problem()
    rec.observe(step(1, 1, 1, 1, 2))  # turned south at once: 1x7
    assert np.argmax(rec.posterior()) == 1


def test_costs_are_the_planners_and_witnesses_change_no_cost():
    observed = [step(2, 3, 1, 0, 2), step(5, 6, 1, 0, 2), step(9, 7, 3, 1, 2)]
    runs = {}
    for witnesses in (True, False):
        # Each run from an empty process cache: a shared one would serve the
        # first run's plans to the second and hide its planner calls.
        clear_cache()
        rec, _ = adapted(use_plan_witnesses=witnesses)
        posteriors = []
        for s in observed:
            rec.observe(s)
            posteriors.append(rec.posterior())
        runs[witnesses] = rec, posteriors
    (fast, fast_posteriors), (slow, slow_posteriors) = runs[True], runs[False]
    for p, q in zip(fast_posteriors, slow_posteriors, strict=True):
        assert np.array_equal(p, q)
    for goal in GOALS:
        assert fast.costs(goal) == slow.costs(goal)
    # Which of the optimal plans the planner returns (its tie-breaking, not
    # fixed across planner versions) decides how many costs an earlier plan
    # proves; each such cost saves exactly one call.
    assert fast.stats["witness_hits"] > 0 and slow.stats["witness_hits"] == 0
    assert fast.stats["planner_calls"] + fast.stats["witness_hits"] == slow.stats["planner_calls"]
    # 7x1 is reached by the straight top-row plan, which the first two steps lie on.
    c_obs, c_not = fast.costs(GOALS[0], fast._observed[:2])
    assert c_obs == 6 and c_not > 6


def test_observed_actions_are_read_as_pddl_reads_them():
    # PDDL is case-insensitive and spacing-blind: a domain may ground an
    # observation as "(MOVE-FORWARD  c1x1 ...)". The costs must be those of the
    # canonical spelling, the plan-witness shortcut included (it compares the
    # observed actions with the planner's plan steps).
    domain = MiniGridDomain(size=5, start=(1, 1), start_dir=0)
    goals = [Goal((3, 1)), Goal((1, 3))]
    costs = {}
    for spelling in ("(move-forward c1x1 c2x1 east)", "( MOVE-FORWARD  c1x1 c2x1 EAST )"):
        clear_cache()
        rec = RamirezGeffnerRecognizer()
        rec.adapt_domain(domain, Budget())
        rec.adapt_goals(goals, Budget())
        costs[spelling] = [rec.costs(g, [spelling]) for g in goals]
    canonical, shouted = costs.values()
    assert canonical == shouted
    # The only optimal plan to 3x1 takes the observed step first.
    assert canonical[0][0] == 2 and canonical[0][1] > 2


def test_inference_translates_each_goal_once(monkeypatch):
    # Inference time is the translator's: grounding a compiled PDDL task costs
    # 0.1-0.3 s of Python, its search about 0.03 s. The observations are compiled
    # into each goal's translated task instead, so the translator runs once per
    # goal however many planner calls follow (benchmarks/reproduce_minigrid.py
    # prints the seconds per problem).
    translations = []
    real = planner_module._translate_inprocess
    monkeypatch.setattr(
        planner_module,
        "_translate_inprocess",
        lambda work, limit: translations.append(work) or real(work, limit),
    )
    clear_cache()
    rec, domain = adapted()
    trajectory = domain.generate_trajectory(GOALS[2], noise=0.0, seed=0)
    for s in trajectory.steps[1::4]:  # ~30 % observability, non-consecutive
        rec.observe(s)
        p = rec.posterior()
    assert np.argmax(p) == 2
    assert rec.stats["planner_calls"] > len(GOALS)
    assert len(translations) == len(GOALS)


def test_impossible_observation_gives_zero_and_uniform_fallback():
    rec, _ = adapted()
    rec.observe(step(0, 7, 7, 0, 2))  # a bump at 7x7 east: plans to 7x7 can do it
    p = rec.posterior()
    assert p[2] > p[0] and p[2] > p[1]
    rec.reset_problem()
    # Walk into lava at 3x3: skipped (the model forbids it), posterior stays uniform.
    rec.observe(step(3, 3, 2, 1, 2))
    assert rec.stats["skipped_observations"] == 1
    assert np.allclose(rec.posterior(), 1 / 3)


def test_planner_failure_raises_planner_error():
    rec, _ = adapted(search="astar(lmcut())")  # no conditional effects in lmcut
    rec.observe(step(1, 2, 1, 0, 2))
    rec.observe(step(2, 3, 1, 0, 2))
    with pytest.raises(PlannerError):
        rec.posterior()


def test_embeds_is_ordered_subsequence():
    plan = ("a", "b", "c", "d")
    assert embeds(plan, ["a", "c"]) and embeds(plan, []) and not embeds(plan, ["c", "a"])


def test_bad_config_and_domain():
    with pytest.raises(ValueError, match="formulation"):
        RGConfig(formulation=2011)
    with pytest.raises(ValueError, match="beta"):
        RGConfig(beta=0)
    # pyperplan plans plain STRIPS, and every compiled task has conditional effects
    with pytest.raises(ValueError, match="cannot plan with pyperplan: .* conditional effects"):
        RGConfig(backend="pyperplan")

    class NoPddl:
        supports_pddl = False

    with pytest.raises(ValueError, match="PDDL"):
        RamirezGeffnerRecognizer().adapt_domain(NoPddl(), Budget())
