"""The per-seed evaluation loop: AURA's phases on one GDGR sequence.

:class:`SeedRunner` is the only code that calls a recognizer. It runs in the
parent process (``workers=1`` without a time-out) or in a child process (see
:mod:`gdgr_bench.harness.evaluate`), and reports through an ``emit`` callback
whose messages are plain tuples of JSON-able values:

* ``("start", seed, index, replay, stub)``: a problem begins (timer for
  time-outs; ``stub`` is the harness-side part of its record);
* ``("phase", seed, index, phase)``: a phase begins (progress display);
* ``("record", seed, record)``: a problem is finished (journaled);
* ``("state", seed, index, payload)``: recognizer state after a problem;
* ``("status", seed, text)``: what a long phase is at, from
  :func:`~gdgr_bench.status.report_status` (progress display; sent by
  :mod:`~gdgr_bench.harness.evaluate`'s task runner, at most twice a second).

The true goal (:class:`~gdgr_bench.core.ProblemKey`) is read only to fill the
record, after the recognizer has produced its posteriors, and is never handed
to it.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from gdgr_bench.core import Budget, GRProblem, ProblemKey, ProblemOutcome, validate_posterior
from gdgr_bench.domains.base import process_env_steps
from gdgr_bench.harness.aggregates import PHASES
from gdgr_bench.status import ProblemStamp, problem_context
from gdgr_bench.suites.base import GDGRSequence, ProblemSpec

try:
    import resource
except ImportError:  # Windows: no child accounting
    resource = None  # type: ignore[assignment]


__all__ = [
    "SeedRunner",
    "Emit",
    "failed_record",
    "from_jsonable",
    "problem_stub",
    "tie_break",
    "to_jsonable",
]


def _cpu_seconds() -> float:
    """CPU seconds of this process plus those of its children that have exited.

    A planner run as a subprocess (R&G's Fast Downward) is then part of the
    phase's ``cpu_s``; a child still running when the phase ends is not.
    """
    cpu = time.process_time()
    if resource is not None:
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu += usage.ru_utime + usage.ru_stime
    return cpu


Emit = Callable[[tuple[Any, ...]], None]

_MASK = (1 << 64) - 1


def top_goals(posterior: Sequence[float]) -> list[int]:
    """The goals a posterior ranks first, ties included.

    Their count is the *spread* planning-based GR reports beside accuracy
    (Ramirez & Geffner): a recognizer that returns a set of goals, rather
    than one, is scored by whether the true goal is in it and by its size.
    The guess is one of them (:func:`pick_guess`).
    """
    # plain Python on the short list is faster than numpy calls here
    best = max(posterior)
    return [i for i, p in enumerate(posterior) if p == best]


def pick_guess(posterior: Sequence[float], seed: int, index: int, step: int) -> int:
    """The guess of a posterior: its most probable goal, a tie broken by :func:`tie_break`."""
    ties = top_goals(posterior)
    return ties[0] if len(ties) == 1 else ties[tie_break(len(ties), seed, index, step)]


def tie_break(num_ties: int, seed: int, index: int, step: int) -> int:
    """A deterministic pseudo-random pick in ``range(num_ties)`` (splitmix64).

    Ties in a posterior (every step of ``uniform``) are broken by a hash of
    ``(seed, problem index, observation index)`` instead of "first max", so a
    floor is not flattered or punished by the order of the candidate goals.
    """
    z = (seed * 0x9E3779B97F4A7C15 + index * 0xBF58476D1CE4E5B9 + step * 0x94D049BB133111EB) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return (z ^ (z >> 31)) % num_ties


def to_jsonable(obj: Any) -> Any:
    """Encode a recognizer state (dicts, lists, tuples, numbers, strings, numpy) as JSON data.

    NumPy arrays and scalars keep their dtype and tuples stay tuples
    (:func:`from_jsonable` restores them): a float32 that came back as a
    Python float would compute otherwise after a resume.

    Raises:
        ValueError: For anything else (the state is then not journaled).
    """
    # NumPy first: np.float64 is a float, and would come back a plain one
    if isinstance(obj, np.generic):
        return {"__npscalar__": obj.item(), "dtype": str(obj.dtype)}
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    if isinstance(obj, np.ndarray):
        return {"__ndarray__": obj.tolist(), "dtype": str(obj.dtype), "shape": list(obj.shape)}
    if isinstance(obj, tuple):
        return {"__tuple__": [to_jsonable(x) for x in obj]}
    if isinstance(obj, list):
        return [to_jsonable(x) for x in obj]
    if isinstance(obj, dict):
        out = {}
        for key, value in obj.items():
            if not isinstance(key, str):
                raise ValueError(f"state dict key {key!r} is not a string")
            out[key] = to_jsonable(value)
        return out
    raise ValueError(f"state holds a {type(obj).__name__}, which is not JSON/numpy-safe")


def from_jsonable(obj: Any) -> Any:
    """Inverse of :func:`to_jsonable`."""
    if isinstance(obj, dict):
        if "__ndarray__" in obj:
            return np.asarray(obj["__ndarray__"], dtype=obj["dtype"]).reshape(obj["shape"])
        if "__npscalar__" in obj:
            return np.dtype(obj["dtype"]).type(obj["__npscalar__"])
        if "__tuple__" in obj:
            return tuple(from_jsonable(x) for x in obj["__tuple__"])
        return {k: from_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [from_jsonable(x) for x in obj]
    return obj


def same_state(a: Any, b: Any) -> bool:
    """Whether two states are equal in value and in type, all the way down.

    A state that a JSON round trip does not give back so (a subclass, an
    object array, a float key) is not journaled: the resume replays instead.
    """
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, np.generic):
        return a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if isinstance(a, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(same_state(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same_state(a[k], b[k]) for k in a)
    return bool(a == b)


class _PhaseError(Exception):
    """A recognizer phase failed; carries the record's failure fields."""

    def __init__(self, phase: str, kind: str, message: str) -> None:
        super().__init__(message)
        self.phase = phase
        self.kind = kind
        self.message = message


_SHA256 = re.compile(r"[0-9a-f]{64}")


def _artifact_count(recognizer: Any) -> int | None:
    """How many entries the optional ``artifacts`` holds: ``None`` without one, 0 if unreadable.

    Not ``hasattr``: a property that raises something else than AttributeError
    would escape it and stop the run, where it must fail one problem.
    """
    try:
        value = recognizer.artifacts
    except AttributeError:
        return None
    except Exception:  # noqa: BLE001 - a broken attribute is reported by _new_artifacts
        return 0
    try:
        return len(value)
    except Exception:  # noqa: BLE001 - likewise
        return 0


def _new_artifacts(recognizer: Any, before: int) -> tuple[list[dict[str, str]], str | None]:
    """The ``artifacts`` entries added since ``before``, and what is wrong with them, if anything.

    ``artifacts`` (optional) lists every stored file the recognizer has read,
    in order, as ``{"name": str, "sha256": hex digest}``: the weights a result
    rests on, named in its record so that a rerun with other files says so.
    """
    try:
        value = recognizer.artifacts
        if isinstance(value, str | bytes) or not isinstance(value, Sequence):
            return [], f"artifacts must be a sequence of dicts, got {type(value).__name__}"
        entries = list(value)[before:]
    except Exception as exc:  # noqa: BLE001 - a recognizer error is a failure record
        return [], f"reading artifacts failed: {_describe(exc)}"
    checked: list[dict[str, str]] = []
    for i, entry in enumerate(entries, start=before):
        name = entry.get("name") if isinstance(entry, Mapping) else None
        digest = entry.get("sha256") if isinstance(entry, Mapping) else None
        if not (isinstance(name, str) and name and isinstance(digest, str)):
            return checked, f"artifacts[{i}] must be {{'name': str, 'sha256': str}}, got {entry!r}"
        if not _SHA256.fullmatch(digest):
            return checked, f"artifacts[{i}]['sha256'] is not 64 lowercase hex digits: {digest!r}"
        checked.append({"name": name, "sha256": digest})
    return checked, None


def _describe(exc: BaseException) -> str:
    """``"Type: message (at file:line)"`` for the innermost frame."""
    tb = exc.__traceback__
    where = ""
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    if tb is not None:
        where = f" (at {tb.tb_frame.f_code.co_filename}:{tb.tb_lineno})"
    return f"{type(exc).__name__}: {exc}{where}"


class SeedRunner:
    """Runs one recognizer instance through one seeded GDGR sequence.

    Args:
        recognizer: A fresh recognizer instance.
        sequence: The seed's GDGR sequence.
        emit: Message sink (see the module docstring).
        run: The run's digest (:func:`~gdgr_bench.harness.results.run_digest`):
            each problem's phases then run under its
            :func:`~gdgr_bench.status.current_problem` stamp.
    """

    def __init__(
        self, recognizer: Any, sequence: GDGRSequence, emit: Emit, run: str | None = None
    ) -> None:
        self.recognizer = recognizer
        self.run = run
        self.sequence = sequence
        self.seed = sequence.seed
        self.emit = emit
        self.privileged = bool(getattr(recognizer, "privileged", False))
        self.initialized = False
        self.prev_domain_id: str | None = None
        self.prev_goals: tuple[str, ...] | None = None
        self.can_save_state = callable(getattr(recognizer, "get_state", None)) and callable(
            getattr(recognizer, "set_state", None)
        )

    # ------------------------------------------------------------- bookkeeping
    def markers(self) -> dict[str, Any]:
        """The harness-side memory that decides which phases run next."""
        return {
            "initialized": self.initialized,
            "prev_domain_id": self.prev_domain_id,
            "prev_goals": None if self.prev_goals is None else list(self.prev_goals),
        }

    def restore(self, payload: dict[str, Any]) -> None:
        """Restore recognizer state and markers saved by :meth:`save_state`."""
        self.recognizer.set_state(from_jsonable(payload["state"]))
        markers = payload["markers"]
        self.initialized = bool(markers["initialized"])
        self.prev_domain_id = markers["prev_domain_id"]
        goals = markers["prev_goals"]
        self.prev_goals = None if goals is None else tuple(goals)

    def save_state(self) -> dict[str, Any] | None:
        """JSON payload of the recognizer's ``get_state()`` plus markers, or ``None``."""
        if not self.can_save_state:
            return None
        try:
            state = self.recognizer.get_state()
            payload = {"state": to_jsonable(state), "markers": self.markers()}
            text = json.dumps(payload, allow_nan=False)  # as the journal writes it: no inf, no NaN
            if not same_state(from_jsonable(json.loads(text)["state"]), state):
                return None  # it would not come back as it was: replay instead
        except Exception:  # noqa: BLE001 - an unsavable state falls back to replay
            return None
        return payload

    def _env_steps(self) -> int:
        # Process-wide, not summed over the sequence's domains: steps in a
        # domain the recognizer built itself are the phase's cost too.
        return process_env_steps()

    def _grad_updates(self) -> int | None:
        """The recognizer's ``grad_updates`` count, or ``None`` (none, or one that raised).

        Read in each phase's ``finally``: a property that raised there would
        end the run, not fail a problem.
        """
        try:
            value = getattr(self.recognizer, "grad_updates", None)
        except Exception:  # noqa: BLE001 - an optional attribute: not counted
            return None
        return int(value) if isinstance(value, int | np.integer) else None

    def _phase(self, index: int, name: str, call: Callable[[], Any], costs: dict[str, Any]) -> None:
        self.emit(("phase", self.seed, index, name))
        steps0, grads0 = self._env_steps(), self._grad_updates()
        wall0, cpu0 = time.perf_counter(), _cpu_seconds()
        try:
            call()
        # SystemExit too: a recognizer's sys.exit() fails its problem, not the run.
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - a failure record
            raise _PhaseError(name, "exception", _describe(exc)) from exc
        finally:
            grads1 = self._grad_updates()
            costs[name] = {
                "wall_s": time.perf_counter() - wall0,
                "cpu_s": _cpu_seconds() - cpu0,
                "env_steps": self._env_steps() - steps0,
                "grad_updates": None if grads1 is None or grads0 is None else grads1 - grads0,
            }
            # To the parent as each phase ends: a problem killed later keeps them.
            self.emit(("cost", self.seed, index, name, costs[name]))

    # ------------------------------------------------------------------ running
    def run_problem(
        self, problem: GRProblem, key: ProblemKey, spec: ProblemSpec, replay: bool = False
    ) -> dict[str, Any]:
        """Run every phase of one problem and return its record.

        ``replay=True`` (resume without saved state) runs the same calls to
        rebuild the recognizer's memory; the record is then not emitted.
        """
        if self.run is None:
            return self._run_problem(problem, key, spec, replay)
        with problem_context(ProblemStamp(self.run, self.seed, problem.index, replay)):
            return self._run_problem(problem, key, spec, replay)

    def _run_problem(
        self, problem: GRProblem, key: ProblemKey, spec: ProblemSpec, replay: bool
    ) -> dict[str, Any]:
        rec = self.recognizer
        index = problem.index
        stub = problem_stub(self.seed, problem, key, spec)
        self.emit(("start", self.seed, index, replay, stub))
        costs: dict[str, Any] = {}
        guesses: list[int] = []
        posteriors: list[list[float]] = []
        latencies: list[float] = []
        failure: dict[str, str] | None = None
        artifacts_before = _artifact_count(rec)
        try:
            if not self.initialized:
                init = getattr(rec, "init_memory", None)
                if callable(init):
                    self._phase(
                        index,
                        "init_memory",
                        lambda: init(self.sequence.prior_domains, Budget()),
                        costs,
                    )
                self.initialized = True
            if self.privileged:
                # privileged ceilings (oracle) read the problem's noise level;
                # the GRProblem holds no true goal, so nothing leaks
                bind = getattr(rec, "bind_problem", None)
                if callable(bind):
                    try:
                        bind(problem)
                    except (Exception, SystemExit) as exc:  # noqa: BLE001 - as in a phase
                        raise _PhaseError("bind_problem", "exception", _describe(exc)) from exc
            domain_id = problem.domain.domain_id
            domain_changed = domain_id != self.prev_domain_id
            if domain_changed:
                # Until it succeeds, the recognizer's domain is unknown: one that
                # failed half-way must adapt again, even to the domain it had.
                # Goal models belong to a domain: a new domain re-adapts the goals.
                self.prev_domain_id = self.prev_goals = None
                self._phase(
                    index, "adapt_domain", lambda: rec.adapt_domain(problem.domain, Budget()), costs
                )
                self.prev_domain_id = domain_id
            goal_names = problem.goal_names
            if goal_names != self.prev_goals:
                self.prev_goals = None
                self._phase(
                    index, "adapt_goals", lambda: rec.adapt_goals(problem.goals, Budget()), costs
                )
                self.prev_goals = goal_names
            # A lambda: a recognizer without the method fails its problem, not the run.
            self._phase(index, "reset_problem", lambda: rec.reset_problem(), costs)
            self._infer(problem, guesses, posteriors, latencies, costs)
            final = np.asarray(posteriors[-1], dtype=np.float64)
            outcome = ProblemOutcome(problem=problem, posterior=final, guess=guesses[-1])
            self._phase(index, "update_memory", lambda: rec.update_memory(outcome), costs)
        except _PhaseError as err:
            failure = {"phase": err.phase, "kind": err.kind, "message": err.message}
        artifacts: list[dict[str, str]] = []
        if artifacts_before is not None:
            artifacts, wrong = _new_artifacts(rec, artifacts_before)
            if wrong is not None and failure is None:
                failure = {"phase": "artifacts", "kind": "exception", "message": wrong}
        ok = failure is None
        record = {
            **stub,
            "status": "ok" if ok else "failed",
            "failure": failure,
            "guess": guesses[-1] if ok else None,
            "final_posterior": posteriors[-1] if ok else None,
            "guesses": guesses,
            "posteriors": posteriors,
            "latency_s": latencies,
            "phases": costs,
        }
        if artifacts_before is not None:
            # Only for recognizers that have the attribute: the records of the
            # others stay as they were, content hashes included.
            record["artifacts"] = artifacts
        if not replay:
            self.emit(("record", self.seed, record))
            if ok:
                payload = self.save_state()
                if payload is not None:
                    self.emit(("state", self.seed, index, payload))
        return record

    def _infer(
        self,
        problem: GRProblem,
        guesses: list[int],
        posteriors: list[list[float]],
        latencies: list[float],
        costs: dict[str, Any],
    ) -> None:
        """Posterior before the first and after every observation (timed per step)."""
        rec = self.recognizer
        index = problem.index
        num_goals = len(problem.goals)
        seed = self.seed
        self.emit(("phase", seed, index, "inference"))
        steps0, grads0 = self._env_steps(), self._grad_updates()
        wall0, cpu0 = time.perf_counter(), _cpu_seconds()
        perf = time.perf_counter
        j = 0
        try:
            try:
                raw = rec.posterior()  # the prior: not timed as an inference step
            except (Exception, SystemExit) as exc:  # noqa: BLE001 - as in a phase
                raise _PhaseError("inference", "exception", _describe(exc)) from exc
            self._take(raw, num_goals, index, 0, guesses, posteriors)
            for j, step in enumerate(problem.observations, start=1):
                try:
                    t0 = perf()
                    rec.observe(step)
                    raw = rec.posterior()
                    latencies.append(perf() - t0)
                except (Exception, SystemExit) as exc:  # noqa: BLE001 - as in a phase
                    raise _PhaseError(
                        "inference", "exception", f"at observation {j}: {_describe(exc)}"
                    ) from exc
                self._take(raw, num_goals, index, j, guesses, posteriors)
        finally:
            grads1 = self._grad_updates()
            costs["inference"] = {
                "wall_s": time.perf_counter() - wall0,
                "cpu_s": _cpu_seconds() - cpu0,
                "env_steps": self._env_steps() - steps0,
                "grad_updates": None if grads1 is None or grads0 is None else grads1 - grads0,
            }
            self.emit(("cost", seed, index, "inference", costs["inference"]))  # as _phase's

    def _take(
        self,
        raw: Any,
        num_goals: int,
        index: int,
        j: int,
        guesses: list[int],
        posteriors: list[list[float]],
    ) -> None:
        try:
            post = validate_posterior(raw, num_goals)
        except Exception as exc:  # noqa: BLE001 - an object whose __array__ raises, too
            where = "before the first observation" if j == 0 else f"after observation {j}"
            message = str(exc) if isinstance(exc, ValueError) else _describe(exc)
            raise _PhaseError("inference", "invalid_posterior", f"{where}: {message}") from None
        values = post.tolist()
        guesses.append(pick_guess(values, self.seed, index, j))
        posteriors.append(values)


def problem_stub(
    seed: int, problem: GRProblem, key: ProblemKey, spec: ProblemSpec
) -> dict[str, Any]:
    """The fields of a record known before the recognizer runs (harness-side)."""
    return {
        "seed": seed,
        "index": problem.index,
        "domain_id": problem.domain.domain_id,
        "tags": problem_tags(spec),
        "goals": list(problem.goal_names),
        "true_goal": key.true_goal.name,
        "true_index": key.true_index,
        "actor_success": bool(key.actor_success),
        "n_observations": len(problem.observations),
        "trajectory_length": problem.trajectory_length,
    }


def failed_record(
    stub: dict[str, Any],
    phase: str,
    kind: str,
    message: str,
    phases: dict[str, dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """A failure record for a problem whose process was killed or died.

    ``phases``: the costs known of it (see :func:`killed_phases`).
    """
    return {
        **stub,
        "status": "failed",
        "failure": {"phase": phase, "kind": kind, "message": message},
        "guess": None,
        "final_posterior": None,
        "guesses": [],
        "posteriors": [],
        "latency_s": [],
        "phases": dict(phases or {}),
    }


def killed_phases(
    finished: dict[str, dict[str, Any]], phase: str, seconds: float
) -> dict[str, dict[str, Any]]:
    """The costs of a problem whose process was killed in ``phase`` after ``seconds`` there.

    The phases that ended are as the process metered them; the one it was
    killed in has the wall seconds the parent saw, and no CPU seconds or env
    steps (metered in the process that is gone): a lower bound of its cost.
    """
    phases = dict(finished)
    if phase in PHASES and phase not in phases:
        phases[phase] = {
            "wall_s": max(float(seconds), 0.0),
            "cpu_s": 0.0,
            "env_steps": 0,
            "grad_updates": None,
        }
    return phases


def problem_tags(spec: ProblemSpec) -> dict[str, str]:
    """A record's tags: the spec's own, plus observability, noise, goal count, consecutive.

    From the spec alone (a problem takes those from it), so that validation
    can check a record's tags against the installed suite without a rollout.
    """
    tags = {str(k): str(v) for k, v in spec.tags.items()}
    tags["observability"] = f"{float(spec.observability):g}"
    tags["noise"] = f"{float(spec.noise):g}"
    tags["goal_count"] = str(len(spec.goals))
    tags["consecutive"] = str(bool(spec.consecutive)).lower()
    return tags
