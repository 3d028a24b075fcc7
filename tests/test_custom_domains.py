"""A user's own domain family: the contract checker, registration, and every consumer.

The worked example, Gymnasium's FrozenLake (``gdgr_bench.examples.frozen_lake``),
reaches the package through the entry-point groups a user's package would use.
"""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import textwrap

import gymnasium as gym
import numpy as np
import pytest
from _plugin import install_plugin, run_cli
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from gdgr_bench.core import Goal, ObservationStep
from gdgr_bench.domains import (
    Domain,
    DomainCheckError,
    check_domain,
    domain_class,
    domain_families,
    make_domain,
    register_domain,
)
from gdgr_bench.domains.base import Trajectory
from gdgr_bench.envs import actor_observer
from gdgr_bench.examples.frozen_lake import FrozenLakeDomain
from gdgr_bench.harness import evaluate
from gdgr_bench.suites import ProblemSpec, SuiteSpec, get_suite, register_suite

SUITE = "examples/frozen-lake-v0"


@pytest.mark.parametrize(
    "spec",
    [
        {"family": "minigrid", "lava": [[4, 4]]},
        {"family": "pointmaze", "maze": "four-rooms-11x11"},
        {"family": "panda-reach"},
        {"family": "frozen-lake"},
        {"family": "frozen-lake", "map_name": "4x4", "slippery": True},
    ],
    ids=lambda spec: "-".join(str(v) for v in spec.values())[:40],
)
def test_the_packages_families_and_the_example_pass_check_domain(spec: dict) -> None:
    check_domain(spec)


def test_the_example_is_found_through_its_entry_points() -> None:
    assert "frozen-lake" in domain_families()
    assert domain_class("frozen-lake") is FrozenLakeDomain
    assert get_suite(SUITE).spec.family == "frozen-lake"


class _Careless(FrozenLakeDomain):
    """A family that breaks the contract in six ways at once."""

    family = "careless-lake"
    training_presets = {"draco": {"reward_shapin": 1.0}, "drako": {}}

    @property
    def spec(self) -> dict:
        return {"family": self.family, "desc": tuple(self.desc)}  # a tuple: not JSON's

    def generate_trajectory(self, goal: Goal, noise: float, seed: int) -> Trajectory:
        run = super().generate_trajectory(goal, noise, int(np.random.randint(1 << 30)))
        steps = tuple(
            ObservationStep(s.t, s.observation.astype(np.float64), s.action, s.state)
            for s in run.steps
        )
        return Trajectory(run.goal, steps, run.success)

    def actor_log_likelihood(self, steps, goal, noise):
        return super().actor_log_likelihood(steps, goal, noise) + 0.1


def test_check_domain_lists_every_fault() -> None:
    register_domain(_Careless)
    with pytest.raises(DomainCheckError) as caught:
        check_domain(_Careless())
    found = "\n".join(caught.value.problems)
    assert "spec does not survive JSON" in found
    assert "observations must be float32 arrays" in found
    assert "must be deterministic in the seed" in found
    assert "sum to" in found
    assert "training_presets['draco'] raised ValueError: 'draco' has no config field" in found
    assert "training_presets: unknown recognizer 'drako'. Did you mean 'draco'?" in found
    with pytest.raises(DomainCheckError, match="is not registered"):

        class Unregistered(FrozenLakeDomain):
            family = "unregistered-lake"

        check_domain(Unregistered())


class _Endless(FrozenLakeDomain):
    """A family whose envs have no step limit."""

    family = "endless-lake"

    def goal_env(self, goal, view):
        env = super().goal_env(goal, view)
        env.env = env.env.env  # the observation wrapper over the lake, without TimeLimit
        return env


def test_check_domain_finds_episodes_that_never_end() -> None:
    register_domain(_Endless)
    with pytest.raises(DomainCheckError, match="did not end within 10000 steps"):
        check_domain({"family": "endless-lake", "map_name": "4x4"})


class _ElsewhereLake(FrozenLakeDomain):
    """A family whose goal-directed env pursues one fixed corner, whatever it is asked."""

    family = "elsewhere-lake"

    def goal_env(self, goal, view):
        return super().goal_env(Goal((0, self.rows - 1)), view)


class _TellingLake(FrozenLakeDomain):
    """A family whose trajectories mark the goal's cell in every observation after the first."""

    family = "telling-lake"

    def generate_trajectory(self, goal: Goal, noise: float, seed: int) -> Trajectory:
        run = super().generate_trajectory(goal, noise, seed)
        x, y = (int(c) for c in self.validate_goal(goal).coords)
        steps = []
        for s in run.steps:
            observation = s.observation.copy()
            if s.t > 0:
                observation[y * self.cols + x] = 0.5
            steps.append(ObservationStep(s.t, observation, s.action, s.state))
        return Trajectory(run.goal, tuple(steps), run.success)

    def validate_goal(self, goal):
        if isinstance(goal, tuple) and any(c != c for c in goal):  # NaN taken as a goal
            return Goal((3, 3))
        return super().validate_goal(goal)


def test_check_domain_finds_an_env_of_another_goal_and_a_goal_in_the_observations() -> None:
    register_domain(_ElsewhereLake)
    register_domain(_TellingLake)
    with pytest.raises(DomainCheckError, match="the env does not end where the actor's goal is"):
        check_domain({"family": "elsewhere-lake", "map_name": "4x4"})
    with pytest.raises(DomainCheckError) as caught:
        check_domain({"family": "telling-lake", "map_name": "4x4"})
    found = "\n".join(caught.value.problems)
    assert "observe otherwise: the trajectory's observation holds the goal" in found
    assert "validate_goal((nan, nan)) accepted it" in found


def test_register_domain_refuses_what_is_not_a_family() -> None:
    class Taken(FrozenLakeDomain):
        family = "minigrid"

    class Twin(FrozenLakeDomain):
        family = "frozen-lake"

    class Badly(FrozenLakeDomain):
        family = "Bad/Name"

    class Abstract(Domain):
        family = "abstract-lake"

    with pytest.raises(ValueError, match="one of the package's own"):
        register_domain(Taken)
    with pytest.raises(ValueError, match="already registered by another class"):
        register_domain(Twin)
    with pytest.raises(ValueError, match="lower-case name"):
        register_domain(Badly)
    with pytest.raises(ValueError, match="does not implement the abstract members"):
        register_domain(Abstract)
    with pytest.raises(ValueError, match="subclass of gdgr_bench.domains.Domain"):
        register_domain(dict)
    assert register_domain(FrozenLakeDomain) is FrozenLakeDomain  # again: a no-op
    with pytest.raises(KeyError, match="Did you mean 'frozen-lake'"):
        make_domain({"family": "frozen-lakes"})


def _lake_oracle_by_enumeration(
    domain: FrozenLakeDomain, goal: Goal, times: list[int], observability: float
) -> dict[tuple, float]:
    """``P(observed steps, which were kept | goal)`` by summing every action sequence."""
    pi = domain.policy(goal)
    out: dict[tuple, float] = {}
    env = domain.goal_env(goal, "symbolic")
    for actions in itertools.product(range(4), repeat=domain.max_steps):
        xy, _ = env.reset(seed=0)
        prob, steps = 1.0, []
        for t, a in enumerate(actions):
            cell = (int(xy[0]), int(xy[1]))
            prob *= pi[cell[1] * domain.cols + cell[0], a]
            steps.append((t, cell, a))
            xy, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                break
        length = len(steps)
        if length < len(actions):  # the sequence's tail is never taken: count each once
            if any(actions[length:]):
                continue
        k = max(1, math.floor(observability * length + 0.5))
        if k != len(times) or times[-1] >= length:
            continue
        key = tuple(steps[t] for t in times)
        out[key] = out.get(key, 0.0) + prob / math.comb(length, k)
    return out


def test_the_example_refuses_goals_and_specs_it_cannot_take() -> None:
    from gdgr_bench.examples.frozen_lake import FrozenLakeDomain

    walled = FrozenLakeDomain(desc=["SFFF", "FFHH", "FFHF"])  # 3x2: holes all round
    assert "3x2" not in {g.name for g in walled.all_goals()}
    for goal, message in (
        ("3x2", "walled in by holes"),
        ((1.9, 0), "integers"),
        (5, "is not a cell"),
    ):
        with pytest.raises(ValueError, match=message):
            walled.validate_goal(goal)
    for spec, message in (
        ({"slippery": "false"}, "slippery must be true or false"),
        ({"rationality": float("inf")}, "rationality must be a positive number"),
        ({"desc": "SFFF"}, "desc is a list of rows"),
    ):
        with pytest.raises(ValueError, match=message):
            FrozenLakeDomain(**spec)


def test_the_examples_oracle_model_is_exact_with_the_length_evidence() -> None:
    # A 1x3 lake: 6 steps at most, 4^6 action sequences summed by brute force.
    domain = FrozenLakeDomain(desc=["SFF"], rationality=1.0)
    goal = domain.validate_goal("2x0")
    for times in ([0], [1], [0, 2]):
        exact = _lake_oracle_by_enumeration(domain, goal, times, 0.25)
        assert exact
        for (*observed,), probability in list(exact.items())[:6]:
            steps = [
                ObservationStep(t, np.zeros(4, np.float32), a, cell) for t, cell, a in observed
            ]
            ours = domain.observation_log_likelihood(steps, goal, 0.0, (0.25, False))
            assert ours == pytest.approx(math.log(probability), rel=1e-9)


def test_the_example_suite_runs_the_reference_recognizers_in_the_harness() -> None:
    results = {
        name: evaluate(name, SUITE, seeds=[0], config_overrides=config, progress=False)
        for name, config in {
            "oracle": None,
            "proximity": None,
            "graql": {"env_steps": 20_000},
        }.items()
    }
    for name, result in results.items():
        records = result.records
        assert len(records) == 8 and all(r["status"] == "ok" for r in records), name
    rg = evaluate("rg", SUITE, seeds=[0], progress=False)  # through the example's PDDL model
    assert {r["status"] for r in rg.records} == {"ok"}
    slippery = {"family": "frozen-lake", "map_name": "4x4", "slippery": True}
    problem = ProblemSpec(slippery, ("3x0", "2x3"), "2x3", 0.5)
    register_suite(SuiteSpec("tester/slippery-v0", "Ice.", "frozen-lake", (), {"test": (problem,)}))
    refused = evaluate("rg", "tester/slippery-v0", seeds=[0], progress=False)
    assert "R&G needs a PDDL model" in json.dumps(refused.records[0]["failure"])


def test_a_family_of_ones_own_declares_the_training_aids_its_learners_start_from() -> None:
    # The package's presets cover its own families; a family of one's own says
    # what a learner needs on it (the example: reward shaping for DRACO).
    from gdgr_bench.recognizers import over_preset, training_preset

    declared = FrozenLakeDomain.training_presets["draco"]
    preset = training_preset("draco", "frozen-lake")
    assert preset == declared and preset["trpo"] is not declared["trpo"]  # a copy to change
    assert training_preset("graql", "frozen-lake") == {}
    # A nested config given as a dict of fields merges as the package's do.
    merged = over_preset(preset, {"trpo": '{"batch_episodes": 40}'})["trpo"]
    assert merged == {**declared["trpo"], "batch_episodes": 40}
    run = evaluate(
        "draco",
        SUITE,
        seeds=[0],
        preset=True,
        config_overrides={"iterations": 1},
        progress=False,
    )
    config = run.data["recognizer"]["config"]
    assert config["reward_shaping"] == declared["reward_shaping"] and config["iterations"] == 1


def test_the_observer_env_and_the_pettingzoo_env_take_the_example() -> None:
    env_id = "GDGR-FrozenLakeTest-v0"
    if env_id not in gym.registry:
        gym.register(
            env_id,
            entry_point="gdgr_bench.envs.observer:ObserverEnv",
            kwargs={"suite": SUITE, "family": "frozen-lake"},
        )
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs["state"].shape == (2,) and obs["observation"].shape == (64,)
    assert env.render().shape == (400, 400, 3)
    with pytest.raises(ValueError, match="register an id of its own"):
        gym.make("GDGR-MiniGrid-v0", suite=SUITE)
    parallel_api_test(actor_observer.parallel_env(domain={"family": "frozen-lake"}), 60)


def test_a_new_actor_version_makes_cached_trajectories_stale(monkeypatch, tmp_path) -> None:
    import gdgr_bench.suites as suites

    monkeypatch.setenv("GDGR_BENCH_CACHE", str(tmp_path))
    suite = get_suite(SUITE)
    first = suite.sequence(seed=5, progress=False)
    calls = []
    real = suites._generate
    monkeypatch.setattr(suites, "_generate", lambda *a, **k: calls.append(1) or real(*a, **k))
    suite.sequence(seed=5, progress=False)
    assert not calls  # cached
    monkeypatch.setattr(FrozenLakeDomain, "actor_version", "2")
    again = suite.sequence(seed=5, progress=False)
    assert calls == [1]
    assert [len(p.observations) for p in again.problems] == [
        len(p.observations) for p in first.problems
    ]


def test_a_family_registered_in_process_reaches_the_workers(tmp_path, monkeypatch) -> None:
    (tmp_path / "thin_ice.py").write_text(
        textwrap.dedent(
            """
            from gdgr_bench.examples.frozen_lake import FrozenLakeDomain

            class ThinIce(FrozenLakeDomain):
                family = "thin-ice"
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    from thin_ice import ThinIce  # type: ignore[import-not-found]

    register_domain(ThinIce)
    ice = {"family": "thin-ice", "map_name": "4x4"}
    suite = register_suite(
        SuiteSpec(
            suite_id="tester/thin-ice-v0",
            description="A user's family in the tests.",
            family="thin-ice",
            prior_domains=(ice,),
            splits={"test": (ProblemSpec(ice, ("3x0", "2x3"), "2x3", 0.5),)},
        )
    )
    result = evaluate("proximity", suite.suite_id, seeds=[0, 1], workers=2, progress=False)
    assert [r["status"] for r in result.records] == ["ok", "ok"]


def test_an_installed_packages_family_reaches_the_cli(tmp_path) -> None:
    """A package declares a family and a suite on it; ``gdgr-bench`` runs them."""
    env = install_plugin(
        tmp_path,
        "glacier",
        """
        from gdgr_bench.examples.frozen_lake import FrozenLakeDomain
        from gdgr_bench.suites import ProblemSpec, SuiteSpec

        class Glacier(FrozenLakeDomain):
            family = "glacier"

        class Careless(Glacier):
            family = "careless"

            def generate_trajectory(self, goal, noise, seed):  # a new seed at every call
                self.calls = getattr(self, "calls", 0) + 1
                return super().generate_trajectory(goal, noise, seed + self.calls)

        def suite():
            ice = {"family": "glacier", "map_name": "4x4"}
            problem = ProblemSpec(ice, ("3x0", "2x3"), "2x3", 0.5)
            return SuiteSpec("plugin/glacier-v0", "a plugin's family", "glacier",
                             (ice,), {"test": (problem,)})
        """,
        """
        [gdgr_bench.domains]
        glacier = glacier:Glacier
        careless = glacier:Careless
        broken = glacier:Missing
        minigrid = glacier:Glacier

        [gdgr_bench.suites]
        plugin/glacier-v0 = glacier:suite
        """,  # minigrid is one of the package's own families: ignored
    )

    def cli(*args: str, expect: int = 0) -> subprocess.CompletedProcess:
        return run_cli(tmp_path, env, *args, expect=expect)

    listed = cli("list")
    families = listed.stdout.splitlines()[0]
    assert "glacier," in families and "frozen-lake" in families
    assert "broken (cannot be loaded:" in families  # the others still list
    assert "the domain 'minigrid' of the entry point" in listed.stderr  # ignored
    out = tmp_path / "run.json"
    cli("run", "--recognizer", "oracle", "--suite", "plugin/glacier-v0", "--out", str(out))
    cli("validate", str(out))
    assert json.loads(out.read_text())["records"][0]["status"] == "ok"
    assert "passes check_domain" in cli("check-domain", "glacier").stdout
    refused = cli("check-domain", "careless", expect=1)
    assert "must be deterministic in the seed" in " ".join(refused.stderr.split())
    cli("demo", "--suite", "plugin/glacier-v0", "--pictures", "pictures")
    assert len(list((tmp_path / "pictures").glob("plugin__glacier-v0_*.png"))) >= 2


def test_workers_refuse_a_family_they_could_not_import() -> None:
    namespace: dict = {}
    exec(  # a class of no module, as a notebook cell or a pasted example makes
        "from gdgr_bench.examples.frozen_lake import FrozenLakeDomain\n"
        "class Pond(FrozenLakeDomain):\n    family = 'pond'\n",
        namespace,
    )
    register_domain(namespace["Pond"])
    pond = {"family": "pond", "map_name": "4x4"}
    problem = ProblemSpec(pond, ("3x0", "2x3"), "2x3", 0.5)
    register_suite(SuiteSpec("tester/pond-v0", "A pond.", "pond", (pond,), {"test": (problem,)}))
    with pytest.raises(ValueError, match="define the class in a module, or run with workers=1"):
        evaluate("proximity", "tester/pond-v0", seeds=[0, 1], workers=2, progress=False)
    assert len(evaluate("proximity", "tester/pond-v0", seeds=[0, 1], progress=False).records) == 2


def test_a_family_without_a_map_gets_plain_axes_and_a_line_for_one_coordinate() -> None:
    from gdgr_bench.envs.picture import problem_picture

    class Unmapped(FrozenLakeDomain):
        family = "unmapped-lake"

        def draw_map(self, ax):
            return None

    lake = Unmapped(map_name="4x4")
    goals = [lake.validate_goal("3x0"), lake.validate_goal("2x3")]
    mapped = problem_picture(FrozenLakeDomain(map_name="4x4"), goals, np.zeros((0, 2)))
    plain = problem_picture(lake, goals, np.asarray([[0.0, 0.0], [1.0, 0.0]]), guess=0)
    assert plain.shape == mapped.shape == (400, 400, 3) and not np.array_equal(plain, mapped)
    line = problem_picture(lake, [Goal((1,)), Goal((8,))], np.asarray([[0.0], [2.0]]))
    assert line.shape == (400, 400, 3) and len(np.unique(line.reshape(-1, 3), axis=0)) > 2


def test_a_class_defined_again_takes_its_family_over() -> None:
    # A notebook cell rerun: the same module and name, a new class object.
    def define() -> type:
        class RerunLake(FrozenLakeDomain):
            family = "rerun-lake"

        return RerunLake

    first, again = define(), define()
    assert first is not again
    assert register_domain(first) is first
    assert register_domain(again) is again
    assert type(make_domain({"family": "rerun-lake", "map_name": "4x4"})) is again
