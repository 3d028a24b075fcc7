"""Results files: JSON documents checked by a published JSON Schema.

A results file holds the run's metadata (package version, git revision,
suite id + content hash, recognizer name + full config + privileged flag,
seeds, split, hardware, timestamps), every per-problem record and the
aggregates derived from them (:func:`~gdgr_bench.harness.aggregates.compute_aggregates`).
The schema is ``gdgr_bench/harness/results.schema.json`` (draft 2020-12).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import math
import os
import platform
import re
import subprocess
from collections.abc import Callable, Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import Any, cast

from gdgr_bench.core import plain_data
from gdgr_bench.files import atomic_write
from gdgr_bench.harness.aggregates import compute_aggregates, point_scores
from gdgr_bench.harness.numerics import cpuinfo_field, numerics_info, torch_threads

__all__ = [
    "FORMAT",
    "MAX_RESULTS_BYTES",
    "SCHEMA_PATH",
    "SCHEMA_VERSION",
    "Results",
    "actors_agree",
    "build_meta",
    "combined_package",
    "hardware_info",
    "json_value",
    "load_results",
    "package_info",
    "quick_check",
    "results_schema",
    "run_key",
    "same_tracked_content",
    "schema_errors",
    "stored_files",
    "strip_timings",
    "tracked_changes",
    "validate_results",
]

FORMAT = "gdgr-bench-results"
SCHEMA_VERSION = 1
SCHEMA_PATH = Path(__file__).with_name("results.schema.json")
#: Larger files are refused by :func:`load_results`, before parsing, so a stray
#: huge file cannot exhaust memory. It must stay above what the harness itself
#: writes: a file grows by ~1.5 KB a problem, and 200 PandaReach seeds (40,000
#: problems, ``benchmarks/target_margins.py --seeds $(seq 100 299)``) write 60
#: MiB, which the earlier 50 MiB refused after the run. Leaderboard uploads
#: have their own, tighter cap (:data:`gdgr_bench.leaderboard.checks.MAX_BYTES`).
MAX_RESULTS_BYTES = 512 * 1024 * 1024

_TIMING_KEYS = ("wall_s", "cpu_s", "latency_s")


def _jsonable_override(value: Any) -> Any:
    """JSON form of an override value: nested config dataclasses become dicts.

    ``make_recognizer`` rebuilds them from such dicts, so ``leaderboard verify``
    can rerun a submission whose overrides hold a nested config.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    return str(value)


@cache
def results_schema() -> dict[str, Any]:
    """The results JSON Schema (draft 2020-12) as a dict, read once a process.

    The same dict every call, which this module's checks read too: not to be
    changed in place.
    """
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


# ------------------------------------------------------------------- metadata
def _package_version() -> str:
    try:
        from importlib.metadata import PackageNotFoundError, version

        return version("gdgr-bench")
    except PackageNotFoundError:
        pass
    try:
        import gdgr_bench

        return str(getattr(gdgr_bench, "__version__", "0+unknown"))
    except Exception:  # noqa: BLE001 - the package may be half-written during development
        return "0+unknown"


#: The checkout this package runs from, when it runs from one.
_CHECKOUT = Path(__file__).resolve().parents[2]
#: Tracked paths the package writes and no run reads (submissions,
#: verifications, the built board): changing them leaves what a revision
#: reruns as it is, so they do not make a run ``git_dirty``.
OUTPUT_PATHS = ("leaderboard",)


def _git(*args: str, root: Path = _CHECKOUT) -> str | None:
    """``git -C <root> args`` stdout, or ``None`` outside a checkout / without git."""
    try:
        out = subprocess.run(
            ["git", "-C", str(root), *args],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout if out.returncode == 0 else None


_REVISION = re.compile(r"[0-9a-f]{40}")


def _git_revision(root: Path = _CHECKOUT) -> str | None:
    text = (_git("rev-parse", "HEAD", root=root) or "").strip()
    return text if _REVISION.fullmatch(text) else None


def _output_paths_excluded() -> list[str]:
    return [f":(top,exclude){path}" for path in OUTPUT_PATHS]


def tracked_changes(root: Path = _CHECKOUT) -> bool | None:
    """Whether tracked files under ``root`` differ from ``HEAD``, :data:`OUTPUT_PATHS` aside.

    ``None`` outside a checkout or without git. Recording a verification
    writes into ``leaderboard/``; without the exclusion every later run of
    the same checkout would call itself dirty.
    """
    excluded = _output_paths_excluded()
    status = _git("status", "--porcelain", "--untracked-files=no", "--", ":/", *excluded, root=root)
    return None if status is None else bool(status.strip())


def same_tracked_content(a: str, b: str, root: Path = _CHECKOUT) -> bool:
    """Whether revisions ``a`` and ``b`` hold the same files, :data:`OUTPUT_PATHS` aside.

    ``False`` when git cannot tell (no checkout, a revision it does not
    have, a string that is no full revision): the answer decides whether one
    revision still rebuilds some work. The revisions can come from files
    (a journal, a merged part), so nothing else reaches git's command line.
    """
    if a == b:
        return True
    if not (_REVISION.fullmatch(a) and _REVISION.fullmatch(b)):
        return False
    names = _git("diff", "--name-only", a, b, "--", ":/", *_output_paths_excluded(), root=root)
    return names is not None and not names.strip()


def _cpu_model() -> str:
    model = cpuinfo_field("model name")
    if model is not None:
        return model
    return platform.processor() or platform.machine() or "unknown"


def hardware_info() -> dict[str, Any]:
    """CPU model, core count, torch threads, platform.

    ``numerics`` is :func:`~gdgr_bench.harness.numerics.numerics_info`: the
    floating-point paths, which decide whether another CPU reruns a trained
    recognizer bit for bit.
    """
    return {
        "cpu_model": _cpu_model(),
        "cpu_count": os.cpu_count() or 1,
        "torch_threads": torch_threads(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numerics": numerics_info(),
    }


def package_info(root: Path = _CHECKOUT) -> dict[str, Any]:
    """The package that runs: name, version, git revision, whether tracked files differ.

    Read from git at each call, not once a process: a notebook or a script
    can outlive a commit, and a run takes it at its start and its end
    (:func:`combined_package`). ``git_dirty`` says whether the revision alone
    would not rebuild the run (:func:`tracked_changes`); both are ``None``
    outside a checkout.
    """
    revision = _git_revision(root)
    return {
        "name": "gdgr-bench",
        "version": _package_version(),
        "git_revision": revision,
        "git_dirty": None if revision is None else tracked_changes(root),
    }


def combined_package(
    packages: Sequence[Mapping[str, Any]], root: Path = _CHECKOUT
) -> dict[str, Any]:
    """One ``package`` for work that several package states did.

    That is a run read at its start and its end (the checkout can change
    while it runs: workers start later and import what is there then), a
    resumed run (its journal keeps the states it started and was resumed
    from), or parts joined by :func:`~gdgr_bench.harness.merge.merge_results`.

    The first state's revision stays where every state has one and all hold
    the same files (:func:`same_tracked_content`; a later commit of
    leaderboard files alone keeps it). Otherwise it is ``None``: no one
    revision rebuilds the work. ``git_dirty`` is ``True`` if any state had
    tracked changes, ``False`` if none had, else ``None``. Name and version
    are the first state's.
    """
    if not packages:
        raise ValueError("combined_package needs at least one package state")
    package = dict(packages[0])
    revisions = [p.get("git_revision") for p in packages]
    first = revisions[0]
    same = first is not None and all(
        r is not None and same_tracked_content(first, r, root) for r in revisions[1:]
    )
    package["git_revision"] = first if same else None
    dirty = [p.get("git_dirty") for p in packages]
    if any(flag is True for flag in dirty):
        package["git_dirty"] = True
    elif all(flag is False for flag in dirty):
        package["git_dirty"] = False
    else:
        package["git_dirty"] = None
    return package


def actors_agree(recorded: str | None, other: str | None) -> bool:
    """Whether two recorded actors (``suite.actor``) can be one.

    A results file, journal or part made before runs recorded their actor has
    none (``None``), and agrees with any: the shipped actor weights have not
    changed since the package's first commit.
    """
    return recorded is None or other is None or recorded == other


def json_value(value: Any) -> Any:
    """``value`` as a results file holds it, read back from JSON.

    A dataclass instance becomes its dict, and a value JSON has no type for
    its ``str``. It is the one transform for recognizer configs: results
    write them with it, and ``leaderboard verify`` compares a rebuilt config
    with a submitted one by it.
    """
    return json.loads(json.dumps(plain_data(value), default=str))


def _config_dict(recognizer: Any) -> dict[str, Any]:
    config = getattr(recognizer, "config", None)
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise ValueError(
            f"recognizer {getattr(recognizer, 'name', recognizer)!r} has config "
            f"{config!r}; it must be a dataclass instance (it is written to results)"
        )
    return json_value(config)


def run_key(
    suite: Any, split: str, seeds: Sequence[int], recognizer: Any, source: Any
) -> dict[str, Any]:
    """What identifies a run: a resumed journal must match it exactly."""
    name = getattr(recognizer, "name", None)
    if not isinstance(name, str) or not name:
        raise ValueError(f"recognizer {recognizer!r} has no string 'name' attribute")
    return {
        "suite_id": suite.suite_id,
        "suite_hash": suite.content_hash,
        "actor": suite.actor_fingerprint,
        "split": split,
        "seeds": [int(s) for s in seeds],
        "recognizer": {
            "name": name,
            "target": source.label,
            "config": _config_dict(recognizer),
            "privileged": bool(getattr(recognizer, "privileged", False)),
        },
    }


def run_digest(key: Mapping[str, Any]) -> str:
    """A short digest of a :func:`run_key`: the same for a run and its resumes.

    The harness stamps each problem with it (:func:`~gdgr_bench.status.current_problem`).
    """
    text = json.dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _iso(ts: float) -> str:
    return _dt.datetime.fromtimestamp(ts, tz=_dt.UTC).isoformat()


def build_meta(
    suite: Any,
    split: str,
    seeds: Sequence[int],
    recognizer: Any,
    source: Any,
    *,
    started_at: float,
    finished_at: float,
    workers: int,
    problem_timeout: float | None,
    resumed: bool,
    package: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Every top-level field of a results file except records and aggregates.

    ``package`` is what ran the work (:func:`combined_package` of the
    states a run saw); ``None`` reads :func:`package_info` now.
    """
    key = run_key(suite, split, seeds, recognizer, source)
    return {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "package": dict(package) if package is not None else package_info(),
        "suite": {
            "id": suite.suite_id,
            "content_hash": suite.content_hash,
            "split": split,
            # The spec's hash does not cover what rolled the trajectories out.
            "actor": key["actor"],
        },
        "recognizer": {
            **key["recognizer"],
            "view": str(getattr(recognizer, "view", "")),
            "config_overrides": json.loads(
                json.dumps(getattr(source, "overrides", {}) or {}, default=_jsonable_override)
            ),
            # Only where set, so every other run's file stays as it was.
            **({"replayed": True} if getattr(recognizer, "replayed", False) else {}),
        },
        "seeds": key["seeds"],
        "hardware": hardware_info(),
        "run": {
            "started_at": _iso(started_at),
            "finished_at": _iso(finished_at),
            "workers": int(workers),
            "problem_timeout": problem_timeout,
            "resumed": bool(resumed),
        },
    }


# -------------------------------------------------------------------- Results
class Results:
    """A results document (a JSON-able dict) with helpers.

    Args:
        data: The document (see the schema).
    """

    def __init__(self, data: dict[str, Any]) -> None:
        self.data = data

    @property
    def records(self) -> list[dict[str, Any]]:
        """Per-problem records, ordered by (seed position, problem index)."""
        return self.data["records"]

    @property
    def aggregates(self) -> dict[str, Any]:
        """The aggregates (see :func:`compute_aggregates`)."""
        return self.data["aggregates"]

    @property
    def recognizer_name(self) -> str:
        """The recognizer's registry-style name."""
        return self.data["recognizer"]["name"]

    @property
    def privileged(self) -> bool:
        """Whether the recognizer read privileged information (never ranked)."""
        return bool(self.data["recognizer"]["privileged"])

    @property
    def replayed(self) -> bool:
        """Whether the answers were computed outside the harness (``gdgr-bench score``).

        The harness then measured none of the recognizer's cost: the records'
        phase costs are the replay's, not the recognizer's.
        """
        return bool(self.data["recognizer"].get("replayed", False))

    def to_dict(self) -> dict[str, Any]:
        """The document itself."""
        return self.data

    def comparable(self) -> dict[str, Any]:
        """The document without timings, timestamps, hardware and run details.

        Two runs of the same recognizer, suite and seeds give equal
        ``comparable()`` whatever ``workers`` or interruptions were.
        """
        data = {k: v for k, v in self.data.items() if k not in ("run", "hardware")}
        return strip_timings(data)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the file atomically (temp file in the same folder, fsync, ``os.replace``)."""
        path = Path(path)
        text = json.dumps(self.data, indent=1, allow_nan=False)
        atomic_write(path, text.encode("utf-8"))  # readable by others, as its journal is
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Results:
        """Read a results file (see :func:`load_results`)."""
        return cls(load_results(path))

    @classmethod
    def of(cls, source: str | os.PathLike[str] | dict[str, Any] | Results) -> Results:
        """``source`` as a :class:`Results`: a path is read, a dict wrapped, a Results kept.

        Raises:
            ValueError: For a path :func:`load_results` refuses.
        """
        if isinstance(source, Results):
            return source
        if isinstance(source, dict):
            return cls(source)
        return cls.load(source)

    def __repr__(self) -> str:
        agg = self.data.get("aggregates", {}).get("overall", {})
        f1 = (agg.get("f1") or {}).get("mean")
        return (
            f"Results({self.data['recognizer']['name']!r} on {self.data['suite']['id']!r}, "
            f"{len(self.records)} problems, F1={f1})"
        )


def stored_files(records: Sequence[dict[str, Any]]) -> tuple[tuple[str, str], ...]:
    """``(name, sha256)`` of every stored file the records say was read (``artifacts``).

    Each file once, in the order first read; empty when none was, or the
    records predate the field.
    """
    return tuple(
        dict.fromkeys(
            (str(a["name"]), str(a["sha256"])) for r in records for a in r.get("artifacts", ())
        )
    )


def strip_timings(obj: Any) -> Any:
    """A copy of ``obj`` without wall/CPU seconds and latencies (nondeterministic)."""
    if isinstance(obj, dict):
        return {k: strip_timings(v) for k, v in obj.items() if k not in _TIMING_KEYS}
    if isinstance(obj, list):
        return [strip_timings(v) for v in obj]
    return obj


def load_results(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a results JSON file, refusing huge or non-JSON files cleanly.

    Raises:
        ValueError: If the file is missing, over :data:`MAX_RESULTS_BYTES`, not
            UTF-8 JSON, or not a JSON object.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ValueError(f"cannot read results file {path}: {exc.strerror}") from None
    if size > MAX_RESULTS_BYTES:
        raise ValueError(
            f"{path} is {size / 2**20:.1f} MiB; results files are limited to "
            f"{MAX_RESULTS_BYTES // 2**20} MiB"
        )
    try:
        raw = path.read_bytes()
    except OSError as exc:  # a folder, no permission: stat() passed them
        raise ValueError(f"cannot read results file {path}: {exc.strerror}") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path} is not a JSON results file: {exc}") from None
    except RecursionError:
        raise ValueError(f"{path} is not a results file: its JSON is nested too deeply") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path} holds a JSON {type(data).__name__}, not a results object")
    return data


# ----------------------------------------------------------------- validation
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _json_path(parts: Sequence[Any]) -> str:
    text = ""
    for part in parts:
        if isinstance(part, int):
            text += f"[{part}]"
        elif _IDENT.match(str(part)):
            text += f".{part}" if text else str(part)
        else:
            text += f"[{json.dumps(str(part))}]"
    return text or "(root)"


def _compare(recorded: Any, derived: Any, path: list[Any], errors: list[str]) -> None:
    if isinstance(derived, dict):
        if not isinstance(recorded, dict):
            errors.append(f"{_json_path(path)}: expected an object, found {recorded!r}")
            return
        for key in derived:
            if key not in recorded:
                errors.append(f"{_json_path([*path, key])}: missing (the records give it)")
            else:
                _compare(recorded[key], derived[key], [*path, key], errors)
        for key in recorded:
            if key not in derived:
                errors.append(f"{_json_path([*path, key])}: not derivable from the records")
        return
    if isinstance(derived, list):
        if not isinstance(recorded, list) or len(recorded) != len(derived):
            errors.append(f"{_json_path(path)}: recorded {recorded!r}, records give {derived!r}")
            return
        for i, (a, b) in enumerate(zip(recorded, derived, strict=True)):
            _compare(a, b, [*path, i], errors)
        return
    if isinstance(derived, float) and isinstance(recorded, int | float):
        if not isinstance(recorded, bool) and math.isclose(
            float(recorded), derived, rel_tol=1e-9, abs_tol=1e-12
        ):
            return
    elif recorded == derived and type(recorded) is type(derived):
        return
    elif isinstance(derived, int) and isinstance(recorded, float) and recorded == derived:
        return
    errors.append(
        f"{_json_path(path)}: recorded {recorded!r} but the per-problem records give {derived!r}"
    )


def _record_errors(records: Sequence[dict[str, Any]], seeds: Sequence[int]) -> list[str]:
    """Record order and consistency: seeds, (seed, index) order, true goal and guess."""
    if not records:
        return ["records: empty; a results file holds at least one problem's record"]
    errors: list[str] = []
    position = {s: i for i, s in enumerate(seeds)}
    last: tuple[int, int] | None = None
    for i, record in enumerate(records):
        if record["seed"] not in position:
            errors.append(f"records[{i}].seed: {record['seed']} is not among seeds {seeds}")
            continue
        order = (position[record["seed"]], record["index"])
        if last is not None and order <= last:
            errors.append(f"records[{i}]: out of order or duplicated (seed, index)")
        last = order
        goals = record["goals"]
        if (
            record["true_goal"] not in goals
            or goals.index(record["true_goal"]) != record["true_index"]
        ):
            errors.append(f"records[{i}].true_index: does not point at true_goal in goals")
        # The status and the failure say one thing: reports count failures by either.
        if (record["status"] == "ok") != (record["failure"] is None):
            errors.append(
                f"records[{i}].failure: {record['failure']!r} for a problem of status "
                f"{record['status']!r}"
            )
        guesses, posteriors = record["guesses"], record["posteriors"]
        steps = record["n_observations"] + 1  # the guess before any observation, then one each
        if len(guesses) != len(posteriors):
            errors.append(
                f"records[{i}]: {len(guesses)} online guesses but {len(posteriors)} posteriors"
            )
        if record["status"] == "ok":
            guess = record["guess"]
            if not isinstance(guess, int) or isinstance(guess, bool) or not 0 <= guess < len(goals):
                errors.append(f"records[{i}].guess: not an index into goals")
            post = record["final_posterior"]
            if post is None or len(post) != len(goals):
                errors.append(f"records[{i}].final_posterior: needs one value per goal")
            # What is scored (guess, final_posterior) must be the online record's
            # last step, which the harness derives it from: else an edited guess
            # would score while every rerun of the problem still agrees.
            if len(guesses) != steps:
                errors.append(
                    f"records[{i}].guesses: {len(guesses)} online guesses, but "
                    f"n_observations + 1 = {steps}"
                )
            elif guess != guesses[-1]:
                errors.append(
                    f"records[{i}].guess: {guess!r}, but the last online guess is {guesses[-1]!r}"
                )
            if posteriors and post != posteriors[-1]:
                errors.append(f"records[{i}].final_posterior: is not the last of posteriors")
        else:
            if record["guess"] is not None or record["final_posterior"] is not None:
                errors.append(
                    f"records[{i}]: a {record['status']!r} problem has no guess or final_posterior"
                )
            if len(guesses) > steps:
                errors.append(
                    f"records[{i}].guesses: {len(guesses)} online guesses, over "
                    f"n_observations + 1 = {steps}"
                )
    return errors


def _online_errors(records: Sequence[dict[str, Any]]) -> list[str]:
    """Every recorded posterior is one, and each online guess is the harness's pick from it.

    The guess of a step is its posterior's most probable goal, a tie broken
    by :func:`~gdgr_bench.harness.loop.pick_guess`'s fixed hash, so it can be
    derived again; the online accuracy is scored from these guesses. One
    message per record at most (its first bad step).
    """
    from gdgr_bench.core import validate_posterior
    from gdgr_bench.harness.loop import pick_guess

    errors: list[str] = []
    for i, record in enumerate(records):
        n_goals, seed, index = len(record["goals"]), record["seed"], record["index"]
        for j, (posterior, guess) in enumerate(
            zip(record["posteriors"], record["guesses"], strict=False)
        ):
            try:
                validate_posterior(posterior, n_goals)
            except ValueError as exc:
                errors.append(f"records[{i}].posteriors[{j}]: {exc}")
                break
            picked = pick_guess(posterior, seed, index, j)
            if guess != picked:
                errors.append(
                    f"records[{i}].guesses[{j}]: {guess!r}, but its posterior's guess is {picked}"
                )
                break
    return errors


def _suite_errors(
    records: Sequence[dict[str, Any]], seeds: Sequence[int], suite: Any, split: str
) -> list[str]:
    """The records are the installed suite split's problems: all of them, each as specified.

    Each seed runs every problem of the split (:func:`evaluate` has no
    subset), so a seed's records are its indices ``0 .. N-1``; each record's
    goals, true goal and condition tags are the problem spec's, which need no
    rollout to check. Without this, a file could leave out the problems it
    got wrong, or add problems the suite does not have, and still validate.
    """
    from gdgr_bench.harness.loop import problem_tags

    try:
        specs = suite.problem_specs(split)
    except KeyError as exc:
        return [f"suite.split: {exc.args[0] if exc.args else exc}"]
    errors: list[str] = []
    held: dict[int, set[int]] = {s: set() for s in seeds}
    for i, record in enumerate(records):
        index = record["index"]
        if not 0 <= index < len(specs):
            errors.append(
                f"records[{i}].index: {index} is not a problem of split {split!r} "
                f"({len(specs)} problems)"
            )
            continue
        held.setdefault(record["seed"], set()).add(index)
        spec = specs[index]
        expected = problem_tags(spec)
        for field_name, value in (
            ("goals", list(spec.goals)),
            ("true_goal", spec.true_goal),
            ("tags", expected),
        ):
            if record[field_name] != value:
                errors.append(
                    f"records[{i}].{field_name}: {record[field_name]!r}, but problem {index} "
                    f"of {suite.suite_id!r} has {value!r}"
                )
    for seed, indices in held.items():
        if len(indices) < len(specs):
            missing = sorted(set(range(len(specs))) - indices)
            listed = ", ".join(map(str, missing[:10])) + (", ..." if len(missing) > 10 else "")
            errors.append(
                f"records: seed {seed} lacks {len(missing)} of the split's {len(specs)} "
                f"problems (index {listed})"
            )
    return errors


#: The record fields :func:`quick_check` reads.
_QUICK_FIELDS = (
    "seed",
    "index",
    "goals",
    "true_goal",
    "true_index",
    "status",
    "guess",
    "final_posterior",
    "guesses",
    "posteriors",
    "n_observations",
    "tags",
)


def quick_check(data: dict[str, Any]) -> list[str]:
    """The cheap part of :func:`validate_results`, for commands that only read a file.

    ``report``, ``plot`` and ``compare`` run it on every file. It checks the
    format and schema version, the top-level fields and their JSON types, each
    record's order, true goal and guess, and that every point value a table
    or a figure shows (problem count; accuracy, precision, recall and F1,
    overall and per cell) is the records'. It takes milliseconds where the
    full schema and the recomputed bootstrap intervals take seconds on a big
    file.

    Returns:
        Messages that start with the JSON path of the field at fault; empty
        when the file passes.
    """
    schema = results_schema()
    kinds = {"object": dict, "array": list, "string": str}
    missing = [key for key in schema["required"] if key not in data]
    errors = [f"(file): lacks {', '.join(missing)}"] if missing else []
    errors += [
        f"{key}: is not a JSON {spec['type']}"
        for key, spec in schema["properties"].items()
        if key in data
        and spec.get("type") in kinds
        and not isinstance(data[key], kinds[spec["type"]])
    ]
    # One level down too (aggregates.cost, recognizer.name, ...): a table reads them.
    for key, spec in schema["properties"].items():
        if key not in data or not isinstance(data[key], dict):
            continue
        for name, inner in spec.get("properties", {}).items():
            kind = _resolved(schema, inner).get("type")  # a list of types: validate's
            if isinstance(kind, str) and kind in kinds and name in data[key]:
                if not isinstance(data[key][name], kinds[kind]):
                    errors.append(f"{key}.{name}: is not a JSON {kind}")
    if errors:
        return errors
    if data["format"] != FORMAT or data["schema_version"] != SCHEMA_VERSION:
        return [
            f"format / schema_version: {data['format']!r} v{data['schema_version']!r}, but "
            f"this gdgr_bench reads {FORMAT!r} v{SCHEMA_VERSION}"
        ]
    records = data["records"]
    for i, record in enumerate(records):
        lacking = [k for k in _QUICK_FIELDS if not isinstance(record, dict) or k not in record]
        if lacking:
            return [f"records[{i}]: lacks {', '.join(lacking)}"]
    try:
        errors = _record_errors(records, data["seeds"])
    except (TypeError, AttributeError) as exc:  # a field of the wrong JSON type
        return [f"records: {type(exc).__name__}: {exc}"]
    if errors:
        return errors
    overall = data["aggregates"].get("overall", {})
    if overall.get("n") != len(records):
        return [f"aggregates.overall.n: {overall.get('n')!r}, but {len(records)} records"]
    # Every point value a table or a figure shows (the intervals are validate's).
    groups = data["aggregates"].get("groups") or {}
    try:
        points = point_scores(records)
    except (TypeError, AttributeError, ValueError) as exc:  # a field of the wrong JSON type
        return [f"records: {type(exc).__name__}: {exc}"]
    for key, scores in points.items():
        block = overall if key == "overall" else groups.get(key)
        where = (
            "aggregates.overall" if key == "overall" else f"aggregates.groups[{json.dumps(key)}]"
        )
        if not isinstance(block, dict):
            return [f"{where}: missing (the records give it)"]
        for name, derived in scores.items():
            entry = block.get(name)
            stored = entry.get("mean") if isinstance(entry, dict) else None
            if not isinstance(stored, int | float) or abs(stored - derived) > 1e-9:
                return [f"{where}.{name}.mean: recorded {stored!r}, the records give {derived}"]
    return []


@cache
def _schema_validator() -> Any:
    import jsonschema

    return jsonschema.Draft202012Validator(results_schema())


@cache
def _fast_schema_check() -> Callable[[Any], bool] | None:
    """The results schema compiled by jsonschema-rs: valid or not, no messages."""
    try:
        import jsonschema_rs
    except ImportError:  # an optional speed-up where it cannot install
        return None
    return cast(Callable[[Any], bool], jsonschema_rs.validator_for(results_schema()).is_valid)


def schema_errors(data: Any) -> list[str]:
    """Every message of the JSON Schema against ``data``, ``"<json path>: <message>"``.

    jsonschema-rs first decides whether the document is valid: on a results
    file of 2,400 records that takes milliseconds, where Python's jsonschema
    takes seconds (most of a leaderboard build). Only an invalid document, or
    one holding a value the Rust side cannot take (a NaN), goes through
    jsonschema, whose messages are the ones reported. A test holds the two to
    the same verdict on valid and broken files. Then :func:`_float_integer_errors`.
    """
    fast = _fast_schema_check()
    if fast is not None:
        try:
            if fast(data):
                return _float_integer_errors(data)
        except Exception:  # noqa: BLE001 - jsonschema decides what the Rust side cannot read
            pass
    return [
        f"{_json_path(list(err.absolute_path))}: {err.message}"
        for err in sorted(
            _schema_validator().iter_errors(data), key=lambda e: list(map(str, e.path))
        )
    ] + _float_integer_errors(data)


#: id of a node of :func:`results_schema` -> whether it holds an integer below it. By id:
#: the cached schema's nodes live as long as the process, so ids are not reused.
_HOLDS_INTEGERS: dict[int, bool] = {}


def _float_integer_errors(data: Any) -> list[str]:
    """Where ``data`` holds a float, such as ``1.0``, that the schema types as an integer.

    JSON Schema counts ``1.0`` as an integer, but every reader of a results
    file takes a seed, an index or a count as a Python ``int``: ``1.0`` there
    would pass the schema and fail later with a ``TypeError``. Walks only the
    parts of the schema that hold an integer somewhere.
    """
    schema = results_schema()
    errors: list[str] = []

    def descend(node: Any) -> bool:
        if id(node) not in _HOLDS_INTEGERS:
            _HOLDS_INTEGERS[id(node)] = _holds_integers(schema, node)
        return _HOLDS_INTEGERS[id(node)]

    def walk(value: Any, node: Any, path: list[Any]) -> None:
        node = _resolved(schema, node)
        if not isinstance(node, dict):
            return
        kind = node.get("type")
        kinds = kind if isinstance(kind, list) else [kind]
        if isinstance(value, float) and "integer" in kinds and "number" not in kinds:
            errors.append(f"{_json_path(path)}: {value!r} is not an integer (a float)")
            return
        for branch in node.get("oneOf", ()):
            walk(value, branch, path)
        if isinstance(value, dict):
            properties = node.get("properties", {})
            others = node.get("additionalProperties")
            for key, item in value.items():
                sub = properties.get(key, others)
                if descend(sub):
                    walk(item, sub, [*path, key])
        elif isinstance(value, list) and descend(node.get("items")):
            for i, item in enumerate(value):
                walk(item, node["items"], [*path, i])

    walk(data, schema, [])
    return errors


def _resolved(schema: dict[str, Any], node: Any) -> Any:
    """``node``, or what its ``$ref`` (a pointer into ``schema``, ``#/a/b``) names."""
    ref = node.get("$ref") if isinstance(node, dict) else None
    if not isinstance(ref, str):
        return node
    target: Any = schema
    for part in ref.removeprefix("#/").split("/"):
        target = target[part]
    return target


def _holds_integers(schema: dict[str, Any], node: Any, seen: frozenset[str] = frozenset()) -> bool:
    """Whether a schema node types anything under it as an integer."""
    if isinstance(node, dict):
        ref = node.get("$ref")
        if isinstance(ref, str):
            return ref not in seen and _holds_integers(
                schema, _resolved(schema, node), seen | {ref}
            )
        kind = node.get("type")
        if kind == "integer" or (isinstance(kind, list) and "integer" in kind):
            return True
        return any(_holds_integers(schema, v, seen) for v in node.values())
    if isinstance(node, list):
        return any(_holds_integers(schema, v, seen) for v in node)
    return False


def validate_results(
    results: str | os.PathLike[str] | dict[str, Any] | Results, check_suite: bool = True
) -> list[str]:
    """Every problem found in a results file; an empty list means valid.

    Checks, in order: the JSON Schema; the suite content hash against the
    installed suite (``check_suite``); record order and consistency (true goal
    among the goals, the scored guess and posterior the online record's last);
    with the suite, that each seed holds every problem of the split, each as
    the suite specifies it (goals, true goal, tags); that every recorded
    posterior is a probability vector whose guess is the recorded one; the
    aggregates, recomputed from the per-problem records and compared field
    by field.

    Args:
        results: A path, a loaded dict or a :class:`Results`.
        check_suite: Compare the suite hash with the installed suite's, and
            the records with its problems.

    Returns:
        Messages that start with the JSON path of the field at fault
        (``aggregates.overall.f1.mean: recorded 0.9 but ...``).
    """
    try:
        data: Any = Results.of(results).data
    except ValueError as exc:
        return [f"(file): {exc}"]
    errors = schema_errors(data)
    if errors:
        return errors
    suite = None
    if check_suite:
        try:
            from gdgr_bench.suites import get_suite

            suite = get_suite(data["suite"]["id"])
        except KeyError as exc:
            errors.append(f"suite.id: {exc.args[0] if exc.args else exc}")
        except Exception as exc:  # noqa: BLE001 - an unimportable suite module is a finding
            errors.append(f"suite.id: cannot load the installed suites: {exc}")
        else:
            if suite.content_hash != data["suite"]["content_hash"]:
                errors.append(
                    f"suite.content_hash: {data['suite']['content_hash']!r} does not match the "
                    f"installed suite {suite.suite_id!r} ({suite.content_hash!r})"
                )
                suite = None  # another suite's problems: nothing to check the records against
            elif not actors_agree(data["suite"].get("actor"), suite.actor_fingerprint):
                errors.append(
                    f"suite.actor: the records were observed from actor "
                    f"{data['suite']['actor']!r}, but the installed suite {suite.suite_id!r} "
                    f"rolls its trajectories out with {suite.actor_fingerprint!r}: other "
                    "observations, so not the installed suite's problems"
                )
                suite = None
    seeds = data["seeds"]
    if "merged_from" in data:
        part_seeds = [s for part in data["merged_from"] for s in part["seeds"]]
        if sorted(part_seeds) != sorted(seeds):
            errors.append(f"merged_from: the parts' seeds {part_seeds} are not the seeds {seeds}")
    errors += _record_errors(data["records"], seeds)
    if not errors and suite is not None:
        errors += _suite_errors(data["records"], seeds, suite, data["suite"]["split"])
    if not errors:
        errors += _online_errors(data["records"])
    if errors:
        return errors
    try:
        derived = compute_aggregates(data["records"], data["aggregates"]["bootstrap"]["seed"])
    except Exception as exc:  # noqa: BLE001
        return [f"records: cannot recompute the aggregates: {type(exc).__name__}: {exc}"]
    _compare(data["aggregates"], json.loads(json.dumps(derived)), ["aggregates"], errors)
    return errors
