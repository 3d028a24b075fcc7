"""GRAQL: tabular Q-learning in the real MiniGrid env, KL inference, goal recall."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from gdgr_bench.core import Budget, Goal, ObservationStep
from gdgr_bench.domains.minigrid import MiniGridDomain
from gdgr_bench.recognizers.protocol import Recognizer

try:
    from gdgr_bench.baselines.distances import kl_divergence
    from gdgr_bench.baselines.graql import GRAQLConfig, GRAQLRecognizer, softmax_policy
except ImportError:  # source checkout, package not installed
    from baselines.distances import kl_divergence  # type: ignore[no-redef]
    from baselines.graql import GRAQLConfig, GRAQLRecognizer, softmax_policy  # type: ignore[no-redef]

STEPS = 15_000  # per goal: about 0.2 s of CPU each
EAST, WEST = Goal((7, 1)), Goal((1, 7))


def step(t, x, y, d, action):
    return ObservationStep(
        t=t, observation=np.zeros(148, np.float32), action=action, state=(x, y, d)
    )


def heading_east():
    return [step(1, 2, 1, 0, 2), step(2, 3, 1, 0, 2), step(4, 5, 1, 0, 2)]


def adapted(seed=0, steps=STEPS, goals=(EAST, WEST), domain=None):
    domain = domain or MiniGridDomain()
    rec = GRAQLRecognizer(GRAQLConfig(env_steps=steps), seed=seed)
    rec.adapt_domain(domain, Budget())
    rec.adapt_goals(list(goals), Budget())
    return rec, domain


def test_protocol_attributes():
    rec = GRAQLRecognizer()
    assert isinstance(rec, Recognizer)
    assert (rec.name, rec.view, rec.privileged) == ("graql", "symbolic", False)
    assert GRAQLRecognizer(seed=3).config.seed == 3


def test_a_table_the_wall_clock_stopped_says_so(caplog):
    rec = GRAQLRecognizer(GRAQLConfig(env_steps=STEPS))
    domain = MiniGridDomain()
    rec.adapt_domain(domain, Budget())
    with caplog.at_level(logging.WARNING, logger="gdgr_bench.baselines.graql"):
        rec.adapt_goals([EAST], Budget(seconds=1e-9))
    assert domain.env_steps == 0
    assert f"Q-learning stopped by its 0 s wall-clock cap after 0 of {STEPS} env" in caplog.text


def test_ranks_true_goal_first():
    rec, domain = adapted()
    assert domain.env_steps == 2 * STEPS  # real env steps, counted by the domain
    assert np.allclose(rec.posterior(), 0.5)
    rec.reset_problem()
    for s in heading_east():
        rec.observe(s)
        p = rec.posterior()
        assert p.shape == (2,) and np.isclose(p.sum(), 1.0)
    assert p[0] > 0.9, p
    assert rec.divergences()[0] < rec.divergences()[1]
    # reset_problem forgets the evidence.
    rec.reset_problem()
    assert np.allclose(rec.posterior(), 0.5)
    rec.observe(step(1, 1, 2, 1, 2))  # heading south at the west wall
    assert np.argmax(rec.posterior()) == 1


def test_learned_policy_reaches_goal():
    rec, domain = adapted()
    table = rec._memory[(domain.domain_id, EAST.name)]
    env = domain.make_env(EAST, view="symbolic")
    obs, _ = env.reset(seed=0)
    for _ in range(6):
        obs, reward, terminated, _, _ = env.step(int(np.argmax(table[tuple(obs)])))
    assert terminated and reward > 0


def test_recall_spends_no_env_steps():
    rec, domain = adapted()
    before = domain.env_steps
    rec.adapt_goals([WEST, EAST], Budget())  # same goals, other order
    assert domain.env_steps == before
    assert rec.stats["goals_recalled"] == 2 and rec.stats["goals_learned"] == 2
    rec.adapt_goals([EAST, Goal((7, 7))], Budget(env_steps=500))
    assert domain.env_steps == before + 500  # only the new goal learns, within budget
    assert rec.stats["goals_learned"] == 3 and rec.stats["env_steps"] == 2 * STEPS + 500
    # A changed layout is another domain: nothing recalled from the first.
    lava = MiniGridDomain(lava=[[4, 4]])
    rec.adapt_domain(lava, Budget())
    rec.adapt_goals([EAST], Budget(env_steps=100))
    assert lava.env_steps == 100
    assert (lava.domain_id, EAST.name) in rec.memory_keys()


def test_same_seed_same_tables_and_posterior():
    first, d1 = adapted(seed=7, steps=5_000)
    second, d2 = adapted(seed=7, steps=5_000)
    other, _ = adapted(seed=8, steps=5_000)
    key = (d1.domain_id, EAST.name)
    assert np.array_equal(first._memory[key], second._memory[key])
    assert not np.array_equal(first._memory[key], other._memory[key])
    for rec in (first, second):
        for s in heading_east():
            rec.observe(s)
    assert np.array_equal(first.posterior(), second.posterior())


def test_tables_are_those_every_shipped_row_was_learned_with():
    """Pinned bytes: Q-learning is plain float arithmetic on a seeded stream, so a
    faster loop must learn the very same tables (these are 091ab0c's)."""
    import hashlib

    domain = MiniGridDomain(lava=[[3, 3], [5, 5]])
    rec, _ = adapted(seed=7, steps=5_000, domain=domain)
    digests = {
        name: hashlib.sha256(rec._memory[(domain.domain_id, name)].tobytes()).hexdigest()[:16]
        for name in (EAST.name, WEST.name)
    }
    assert digests == {EAST.name: "066e4bf3ef5bccff", WEST.name: "a93641caf0d2bfc7"}


@pytest.mark.parametrize("direction", ["policy_to_observed", "observed_to_policy"])
def test_divergence_is_the_shared_kl_of_the_deep_recognizers(direction):
    rec = GRAQLRecognizer(GRAQLConfig(env_steps=STEPS, kl_direction=direction))
    rec.adapt_domain(MiniGridDomain(), Budget())
    rec.adapt_goals([EAST, WEST], Budget())
    for s in heading_east():
        rec.observe(s)
    expected = [
        sum(
            kl_divergence(policy[tuple(s.state)][None, :], [s.action], 0.075, direction=direction)
            for s in heading_east()
        )
        for policy in rec._policies
    ]
    assert np.allclose(rec.divergences(), expected, rtol=0, atol=1e-12)
    assert np.argmax(rec.posterior()) == 0
    with pytest.raises(ValueError, match="'policy_to_observed' or 'observed_to_policy'"):
        GRAQLConfig(kl_direction="policy_obs")
    with pytest.raises(ValueError, match="kl_smoothing"):
        GRAQLConfig(kl_smoothing=0.0)


def test_log_policy_scale_does_not_flatten_with_distance():
    gamma, temperature = 0.9, 0.05
    # Exact values Q = gamma^(steps to go): one state 2 steps from the goal, one 9.
    near, far = gamma ** np.array([3.0, 2.0, 1.0]), gamma ** np.array([10.0, 9.0, 8.0])
    value_near, value_far = (softmax_policy(q, temperature) for q in (near, far))
    assert value_far[2] < value_near[2]  # the value scale flattens far from the goal
    log_near, log_far = (softmax_policy(q, temperature, "log") for q in (near, far))
    assert np.allclose(log_near, log_far)  # the log scale prices a step the same anywhere
    # A state never rewarded stays uniform; an action never rewarded gets ~0.
    assert np.allclose(softmax_policy(np.zeros(3), temperature, "log"), 1 / 3)
    assert softmax_policy(np.array([0.0, 0.5, 0.6]), temperature, "log")[0] < 1e-100
    with pytest.raises(ValueError, match="policy_scale"):
        GRAQLConfig(policy_scale="linear")


def test_bad_input_raises():
    with pytest.raises(ValueError, match="alpha"):
        GRAQLConfig(alpha=0.0)
    rec = GRAQLRecognizer(GRAQLConfig(env_steps=10))
    with pytest.raises(ValueError, match="before adapt_domain"):
        rec.adapt_goals([EAST], Budget())
    rec.adapt_domain(MiniGridDomain(), Budget())
    with pytest.raises(ValueError, match="before adapt_goals"):
        rec.observe(step(0, 1, 1, 0, 2))
    rec.adapt_goals([EAST], Budget())
    with pytest.raises(ValueError, match="state"):
        rec.observe(ObservationStep(t=0, observation=np.zeros(148, np.float32), action=2))
