"""``evaluate``: a recognizer x a suite x seeds -> :class:`Results`.

Execution
    Each seed's GDGR sequence is run by its own fresh recognizer instance
    (:class:`~gdgr_bench.harness.loop.SeedRunner`), so results never depend on
    ``workers``: seeds run in parallel child processes (``spawn``) when
    ``workers > 1``, and records are sorted by ``(seed position, index)``.
    With ``workers=1`` and no ``problem_timeout`` everything runs in-process.

Time-outs
    With ``problem_timeout`` every seed runs in a child process; the parent
    times each problem (all its phases, from the child's "start" message) and,
    past the limit, kills the child (SIGKILL: a hang in C code is interrupted
    too), records the problem as failed (kind ``"timeout"``) and starts a new
    child with a *fresh* recognizer from the next problem (its ``init_memory``
    runs again). A child that dies (segfault, ``os._exit``) is handled the same
    way (kind ``"crash"``).

Journal and resume
    With ``out``, every finished problem is appended to ``<out>.journal.jsonl``
    and fsync'd (the parent is the only writer). ``resume=True`` reads it back
    (a torn last line is dropped) and redoes at most the problems in flight.
    The recognizer's memory across problems is restored in one of two ways:

    * if it has ``get_state()`` / ``set_state(state)`` and the state is JSON /
      numpy-safe, the state after every problem is journaled with the
      harness's phase markers, and resume calls ``set_state`` on a fresh
      instance;
    * otherwise resume *replays* the finished problems since the last fresh
      start (every phase, in order, without re-recording them), which rebuilds
      the memory of a deterministic recognizer exactly.

    Final results then equal an uninterrupted run's (timings aside). The
    results file is written atomically (temp file + ``os.replace``) and the
    journal removed afterwards; ``resume=True`` on a finished run just loads it.
    Without ``resume``, a run refuses to start where it would throw away
    finished work: a journal holding finished problems, or an ``out`` file of
    another run (``overwrite=True``, the CLI's ``--force``, starts afresh).

Provenance
    The results file's ``package`` (version, git revision, ``git_dirty``) is
    the checkout read when the run starts and again when it ends; a resumed
    run adds the states its journal started and was resumed from. Where they differ (a commit
    or an edit while it ran: workers start later and import what is there
    then) the file keeps a revision only if it still rebuilds every record
    (:func:`~gdgr_bench.harness.results.combined_package`), and a
    :class:`CheckoutChangedWarning` says so.

Privileged recognizers
    If ``getattr(recognizer, "privileged", False)`` is true, the harness calls
    its optional ``bind_problem(problem)`` with the :class:`GRProblem` (never
    the key) before the problem's adaptation phases; results are marked
    privileged and never ranked.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import json
import math
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import warnings
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

import numpy as np

from gdgr_bench.core import leaf_differences
from gdgr_bench.domains import register_domain, user_domain_classes
from gdgr_bench.harness.aggregates import compute_aggregates
from gdgr_bench.harness.loop import SeedRunner, failed_record, killed_phases
from gdgr_bench.harness.numerics import torch_threads
from gdgr_bench.harness.results import (
    Results,
    actors_agree,
    build_meta,
    combined_package,
    package_info,
    run_digest,
    run_key,
)
from gdgr_bench.status import status_sink

__all__ = [
    "CheckoutChangedWarning",
    "JOURNAL_SUFFIX",
    "MAX_SEED",
    "PresetWarning",
    "RecognizerSource",
    "RunTerminated",
    "check_seeds",
    "evaluate",
    "journal_path",
]

#: The largest sequence seed: seeds are the integers 0 to 2**32 - 1.
MAX_SEED = 2**32 - 1


def check_seeds(seeds: Sequence[int]) -> list[int]:
    """The sequence seeds of a run or a dataset, as integers, refused before any work.

    Raises:
        ValueError: For no seeds, one that is not an integer (``int()`` would
            make seed 1 of 1.5 or "1"), a repeated one (a run would score its
            problems twice, a dataset write them twice), or one outside 0 to
            2**32 - 1 (the sequences seed numpy with them and the aggregates
            hold them as int64, so a bad one used to fail mid-run).
    """
    seeds = list(seeds)
    # numpy's integers count; bool is an int to Python but never a seed.
    not_int = [s for s in seeds if isinstance(s, bool) or not isinstance(s, int | np.integer)]
    if not_int:
        raise ValueError(f"seeds must be integers, got {not_int}")
    values = [int(s) for s in seeds]
    if not values:
        raise ValueError("no seeds given: name at least one sequence seed")
    if len(set(values)) != len(values):
        raise ValueError(f"seeds must be distinct, got {values}")
    outside = [s for s in values if not 0 <= s <= MAX_SEED]
    if outside:
        raise ValueError(f"seeds must be integers from 0 to 2**32 - 1, got {outside}")
    return values


# --------------------------------------------------------------------- sources
@dataclass(frozen=True)
class RecognizerSource:
    """How to build a fresh recognizer for a seed (picklable for child processes).

    Exactly one of ``target`` (registry name, ``"module:attr"`` path, or a
    class/factory, called with the ``seed`` it accepts, as the CLI calls it:
    :func:`~gdgr_bench.recognizers.construct`) and ``instance`` is set. An
    instance is deep-copied for every seed so that seeds never share memory.
    """

    target: str | Callable[[], Any] | None = None
    instance: Any = None
    overrides: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, recognizer: Any, overrides: dict[str, Any] | None = None) -> RecognizerSource:
        """Wrap what a user passed to :func:`evaluate`."""
        overrides = dict(overrides or {})
        if isinstance(recognizer, str):
            return cls(target=recognizer, overrides=overrides)
        if isinstance(recognizer, type) or (
            callable(recognizer) and not hasattr(recognizer, "posterior")
        ):
            if overrides:
                raise ValueError("config_overrides need a registry name or import path")
            return cls(target=recognizer)
        if overrides:
            raise ValueError("config_overrides need a registry name or import path")
        return cls(instance=recognizer)

    @property
    def label(self) -> str:
        """What to write as the recognizer's ``target`` in results."""
        if isinstance(self.target, str):
            return self.target
        obj = self.target if self.target is not None else type(self.instance)
        return f"{getattr(obj, '__module__', '?')}:{getattr(obj, '__qualname__', repr(obj))}"

    def build(self, seed: int) -> Any:
        """A fresh recognizer for ``seed``."""
        from gdgr_bench.recognizers import construct, make_recognizer

        if isinstance(self.target, str):
            return make_recognizer(self.target, self.overrides or None, seed=seed)
        if self.target is not None:
            return construct(self.target, seed=seed)
        return copy.deepcopy(self.instance)


# ---------------------------------------------------------------------- journal
#: What :func:`journal_path` appends to a results path.
JOURNAL_SUFFIX = ".journal.jsonl"


def journal_path(out: str | os.PathLike[str]) -> Path:
    """The journal of a run writing ``out``: ``<out>.journal.jsonl``."""
    return Path(f"{os.fspath(out)}{JOURNAL_SUFFIX}")


class _Journal:
    """Append-only JSONL, one fsync'd line per event."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fh = open(path, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()

    def write(self, entry: dict[str, Any]) -> None:
        self._fh.write(json.dumps(entry, separators=(",", ":"), allow_nan=False) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def _read_journal(path: Path) -> list[dict[str, Any]]:
    """Entries of a journal; a torn last line (killed mid-write) is cut off the file."""
    data = path.read_bytes()
    good = data.rfind(b"\n") + 1
    if good < len(data):
        with open(path, "r+b") as fh:
            fh.truncate(good)
    entries = []
    for number, raw in enumerate(data[:good].splitlines(), 1):
        if not raw.strip():
            continue
        try:
            entry = json.loads(raw.decode("utf-8"))  # written ASCII: any other byte is damage
            why = _entry_fault(entry)
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            why = str(exc)
        if why:
            raise ValueError(
                f"{path}, line {number}: not a journal entry ({why}); the journal was "
                "edited or damaged: fix or remove that line, or start afresh with --force"
            )
        entries.append(entry)
    return entries


#: What each kind of journal entry holds (see :class:`_Journal`'s writers).
_ENTRY_FIELDS = {
    "header": ("run_key",),
    "record": ("record",),
    "state": ("seed", "index", "payload"),
    "resumed": ("package",),
}


def _entry_fault(entry: Any) -> str:
    """What is wrong with one parsed journal line, or ``""``."""
    if not isinstance(entry, dict) or entry.get("type") not in _ENTRY_FIELDS:
        return f"no entry of a known type: {str(entry)[:80]}"
    lacking = [k for k in _ENTRY_FIELDS[entry["type"]] if k not in entry]
    if lacking:
        return f"a {entry['type']} entry without {', '.join(lacking)}"
    record = entry.get("record")
    if entry["type"] == "record" and not (
        isinstance(record, dict) and all(k in record for k in ("seed", "index"))
    ):
        return "a record entry whose record has no seed and index"
    return ""


# ------------------------------------------------------------------------ tasks
@dataclass
class _Task:
    """One seed's remaining work for a worker."""

    source: RecognizerSource
    suite: Any
    split: str
    seed: int
    start: int
    replay_from: int
    state: dict[str, Any] | None
    torch_threads: int | None
    progress: bool = True
    #: The suite's family where the parent's :func:`~gdgr_bench.domains.register_domain`
    #: added it: a spawned worker imports the package afresh and would not know it.
    domains: dict[str, type] = field(default_factory=dict)
    #: The run's digest, each problem's stamp (:func:`~gdgr_bench.status.current_problem`).
    run: str | None = None


def _worker_domains(suite: Any) -> dict[str, type]:
    """The suite's family for the workers, where this process registered it.

    Raises:
        ValueError: If a worker could not import the class (one defined in a
            notebook or an ``exec``): a worker gets it by module and name.
    """
    import pickle
    import sys

    family = suite.spec.family
    cls = user_domain_classes().get(family)
    if cls is None:
        return {}
    main = sys.modules.get("__main__")
    try:
        if cls.__module__ == "__main__" and not getattr(main, "__file__", None):
            raise ValueError("it lives in an interactive __main__")
        pickle.loads(pickle.dumps(cls))  # a class pickles as its module and name
    except Exception as exc:  # noqa: BLE001 - each reason reads the same to the user
        raise ValueError(
            f"workers > 1 run in processes of their own, which import the domain family "
            f"{family!r} as {cls.__module__}.{cls.__qualname__} and cannot ({exc}): "
            "define the class in a module, or run with workers=1"
        ) from None
    return {family: cls}


def _run_task(task: _Task, emit: Callable[[tuple[Any, ...]], None]) -> None:
    """Build the sequence and a fresh recognizer, restore memory, run the rest."""
    for cls in task.domains.values():
        register_domain(cls)  # a no-op in the parent's own process
    if task.torch_threads is not None:
        import torch

        torch.set_num_threads(task.torch_threads)
    sequence = task.suite.sequence(seed=task.seed, split=task.split, progress=task.progress)
    recognizer = task.source.build(task.seed)
    runner = SeedRunner(recognizer, sequence, emit, run=task.run)
    if task.state is not None:
        runner.restore(task.state)
    items = list(sequence)
    with status_sink(_throttled_status(task.seed, emit)):
        for problem, key, spec in items[task.replay_from : task.start]:
            runner.run_problem(problem, key, spec, replay=True)
        for problem, key, spec in items[task.start :]:
            runner.run_problem(problem, key, spec)
    emit(("done", task.seed))


def _throttled_status(
    seed: int, emit: Callable[[tuple[Any, ...]], None], period: float = 0.5
) -> Callable[[str], None]:
    """A :func:`~gdgr_bench.status.report_status` sink that emits ``("status", seed, text)``.

    At most one message every ``period`` seconds: a fast training loop would
    otherwise send the parent a message per iteration for a bar it redraws a
    few times a second.
    """
    last = -period

    def sink(text: str) -> None:
        nonlocal last
        now = time.monotonic()
        if now - last >= period:
            last = now
            emit(("status", seed, text))

    return sink


def _child_main(conn: Connection) -> None:
    """Entry point of a worker process: run tasks sent by the parent until ``None``.

    A worker is reused for several seeds so that its start-up (imports, torch)
    is paid once per worker, not once per seed. It leads a process group of
    its own, so that a kill on a time-out takes the processes its recognizer
    started too (a planner's search), not the worker alone.
    """
    if hasattr(os, "setpgid"):
        os.setpgid(0, 0)
        _die_with_parent()
    try:
        while True:
            task = conn.recv()
            if task is None:
                break
            try:
                _run_task(task, conn.send)
            except (BrokenPipeError, EOFError):
                raise
            except BaseException as exc:  # noqa: BLE001 - reported to the parent
                conn.send(("fatal", task.seed, f"{type(exc).__name__}: {exc}"))
                break
    except (BrokenPipeError, EOFError, OSError):
        os._exit(1)  # the parent is gone: stop quietly
    finally:
        try:
            conn.close()
        except OSError:
            pass


# -------------------------------------------------------------------- the run
class _Run:
    """Parent-side state: journal, records, progress, message handling."""

    def __init__(self, journal: _Journal | None, progress: Any, task_id: Any) -> None:
        self.journal = journal
        self.records: dict[tuple[int, int], dict[str, Any]] = {}
        self.states: dict[int, dict[int, dict[str, Any]]] = {}
        self.current: dict[int, tuple[int, float, dict[str, Any], str]] = {}
        # Of each seed's running problem: the costs of its ended phases, and
        # when its running phase began (what a killed problem's record keeps).
        self.costs: dict[int, dict[str, dict[str, Any]]] = {}
        self.phase_began: dict[int, float] = {}
        self.progress = progress
        self.task_id = task_id

    def handle(self, msg: tuple[Any, ...]) -> None:
        kind, seed = msg[0], msg[1]
        if kind == "start":
            _, _, index, replay, stub = msg
            self.current[seed] = (index, time.monotonic(), stub, "start")
            self.costs[seed] = {}
            # A problem killed before its first phase message bills no phase,
            # so the time is not needed then; dropped so no later reader can
            # take the previous problem's phase start for this one's.
            self.phase_began.pop(seed, None)
            self._show(seed, index, "replay" if replay else "start")
        elif kind == "phase":
            index, phase = msg[2], msg[3]
            if seed in self.current:
                i, t0, stub, _ = self.current[seed]
                self.current[seed] = (i, t0, stub, phase)
            self.phase_began[seed] = time.monotonic()
            self._show(seed, index, phase)
        elif kind == "cost":
            _, _, _, phase, cost = msg
            self.costs.setdefault(seed, {})[phase] = cost
        elif kind == "status":
            self._show_status(seed, msg[2])
        elif kind == "record":
            self.add_record(msg[2])
        elif kind == "state":
            _, _, index, payload = msg
            self.states.setdefault(seed, {})[index] = payload
            if self.journal is not None:
                self.journal.write(
                    {"type": "state", "seed": seed, "index": index, "payload": payload}
                )
        elif kind == "done":
            self.current.pop(seed, None)
        elif kind == "fatal":
            raise RuntimeError(f"seed {seed}: the evaluation could not run: {msg[2]}")

    def add_record(self, record: dict[str, Any]) -> None:
        key = (record["seed"], record["index"])
        if key in self.records:
            return
        self.records[key] = record
        self.current.pop(record["seed"], None)
        if self.journal is not None:
            self.journal.write({"type": "record", "record": record})
        if self.progress is not None:
            self.progress.advance(self.task_id)

    def _show(self, seed: int, index: int, phase: str) -> None:
        if self.progress is not None:
            description = _description(seed, index, phase)
            self.progress.update(self.task_id, description=description, status="")

    def _show_status(self, seed: int, text: str) -> None:
        """Show ``text`` beside its own seed's problem and phase.

        With ``--workers`` > 1 the one bar shows whichever seed spoke last;
        a status names that seed's problem again, so that it is never read
        as another seed's.
        """
        if self.progress is None:
            return
        if seed in self.current:
            index, _, _, phase = self.current[seed]
            description = _description(seed, index, phase)
            self.progress.update(self.task_id, description=description, status=text)
        else:
            self.progress.update(self.task_id, status=text)


def _description(seed: int, index: int, phase: str) -> str:
    """The bar's description of one seed's running problem."""
    return f"seed {seed} problem {index}: {phase}"


def _plan(
    seed: int,
    num_problems: int,
    records: dict[tuple[int, int], dict[str, Any]],
    states: dict[int, dict[int, dict[str, Any]]],
) -> tuple[int, int, dict[str, Any] | None] | None:
    """``(start, replay_from, state)`` to finish ``seed``, or ``None`` if it is done."""
    start = 0
    while (seed, start) in records:
        start += 1
    if start >= num_problems:
        return None
    boundary = 0
    for i in range(start):
        failure = records[(seed, i)].get("failure") or {}
        if failure.get("kind") in ("timeout", "crash"):
            boundary = i + 1  # a fresh recognizer started after this problem
    saved = states.get(seed, {})
    for j in range(start - 1, boundary - 1, -1):
        if j in saved:
            return start, j + 1, saved[j]
    return start, boundary, None


class PresetWarning(UserWarning):
    """A recognizer with a family training preset runs without it."""


class CheckoutChangedWarning(UserWarning):
    """The checkout a run started from is not the one it ended with."""


#: The package state of a journal written before journals kept theirs: it
#: says nothing of the code that made its records.
_UNKNOWN_PACKAGE: dict[str, Any] = {"git_revision": None, "git_dirty": None}


def _state(package: dict[str, Any]) -> str:
    revision = package.get("git_revision")
    if revision is None:
        return "an unknown revision"
    dirty = package.get("git_dirty")
    return f"{revision[:12]}" + (" with tracked files changed" if dirty else "")


def _warn_if_checkout_changed(packages: list[dict[str, Any]], combined: dict[str, Any]) -> None:
    states = [(p.get("git_revision"), p.get("git_dirty")) for p in packages]
    if len(set(states)) == 1:
        return
    kept = combined["git_revision"]
    warnings.warn(
        "the checkout changed since this run started (from "
        + " to ".join(dict.fromkeys(_state(p) for p in packages))
        + "); the results file records "
        + (f"revision {kept[:12]}, which holds the same files" if kept else "no git revision")
        + (", with git_dirty true" if combined["git_dirty"] else ""),
        CheckoutChangedWarning,
        stacklevel=3,
    )


def _with_preset(
    recognizer: Any, suite: Any, overrides: dict[str, Any] | None, preset: bool
) -> dict[str, Any] | None:
    """``overrides`` over the recognizer's family training preset when ``preset``."""
    from gdgr_bench.recognizers import over_preset, training_preset

    if not isinstance(recognizer, str):
        if preset:
            raise ValueError("preset=True needs the recognizer as a registry name")
        return overrides
    base = training_preset(recognizer, suite.spec.family)
    if preset:
        return over_preset(base, overrides) or None
    missing = sorted(set(base) - set(overrides or {}))
    if missing:
        warnings.warn(
            f"{recognizer!r} runs without part of its training preset for "
            f"{suite.spec.family!r} (what its shipped memories were trained with, or "
            f"the family's own training_presets; config defaults for: "
            f"{', '.join(missing)}). Pass preset=True to start from it (as "
            "`gdgr-bench run` does).",
            PresetWarning,
            stacklevel=3,
        )
    return overrides


def evaluate(
    recognizer: Any,
    suite: Any,
    seeds: Sequence[int] = (0,),
    split: str | None = None,
    workers: int = 1,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    problem_timeout: float | None = None,
    progress: bool = True,
    config_overrides: dict[str, Any] | None = None,
    preset: bool = False,
    overwrite: bool = False,
) -> Results:
    """Evaluate a recognizer on every problem of a suite split, for each seed.

    Args:
        recognizer: A registry name (``"uniform"``), an import path
            (``"mypkg.mod:MyRecognizer"``), a class or factory (called with
            ``seed`` where it takes one, as the CLI calls it), or an instance
            (deep-copied per seed; only with ``workers=1`` and, with a
            time-out, only if picklable).
        suite: A suite id or a :class:`~gdgr_bench.suites.Suite`.
        seeds: Seeds (0 to :data:`MAX_SEED`); each seed draws its own sequence and
            its own recognizer.
        split: Split name (the suite's default when ``None``).
        workers: Seeds run in parallel (child processes) when ``> 1``.
        out: Results path; enables the journal and ``resume``. A results file
            already there is replaced only by a rerun of the same run (same
            suite, split, seeds and recognizer config) or with ``overwrite``.
        resume: Continue the run journaled next to ``out``.
        problem_timeout: Seconds one problem (all its phases) may take.
        progress: Show a rich progress bar.
        config_overrides: ``{field: value}`` for a name or import path.
        preset: Start a registry recognizer from its training preset for the
            suite's domain family (:func:`gdgr_bench.recognizers.training_preset`,
            what ``gdgr-bench run`` does unless ``--no-preset``);
            ``config_overrides`` override it. Without it, a recognizer whose
            preset fields are not all in ``config_overrides`` runs on its config
            defaults for those, and a :class:`PresetWarning` names them.
        overwrite: Start afresh even where ``out`` holds another run's results
            or its journal holds the finished problems of an interrupted run
            (both refused without it: they are work already paid for).

    Returns:
        The :class:`Results` (also written to ``out`` when given).

    Raises:
        ValueError: For bad arguments, a journal of a different run, another
            run writing the same ``out``, or (without ``overwrite``) work of an
            earlier run that starting afresh would lose.
        KeyError: For an unknown suite, split or recognizer.
        RuntimeError: For a run that could not finish (a worker that died
            between problems, a failed replay); its finished problems are kept.
        RunTerminated: A ``SystemExit`` (status 143) when SIGTERM ended the
            run, after its cleanup (workers and what they started killed, the
            journal kept for ``resume``).
    """
    if isinstance(suite, str):
        from gdgr_bench.suites import get_suite

        suite = get_suite(suite)
    config_overrides = _with_preset(recognizer, suite, config_overrides, preset)
    split = split or suite.spec.default_split
    if split not in suite.spec.splits:
        raise KeyError(
            f"suite {suite.suite_id!r} has no split {split!r}; valid splits: "
            f"{', '.join(suite.split_names)}"
        )
    num_problems = len(suite.spec.splits[split])
    seeds = check_seeds(seeds)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if problem_timeout is not None and not 0 < problem_timeout < math.inf:  # NaN too
        raise ValueError(f"problem_timeout must be a finite number > 0, got {problem_timeout}")
    if resume and out is None:
        raise ValueError("resume=True needs out= (the journal lives next to the results file)")
    source = RecognizerSource.of(recognizer, config_overrides)
    use_children = workers > 1 or problem_timeout is not None
    if use_children and source.instance is not None:
        if workers > 1:
            raise ValueError(
                "workers > 1 needs the recognizer as a registry name, import path or "
                "factory, so every seed gets a fresh instance in its own process"
            )
        import pickle

        try:
            pickle.dumps(source.instance)
        except Exception as exc:  # noqa: BLE001
            raise ValueError(
                f"problem_timeout runs the recognizer in a child process, but this "
                f"instance cannot be pickled ({exc}); pass a name, path or factory"
            ) from None

    domains = _worker_domains(suite) if use_children else {}
    probe = source.build(seeds[0])
    key = run_key(suite, split, seeds, probe, source)
    packages = [package_info()]  # read again at the end (module docstring)
    out_path = Path(out) if out is not None else None
    if out_path is not None and out_path.is_dir():  # refused now, not after the whole run
        raise ValueError(f"{out_path} is a folder: name the results file to write there")
    # Outermost: a SIGTERM anywhere in the run, the lock's cleanup included,
    # leaves as RunTerminated (see _sigterm_unwinds).
    with _terminated_as_exit(), _out_lock(out_path):
        journal: _Journal | None = None
        records: dict[tuple[int, int], dict[str, Any]] = {}
        states: dict[int, dict[int, dict[str, Any]]] = {}
        resumed = False
        started_at = time.time()
        if out_path is not None:
            jpath = journal_path(out_path)
            # A run killed before its header line was whole left an empty journal
            # (its torn line is cut off): nothing finished, so it starts afresh.
            entries = _read_journal(jpath) if resume and jpath.exists() else []
            if entries:
                if entries[0].get("type") != "header":
                    raise ValueError(f"{jpath} is not a gdgr_bench journal (no header line)")
                _check_key(entries[0]["run_key"], key, jpath)
                # Not part of the run key (a merge compares it), but a resume under
                # another time-out would record this one beside the other's failures.
                if entries[0].get("problem_timeout", problem_timeout) != problem_timeout:
                    raise ValueError(
                        f"{jpath} is of a run with problem_timeout="
                        f"{entries[0]['problem_timeout']}, and this one has {problem_timeout}: "
                        "resume it with the same --problem-timeout"
                    )
                started_at = float(entries[0].get("started_at", started_at))
                earlier = [entries[0].get("package") or _UNKNOWN_PACKAGE]
                for entry in entries[1:]:
                    if entry["type"] == "record":
                        r = entry["record"]
                        records[(r["seed"], r["index"])] = r
                    elif entry["type"] == "state":
                        states.setdefault(entry["seed"], {})[entry["index"]] = entry["payload"]
                    elif entry["type"] == "resumed":  # an earlier resume's checkout
                        earlier.append(entry["package"])
                packages[:0] = earlier
                resumed = True
                journal = _Journal(jpath)
                journal.write({"type": "resumed", "package": packages[-1]})
            elif resume and out_path.exists():
                finished = Results.load(out_path)
                _check_key(run_key_of(finished), key, out_path)
                return finished
            else:
                if not overwrite:
                    _refuse_to_lose(out_path, jpath, key)
                out_path.parent.mkdir(parents=True, exist_ok=True)
                jpath.write_text("")
                journal = _Journal(jpath)
                journal.write(
                    {
                        "type": "header",
                        "run_key": key,
                        "started_at": started_at,
                        "package": packages[0],
                        "problem_timeout": problem_timeout,
                    }
                )

        bar = None
        task_id = None
        if progress:
            from gdgr_bench.harness.progress import problem_bar

            bar = problem_bar()
            task_id = bar.add_task(
                f"{key['recognizer']['name']} on {suite.suite_id}",
                total=num_problems * len(seeds),
                completed=len(records),
            )
            bar.start()
        run = _Run(journal, bar, task_id)
        run.records = records
        run.states = states
        threads = torch_threads()
        with _sigterm_unwinds():
            try:
                tasks = []
                for seed in seeds:
                    plan = _plan(seed, num_problems, records, states)
                    if plan is not None:
                        start, replay_from, state = plan
                        tasks.append(
                            _Task(
                                source,
                                suite,
                                split,
                                seed,
                                start,
                                replay_from,
                                state,
                                threads,
                                progress,
                                domains,
                                run_digest(key),
                            )
                        )
                if not use_children:
                    for i, task in enumerate(tasks):
                        if i == 0 and task.seed == seeds[0] and source.instance is None:
                            task.source = _Prebuilt(source, probe)  # type: ignore[assignment]
                        _run_task(task, run.handle)
                else:
                    _run_children(tasks, run, workers, problem_timeout, num_problems)
            finally:
                if bar is not None:
                    bar.stop()
                if journal is not None:
                    journal.close()

        ordered = [run.records[(s, i)] for s in seeds for i in range(num_problems)]
        packages.append(package_info())
        package = combined_package(packages)
        _warn_if_checkout_changed(packages, package)
        meta = build_meta(
            suite,
            split,
            seeds,
            probe,
            source,
            started_at=started_at,
            finished_at=time.time(),
            workers=workers,
            problem_timeout=problem_timeout,
            resumed=resumed,
            package=package,
        )
        results = Results({**meta, "records": ordered, "aggregates": compute_aggregates(ordered)})
        if out_path is not None:
            results.save(out_path)
            journal_path(out_path).unlink(missing_ok=True)
        return results


class _Prebuilt:
    """A source that hands out the already built probe once (saves a construction)."""

    def __init__(self, source: RecognizerSource, instance: Any) -> None:
        self._source = source
        self._instance = instance

    def build(self, seed: int) -> Any:
        instance, self._instance = self._instance, None
        return instance if instance is not None else self._source.build(seed)


class _Terminating(BaseException):
    """SIGTERM arrived: raised where the run is, up to :func:`_sigterm_unwinds`.

    A ``BaseException`` and no ``SystemExit``, as ``KeyboardInterrupt`` is: a
    recognizer phase turns an ``Exception`` or ``SystemExit`` into its
    problem's failure record, and a terminated run must end, not record a
    failed problem and go on.
    """


class RunTerminated(SystemExit):
    """A run ended by SIGTERM, its cleanup done and its journal kept.

    A ``SystemExit`` with the shell's status for the signal (143): uncaught, a
    script that called :func:`evaluate` exits as the signal's default would
    have, without a traceback; ``gdgr-bench run`` says how to resume.
    """

    exit_code = 128 + int(signal.SIGTERM)


@contextlib.contextmanager
def _terminated_as_exit() -> Iterator[None]:
    """A :class:`_Terminating` leaves the run as :class:`RunTerminated`.

    One place, around the whole run: the handler of :func:`_sigterm_unwinds`
    can fire anywhere inside it, even as that block installs or restores
    itself, or in the out lock's cleanup.
    """
    try:
        yield
    except _Terminating:
        raise RunTerminated(RunTerminated.exit_code) from None


@contextlib.contextmanager
def _sigterm_unwinds() -> Iterator[None]:
    """Make SIGTERM end the run as Ctrl-C does: by an exception, its cleanup run.

    A batch scheduler's stop, ``timeout`` and ``docker stop`` send SIGTERM,
    whose default kills the process at once, so the workers' process groups
    (and what their recognizers started) outlived it. The handler raises
    :class:`_Terminating`, the run unwinds through its cleanup, and
    :func:`_terminated_as_exit` around it turns that into
    :class:`RunTerminated`. Only in the main thread, and only where nobody
    else handles SIGTERM.
    """
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(
        signal.SIGTERM
    ) not in (signal.SIG_DFL, None):
        yield
        return

    def unwind(signum: int, frame: object) -> None:
        # One is enough: a second (systemd, Slurm and `kill` twice send one)
        # landing in the cleanup would cut it short before the workers' groups
        # are killed. The handler before is put back when the block ends.
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise _Terminating

    previous = signal.getsignal(signal.SIGTERM)
    try:
        signal.signal(signal.SIGTERM, unwind)
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _out_lock(out_path: Path | None) -> Iterator[None]:
    """Hold ``<out>.lock`` for the whole run: a second run on the same ``--out`` is refused.

    Two runs writing one journal and one results file would each empty the
    other's journal or interleave their records, and the last to end would
    write its file over the other's. An advisory ``flock``, so a lock left by
    a killed run is free again (the kernel drops it with the process); the
    file is removed at the end. Where ``fcntl`` is missing (Windows) no lock
    is taken.

    Raises:
        ValueError: If another run holds the lock.
    """
    if out_path is None:
        yield
        return
    try:
        import fcntl
    except ImportError:  # not on this platform: unguarded, as before
        yield
        return
    lock_path = out_path.with_name(out_path.name + ".lock")
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            try:
                same = os.stat(lock_path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
        except BlockingIOError:
            os.close(fd)
            raise ValueError(
                f"another run is writing {out_path} (it holds {lock_path.name}): wait for "
                "it to end, or give this run another out path"
            ) from None
        except BaseException:  # ENOLCK on a network disk, say: no descriptor left open
            os.close(fd)
            raise
        if same:
            break
        # The run before removed the file between our open and our lock: this
        # lock is on a file nobody else will see. Take the path's own.
        os.close(fd)
    try:
        yield
    finally:
        try:
            # A lock file left behind is harmless (the next run locks it anew):
            # a run whose results are written does not fail for it.
            with contextlib.suppress(OSError):
                lock_path.unlink(missing_ok=True)
        finally:
            os.close(fd)  # the lock goes with it


def run_key_of(results: Results) -> dict[str, Any]:
    """The run key of a finished results file (what a resume must match)."""
    data = results.data
    return {
        "suite_id": data["suite"]["id"],
        "suite_hash": data["suite"]["content_hash"],
        "actor": data["suite"].get("actor"),  # absent from files made before it was recorded
        "split": data["suite"]["split"],
        "seeds": data["seeds"],
        "recognizer": {
            k: data["recognizer"][k] for k in ("name", "target", "config", "privileged")
        },
    }


def _refuse_to_lose(out: Path, journal: Path, key: dict[str, Any]) -> None:
    """Raise where starting a run afresh at ``out`` would throw away finished work.

    That is a journal holding finished problems (an interrupted run, which
    ``resume`` continues) or a results file of another run. A finished file of
    this same run is replaced: rerunning a command remakes its results.
    """
    if journal.exists():
        finished = sum(entry.get("type") == "record" for entry in _read_journal(journal))
        if finished:
            raise ValueError(
                f"{journal} holds {finished} finished problem(s) of an interrupted run; "
                "add --resume (resume=True) to continue it, or --force (overwrite=True) "
                "to start over"
            )
    if out.exists():
        try:
            same = not _key_differences(run_key_of(Results.load(out)), key)
        except (OSError, ValueError, KeyError, TypeError):
            same = False
        if not same:
            raise ValueError(
                f"{out} already holds the results of another run (or is not a results "
                "file); pass another --out, or --force (overwrite=True) to replace it"
            )


def _key_differences(found: dict[str, Any], expected: dict[str, Any]) -> list[str]:
    """The run-key fields in which ``found`` is another run than ``expected``.

    A journal or results file made before runs recorded their actor agrees
    with any (:func:`~gdgr_bench.harness.results.actors_agree`).
    """
    return [
        name
        for name in expected
        if not (
            actors_agree(found.get(name), expected[name])
            if name == "actor"
            else found.get(name) == expected[name]
        )
    ]


def _check_key(found: dict[str, Any], expected: dict[str, Any], path: Path) -> None:
    differences = _key_differences(found, expected)
    if differences:
        # Each differing leaf by its path: two whole config dicts left the reader
        # to find the one field that differs by eye.
        leaves = [
            f"{field}: {was!r} there, {now!r} here"
            for name in differences
            for field, was, now in leaf_differences(found.get(name), expected[name], name)
        ] or differences
        shown = "; ".join(leaves[:5]) + (f"; and {len(leaves) - 5} more" if len(leaves) > 5 else "")
        raise ValueError(
            f"{path} belongs to a different run ({shown}); run with another out path, "
            "or --force (overwrite=True) to start over"
        )


def _die_with_parent() -> None:
    """On Linux, have the kernel kill this worker when the run's process dies.

    A worker in a process group of its own no longer gets the signals a
    terminal sends the run's group (a hang-up): without this, one killed
    that way would leave its workers computing.
    """
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() == 1:  # the run died before the line above
        os._exit(1)


def _kill_group(process: Any) -> None:
    """SIGKILL a worker and every process of its group (see :func:`_child_main`).

    A worker that has not made its group yet is killed alone.
    """
    if hasattr(os, "killpg"):
        try:
            os.killpg(process.pid, signal.SIGKILL)
            return
        except (ProcessLookupError, PermissionError):
            pass
    process.kill()


@dataclass
class _Worker:
    process: Any
    conn: Connection
    task: _Task | None = None
    started: bool = False


def _run_children(
    tasks: list[_Task],
    run: _Run,
    workers: int,
    problem_timeout: float | None,
    num_problems: int,
) -> None:
    """Run tasks in at most ``workers`` reusable ``spawn`` child processes."""
    ctx = mp.get_context("spawn")
    pending: deque[_Task] = deque(tasks)
    pool: list[_Worker] = []
    stopped: list[str] = []  # seeds that cannot go on (a failed replay), why

    def spawn() -> _Worker:
        parent_conn, child_conn = ctx.Pipe(duplex=True)
        process = ctx.Process(target=_child_main, args=(child_conn,), daemon=True)
        process.start()
        child_conn.close()
        worker = _Worker(process, parent_conn)
        pool.append(worker)
        return worker

    def assign(worker: _Worker, task: _Task) -> None:
        worker.task = task
        worker.started = False
        worker.conn.send(task)

    def retire(worker: _Worker) -> None:
        _kill_group(worker.process)
        worker.process.join()
        worker.conn.close()
        pool.remove(worker)

    def restart_after(worker: _Worker, kind: str, reason: str) -> None:
        task = worker.task
        assert task is not None
        seed = task.seed
        current = run.current.pop(seed, None)
        started = worker.started
        retire(worker)
        if not started:
            raise RuntimeError(
                f"seed {seed}: the recognizer process died before its first problem "
                f"(exit code {worker.process.exitcode}): {reason}"
            )
        if current is None:  # after a record, before the next start: no problem to fail
            last = max((i for s, i in run.records if s == seed), default="-")
            raise RuntimeError(
                f"seed {seed}: the recognizer process died between problems, after problem "
                f"{last} (in get_state, or building the next seed's "
                f"recognizer; exit code {worker.process.exitcode}): {reason}. Its finished "
                "problems are kept: a resume (--resume) goes on from them"
            )
        index, began, stub, phase = current
        if (seed, index) in run.records:
            # A replay rebuilding the recognizer's memory (resume) failed: the
            # problems after it would run with another memory than the run's.
            # The seed stops; the others go on, and the run fails at the end.
            stopped.append(
                f"seed {seed}: replaying problem {index} to restore the recognizer's memory "
                f"failed ({reason}), so the problems after it cannot continue the same run; "
                "its finished problems stay in the journal. Resume again (with a larger "
                "problem_timeout if it timed out), or start the run afresh (--force)"
            )
            return
        seconds = time.monotonic() - run.phase_began.get(seed, began)
        phases = killed_phases(run.costs.get(seed, {}), phase, seconds)
        run.add_record(failed_record(stub, phase, kind, reason, phases))
        if index + 1 < num_problems:
            pending.appendleft(
                dataclasses.replace(task, start=index + 1, replay_from=index + 1, state=None)
            )

    def take(sender: _Worker) -> bool:
        """Handle one message of ``sender``; ``False`` once it is done or died."""
        try:
            msg = sender.conn.recv()
        except (EOFError, OSError):
            sender.process.join(5)
            code = sender.process.exitcode
            restart_after(sender, "crash", f"the recognizer process died (exit code {code})")
            return False
        if msg[0] == "start":
            sender.started = True
        run.handle(msg)
        if msg[0] == "done":
            sender.task = None
            return False
        return True

    def drain(sender: _Worker) -> None:
        """Handle every message ``sender`` has sent so far (at least one if it is ready)."""
        while sender.task is not None and sender.conn.poll() and take(sender):
            pass

    try:
        while pending or any(w.task is not None for w in pool):
            for worker in pool:
                if worker.task is None and pending:
                    assign(worker, pending.popleft())
            while pending and len(pool) < workers:
                assign(spawn(), pending.popleft())
            busy = [w for w in pool if w.task is not None]
            timeout = 0.5
            if problem_timeout is not None:
                now = time.monotonic()
                for w in busy:
                    if w.task is not None and w.task.seed in run.current:
                        left = run.current[w.task.seed][1] + problem_timeout - now
                        timeout = min(timeout, max(left, 0.0))
            ready = wait([w.conn for w in busy], timeout=timeout)
            for conn in ready:
                sender = next((w for w in pool if w.conn is conn), None)
                if sender is not None and sender.task is not None:
                    drain(sender)
            if problem_timeout is not None:
                for worker in list(pool):
                    if worker.task is None:
                        continue
                    # What it sent and the parent has not read yet counts: a slow
                    # parent (a journal on a slow disk) is no problem's time-out.
                    drain(worker)
                    if worker.task is None or worker not in pool:
                        continue
                    now = time.monotonic()
                    current = run.current.get(worker.task.seed)
                    if current is not None and now - current[1] > problem_timeout:
                        restart_after(
                            worker,
                            "timeout",
                            # No problem index here: the record holds it, and
                            # one wording lets the run's summary group them.
                            f"ran past problem_timeout={problem_timeout:g} s "
                            f"(in phase {current[3]}); the process was killed",
                        )
    finally:
        _stop_workers(pool)
    if stopped:
        raise RuntimeError("; ".join(stopped))


def _stop_workers(pool: list[_Worker]) -> None:
    """Tell each worker to stop, wait two seconds for all, then kill their groups."""
    for worker in pool:
        try:
            worker.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
    # Two seconds for all of them together, not each: eight busy workers
    # would outlast docker stop's ten-second grace one by one.
    deadline = time.monotonic() + 2.0
    for worker in pool:
        worker.process.join(max(0.0, deadline - time.monotonic()))
    for worker in pool:
        # The group goes whether the worker ended or not: processes its
        # recognizer started and left behind are in it.
        _kill_group(worker.process)
        worker.process.join()
        worker.conn.close()
