"""Say where a long phase is, in the harness's progress bar.

A recognizer's adaptation can run for an hour (GC-AURA's PointMaze training:
up to 2048 TRPO iterations), during which the harness's bar only says which
phase is running. :func:`report_status` puts a short line below it::

    seed 0 problem 0: adapt_domain ━━━━━━━━━━━━━━━━━━━━ 0/40 0:12:31 -:--:--
      it 340/2048 success 0.45 gc-aura pointmaze

Any recognizer may call it, the shipped ones from their training loops.
Outside a harness run it does nothing, so calling it costs nothing to a
recognizer used on its own.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

__all__ = ["report_status", "status_sink"]

_SINK: ContextVar[Callable[[str], None] | None] = ContextVar("gdgr_bench_status", default=None)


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
