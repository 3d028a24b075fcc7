"""The oracle's MiniGrid likelihood is exact: checked against Monte-Carlo rollouts."""

from __future__ import annotations

import numpy as np

from gdgr_bench.domains import make_domain


def test_forward_likelihood_matches_rollout_frequency() -> None:
    domain = make_domain({"family": "minigrid", "lava": [[3, 1], [2, 3]]})
    goal = domain.validate_goal("5x5")
    noise = 0.5
    reference = domain.generate_trajectory(goal, noise, seed=4)
    observed = [reference.steps[1], reference.steps[3]]
    exact = float(np.exp(domain.observation_log_likelihood(observed, goal, noise)))
    n = 3000
    hits = 0
    for seed in range(n):
        steps = domain.generate_trajectory(goal, noise, seed=10_000 + seed).steps
        hits += all(
            len(steps) > o.t and steps[o.t].state == o.state and steps[o.t].action == o.action
            for o in observed
        )
    sd = np.sqrt(exact * (1 - exact) / n)
    assert abs(hits / n - exact) < 4 * sd


def test_states_count_as_evidence() -> None:
    domain = make_domain("minigrid")
    a, b = domain.validate_goal("7x1"), domain.validate_goal("7x4")
    steps = domain.generate_trajectory(b, 0.0, seed=0).steps
    # A late step on b's path: its action may fit both goals, its state and time do not.
    late = [steps[-2]]
    full_a = domain.observation_log_likelihood(late, a, 0.1)
    full_b = domain.observation_log_likelihood(late, b, 0.1)
    assert full_b > full_a
    # Without observations the likelihood is 1 for every goal.
    assert domain.observation_log_likelihood([], a, 0.1) == 0.0


def _suite_frequency(domain, goal, noise: float, p: float, seed0: int, matches) -> float:
    """How often the suite's process (a rollout, then its kept steps) gives what ``matches``."""
    from gdgr_bench.observations import observed_indices

    n, hits = 6000, 0
    for seed in range(n):
        steps = domain.generate_trajectory(goal, noise, seed=seed0 + seed).steps
        idx = observed_indices(len(steps), p, False, np.random.default_rng(seed))
        hits += bool(matches(steps, idx))
    return hits / n


def _agrees(exact: float, frequency: float, n: int = 6000) -> bool:
    return abs(frequency - exact) < 4 * np.sqrt(exact * (1 - exact) / n)


def _same_steps(steps, idx, observed) -> bool:
    return all(
        steps[i].state == o.state and steps[i].action == o.action
        for i, o in zip(idx, observed, strict=False)
    )


def _a_suite_problem():
    """A MiniGrid trajectory and the steps the suite's process keeps of it."""
    from gdgr_bench.observations import observed_indices

    domain = make_domain("minigrid")
    goal = domain.validate_goal("3x2")
    noise, p = 0.3, 0.4
    reference = domain.generate_trajectory(goal, noise, seed=1)
    kept = observed_indices(len(reference), p, False, np.random.default_rng(0))
    return domain, goal, noise, p, reference, kept


def test_sampling_evidence_matches_the_suite_process() -> None:
    domain, goal, noise, p, reference, kept = _a_suite_problem()
    observed = [reference.steps[i] for i in kept]
    exact = float(np.exp(domain.observation_log_likelihood(observed, goal, noise, (p, False))))
    frequency = _suite_frequency(
        domain,
        goal,
        noise,
        p,
        100_000,
        lambda steps, idx: np.array_equal(idx, kept) and _same_steps(steps, idx, observed),
    )
    assert _agrees(exact, frequency)


def test_the_online_sampling_evidence_matches_the_suite_process() -> None:
    # After the first j of the problem's k observed steps, what was kept so far
    # is evidence too: the other k - j kept steps lie after the last one seen.
    domain, goal, noise, p, reference, kept = _a_suite_problem()
    k = len(kept)
    first = [reference.steps[kept[0]]]  # the first of k
    exact = float(np.exp(domain.observation_log_likelihood(first, goal, noise, (p, False, k))))
    frequency = _suite_frequency(
        domain,
        goal,
        noise,
        p,
        200_000,
        lambda steps, idx: len(idx) == k and idx[0] == kept[0] and _same_steps(steps, idx, first),
    )
    assert k > 1 and exact > 0.01 and _agrees(exact, frequency)
    # With every step in, the count adds nothing: the complete sequence's evidence.
    whole = [reference.steps[i] for i in kept]
    assert domain.observation_log_likelihood(
        whole, goal, noise, (p, False, k)
    ) == domain.observation_log_likelihood(whole, goal, noise, (p, False))
