"""Checks a results file must pass before it enters the leaderboard.

The results format itself (schema, suite hash, aggregates recomputed from the
per-problem records) is the harness's business: :func:`check_document` calls
:func:`gdgr_bench.harness.validate_results` for it. This module adds only what
a *public* table needs on top: bounded size, strict JSON, a released suite,
complete provenance and names that are safe to print.

Every error is one string ``"<field path>: <what is wrong>"``; ``(root)`` is
the document itself (the harness's spelling).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections import OrderedDict
from typing import Any

__all__ = [
    "MAX_BYTES",
    "NAME_PATTERN",
    "SubmissionError",
    "check_document",
    "content_hash",
    "parse_submission",
    "strict_json",
]

#: Largest accepted submission. Submissions live in git, so the cap is tighter
#: than the harness's own :data:`~gdgr_bench.harness.results.MAX_RESULTS_BYTES`;
#: it also keeps a hostile upload from exhausting memory before it is parsed.
MAX_BYTES = 16 * 1024 * 1024

#: Recognizer names become file names, HTML ids and table cells: keep them plain.
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]{0,63}$")

#: Floors every table shows beside the ranked rows (see DESIGN.md, Recognizers).
FLOOR_RECOGNIZERS = ("uniform", "proximity")


#: Errors printed per rejected file (a forged file can produce hundreds).
_SHOWN_ERRORS = 25


class SubmissionError(ValueError):
    """A submission was rejected; ``errors`` lists every problem with its field path."""

    def __init__(self, source: str, errors: list[str]) -> None:
        self.source = source
        self.errors = list(errors)
        shown = self.errors[:_SHOWN_ERRORS]
        lines = "\n".join(f"  - {e}" for e in shown)
        if len(self.errors) > len(shown):
            lines += f"\n  ... and {len(self.errors) - len(shown)} more"
        super().__init__(f"{source}: rejected ({len(self.errors)} problem(s)):\n{lines}")


def _reject_constant(name: str) -> float:
    # NaN/Infinity are not JSON; Python accepts them by default and they would
    # poison every mean and comparison downstream.
    raise ValueError(f"non-standard JSON constant {name}")


def _finite_float(text: str) -> float:
    # 1e999 is valid JSON that Python reads as inf: the same poison as Infinity.
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"number {text} is out of the float range")
    return value


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    # Two parsers may keep different copies of a duplicated key, so a forged
    # file could show one score to a reviewer and another to the builder.
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}")
        out[key] = value
    return out


def strict_json(text: str, allow_nan: bool = False) -> Any:
    """Parse JSON strictly: no ``NaN``/``Infinity``, no number that reads as inf, no duplicated key.

    Args:
        text: The JSON text.
        allow_nan: Read ``NaN``, ``Infinity`` and ``1e999`` as floats, for a
            caller whose own checks then name the field that holds them.

    Raises:
        ValueError: For any of them, or broken JSON (a ``json.JSONDecodeError``).
        RecursionError: For nesting too deep to parse.
    """
    if allow_nan:
        return json.loads(text, object_pairs_hook=_no_duplicate_keys)
    return json.loads(
        text,
        parse_constant=_reject_constant,
        parse_float=_finite_float,
        object_pairs_hook=_no_duplicate_keys,
    )


def parse_submission(raw: bytes, source: str = "submission") -> dict[str, Any]:
    """Parse the bytes of a results file strictly.

    Args:
        raw: The file's bytes.
        source: Name used in error messages.

    Returns:
        The decoded JSON object.

    Raises:
        SubmissionError: If the file is too large, not UTF-8, not strict JSON
            (NaN, duplicate keys, excessive nesting), not a JSON object, or
            holds a string that is no text (a lone surrogate escape).
    """
    if len(raw) > MAX_BYTES:
        raise SubmissionError(
            source, [f"(root): file is {len(raw)} bytes, over the {MAX_BYTES}-byte limit"]
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SubmissionError(
            source, [f"(root): not UTF-8 text ({exc.reason} at byte {exc.start})"]
        ) from None
    try:
        doc = strict_json(text)
    except json.JSONDecodeError as exc:
        raise SubmissionError(
            source, [f"(root): broken JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"]
        ) from None
    except RecursionError:
        raise SubmissionError(source, ["(root): JSON nested too deeply"]) from None
    except ValueError as exc:
        raise SubmissionError(source, [f"(root): invalid JSON: {exc}"]) from None
    if not isinstance(doc, dict):
        raise SubmissionError(source, [f"(root): expected a JSON object, got {type(doc).__name__}"])
    try:  # what content_hash encodes: JSON's \ud800 escapes decode to no UTF-8 text
        json.dumps(doc, ensure_ascii=False).encode("utf-8")
    except UnicodeEncodeError as exc:
        raise SubmissionError(
            source,
            [f"(root): a string holds a lone UTF-16 surrogate ({exc.object[exc.start]!r})"],
        ) from None
    return doc


def content_hash(doc: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of a document (key order and spacing ignored).

    Two files that differ only in formatting are the same submission.
    """
    canonical = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def _get(doc: Any, path: str) -> tuple[bool, Any]:
    node = doc
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return False, None
        node = node[part]
    return True, node


def _provenance_errors(doc: dict[str, Any]) -> list[str]:
    errors: list[str] = []
    # A leaderboard row is only as good as its provenance: each must be non-empty.
    required = {
        "package.version": str,
        "suite.id": str,
        "suite.content_hash": str,
        "recognizer.name": str,
        "recognizer.config": dict,
        "seeds": list,
        "hardware": dict,
        "hardware.cpu_model": str,
    }
    for path, kind in required.items():
        found, value = _get(doc, path)
        if not found:
            errors.append(f"{path}: missing (required provenance)")
        elif not isinstance(value, kind):
            errors.append(f"{path}: expected {kind.__name__}, got {type(value).__name__}")
        elif kind in (str, list) and len(value) == 0:
            errors.append(f"{path}: empty (required provenance)")
    found, seeds = _get(doc, "seeds")
    if found and isinstance(seeds, list):
        for i, seed in enumerate(seeds):
            if isinstance(seed, bool) or not isinstance(seed, int):
                errors.append(f"seeds[{i}]: expected an integer seed, got {seed!r}")
        if len(set(map(repr, seeds))) != len(seeds):
            errors.append("seeds: duplicated seeds")
    found, name = _get(doc, "recognizer.name")
    if found and isinstance(name, str) and name and not NAME_PATTERN.match(name):
        errors.append(f"recognizer.name: {not_a_plain_name(name)}")
    return errors


def not_a_plain_name(name: str) -> str:
    """What is wrong with a ``recognizer.name`` that :data:`NAME_PATTERN` refuses."""
    return (
        f"{name[:80]!r} is not a plain name (letters, digits and ._+- only, at most 64 characters)"
    )


_UNIT_SCORES = ("accuracy", "precision", "recall", "f1")


def _range_errors(doc: dict[str, Any]) -> list[str]:
    """Scores the table shows must lie in [0, 1] (the schema leaves intervals unbounded)."""
    aggregates = doc.get("aggregates")
    if not isinstance(aggregates, dict):
        return []
    blocks: list[tuple[str, Any]] = [("aggregates.overall", aggregates.get("overall"))]
    groups = aggregates.get("groups")
    if isinstance(groups, dict):
        blocks += [(f"aggregates.groups[{json.dumps(k)}]", v) for k, v in groups.items()]
    blocks.append(("aggregates", {"iqm_f1": aggregates.get("iqm_f1")}))
    errors = []
    for where, block in blocks:
        if not isinstance(block, dict):
            continue
        for score in (*_UNIT_SCORES, "iqm_f1"):
            interval = block.get(score)
            if not isinstance(interval, dict):
                continue
            for end in ("mean", "low", "high"):
                value = interval.get(end)
                if (
                    isinstance(value, int | float)
                    and not isinstance(value, bool)
                    and not (0.0 <= value <= 1.0)
                ):
                    errors.append(f"{where}.{score}.{end}: {value!r} is outside [0, 1]")
    return errors


#: Results of :func:`check_document` by content hash: validation recomputes
#: every bootstrap interval, and build/validate/submit see the same files.
_CHECKED: OrderedDict[str, list[str]] = OrderedDict()
_CHECKED_MAX = 128


def check_document(doc: dict[str, Any]) -> list[str]:
    """All reasons a parsed results document cannot enter the leaderboard.

    Runs the harness's :func:`~gdgr_bench.harness.results.validate_results`
    (schema, released suite and its content hash, the records against the
    suite's problems, aggregates recomputed from the per-problem records) and
    the leaderboard's own checks (scores in range, the suite's default split,
    the registered privileged flag, complete provenance, plain names).

    Args:
        doc: A parsed results document.

    Returns:
        Error strings ``"<field path>: <problem>"``; empty when it is acceptable.
    """
    digest = content_hash(doc)
    if digest in _CHECKED:
        _CHECKED.move_to_end(digest)
        return list(_CHECKED[digest])
    errors = _check_uncached(doc)
    _CHECKED[digest] = list(errors)
    if len(_CHECKED) > _CHECKED_MAX:
        _CHECKED.popitem(last=False)
    return errors


def _suite_field(doc: Any, key: str) -> Any:
    """``doc["suite"][key]``, or None where the document lacks it (the schema says so)."""
    meta = doc.get("suite") if isinstance(doc, dict) else None
    return meta.get(key) if isinstance(meta, dict) else None


def _released_suite_errors(doc: dict[str, Any]) -> list[str]:
    """An error unless the suite is one of the package's own (``gdgr/``).

    A suite an installed package registers passes ``validate_results`` too.
    """
    from gdgr_bench.suites import RESERVED_NAMESPACE, is_package_suite

    suite_id = _suite_field(doc, "id")
    if isinstance(suite_id, str) and not is_package_suite(suite_id):
        return [
            f"suite.id: {suite_id!r} is not a released gdgr_bench suite; the leaderboard "
            f"ranks the {RESERVED_NAMESPACE}/ suites only"
        ]
    return []


def _split_errors(doc: dict[str, Any]) -> list[str]:
    """An error unless the file ran the suite's default split, the one the board ranks.

    A suite's splits share its content hash, so a train-split row would land
    in the test table, and its oracle could become the ceiling every test
    row is measured against.
    """
    from gdgr_bench.suites import get_suite

    suite, split = _suite_field(doc, "id"), _suite_field(doc, "split")
    if not isinstance(suite, str):
        return []  # the schema names what is missing
    try:
        default = get_suite(suite).spec.default_split
    except KeyError:  # an unknown suite has its own message
        return []
    if split != default:
        return [
            f"suite.split: {split!r}; the leaderboard ranks the default split of "
            f"{suite!r}, {default!r}, only"
        ]
    return []


def _privileged_errors(doc: dict[str, Any]) -> list[str]:
    """The privileged flag must be the registered recognizer's; nobody else's may be set.

    A privileged row is a ceiling: never ranked, and the best one sets the
    problems every row must hold to be ranked. So the flag is not the
    submitter's to choose: a registered recognizer's is its class's, and a
    recognizer the package does not register cannot be a ceiling here.
    """
    from gdgr_bench.recognizers import registered_target

    meta = doc.get("recognizer")
    if not isinstance(meta, dict) or not isinstance(meta.get("name"), str):
        return []  # the schema names what is missing
    name, flag = meta["name"], meta.get("privileged")
    target = registered_target(meta)
    if target is not None:
        registered = bool(getattr(target, "privileged", False))
        if flag != registered:
            return [
                f"recognizer.privileged: {flag!r}, but the registered recognizer {name!r} is "
                f"{'' if registered else 'not '}privileged"
            ]
    elif flag:
        return [
            f"recognizer.privileged: true, but {name!r} is not a registered recognizer; "
            "only the package's own ceilings may be privileged on the leaderboard"
        ]
    return []


def _name_errors(doc: dict[str, Any]) -> list[str]:
    """A registered recognizer's name is only its own; ``replayed`` only a predictions replay's.

    The board keeps one row per name and shows the ``uniform`` and
    ``proximity`` rows as its floors: a user's class under a registered name
    would take the reference row's place (``submit --replace``), and a floor
    forged so would set the page's reference. A replayed row's cost reads
    "not measured": a run of anything but the replay of a predictions file
    must not hide its cost under the flag.
    """
    from gdgr_bench.datasets.predictions import PredictionsReplay
    from gdgr_bench.recognizers import RECOGNIZERS, registered_target

    meta = doc.get("recognizer")
    if not isinstance(meta, dict) or not isinstance(meta.get("name"), str):
        return []  # the schema names what is missing
    name, errors = meta["name"], []
    if name in RECOGNIZERS and registered_target(meta) is None:
        errors.append(
            f"recognizer.name: {name!r} is a registered recognizer's name, but this file "
            f"ran {meta.get('target')!r}; give your recognizer a name of its own"
        )
    replay = f"{PredictionsReplay.__module__}:{PredictionsReplay.__name__}"
    if meta.get("replayed") and meta.get("target") != replay:
        errors.append(
            f"recognizer.replayed: true, but this file ran {meta.get('target')!r}, not the "
            f"replay of a predictions file ({replay}): its cost was measured"
        )
    return errors


def _check_uncached(doc: dict[str, Any]) -> list[str]:
    from gdgr_bench.harness.results import validate_results

    # Range errors first: "1.7 is outside [0, 1]" says more than a mismatch.
    errors = _range_errors(doc)
    errors += _released_suite_errors(doc)
    errors += _split_errors(doc)
    errors += _privileged_errors(doc)
    errors += _name_errors(doc)
    errors += validate_results(doc, check_suite=True)
    # Provenance checks repeat what the schema already says for missing fields;
    # keep only those about fields the harness did not complain about.
    seen = {e.split(":", 1)[0].strip() for e in errors}
    text = "\n".join(errors)
    for error in _provenance_errors(doc):
        path = error.split(":", 1)[0].strip()
        if path in seen or f"'{path.rsplit('.', 1)[-1]}' is a required property" in text:
            continue
        errors.append(error)
    return errors
