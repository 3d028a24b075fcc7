"""``check_recognizer``: the recognizer counterpart of PettingZoo's ``api_test``.

Run it on your own recognizer before evaluating it::

    from gdgr_bench.recognizers import check_recognizer
    check_recognizer(MyRecognizer, "gdgr/minigrid-tiny-v0")   # a factory: checks determinism too
"""

from __future__ import annotations

import copy
import dataclasses
import json
from collections.abc import Callable
from typing import Any, get_args

import numpy as np

from gdgr_bench.core import ProblemKey
from gdgr_bench.recognizers.protocol import REQUIRED_METHODS, RecognizerView
from gdgr_bench.suites.base import GDGRSequence

__all__ = ["RecognizerCheckError", "check_recognizer"]

_VIEWS = get_args(RecognizerView)


class RecognizerCheckError(AssertionError):
    """A recognizer broke the contract; ``problems`` lists every finding."""

    def __init__(self, name: str, problems: list[str]) -> None:
        self.problems = problems
        lines = "\n".join(f"  - {p}" for p in problems)
        super().__init__(f"recognizer {name!r} failed check_recognizer:\n{lines}")


def _static_problems(rec: Any) -> list[str]:
    problems = []
    name = getattr(rec, "name", None)
    if not isinstance(name, str) or not name:
        problems.append(f"'name' must be a non-empty string, got {name!r}")
    view = getattr(rec, "view", None)
    if view not in _VIEWS:
        problems.append(f"'view' must be one of {_VIEWS}, got {view!r}")
    config = getattr(rec, "config", None)
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        problems.append(f"'config' must be a dataclass instance, got {config!r}")
    else:
        from gdgr_bench.harness.results import json_value

        try:  # as a results file writes it: strict JSON, no inf, string keys
            json.dumps(json_value(config), allow_nan=False)
        except Exception as exc:  # noqa: BLE001
            problems.append(f"the config cannot be written to a results file: {exc}")
    privileged = getattr(rec, "privileged", False)
    if not isinstance(privileged, bool):
        problems.append(f"'privileged' must be a bool, got {privileged!r}")
    for method in REQUIRED_METHODS:
        if not callable(getattr(rec, method, None)):
            problems.append(f"method {method}() is missing or not callable")
    for optional in ("init_memory", "bind_problem", "get_state", "set_state"):
        if hasattr(rec, optional) and not callable(getattr(rec, optional)):
            problems.append(f"{optional} is present but not callable")
    if callable(getattr(rec, "get_state", None)) != callable(getattr(rec, "set_state", None)):
        problems.append("get_state() and set_state() must come together")
    return problems


def _holds_key(obj: Any, depth: int = 0, seen: set[int] | None = None) -> str | None:
    """Path to a ProblemKey or GDGRSequence (which holds keys) inside ``obj``, if any."""
    seen = set() if seen is None else seen
    if id(obj) in seen or depth > 4:
        return None
    seen.add(id(obj))
    if isinstance(obj, ProblemKey | GDGRSequence):
        return type(obj).__name__
    children: list[tuple[str, Any]] = []
    if isinstance(obj, dict):
        children = [(f"[{k!r}]", v) for k, v in list(obj.items())[:200]]
    elif isinstance(obj, list | tuple | set | frozenset):
        children = [(f"[{i}]", v) for i, v in enumerate(list(obj)[:200])]
    elif hasattr(obj, "__dict__") and not isinstance(obj, type):
        children = [(f".{k}", v) for k, v in vars(obj).items()]
    for label, child in children:
        if isinstance(child, str | bytes | int | float | bool) or child is None:
            continue
        found = _holds_key(child, depth + 1, seen)
        if found is not None:
            return label + " -> " + found
    return None


def _sequence(suite: Any, seed: int, split: str | None) -> GDGRSequence:
    if isinstance(suite, GDGRSequence):
        return suite
    if isinstance(suite, str):
        from gdgr_bench.suites import get_suite

        suite = get_suite(suite)
    return suite.sequence(seed=seed, split=split)


def _run(rec: Any, sequence: GDGRSequence, max_problems: int) -> list[dict[str, Any]]:
    from gdgr_bench.harness.loop import SeedRunner

    records: list[dict[str, Any]] = []

    def emit(msg: tuple[Any, ...]) -> None:
        if msg[0] == "record":
            records.append(msg[2])

    runner = SeedRunner(rec, sequence, emit)
    for problem, key, spec in list(sequence)[:max_problems]:
        runner.run_problem(problem, key, spec)
    return records


def check_recognizer(
    recognizer: Any,
    suite: Any,
    seed: int = 0,
    max_problems: int = 4,
    split: str | None = None,
) -> int:
    """Check that a recognizer honours the Protocol on real problems.

    Checks the attributes (``name``, ``view``, ``config`` a dataclass,
    ``privileged``), that every phase is callable, that the posterior is valid
    (right length, finite, non-negative, sums to 1) before the first and after
    every observation, that ``update_memory`` accepts the outcome, that the
    recognizer never holds a problem key (true goal), and — when given a
    factory — that two fresh instances produce bit-identical posteriors on the
    same problems. Phases run exactly as in :func:`gdgr_bench.harness.evaluate`
    (``bind_problem`` for privileged recognizers included).

    Args:
        recognizer: An instance, a class/factory, or a registry name /
            import path (all but the instance built with ``seed``, as the CLI
            builds them: :func:`~gdgr_bench.recognizers.construct`).
        suite: A suite id, a :class:`~gdgr_bench.suites.Suite`, or a
            :class:`~gdgr_bench.suites.base.GDGRSequence`.
        seed: Sequence seed.
        max_problems: How many problems of the sequence to play.
        split: Split name (the suite's default when ``None``).

    Returns:
        How many problems it played (``max_problems``, or the sequence's
        length where it is shorter).

    Raises:
        RecognizerCheckError: Listing every problem found.
        ValueError: For ``max_problems`` below 1 (nothing would be checked) or
            a seed outside 0 to 2**32 - 1.
    """
    from gdgr_bench.harness.evaluate import check_seeds

    integer = isinstance(max_problems, int | np.integer) and not isinstance(max_problems, bool)
    if not integer or max_problems < 1:
        raise ValueError(f"max_problems must be an integer of at least 1, got {max_problems!r}")
    max_problems = int(max_problems)
    check_seeds([seed])
    factory: Callable[[], Any] | None = None
    if isinstance(recognizer, str):
        from gdgr_bench.recognizers import make_recognizer

        name = recognizer

        def factory() -> Any:
            return make_recognizer(name, seed=seed)

    elif isinstance(recognizer, type) or (
        callable(recognizer) and not hasattr(recognizer, "posterior")
    ):
        from gdgr_bench.recognizers import construct

        target = recognizer

        def factory() -> Any:
            # As the CLI and evaluate() build it, so a class that passes here
            # runs there too.
            return construct(target, seed=seed)

    if factory is not None:
        first = factory()
    else:
        try:  # evaluate() runs each seed on its own deep copy of an instance
            first = copy.deepcopy(recognizer)
        except Exception as exc:  # noqa: BLE001
            label = str(getattr(recognizer, "name", type(recognizer).__name__))
            raise RecognizerCheckError(
                label, [f"the instance cannot be deep-copied, as evaluate() does: {exc}"]
            ) from None
    label = str(getattr(first, "name", type(first).__name__))
    problems = _static_problems(first)
    if problems:
        raise RecognizerCheckError(label, problems)
    sequence = _sequence(suite, seed, split)
    records = _run(first, sequence, max_problems)
    for r in records:
        if r["status"] != "ok":
            f = r["failure"]
            problems.append(
                f"problem {r['index']}: {f['phase']} failed ({f['kind']}): {f['message']}"
            )
    leak = _holds_key(first)
    if leak is not None:
        problems.append(f"the recognizer holds a true-goal key: recognizer{leak}")
    if factory is not None and not problems:
        second = factory()
        again = _run(second, sequence, max_problems)
        for a, b in zip(records, again, strict=True):
            if a["posteriors"] != b["posteriors"]:
                problems.append(
                    f"problem {a['index']}: two fresh instances gave different posteriors "
                    "(seed the recognizer's RNGs from its seed argument)"
                )
                break
    if problems:
        raise RecognizerCheckError(label, problems)
    return len(records)
