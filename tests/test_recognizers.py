from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import sysconfig
import threading
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pytest

from gdgr_bench.harness import evaluate
from gdgr_bench.recognizers import (
    RECOGNIZERS,
    RecognizerCheckError,
    check_recognizer,
    make_recognizer,
    parse_overrides,
)
from gdgr_bench.recognizers.floors import (
    ProximityConfig,
    ProximityRecognizer,
    UniformRecognizer,
    softmax_neg,
)
from gdgr_bench.recognizers.oracle import OracleRecognizer
from gdgr_bench.registry import load_target
from gdgr_bench.suites import get_suite

TINY = "gdgr/minigrid-tiny-v0"


@pytest.mark.parametrize("name", ["uniform", "proximity", "oracle"])
def test_check_recognizer_passes_on_shipped(name):
    check_recognizer(name, TINY)


def test_registry_names_and_lazy_baselines():
    for name in ("uniform", "proximity", "oracle", "graql", "rg", "draco", "gc-aura", "meta-aura"):
        assert name in RECOGNIZERS
    code = (
        "import sys, gdgr_bench.recognizers as r; r.RECOGNIZERS.names();"
        "assert not [m for m in sys.modules if m.startswith('gdgr_bench.baselines')]"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_make_recognizer_names_paths_overrides():
    assert isinstance(make_recognizer("uniform"), UniformRecognizer)
    rec = make_recognizer(
        "gdgr_bench.recognizers.floors:ProximityRecognizer", {"temperature": "0.5"}
    )
    assert isinstance(rec, ProximityRecognizer) and rec.config.temperature == 0.5
    with pytest.raises(KeyError, match="Did you mean 'proximity'"):
        make_recognizer("proximty")
    with pytest.raises(ValueError, match="Did you mean 'temperature'"):
        make_recognizer("proximity", {"temperatur": "1"})
    with pytest.raises(ValueError, match="temperature"):
        make_recognizer("proximity", {"temperature": "hot"})
    with pytest.raises(ValueError, match="cannot import"):
        make_recognizer("no_such_pkg.mod:X")
    assert parse_overrides(["a=1", "b = x"]) == {"a": "1", "b": "x"}
    with pytest.raises(ValueError, match="key=value"):
        parse_overrides(["oops"])


USER_MODULE = """
from gdgr_bench.recognizers.floors import ProximityRecognizer


class NearestGoal(ProximityRecognizer):
    name = "nearest-goal"
"""


def test_the_cli_finds_a_users_recognizer_file_in_the_working_directory(tmp_path):
    # A console script, unlike `python -m`, does not search the working
    # directory: run the installed `gdgr-bench` itself.
    script = Path(sysconfig.get_path("scripts")) / "gdgr-bench"
    if not script.exists():
        pytest.skip(f"no installed console script at {script}")
    (tmp_path / "my_recognizer.py").write_text(USER_MODULE)
    done = subprocess.run(
        [str(script), "run", "--suite", TINY, "--recognizer", "my_recognizer:NearestGoal"]
        + ["--no-progress", "--out", "r.json"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "r.json").read_text())["recognizer"]["name"] == "nearest-goal"


def test_a_working_directory_module_never_shadows_and_its_own_errors_show(tmp_path, monkeypatch):
    (tmp_path / "my_recognizer.py").write_text(USER_MODULE)
    (tmp_path / "broken_recognizer.py").write_text("import no_such_dependency\n")
    (tmp_path / "colorsys.py").write_text("raise RuntimeError('shadowed')\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(tmp_path))])
    assert make_recognizer("my_recognizer:NearestGoal").name == "nearest-goal"
    assert sys.path[-1] == str(tmp_path)  # appended: installed modules come first
    assert load_target("colorsys:rgb_to_hsv")(1, 0, 0) == (0, 1, 1)  # the standard library's
    with pytest.raises(ValueError, match="no_such_dependency"):
        make_recognizer("broken_recognizer:X")


def test_a_dict_field_takes_a_json_object_from_the_cli():
    items = parse_overrides(['meta_overrides={"entropy_coeff": 0.5, "hidden": [32]}'])
    rec = make_recognizer("meta-aura", items)
    assert rec.config.meta_overrides == {"entropy_coeff": 0.5, "hidden": [32]}
    for bad in ("entropy_coeff=0.5", "[1, 2]", '{"entropy_coeff": }'):
        with pytest.raises(ValueError, match="'meta_overrides' expects a JSON object"):
            make_recognizer("meta-aura", {"meta_overrides": bad})
    # The object's keys are still checked against MAMLConfig's fields.
    with pytest.raises(ValueError, match="unknown MAMLConfig fields"):
        make_recognizer("meta-aura", {"meta_overrides": '{"entropy": 0.5}'})


def test_softmax_neg_handles_unreachable_goals():
    assert softmax_neg(np.array([1.0, np.inf]), 1.0).tolist() == [1.0, 0.0]
    assert softmax_neg(np.array([np.inf, np.inf]), 1.0).tolist() == [0.5, 0.5]


def test_oracle_needs_bind_problem():
    seq = get_suite(TINY).sequence(seed=0)
    problem = seq.problems[0]
    rec = OracleRecognizer()
    rec.adapt_domain(problem.domain, None)
    rec.adapt_goals(problem.goals, None)
    with pytest.raises(RuntimeError, match="bind_problem"):
        rec.observe(problem.observations[0])
    rec.bind_problem(problem)
    rec.observe(problem.observations[0])
    assert rec.posterior().sum() == pytest.approx(1.0)


@dataclass
class _Cfg:
    pass


class _NaNRecognizer(UniformRecognizer):
    name = "nan"

    def posterior(self):
        return np.full(self._posterior.size, np.nan)


class _Noisy(UniformRecognizer):
    """Not seeded from its seed argument: two instances disagree."""

    name = "noisy"
    _draws = iter(range(10**6))

    def posterior(self):
        p = np.ones(self._posterior.size)
        p[next(self._draws) % p.size] += 1
        return p / p.sum()


class _Leaky(UniformRecognizer):
    name = "leaky"

    def adapt_domain(self, domain, budget):
        from gdgr_bench.suites import get_suite

        self.cheat = get_suite(TINY).sequence(seed=0)  # holds the keys


def test_checker_catches_broken_recognizers():
    with pytest.raises(RecognizerCheckError, match="NaN"):
        check_recognizer(_NaNRecognizer, TINY, max_problems=1)
    with pytest.raises(RecognizerCheckError, match="different posteriors"):
        check_recognizer(_Noisy, TINY, max_problems=2)
    with pytest.raises(RecognizerCheckError, match="true-goal key"):
        check_recognizer(_Leaky(), TINY, max_problems=1)
    bad = UniformRecognizer()
    bad.config = {"not": "a dataclass"}
    bad.view = "pixels"
    with pytest.raises(RecognizerCheckError) as info:
        check_recognizer(bad, TINY)
    assert len(info.value.problems) == 2
    # What evaluate() could not take: a config no results file can hold, an
    # instance it cannot deep-copy for a seed.
    unwritable = ProximityRecognizer()
    unwritable.config = _KeyedConfig()
    with pytest.raises(RecognizerCheckError, match="cannot be written to a results file"):
        check_recognizer(unwritable, TINY, max_problems=1)
    locked = UniformRecognizer()
    locked.lock = threading.Lock()
    with pytest.raises(RecognizerCheckError, match="cannot be deep-copied"):
        check_recognizer(locked, TINY, max_problems=1)


@dataclass
class _KeyedConfig:
    weights: dict = dataclasses.field(default_factory=lambda: {("7x1", "1x7"): 0.5})


@dataclass
class _SeededConfig:
    seed: int = 0


class _Seeded(UniformRecognizer):
    """Runs the config's seed as given (not the run's)."""

    name = "seeded"

    def __init__(self, config=None, seed: int = 0) -> None:
        super().__init__(None, seed)
        self.config = config or _SeededConfig()


def test_a_seed_override_is_refused_only_where_the_run_sets_the_seed():
    for value in (1, 2, 7):  # the run's seed + 1 too: one probe could meet it by chance
        built = make_recognizer("test_recognizers:_Seeded", {"seed": str(value)})
        assert built.config.seed == value
    with pytest.raises(ValueError, match="takes its seed from the run's"):
        make_recognizer("graql", {"seed": "1"})


def test_the_oracle_asks_a_family_of_the_count_only_if_it_takes_it():
    from gdgr_bench.domains import make_domain

    oracle = OracleRecognizer()
    oracle._sampling, oracle._count = (0.5, False), 3
    oracle._domain = object()  # a family of one's own, written before the count existed
    oracle._steps = [None]
    assert oracle._sampling_now() is None
    oracle._steps = [None] * 3
    assert oracle._sampling_now() == (0.5, False)
    oracle._domain = make_domain("minigrid")  # online_sampling_evidence
    oracle._steps = [None]
    assert oracle._sampling_now() == (0.5, False, 3)


def test_overrides_refuse_what_the_config_cannot_take():
    with pytest.raises(ValueError, match="'temperature' takes a finite number, got 'inf'"):
        make_recognizer("proximity", {"temperature": "inf"})
    with pytest.raises(ValueError, match="temperature must be a positive number, got inf"):
        ProximityRecognizer(ProximityConfig(temperature=float("inf")))
    with pytest.raises(ValueError, match="'gamma' does not take null"):
        make_recognizer("graql", {"gamma": None})
    with pytest.raises(ValueError, match="'hidden' expects an integer, got 1.5"):
        make_recognizer("draco", {"trpo": '{"hidden": [1.5]}'})
    assert make_recognizer("draco", {"trpo": '{"hidden": [64]}'}).config.trpo.hidden == (64,)


def test_oracle_beats_proximity_beats_uniform():
    acc = {
        name: evaluate(name, TINY, seeds=(0, 1), progress=False).aggregates["overall"]
        for name in ("uniform", "proximity", "oracle")
    }
    f1 = {k: v["f1"]["mean"] for k, v in acc.items()}
    ll = {k: v["log_loss"] for k, v in acc.items()}
    assert f1["oracle"] >= f1["proximity"] >= f1["uniform"] - 0.1
    assert ll["oracle"] <= ll["uniform"]


def test_nested_config_override_round_trips_through_json():
    import dataclasses
    import json

    from gdgr_bench.baselines.trpo import TRPOConfig

    from gdgr_bench.harness.results import _jsonable_override

    trpo = TRPOConfig(num_envs=4, hidden=(32, 32))
    recorded = json.loads(json.dumps({"trpo": trpo}, default=_jsonable_override))
    assert recorded["trpo"]["num_envs"] == 4
    rebuilt = make_recognizer("gc-aura", recorded)
    assert dataclasses.is_dataclass(rebuilt.config.trpo)
    # The recognizer reseeds its TRPO config per goal; every other field round-trips.
    got = dataclasses.replace(rebuilt.config.trpo, seed=trpo.seed)
    assert got == trpo


def test_config_values_take_their_fields_types():
    from gdgr_bench.recognizers import _apply_overrides

    rg = make_recognizer("rg", {"formulation": "2009"})  # a Literal's value from its text
    assert rg.config.formulation == 2009
    with pytest.raises(ValueError, match="takes one of 2009, 2010, got '2011'"):
        make_recognizer("rg", {"formulation": "2011"})
    # JSON values inside a nested object are checked as the CLI's strings are.
    draco = make_recognizer("draco", {"trpo": '{"batch_episodes": 20.0}'})
    assert draco.config.trpo.batch_episodes == 20 and type(draco.config.trpo.batch_episodes) is int
    for bad, why in (
        ('{"batch_episodes": 2.5}', "expects an integer"),
        ('{"hidden": 32}', "expects a list"),
        ('{"normalize_advantage": 0}', "expects true or false"),
    ):
        with pytest.raises(ValueError, match=why):
            make_recognizer("draco", {"trpo": bad})

    @dataclasses.dataclass
    class Unresolvable:  # its hints cannot be resolved: the defaults' types stand in
        window: int = 3
        scale: float = 1.0
        other: NoSuchType | None = None  # noqa: F821

    odd = _apply_overrides(Unresolvable(), {"window": "5", "scale": "2"}, "odd")
    assert (odd.window, odd.scale) == (5, 2.0) and type(odd.window) is int


def test_config_values_of_undeclared_or_loose_types_are_taken_as_before():
    from gdgr_bench.recognizers import _apply_overrides

    @dataclasses.dataclass
    class Loose:  # declared, in types that are no plain one
        extra: Any = None
        mode: Literal["fast", "slow", None] = None
        scale: float | int = 1.0
        sizes: Sequence[int] = (64, 64)

    assert typing.get_type_hints(Loose)  # resolved: the declared types are read
    loose = _apply_overrides(Loose(), {"extra": None, "mode": "none", "scale": "2.5"}, "loose")
    assert (loose.extra, loose.mode, loose.scale) == (None, None, 2.5)
    assert _apply_overrides(Loose(), {"sizes": "32,32"}, "loose").sizes == (32, 32)
    assert _apply_overrides(Loose(), {"sizes": [32, 32]}, "loose").sizes == (32, 32)

    @dataclasses.dataclass
    class Unresolved:  # its hints cannot be resolved: JSON values pass as given
        temperature: float = 1
        other: NoSuchType | None = None  # noqa: F821

    assert _apply_overrides(Unresolved(), {"temperature": 0.5}, "u").temperature == 0.5
    assert _apply_overrides(Unresolved(), {"temperature": "0.5"}, "u").temperature == 0.5
