"""``check_domain``: the domain counterpart of Gymnasium's ``check_env``.

Run it on a domain of your own before you build suites on it::

    from gdgr_bench.domains import check_domain, register_domain
    register_domain(FrozenLakeDomain)
    check_domain({"family": "frozen-lake"})

It checks what the harness, the recognizers and the observer envs rely on:
the spec rebuilds the domain, goals validate and name themselves (and
malformed ones, NaN among them, are refused), the envs it builds pass
Gymnasium's checker, count their steps and end where the shipped actor
heads (the goal asked for), their observations and the actor's trajectories
are deterministic in the seed and hold no goal at any step, and the actor's
model (the ``oracle``'s) is a distribution over the actions. Every finding
is listed at once, as :func:`~gdgr_bench.recognizers.check_recognizer` does.
What it cannot see: whether a continuous actor's density is the one its
sampler draws from (only that it is finite), and what a domain does outside
the calls it makes.
"""

from __future__ import annotations

import copy
import json
import warnings
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np

from gdgr_bench.core import Goal, ObservationStep
from gdgr_bench.domains.base import Domain, Trajectory, process_env_steps

__all__ = ["DomainCheckError", "check_domain"]


class DomainCheckError(AssertionError):
    """A domain broke the contract; ``problems`` lists every finding."""

    def __init__(self, name: str, problems: list[str]) -> None:
        self.problems = problems
        lines = "\n".join(f"  - {p}" for p in problems)
        super().__init__(f"domain {name} failed check_domain:\n{lines}")


class _Findings:
    """The problems found so far; :meth:`run` turns an exception into one."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def add(self, text: str) -> None:
        self.problems.append(text)

    def run(self, what: str, check: Callable[[], Any]) -> Any:
        """``check()``, or ``None`` with a finding if it raised."""
        try:
            return check()
        except Exception as exc:  # noqa: BLE001 - every fault is a finding
            self.add(f"{what} raised {type(exc).__name__}: {exc}")
            return None


def _static(domain: Domain, found: _Findings) -> None:
    from gdgr_bench.domains import domain_class

    cls = type(domain)
    try:
        registered = domain_class(domain.family)
    except (KeyError, ValueError):
        registered = None
    if registered is not cls:
        found.add(
            f"family {domain.family!r} is not registered to {cls.__qualname__}: "
            f"register_domain({cls.__qualname__}) first, so that make_domain(spec) rebuilds it"
        )
    if domain.discrete_actions:
        if not (isinstance(domain.num_actions, int) and domain.num_actions >= 2):
            found.add(f"discrete actions need num_actions >= 2, got {domain.num_actions!r}")
    elif not (isinstance(domain.action_dim, int) and domain.action_dim >= 1):
        found.add(f"continuous actions need action_dim >= 1, got {domain.action_dim!r}")
    if not (isinstance(domain.goal_dim, int) and domain.goal_dim >= 1):
        found.add(f"goal_dim must be an int >= 1, got {domain.goal_dim!r}")
    if domain.has_symbolic_state != (domain.state_size > 0):
        found.add(
            f"has_symbolic_state is {domain.has_symbolic_state} but state_size is "
            f"{domain.state_size}: a symbolic state has state_size >= 1 entries, else 0"
        )
    if domain.supports_pddl and cls.to_pddl is Domain.to_pddl:
        found.add("supports_pddl is True but to_pddl is not implemented")


def _spec(domain: Domain, found: _Findings) -> None:
    from gdgr_bench.domains import make_domain

    faults = len(found.problems)
    spec = found.run("spec", lambda: domain.spec)
    if len(found.problems) > faults:  # it raised: said
        return
    if not isinstance(spec, dict):
        found.add(f"spec must be a dict, got {type(spec).__name__}")
        return
    if spec.get("family") != domain.family:
        found.add(f"spec['family'] must be {domain.family!r}, got {spec.get('family')!r}")
    text = found.run("json.dumps(spec)", lambda: json.dumps(spec, sort_keys=True))
    if text is not None and json.loads(text) != spec:
        found.add("spec does not survive JSON (use lists, not tuples, and plain numbers)")
    rebuilt = found.run("make_domain(spec)", lambda: make_domain(spec))
    if rebuilt is not None and (rebuilt != domain or rebuilt.spec != spec):
        found.add("make_domain(domain.spec) does not rebuild an equal domain")
    # The harness deep-copies a recognizer instance per seed, with any domain it holds.
    twin = found.run("copy.deepcopy(domain)", lambda: copy.deepcopy(domain))
    if twin is not None and twin != domain:
        found.add("a deep copy of the domain is not equal to the domain")


def _presets(domain: Domain, found: _Findings) -> None:
    """Each declared training preset names a registry recognizer whose config takes it.

    A misspelt field would otherwise fail every run of that recognizer on
    the family, at its start.
    """
    from gdgr_bench.recognizers import RECOGNIZERS, make_recognizer

    presets = type(domain).training_presets
    if not isinstance(presets, Mapping):
        found.add(f"training_presets must map recognizer names to overrides, got {presets!r}")
        return
    for name, overrides in presets.items():
        if name not in RECOGNIZERS:
            found.add(f"training_presets: {RECOGNIZERS.unknown_message(name)}")
        elif not isinstance(overrides, Mapping):
            found.add(f"training_presets[{name!r}] must be a dict of config fields")
        else:
            build = partial(make_recognizer, name, config_overrides=dict(overrides))
            found.run(f"training_presets[{name!r}]", build)


def _goals(domain: Domain, rng: np.random.Generator, found: _Findings) -> tuple[Goal, Goal] | None:
    drawn: list[Goal] = []
    for _ in range(50):
        goal = found.run("sample_goal(rng)", lambda: domain.sample_goal(rng))
        if not isinstance(goal, Goal):
            if goal is not None:
                found.add(f"sample_goal must return a Goal, got {type(goal).__name__}")
            return None
        drawn.append(goal)
    first = drawn[0]
    if first.discrete != domain.discrete_goals or len(first.coords) != domain.goal_dim:
        found.add(
            f"sampled goal {first!r} is not a goal of discrete={domain.discrete_goals} "
            f"with {domain.goal_dim} coordinates"
        )
    for form in (first.name, first):
        valid = found.run(f"validate_goal({form!r})", partial(domain.validate_goal, form))
        if valid is not None and valid != first:
            found.add(f"validate_goal({form!r}) returned {valid!r}, not the goal itself")
    nan_goal = (float("nan"),) * domain.goal_dim
    for bad in ("not-a-goal", nan_goal):
        try:
            domain.validate_goal(bad)
            found.add(f"validate_goal({bad!r}) accepted it: an invalid goal must raise ValueError")
        except ValueError:
            pass
        except Exception as exc:  # noqa: BLE001
            found.add(f"validate_goal({bad!r}) raised {type(exc).__name__}, not ValueError")
    if domain.discrete_goals:
        every = found.run("all_goals()", domain.all_goals)
        if every is not None:
            missing = [g.name for g in drawn if g not in set(every)]
            if missing:
                found.add(f"sampled goals {sorted(set(missing))} are not in all_goals()")
    other = next((g for g in drawn if g != first), None)
    if other is None:
        found.add("the goal space must hold at least two goals (50 draws gave one)")
        return None
    return first, other


def _env(domain: Domain, goal: Goal, found: _Findings) -> None:
    from gymnasium.utils.env_checker import check_env

    def checked(label: str, make: Callable[[], gym.Env]) -> gym.Env | None:
        env = found.run(label, make)
        if env is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # Gymnasium's advice, not the contract
                found.run(f"check_env({label})", lambda: check_env(env, skip_render_check=True))
        return env

    env = checked(f"make_env({goal.name!r})", lambda: domain.make_env(goal))
    if env is not None:
        if env.observation_space.shape != domain.observation_shape:
            found.add(
                f"make_env's observation shape {env.observation_space.shape} is not "
                f"observation_shape {domain.observation_shape}"
            )
        if env.action_space != domain.action_space:
            found.add(f"make_env's action space {env.action_space} is not {domain.action_space}")
        before, process_before = domain.env_steps, process_env_steps()
        env.reset(seed=0)
        state = found.run("env_state(env)", lambda: domain.env_state(env))
        if domain.has_symbolic_state and not (
            isinstance(state, tuple) and len(state) == domain.state_size
        ):
            found.add(
                f"env_state of a make_env env must be its state, a tuple of {domain.state_size} "
                f"ints (the PettingZoo env reads it), got {state!r}"
            )
        env.step(env.action_space.sample())
        if (domain.env_steps - before, process_env_steps() - process_before) != (1, 1):
            found.add(
                "a step of make_env's env was not counted once: build envs in _build_env "
                "and let make_env wrap them"
            )
        _check_episodes_end(env, f"make_env({goal.name!r})", found)
        env.close()
    _check_actor_ends_the_episode(domain, goal, found)
    conditioned = checked("make_goal_conditioned_env()", domain.make_goal_conditioned_env)
    if conditioned is not None:
        space = conditioned.observation_space
        if not isinstance(space, gym.spaces.Dict) or set(space.spaces) != {
            "observation",
            "desired_goal",
        }:
            found.add(
                "make_goal_conditioned_env's observation must be a Dict of 'observation' "
                f"and 'desired_goal', got {space}"
            )
        elif space["desired_goal"].shape != (domain.goal_dim,):
            found.add(
                f"'desired_goal' has shape {space['desired_goal'].shape}, not ({domain.goal_dim},)"
            )
        else:
            _check_episodes_end(conditioned, "make_goal_conditioned_env()", found)
        conditioned.close()
    if domain.has_symbolic_state:
        symbolic = checked(
            f"make_env({goal.name!r}, view='symbolic')",
            lambda: domain.make_env(goal, view="symbolic"),
        )
        if symbolic is not None:
            space = symbolic.observation_space
            if not isinstance(space, gym.spaces.MultiDiscrete) or space.shape != (
                domain.state_size,
            ):
                found.add(
                    f"the symbolic view must be MultiDiscrete of shape ({domain.state_size},) "
                    f"(state_size), got {space}"
                )
            symbolic.close()


#: Steps within which an episode must end, whatever the policy.
EPISODE_STEP_BOUND = 10_000
#: Episodes in which the shipped actor must reach an end of ``make_env(goal)``.
ACTOR_EPISODES = 8


def _check_episodes_end(env: gym.Env, label: str, found: _Findings) -> None:
    """An episode of one constant action ends (terminated or truncated) within the bound.

    A learner collects whole episodes: an env without a step limit, under a
    policy that never reaches the goal (pushing into a wall), never returns.
    """
    env.action_space.seed(0)  # the same check on every run
    action = env.action_space.sample()
    env.reset(seed=1)
    for _ in range(EPISODE_STEP_BOUND):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            return
    found.add(
        f"an episode of {label} under one constant action did not end within "
        f"{EPISODE_STEP_BOUND} steps: give the env a step limit "
        "(gymnasium.wrappers.TimeLimit), or a learner's collection never returns"
    )


def _check_actor_ends_the_episode(domain: Domain, goal: Goal, found: _Findings) -> None:
    """The shipped actor, acting in ``make_env(goal)`` without noise, ends an episode.

    The actor heads for ``goal``; an env that pursues another goal (or none)
    does not end there, and the actor is truncated at the step limit. A
    recognizer trained in such an env learns a goal nobody asked for. A
    stochastic env (slippery ice) can keep even a good actor from its goal
    for a whole episode, so one episode of :data:`ACTOR_EPISODES` that
    terminates is enough. Any end counts: where failures end episodes too (a
    hole, lava), an env of another goal can pass by a failure, so the check
    finds the env that never ends where the actor goes, not every wrong one.
    """
    label = f"make_env({goal.name!r})"

    def terminates() -> bool:
        env = domain.make_env(goal)
        rng = np.random.default_rng(0)
        try:
            for episode in range(ACTOR_EPISODES):
                observation, _ = env.reset(seed=episode)
                for t in range(EPISODE_STEP_BOUND):
                    step = ObservationStep(t, observation, 0, domain.env_state(env))
                    action = domain.actor_action(step, goal, 0.0, rng)
                    observation, _, terminated, truncated, _ = env.step(action)
                    if terminated:
                        return True
                    if truncated:
                        break
            return False
        finally:
            env.close()

    if found.run(f"the actor's episodes in {label}", terminates) is False:
        found.add(
            f"the shipped actor, heading for {goal.name} in {label} without noise, was "
            f"terminated in none of {ACTOR_EPISODES} episodes (each truncated): the env "
            "does not end where the actor's goal is, so it pursues another goal"
        )


def _check_observations_hold_no_goal(
    domain: Domain, goals: tuple[Goal, Goal], found: _Findings
) -> None:
    """``make_env`` of two goals gives one observation stream under one seed and actions.

    The observation must not hold the goal at any step, not only the first:
    the observer sees the actor's observations, and the harness's records
    and the suites' traces carry them.
    """
    goal, other = goals

    def observations(target: Goal) -> list[np.ndarray]:
        env = domain.make_env(target)
        env.action_space.seed(0)
        observation, _ = env.reset(seed=0)
        seen = [np.asarray(observation)]
        for _ in range(30):
            observation, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:  # the last observation may show the goal reached
                break
            seen.append(np.asarray(observation))
        env.close()
        return seen

    streams = found.run(
        f"make_env({goal.name!r}) and make_env({other.name!r}) under one seed",
        lambda: (observations(goal), observations(other)),
    )
    if streams is None:
        return
    for t, (a, b) in enumerate(zip(*streams, strict=False)):
        if not np.array_equal(a, b):
            found.add(
                f"make_env({goal.name!r}) and make_env({other.name!r}) observe otherwise at "
                f"step {t} under one seed and the same actions: the observation holds the goal "
                "(or the goal changes the dynamics, which the observer would then read)"
            )
            return


def _check_random_actors_observe_alike(
    domain: Domain, goal: Goal, other: Goal, seed: int, found: _Findings
) -> None:
    """With noise 1 the actor ignores its goal: the observations must too.

    Toward either goal, under one seed, every action is uniformly random.
    Where the actions so far were the same, so must each next observation be
    (until either trajectory ends): one that differs holds the goal. Where a
    domain's random stream depends on the goal the actions part, and the
    comparison stops there, saying nothing.
    """
    runs = found.run(
        f"generate_trajectory(..., noise=1.0, seed={seed}) toward {goal.name} and {other.name}",
        lambda: (
            domain.generate_trajectory(goal, 1.0, seed),
            domain.generate_trajectory(other, 1.0, seed),
        ),
    )
    if runs is None:
        return
    for a, b in zip(runs[0].steps, runs[1].steps, strict=False):
        if not (np.array_equal(a.observation, b.observation) and a.state == b.state):
            found.add(
                f"with noise 1 (random actions, the same toward either goal so far), step {a.t} "
                f"toward {goal.name} and toward {other.name} observe otherwise: the "
                "trajectory's observation holds the goal"
            )
            return
        if not np.array_equal(np.asarray(a.action), np.asarray(b.action)):
            return


def _step_problems(domain: Domain, steps: Sequence[ObservationStep]) -> list[str]:
    """What is wrong with a trajectory's steps (the first fault of each kind)."""
    problems: set[str] = set()
    action_space = domain.action_space
    for i, step in enumerate(steps):
        if step.t != i:
            problems.add(f"step {i} has t={step.t}: steps[i].t must be i")
        obs = step.observation
        if not isinstance(obs, np.ndarray) or obs.dtype != np.float32:
            problems.add("observations must be float32 arrays")
        elif obs.shape != domain.observation_shape:
            problems.add(f"an observation has shape {obs.shape}, not {domain.observation_shape}")
        action = step.action
        if domain.discrete_actions:
            ok = isinstance(action, int | np.integer) and 0 <= int(action) < domain.num_actions
        else:
            ok = isinstance(action, np.ndarray) and action_space.contains(action)
        if not ok:
            problems.add(f"action {action!r} is not in the action space {action_space}")
        if domain.has_symbolic_state:
            if step.state is None or len(step.state) != domain.state_size:
                problems.add(f"each step's state must be a tuple of {domain.state_size} ints")
        elif step.state is not None:
            problems.add("a domain without a symbolic state must leave step.state None")
    return sorted(problems)


def _actor(domain: Domain, goals: tuple[Goal, Goal], seed: int, found: _Findings) -> None:
    goal, other = goals
    before = domain.env_steps
    runs: dict[float, Trajectory] = {}
    for noise in (0.0, 0.5):
        label = f"generate_trajectory({goal.name!r}, {noise}, seed={seed})"
        first = found.run(label, partial(domain.generate_trajectory, goal, noise, seed))
        if not isinstance(first, Trajectory):
            if first is not None:
                found.add(f"{label} must return a Trajectory, got {type(first).__name__}")
            return
        if not first.steps:
            found.add(f"{label} has no steps")
            return
        if first.goal != goal:
            found.add(f"{label} records goal {first.goal!r}")
        found.problems += [f"{label}: {p}" for p in _step_problems(domain, first.steps)]
        again = domain.generate_trajectory(goal, noise, seed)
        if again != first:  # a dataclass of steps, equal step by step
            found.add(f"{label} differs between two calls: it must be deterministic in the seed")
        runs[noise] = first
    if domain.env_steps != before:
        found.add("generate_trajectory counted env steps: the actor's rollouts are not a cost")
    toward_other = found.run(
        f"generate_trajectory({other.name!r})", lambda: domain.generate_trajectory(other, 0.0, seed)
    )
    if isinstance(toward_other, Trajectory) and toward_other.steps:
        a, b = runs[0.0].steps[0], toward_other.steps[0]
        if not (np.array_equal(a.observation, b.observation) and a.state == b.state):
            found.add(
                f"the first step toward {goal.name} and toward {other.name} differ under one "
                "seed: the start must not depend on the goal, nor the observation hold it"
            )
        else:
            _check_random_actors_observe_alike(domain, goal, other, seed, found)
    steps = runs[0.0].steps[:20]
    for noise in (0.0, 0.5):
        raw = found.run(
            f"actor_log_likelihood(steps, {goal.name!r}, {noise})",
            partial(domain.actor_log_likelihood, steps, goal, noise),
        )
        if raw is None:
            return
        logp = np.asarray(raw)
        if logp.shape != (len(steps),) or np.isnan(logp).any() or np.isposinf(logp).any():
            found.add(
                f"actor_log_likelihood must give {len(steps)} log-probabilities (no NaN, "
                f"no +inf), got shape {logp.shape}"
            )
        elif not np.isfinite(logp).all():
            found.add("actor_log_likelihood gives the actor's own actions probability 0")
        if domain.discrete_actions:
            _check_action_distribution(domain, steps, goal, noise, found)
    # Every step of the start of a trajectory: no sampling (those steps were all kept).
    total = found.run(
        "observation_log_likelihood",
        lambda: domain.observation_log_likelihood(runs[0.0].steps, goal, 0.0),
    )
    if total is not None and not np.isfinite(total):
        found.add(f"observation_log_likelihood of the actor's own steps is {total}")
    if domain.online_sampling_evidence:  # the oracle asks it at every observation
        own = runs[0.0].steps
        whole = found.run(
            "observation_log_likelihood(..., sampling=(1.0, True))",
            lambda: domain.observation_log_likelihood(own, goal, 0.0, (1.0, True)),
        )
        counted = found.run(
            "observation_log_likelihood(..., sampling=(1.0, True, count))",
            lambda: domain.observation_log_likelihood(own, goal, 0.0, (1.0, True, len(own))),
        )
        first = found.run(
            "observation_log_likelihood(first step, sampling=(1.0, True, count))",
            lambda: domain.observation_log_likelihood(own[:1], goal, 0.0, (1.0, True, len(own))),
        )
        if whole is not None and counted is not None and whole != counted:
            found.add(
                "online_sampling_evidence: with every step in, the count must change nothing "
                f"(sampling without it gives {whole}, with it {counted})"
            )
        if first is not None and not np.isfinite(first):
            found.add(f"online_sampling_evidence: the first of the actor's steps scores {first}")
    rng = np.random.default_rng(seed)
    action = found.run("actor_action", lambda: domain.actor_action(steps[0], goal, 0.0, rng))
    if action is not None and not domain.action_space.contains(
        np.asarray(action, dtype=domain.action_space.dtype)
    ):
        found.add(f"actor_action gave {action!r}, outside {domain.action_space}")
    position = found.run("state_position", lambda: np.asarray(domain.state_position(steps[0])))
    if position is not None and (
        position.shape != (domain.goal_dim,) or not np.isfinite(position).all()
    ):
        found.add(f"state_position must be {domain.goal_dim} finite numbers, got {position!r}")
    distance = found.run("goal_distance", lambda: domain.goal_distance(steps[0], goal))
    if distance is not None and not (np.isfinite(distance) and distance >= 0):
        found.add(f"goal_distance must be a finite number >= 0, got {distance!r}")
    if domain.supports_pddl:
        _pddl(domain, goal, steps[0], found)


def _pddl(domain: Domain, goal: Goal, step: ObservationStep, found: _Findings) -> None:
    """``to_pddl`` gives PDDL text and ``pddl_action`` grounds an observed step (R&G's needs)."""
    texts = found.run(f"to_pddl({goal.name!r})", partial(domain.to_pddl, goal))
    if texts is not None and not (
        isinstance(texts, tuple)
        and len(texts) == 2
        and all(isinstance(t, str) and t.lstrip().startswith("(define") for t in texts)
    ):
        found.add("to_pddl must return (domain_text, problem_text), each a PDDL (define ...)")
    grounded = found.run("pddl_action(step)", partial(domain.pddl_action, step))
    if grounded is not None and not (isinstance(grounded, str) and grounded.startswith("(")):
        found.add(
            f"pddl_action must give a grounded action like '(move c0x0 c1x0)', got {grounded!r}"
        )


def _check_action_distribution(
    domain: Domain, steps: Sequence[ObservationStep], goal: Goal, noise: float, found: _Findings
) -> None:
    """At each step's state the actor's probabilities over every action sum to 1."""
    for step in steps[:5]:
        every = [
            ObservationStep(step.t, step.observation, a, step.state)
            for a in range(domain.num_actions)
        ]
        logp = np.asarray(domain.actor_log_likelihood(every, goal, noise), dtype=np.float64)
        total = float(np.exp(logp).sum())
        if abs(total - 1.0) > 1e-6:
            found.add(
                f"at step {step.t} the actor's probabilities over the {domain.num_actions} "
                f"actions sum to {total:.6g} with noise {noise}, not 1"
            )
            return
        if noise > 0 and logp.min() < np.log(noise / domain.num_actions) - 1e-9:
            found.add(
                f"with noise {noise} every action has probability >= noise / num_actions; "
                f"at step {step.t} one has {np.exp(logp.min()):.3g}"
            )
            return


def check_domain(domain: Domain | dict[str, Any] | str, seed: int = 0) -> None:
    """Check a domain against the contract the benchmark relies on.

    Args:
        domain: A domain, its spec or its family's name (its default domain).
        seed: Seed of the goals drawn and the trajectories rolled out.

    Raises:
        DomainCheckError: Listing every finding.
        KeyError: For a spec of an unknown family.
    """
    from gdgr_bench.domains import make_domain

    if not isinstance(domain, Domain):
        domain = make_domain(domain)
    found = _Findings()
    _static(domain, found)
    _spec(domain, found)
    _presets(domain, found)
    goals = _goals(domain, np.random.default_rng(seed), found)
    if goals is not None:
        _env(domain, goals[0], found)
        _check_observations_hold_no_goal(domain, goals, found)
        _actor(domain, goals, seed, found)
    if found.problems:
        raise DomainCheckError(repr(domain), found.problems)
