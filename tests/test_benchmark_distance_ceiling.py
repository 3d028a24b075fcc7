"""benchmarks/distance_ceiling.py: the MiniGrid Boltzmann policy the paper's KL is scored with."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
from _loader import load_module
from gdgr_bench.baselines.distances import kl_divergence

from gdgr_bench.core import Goal
from gdgr_bench.domains import make_domain
from gdgr_bench.harness import evaluate


def _script():
    return load_module("benchmarks/distance_ceiling.py")


def test_boltzmann_policy_grades_actions_and_favours_the_nearer_goal():
    script = _script()
    domain = make_domain({"family": "minigrid"})
    near, far = Goal((3, 1), discrete=True), Goal((7, 1), discrete=True)
    state = np.array([[1, 1, 0]])  # top-left corner, facing east: "forward" serves both goals
    forward = 2
    for goal in (near, far):
        probs = script.boltzmann_probs(domain, state, goal, gamma=0.9, temperature=0.05)
        np.testing.assert_allclose(probs.sum(axis=1), 1.0)
        assert int(np.argmax(probs)) == forward
        best = domain.distances_after(state, goal)
        assert np.all(best[0, forward] <= best[0])  # a shortest-path action
    # A wasted step costs the near goal more value, so its policy is surer of
    # the shared action and scores the lower divergence.
    kl = {
        goal.name: kl_divergence(
            script.boltzmann_probs(domain, state, goal, 0.9, 0.05), [forward], 1e-3
        )
        for goal in (near, far)
    }
    assert kl["3x1"] < kl["7x1"], kl


def test_pg_entropy_fixed_point_sharpens_toward_shortest_paths_as_c_falls():
    script = _script()
    domain = make_domain({"family": "minigrid"})
    goal = Goal((7, 7), discrete=True)
    dist = domain.distance_table(goal)
    free = np.isfinite(dist) & (dist > 0)
    after = domain.distances_after(domain.all_states(), goal).reshape(*dist.shape, -1)
    shortest = after == after.min(axis=-1, keepdims=True)
    entropy, mass = {}, {}
    for c in (0.2, 0.01):
        table = script.pg_entropy_fixed_point(domain, goal, gamma=0.9, coeff=c)
        np.testing.assert_allclose(table.sum(axis=-1), 1.0)
        entropy[c] = float((-(table * np.log(table)).sum(axis=-1))[free].mean())
        mass[c] = float((table * shortest).sum(axis=-1)[free].mean())
    # DRACO's c = 0.2 leaves its policies nearly uniform (log 3 = 1.10 nats),
    # as its trained ones are; a small c leaves the shortest paths only.
    assert entropy[0.2] > 1.0 > 0.2 > entropy[0.01]
    assert mass[0.01] > 0.95 > 0.6 > mass[0.2] > 1 / 3
    with pytest.raises(ValueError, match="gamma < 1"):
        script.pg_entropy_fixed_point(domain, goal, gamma=1.0, coeff=0.2)


@pytest.mark.parametrize(
    ("fields", "label"),
    [
        ({"policy": "boltzmann", "boltzmann": (0.9, 0.05)}, "boltzmann-0.9-0.05"),
        ({"policy": "pg-entropy", "pg_entropy": (0.9, 0.2)}, "pg-entropy-0.9-0.2"),
    ],
)
def test_minigrid_policy_recognizers_run_through_the_harness(fields, label):
    script = _script()
    config = script.PolicyDistanceConfig(**fields)
    assert script.policy_label(config) == label
    results = evaluate(
        partial(script.PolicyDistanceRecognizer, config),
        "gdgr/minigrid-tiny-v0",
        seeds=(0,),
        progress=False,
    )
    assert results.aggregates["n_failed"] == 0
    assert results.aggregates["overall"]["accuracy"]["mean"] >= 0.5
