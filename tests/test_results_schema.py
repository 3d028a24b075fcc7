"""The two JSON Schema validators of results files give one verdict.

``schema_errors`` lets jsonschema-rs say "valid" and asks Python's jsonschema
for the messages otherwise. That is only sound while the two agree, file for
file: on every shipped submission, and on those files broken in each way the
schema forbids. A release of either that parts from the other fails here.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from gdgr_bench.harness.results import _fast_schema_check, _schema_validator, schema_errors

SUBMISSIONS = sorted((Path(__file__).parent.parent / "leaderboard" / "submissions").glob("*.json"))


def _verdicts(doc: Any) -> tuple[bool, bool]:
    fast = _fast_schema_check()
    assert fast is not None, "jsonschema-rs is a dependency: it must import"
    return fast(doc), _schema_validator().is_valid(doc)


def test_both_validators_accept_every_shipped_submission() -> None:
    assert SUBMISSIONS
    for path in SUBMISSIONS:
        doc = json.loads(path.read_text())
        assert _verdicts(doc) == (True, True), path.name
        assert schema_errors(doc) == []


def _parent(doc: dict, path: str) -> tuple[Any, str | int]:
    """The container of the dotted ``path``'s last key, and that key."""
    *parents, last = path.split(".")
    target: Any = doc
    for key in parents:
        target = target[int(key)] if isinstance(target, list) else target[key]
    return target, int(last) if isinstance(target, list) else last


def _set(path: str, value: Any) -> Callable[[dict], None]:
    def change(doc: dict) -> None:
        target, key = _parent(doc, path)
        target[key] = value

    return change


def _drop(path: str) -> Callable[[dict], None]:
    def change(doc: dict) -> None:
        target, key = _parent(doc, path)
        del target[key]

    return change


BREAKS = {
    "a required field gone": _drop("suite"),
    "a record's field gone": _drop("records.0.guess"),
    "the wrong format": _set("format", "other"),
    "a string for a number": _set("records.0.final_posterior.0", "0.5"),
    "a float for an integer": _set("records.0.index", 1.5),
    "a bool for an integer": _set("records.0.index", True),
    "a revision that is no hash": _set("package.git_revision", "HEAD"),
    "an unknown package name": _set("package.name", "other"),
    "records not a list": _set("records", {}),
    "a null seed list": _set("seeds", None),
    "a negative count": _set("records.0.n_observations", -1),
    "an unknown status": _set("records.0.status", "done"),
    "an unknown phase": _set("records.0.phases.training", {}),
    "a field the schema does not name": _set("records.0.wall_s", 1.0),
    "a failure without its message": _set("records.0.failure", {"phase": "x", "kind": "crash"}),
    "a short artifact hash": _set("records.0.artifacts", [{"name": "a", "sha256": "ab"}]),
}


@pytest.mark.parametrize("change", list(BREAKS.values()), ids=list(BREAKS))
def test_both_validators_refuse_each_break_and_the_messages_name_it(change) -> None:
    doc = json.loads(min(SUBMISSIONS, key=lambda p: p.stat().st_size).read_text())
    broken = copy.deepcopy(doc)
    change(broken)
    assert _verdicts(broken) == (False, False)
    assert schema_errors(broken)  # the messages come from Python's jsonschema


def test_a_nan_the_rust_side_cannot_take_is_left_to_jsonschema() -> None:
    doc = json.loads(min(SUBMISSIONS, key=lambda p: p.stat().st_size).read_text())
    doc["records"][0]["latency_s"][0] = float("nan")  # json.loads reads NaN; the schema allows it
    fast, full = _verdicts(doc)
    assert not fast and full
    assert schema_errors(doc) == []
