"""A small driver for the Fast Downward planner shipped by ``up-fast-downward``.

:func:`plan` solves one PDDL task given as text and returns the optimal plan
and its cost. Backends:

* ``"fd"`` (default): Fast Downward's own translator, imported in this process
  from the ``up_fast_downward`` package (no interpreter start-up per call) and
  interrupted at the time limit, then Fast Downward's search binary as a
  subprocess with a wall-clock limit. This is the planner the driver script
  would run, minus two Python start-ups (about 0.2 s of every call on a small
  grid). The limit holds for each of the two stages.
* ``"fd-driver"``: the full ``fast-downward.py`` driver in a subprocess, killed
  with the processes it started once the call's wall-clock limit passes, for
  checking the fast path.
* ``"pyperplan"``: breadth-first search in pyperplan, used by ``"auto"`` only
  when Fast Downward cannot be found. It handles plain STRIPS only (no
  conditional effects, so no compiled observations).

The default search ``astar(blind())`` is optimal and supports conditional
effects (which the observation compilation needs and ``lmcut`` does not); on
a MiniGrid task (a few hundred states) it takes milliseconds.

:func:`translate` gives the translator's SAS+ task of a PDDL task and
:func:`plan_sas` searches a SAS+ task directly: R&G compiles its observations
into a goal's translated task (:mod:`gdgr_bench.baselines.sas`), so it pays
the translator once per goal instead of once per call.

Results are cached within the process by (domain hash, problem hash, search,
backend), translations by (domain hash, problem hash) and SAS+ results by the
task's hash. A failure or a time-out raises :class:`PlannerError`; a task
proven unsolvable is a result (cost ``inf``), not an error.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import io
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

__all__ = [
    "MAX_TIME_LIMIT",
    "PlanResult",
    "PlannerError",
    "Backend",
    "plan",
    "plan_sas",
    "translate",
    "available_backend",
    "fast_downward_root",
    "clear_cache",
    "cache_info",
]

Backend = Literal["auto", "fd", "fd-driver", "pyperplan"]

DEFAULT_SEARCH = "astar(blind())"

# Fast Downward exit codes (driver/returncodes.py).
_UNSOLVABLE_CODES = {10, 11}
_EXIT_MEANING = {
    12: "search stopped incomplete",
    20: "translator out of memory",
    21: "translator out of time",
    22: "search out of memory",
    23: "search out of time",
    24: "search out of memory and time",
    30: "translator critical error",
    31: "translator input error",
    32: "search critical error",
    33: "search input error",
    34: "search does not support this task (e.g. lmcut with conditional effects)",
    35: "driver critical error",
    36: "driver input error",
    37: "driver unsupported",
}
_COST_RE = re.compile(r";\s*cost\s*=\s*(\d+)")


class PlannerError(RuntimeError):
    """The planner failed or ran out of time; the message carries its output."""


@dataclass(frozen=True)
class PlanResult:
    """One solved planning task.

    Attributes:
        cost: Optimal plan cost (unit costs: the plan length); ``inf`` when the
            task is proven unsolvable.
        plan: The plan's grounded actions in lower case, e.g.
            ``("(move-forward c1x1 c2x1 east)", ...)``; empty when unsolvable.
        seconds: Wall seconds of the planner call that produced it (a cached
            result keeps the time of its first call).
        backend: The backend that solved it.
    """

    cost: float
    plan: tuple[str, ...]
    seconds: float
    backend: str

    @property
    def solvable(self) -> bool:
        """Whether a plan exists."""
        return math.isfinite(self.cost)


_CACHE: dict[tuple[str, str, str, str], PlanResult] = {}
# (domain digest, problem digest) -> the translator's SAS+ text.
_TRANSLATIONS: dict[tuple[str, str], str] = {}
_STATS = {"hits": 0, "misses": 0}


def clear_cache() -> None:
    """Forget every cached plan and translation of this process."""
    _CACHE.clear()
    _TRANSLATIONS.clear()
    _STATS.update(hits=0, misses=0)


def cache_info() -> dict[str, int]:
    """Cache ``hits``, ``misses`` (planner calls) and ``size`` so far."""
    return {**_STATS, "size": len(_CACHE)}


@functools.cache
def fast_downward_root() -> Path | None:
    """Directory of Fast Downward inside ``up_fast_downward`` (``None`` if absent).

    The package is located without importing it: its ``__init__`` imports
    ``unified_planning``, which this project does not need. Looked up once per
    process (about 0.1 ms of file-system calls, which every planner call and
    every R&G cost asked for again).
    """
    try:
        spec = importlib.util.find_spec("up_fast_downward")
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    root = Path(next(iter(spec.submodule_search_locations))) / "downward"
    if (root / "fast-downward.py").exists() and (root / "builds/release/bin/downward").exists():
        return root
    return None


def available_backend() -> str:
    """The backend ``"auto"`` resolves to: ``"fd"`` if Fast Downward is there, else pyperplan.

    Raises:
        PlannerError: If neither planner is installed.
    """
    if fast_downward_root() is not None:
        return "fd"
    if importlib.util.find_spec("pyperplan") is not None:
        return "pyperplan"
    raise PlannerError("no planner found: install up-fast-downward (or pyperplan)")


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _validate(time_limit: float, backend: str) -> str:
    """The resolved backend; raises on a bad time limit or backend."""
    # NaN too; at most a day, which every timer and subprocess wait here takes
    # (subprocess's waits overflow past about 2e6 s)
    if not 0 < time_limit <= MAX_TIME_LIMIT:
        raise ValueError(
            f"time_limit must be a number of seconds in (0, {MAX_TIME_LIMIT:g}], got {time_limit}"
        )
    if backend == "auto":
        backend = available_backend()
    if backend not in ("fd", "fd-driver", "pyperplan"):
        raise ValueError(f"unknown planner backend {backend!r}: use auto, fd, fd-driver, pyperplan")
    return backend


def _cached(
    key: tuple[str, str, str, str], solve: Callable[[], tuple[float, tuple[str, ...]]], backend: str
) -> PlanResult:
    """The cached result under ``key``, or ``solve()``'s, timed and cached."""
    cached = _CACHE.get(key)
    if cached is not None:
        _STATS["hits"] += 1
        return cached
    _STATS["misses"] += 1
    start = time.perf_counter()
    cost, steps = solve()
    result = PlanResult(cost, steps, time.perf_counter() - start, backend)
    _CACHE[key] = result
    return result


def plan(
    domain_text: str,
    problem_text: str,
    *,
    time_limit: float = 10.0,
    search: str = DEFAULT_SEARCH,
    backend: Backend = "auto",
) -> PlanResult:
    """Solve a PDDL task optimally (cached within the process).

    Args:
        domain_text: The PDDL domain.
        problem_text: The PDDL problem.
        time_limit: Wall seconds for the call (translation plus search).
        search: Fast Downward search configuration (ignored by pyperplan,
            which always runs optimal breadth-first search).
        backend: ``"auto"``, ``"fd"``, ``"fd-driver"`` or ``"pyperplan"``.

    Returns:
        The plan and its cost; ``cost == inf`` when proven unsolvable.

    Raises:
        ValueError: If ``time_limit`` is not positive or the backend is unknown.
        PlannerError: If the planner fails or exceeds ``time_limit``.
    """
    resolved = _validate(time_limit, backend)

    def solve() -> tuple[float, tuple[str, ...]]:
        if resolved == "fd":
            start = time.perf_counter()
            sas_text = _translated(domain_text, problem_text, time_limit)
            return _search(sas_text, time_limit - (time.perf_counter() - start), search)
        with tempfile.TemporaryDirectory(prefix="gdgr-plan-") as tmp:
            work = Path(tmp)
            (work / "domain.pddl").write_text(domain_text)
            (work / "problem.pddl").write_text(problem_text)
            if resolved == "fd-driver":
                return _run_fd_driver(work, time_limit, search)
            return _run_pyperplan(work, time_limit)

    key = (_digest(domain_text), _digest(problem_text), search, resolved)
    return _cached(key, solve, resolved)


def translate(domain_text: str, problem_text: str, *, time_limit: float = 10.0) -> str:
    """Fast Downward's SAS+ translation of a PDDL task (cached within the process).

    For :func:`gdgr_bench.baselines.sas.compile_observations_sas`: a goal's task
    is translated once, then compiled and searched (:func:`plan_sas`) per call.
    :func:`plan` does not fill this cache (the compiled PDDL tasks it gets would
    only take memory).

    Raises:
        ValueError: If ``time_limit`` is not positive.
        PlannerError: If Fast Downward is absent, or the translator fails or
            exceeds ``time_limit``.
    """
    _validate(time_limit, "fd")
    key = (_digest(domain_text), _digest(problem_text))
    sas_text = _TRANSLATIONS.get(key)
    if sas_text is None:
        sas_text = _translated(domain_text, problem_text, time_limit)
        _TRANSLATIONS[key] = sas_text
    return sas_text


def _translated(domain_text: str, problem_text: str, time_limit: float) -> str:
    """The translator's SAS+ text of a PDDL task, run in this process."""
    with tempfile.TemporaryDirectory(prefix="gdgr-plan-") as tmp:
        work = Path(tmp)
        (work / "domain.pddl").write_text(domain_text)
        (work / "problem.pddl").write_text(problem_text)
        _translate_inprocess(work, time_limit)
        return (work / "output.sas").read_text()


def plan_sas(
    sas_text: str, *, time_limit: float = 10.0, search: str = DEFAULT_SEARCH
) -> PlanResult:
    """Solve a translated SAS+ task optimally with Fast Downward's search (cached).

    Args:
        sas_text: The task in the translator's output format.
        time_limit: Wall seconds for the search.
        search: Fast Downward search configuration.

    Returns:
        The plan and its cost, as :func:`plan` gives them.

    Raises:
        ValueError: If ``time_limit`` is not positive.
        PlannerError: If Fast Downward is absent, or the search fails or
            exceeds ``time_limit``.
    """
    _validate(time_limit, "fd")
    key = ("sas", _digest(sas_text), search, "fd")
    return _cached(key, lambda: _search(sas_text, time_limit, search), "fd")


# ------------------------------------------------------------------ plan files
def _read_plan(path: Path) -> tuple[float, tuple[str, ...]]:
    if not path.exists():
        raise PlannerError(f"planner reported success but wrote no plan file {path.name}")
    steps: list[str] = []
    cost: float | None = None
    for line in path.read_text().splitlines():
        line = line.strip()
        if line.startswith(";"):
            match = _COST_RE.match(line)
            if match:
                cost = float(match.group(1))
        elif line:
            steps.append(" ".join(line.lower().split()))
    return (float(len(steps)) if cost is None else cost), tuple(steps)


def _tail(text: str, limit: int = 1500) -> str:
    text = text.strip()
    return text if len(text) <= limit else "..." + text[-limit:]


def _fail(code: int, output: str) -> PlannerError:
    meaning = _EXIT_MEANING.get(code, "unexpected exit code")
    return PlannerError(f"Fast Downward exit code {code} ({meaning}): {_tail(output)}")


# ---------------------------------------------------------- Fast Downward (fast)
def _translator_main():  # noqa: ANN202 - returns Fast Downward's modules
    root = fast_downward_root()
    if root is None:
        raise PlannerError("Fast Downward not found (package up-fast-downward)")
    bin_dir = str(root / "builds" / "release" / "bin")
    if bin_dir not in sys.path:
        # The translator imports itself as ``fast_downward.translate``.
        sys.path.append(bin_dir)
    from fast_downward.translate import main as fd_main  # type: ignore[import-not-found]
    from fast_downward.translate import options as fd_options  # type: ignore[import-not-found]
    from fast_downward.translate import pddl_parser  # type: ignore[import-not-found]

    return fd_main, fd_options, pddl_parser


#: The longest time limit a call takes (a day), and so the longest a timer is armed for.
MAX_TIME_LIMIT = 86_400.0


class _TranslatorTimeout(BaseException):
    """Raised into the in-process translator when its time limit passes.

    A ``BaseException``: an ``except Exception`` inside the translator must not
    take it for one of its own errors and go on.
    """


@contextlib.contextmanager
def _interrupt_after(seconds: float) -> Iterator[bool]:
    """Raise :class:`_TranslatorTimeout` in this thread once ``seconds`` have passed.

    By ``SIGALRM`` (a real-time interval timer), so only in the main thread of
    a process whose ``SIGALRM`` nobody else handles; elsewhere nothing is
    armed, and the context yields ``False``: the caller checks the time
    after the fact.
    """
    usable = (
        hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGALRM) in (signal.SIG_DFL, signal.SIG_IGN, None)
        and 0 < seconds <= MAX_TIME_LIMIT  # setitimer refuses inf and ~1e10 s
    )
    if not usable:
        yield False
        return

    def expire(signum: int, frame: object) -> None:
        raise _TranslatorTimeout

    previous = signal.getsignal(signal.SIGALRM)
    try:
        signal.signal(signal.SIGALRM, expire)
        signal.setitimer(signal.ITIMER_REAL, seconds)
        yield True
    finally:
        try:
            signal.setitimer(signal.ITIMER_REAL, 0)
        finally:  # restored even if the timer fired in the line above
            signal.signal(signal.SIGALRM, previous)


def _translate_inprocess(work: Path, time_limit: float) -> float:
    """Translate ``work/domain.pddl`` + ``problem.pddl`` to ``work/output.sas``; its seconds.

    The translator is Fast Downward's own Python, run in this process (no
    interpreter start-up a call). A timer interrupts it at ``time_limit``
    where one can be armed (:func:`_interrupt_after`); elsewhere the limit
    is checked once it returns.
    """
    fd_main, fd_options, pddl_parser = _translator_main()
    start = time.perf_counter()
    log = io.StringIO()
    try:
        # The timer inside: it is disarmed before stdout is given back.
        with contextlib.redirect_stdout(log), _interrupt_after(time_limit):
            fd_options.set_options(
                [
                    str(work / "domain.pddl"),
                    str(work / "problem.pddl"),
                    "--sas-file",
                    str(work / "output.sas"),
                ]
            )
            fd_main.main()
    except _TranslatorTimeout:
        raise PlannerError(
            f"Fast Downward translator exceeded the time limit of {time_limit} s (interrupted)"
        ) from None
    except pddl_parser.ParseError as exc:
        raise PlannerError(f"Fast Downward translator input error: {exc}") from None
    except (Exception, SystemExit) as exc:  # the translator may sys.exit or assert
        raise PlannerError(
            f"Fast Downward translator failed: {type(exc).__name__}: {exc}\n{_tail(log.getvalue())}"
        ) from None
    elapsed = time.perf_counter() - start
    if elapsed > time_limit:  # where no timer could be armed
        raise PlannerError(
            f"Fast Downward translator exceeded the time limit of {time_limit} s ({elapsed:.2f} s)"
        )
    return elapsed


def _search(sas_text: str, time_limit: float, search: str) -> tuple[float, tuple[str, ...]]:
    """Run Fast Downward's search binary on a SAS+ task, in a temporary directory."""
    root = fast_downward_root()
    if root is None:
        raise PlannerError("Fast Downward not found (package up-fast-downward)")
    binary = root / "builds" / "release" / "bin" / "downward"
    with tempfile.TemporaryDirectory(prefix="gdgr-plan-") as tmp:
        work = Path(tmp)
        plan_file = work / "sas_plan"
        try:
            proc = subprocess.run(
                [str(binary), "--search", search, "--internal-plan-file", str(plan_file)],
                input=sas_text,
                capture_output=True,
                text=True,
                timeout=max(time_limit, 0.05),
                check=False,
                cwd=work,
            )
        except subprocess.TimeoutExpired:
            raise PlannerError(
                f"Fast Downward search exceeded the time limit of {time_limit} s"
            ) from None
        if proc.returncode == 0:
            return _read_plan(plan_file)
    if proc.returncode in _UNSOLVABLE_CODES:
        return math.inf, ()
    raise _fail(proc.returncode, proc.stdout + proc.stderr)


# -------------------------------------------------------- Fast Downward (driver)
def _run_fd_driver(work: Path, time_limit: float, search: str) -> tuple[float, tuple[str, ...]]:
    root = fast_downward_root()
    if root is None:
        raise PlannerError("Fast Downward not found (package up-fast-downward)")
    # The limit is the wall clock of the whole call, kept here: the driver's own
    # --overall-time-limit takes whole seconds of CPU and leaves the translator
    # what its start-up has not spent (0 s of a 1 s limit, a kill it reports as
    # exit code 232). It is kept as a backstop, twice the limit and a few
    # seconds more: the driver runs in a session of its own, which the worker's
    # process group does not hold, so a worker killed at once (SIGKILL) would
    # leave it running without one.
    backstop = math.ceil(2 * time_limit) + 5
    cmd = [
        sys.executable,
        str(root / "fast-downward.py"),
        "--overall-time-limit",
        f"{backstop}s",
        "--plan-file",
        str(work / "sas_plan"),
        str(work / "domain.pddl"),
        str(work / "problem.pddl"),
        "--search",
        search,
    ]
    # A session of its own, so that a time-out kills the translator and the search
    # the driver started too, not the driver alone.
    with subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=work,
        env={**os.environ, "PYTHONHASHSEED": "0"},
        start_new_session=True,
    ) as driver:
        try:
            stdout, stderr = driver.communicate(timeout=time_limit)
        except subprocess.TimeoutExpired:
            _kill_session(driver)
            raise PlannerError(
                f"Fast Downward driver exceeded the time limit of {time_limit} s"
            ) from None
        except BaseException:  # Ctrl-C, a terminated run: the session goes too
            _kill_session(driver)
            raise
    proc = subprocess.CompletedProcess(cmd, driver.returncode, stdout, stderr)
    if proc.returncode == 0:
        return _read_plan(work / "sas_plan")
    if proc.returncode in _UNSOLVABLE_CODES:
        return math.inf, ()
    raise _fail(proc.returncode, proc.stdout + proc.stderr)


def _kill_session(driver: subprocess.Popen[str]) -> None:
    """SIGKILL the driver's session (the translator and search it started) and reap it."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(driver.pid, signal.SIGKILL)
    driver.communicate()


# -------------------------------------------------------------------- pyperplan
def _run_pyperplan(work: Path, time_limit: float) -> tuple[float, tuple[str, ...]]:
    try:
        from pyperplan.planner import SEARCHES, search_plan
    except ImportError as exc:
        raise PlannerError(f"pyperplan is not installed: {exc}") from None
    start = time.perf_counter()
    try:
        solution = search_plan(
            str(work / "domain.pddl"), str(work / "problem.pddl"), SEARCHES["bfs"], None
        )
    except Exception as exc:  # pyperplan raises bare errors on unsupported PDDL
        raise PlannerError(
            f"pyperplan failed (it supports plain STRIPS only): {type(exc).__name__}: {exc}"
        ) from None
    if time.perf_counter() - start > time_limit:
        raise PlannerError(f"pyperplan exceeded the time limit of {time_limit} s")
    if solution is None:
        return math.inf, ()
    steps = tuple(" ".join(op.name.lower().split()) for op in solution)
    return float(len(steps)), steps
