"""Say where a long phase is, in the harness's progress bar.

A recognizer's adaptation can run for an hour (GC-AURA's PointMaze training:
up to 2048 TRPO iterations), during which the harness's bar only says which
phase is running. :func:`report_status` puts a short line below it::

    seed 0 problem 0: adapt_domain ━━━━━━━━━━━━━━━━━━━━ 0/40 0:12:31 -:--:--
      it 340/2048 success 0.45 gc-aura pointmaze

Any recognizer may call it, the shipped ones from their training loops.
Outside a harness run it does nothing, so calling it costs nothing to a
recognizer used on its own.

:func:`current_problem` says which run, seed and problem the harness is in
(``None`` outside a run). The shipped recognizers stamp the memories they
train with it, so that a run resumed after a kill bills the memories its
killed problem had already saved (see
:meth:`~gdgr_bench.baselines.deep_common.MemoryFiles.find`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

__all__ = ["ProblemStamp", "current_problem", "problem_context", "report_status", "status_sink"]

_SINK: ContextVar[Callable[[str], None] | None] = ContextVar("gdgr_bench_status", default=None)


@dataclass(frozen=True)
class ProblemStamp:
    """Where in a harness run a phase runs.

    Attributes:
        run: A digest of the run's key (suite, split, seeds, recognizer and
            config): the same for a run and its resumes, other for another run.
        seed: The seed whose sequence the problem is of.
        index: The problem's index in that sequence.
        replay: Whether the problem is replayed to rebuild the recognizer's
            memory on a resume (its record, costs and all, is not kept). Not
            part of :meth:`as_dict`: a replay is the problem it replays.
    """

    run: str
    seed: int
    index: int
    replay: bool = False

    def as_dict(self) -> dict[str, str | int]:
        """JSON-able copy of where (as a memory's sidecar records it)."""
        return {"run": self.run, "seed": self.seed, "index": self.index}


_PROBLEM: ContextVar[ProblemStamp | None] = ContextVar("gdgr_bench_problem", default=None)


def current_problem() -> ProblemStamp | None:
    """The harness run, seed and problem now running (``None`` outside a run)."""
    return _PROBLEM.get()


@contextmanager
def problem_context(stamp: ProblemStamp) -> Iterator[None]:
    """Make ``stamp`` :func:`current_problem` inside the ``with`` block (the harness's use)."""
    token = _PROBLEM.set(stamp)
    try:
        yield
    finally:
        _PROBLEM.reset(token)


def report_status(text: str) -> None:
    """Show ``text`` beside the running phase (a no-op outside a harness run)."""
    sink = _SINK.get()
    if sink is not None:
        sink(str(text))


@contextmanager
def status_sink(sink: Callable[[str], None]) -> Iterator[None]:
    """Route :func:`report_status` to ``sink`` inside the ``with`` block (the harness's use)."""
    token = _SINK.set(sink)
    try:
        yield
    finally:
        _SINK.reset(token)
