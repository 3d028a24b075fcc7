"""R&G's observation compilation on the translated SAS+ task equals the PDDL one."""

from __future__ import annotations

import numpy as np
import pytest

from gdgr_bench.core import Budget, Goal
from gdgr_bench.domains.minigrid import MiniGridDomain
from gdgr_bench.domains.minigrid_pddl import compile_observations, ground_observation

try:
    from gdgr_bench.baselines import planner
    from gdgr_bench.baselines.rg import RamirezGeffnerRecognizer, RGConfig
    from gdgr_bench.baselines.sas import SASTask, compile_observations_sas, operator_name
except ImportError:  # source checkout, package not installed
    from baselines import planner  # type: ignore[no-redef]
    from baselines.rg import RamirezGeffnerRecognizer, RGConfig  # type: ignore[no-redef]
    from baselines.sas import (  # type: ignore[no-redef]
        SASTask,
        compile_observations_sas,
        operator_name,
    )


def observed_sequences(domain, goals, count, seed):
    """Grounded observation subsequences of real actor runs (noisy, so some detour)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        goal = goals[int(rng.integers(len(goals)))]
        steps = domain.generate_trajectory(goal, noise=0.3, seed=int(rng.integers(1 << 30))).steps
        kept = sorted(
            rng.choice(len(steps), size=min(len(steps), int(rng.integers(1, 4))), replace=False)
        )
        grounded = [
            ground_observation(
                domain.size, domain.walls, domain.lava, steps[i].state, int(steps[i].action)
            )
            for i in kept
        ]
        out.append([g for g in grounded if g is not None])
    return [o for o in out if o]


def test_an_operator_name_is_one_well_formed_action():
    assert operator_name("(MOVE-FORWARD  c1x1\tc2x1 east)") == "move-forward c1x1 c2x1 east"
    assert operator_name("turn-left c1x1") == "turn-left c1x1"  # a SAS+ file's spelling
    for bad in ("(a b))", "((a b))", "(a (b))", "(a b", "a b)", "()", "  "):
        with pytest.raises(ValueError, match="is not a grounded PDDL action"):
            operator_name(bad)


def test_sas_compilation_gives_the_pddl_compilations_costs():
    domain = MiniGridDomain(lava=[[3, 3], [5, 5]])
    goals = [Goal((7, 1)), Goal((7, 7)), Goal((4, 6))]
    compared = 0
    for goal in goals:
        base = domain.to_pddl(goal)
        sas_text = planner.translate(*base)
        for obs in observed_sequences(domain, goals, 5, seed=int(goal.coords[1])):
            for negate in (False, True):
                compiled = compile_observations_sas(sas_text, obs, negate=negate)
                pddl = planner.plan(*compile_observations(*base, obs, negate=negate), backend="fd")
                if compiled is None:  # a bump: the translation dropped its empty operator
                    assert any(o.startswith("(bump") for o in obs)
                    continue
                assert planner.plan_sas(compiled).cost == pddl.cost, (goal, obs, negate)
                compared += 1
    assert compared >= 24


def test_an_action_the_translation_dropped_is_left_to_the_pddl_route():
    domain = MiniGridDomain()
    sas_text = planner.translate(*domain.to_pddl(Goal((7, 1))))
    assert compile_observations_sas(sas_text, ["(bump c1x1 north)"]) is None
    obs = ["(move-forward c1x1 c2x1 east)", "(turn-right c2x1 east south)"]
    task = SASTask.parse(compile_observations_sas(sas_text, obs, negate=True))
    base = SASTask.parse(sas_text)
    assert len(task.variables) == len(base.variables) + 2
    assert task.goal == [*base.goal, (len(base.variables) + 1, 0)]
    # Parsing and formatting round-trips the translator's own file.
    assert SASTask.parse(sas_text).format() == sas_text
    with pytest.raises(ValueError, match="version"):
        SASTask.parse(sas_text.replace("begin_version\n3", "begin_version\n2"))
    with pytest.raises(ValueError, match="at least one"):
        compile_observations_sas(sas_text, [])


def test_rg_posteriors_are_the_same_by_either_compilation():
    domain = MiniGridDomain(lava=[[3, 3], [5, 5]])
    goals = [Goal((7, 1)), Goal((1, 7)), Goal((7, 7))]
    steps = domain.generate_trajectory(goals[2], noise=0.0, seed=0).steps[1::4]
    posteriors = {}
    for route in ("sas", "pddl"):
        planner.clear_cache()
        rec = RamirezGeffnerRecognizer(RGConfig(compile_into=route))
        rec.adapt_domain(domain, Budget())
        rec.adapt_goals(goals, Budget())
        posteriors[route] = []
        for s in steps:
            rec.observe(s)
            posteriors[route].append(rec.posterior())
        assert rec.stats["planner_calls"] > len(goals)
    for a, b in zip(posteriors["sas"], posteriors["pddl"], strict=True):
        assert np.array_equal(a, b)
    with pytest.raises(ValueError, match="compile_into"):
        RGConfig(compile_into="strips")
