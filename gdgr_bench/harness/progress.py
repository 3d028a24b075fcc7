"""The progress display of long runs: problems done of all, time elapsed and left.

On a terminal it is a rich bar. Where stderr is not one (``nohup ... > log``,
a batch job), rich draws its bar only once, at the end, so a run of hours
would leave its log empty until it finished; there :class:`LineProgress`
writes a plain line now and then instead.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterator
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rich.console import RenderableType
    from rich.progress import Progress

__all__ = ["CountingBar", "LineProgress", "problem_bar"]


def problem_bar(plain: bool | None = None) -> Progress | LineProgress:
    """A progress display (not started) that counts problems, as ``run`` and ``verify`` show it.

    Below the bar comes the task's ``status`` field, if any, on a line of its
    own: where a long phase is (:func:`gdgr_bench.status.report_status`).

    Args:
        plain: :class:`LineProgress` instead of a rich bar; ``None``: when
            stderr is not a terminal.
    """
    if plain is None:
        plain = not sys.stderr.isatty()
    if plain:
        return LineProgress()
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.text import Text

    class StatusProgress(Progress):
        """A rich bar with each task's status on a line of its own below it.

        Beside the bar a status had what the description and the times left
        of the line: about 14 characters on an 80-column terminal, where
        ``it 340/2048 success 0.45`` was cut to ``it 340/2048 s…``.
        """

        def get_renderables(self) -> Iterator[RenderableType]:
            for task in self.tasks:  # a table a task, so that its status follows its own row
                if not task.visible:
                    continue
                yield self.make_tasks_table([task])
                status = str(task.fields.get("status", ""))
                if status:
                    yield Text(f"  {status}", overflow="ellipsis", no_wrap=True)

    return StatusProgress(
        TextColumn("{task.description}"),
        BarColumn(bar_width=20),  # the description and the times fit 80 columns beside it
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        transient=False,
    )


class LineProgress:
    """Progress as plain lines for a log: the part of rich's ``Progress`` the harness uses.

    A line (elapsed time, problems done of all, description, status) is
    written when a problem is done, at most every ``every`` seconds, and at
    :meth:`stop`; a long phase's status changes alone write one at most every
    ``quiet`` seconds, so a training of hours leaves a line a minute, not one
    an iteration.

    Args:
        stream: Where the lines go (default: stderr).
        every: Least seconds between two lines when problems finish.
        quiet: Least seconds between two lines while none finishes.
    """

    def __init__(self, stream: IO[str] | None = None, every: float = 10.0, quiet: float = 60.0):
        self._stream = stream
        self._every = float(every)
        self._quiet = float(quiet)
        self._tasks: list[dict[str, Any]] = []
        self._start = time.monotonic()
        self._last = -math.inf
        self._closed = False  # its reader went away: it writes no more

    def add_task(self, description: str, total: float | None = None, completed: int = 0) -> int:
        """A counter of ``total`` problems, ``completed`` of them done already; its id."""
        self._tasks.append(
            {"description": description, "total": total, "completed": completed, "status": ""}
        )
        return len(self._tasks) - 1

    def start(self) -> None:
        """Start the clock."""
        self._start = time.monotonic()

    def stop(self) -> None:
        """Write every task's final line."""
        for task_id in range(len(self._tasks)):
            self._write(task_id)

    def update(
        self, task_id: int, *, description: str | None = None, status: str | None = None
    ) -> None:
        """Change the description or the status line; maybe write a line."""
        task = self._tasks[task_id]
        if description is not None:
            task["description"] = description
        if status is not None:
            task["status"] = status
        self._maybe_write(task_id, self._quiet)

    def advance(self, task_id: int, advance: float = 1) -> None:
        """Count ``advance`` more problems done; maybe write a line."""
        self._tasks[task_id]["completed"] += advance
        self._maybe_write(task_id, self._every)

    def _maybe_write(self, task_id: int, wait: float) -> None:
        if time.monotonic() - self._last >= wait:
            self._write(task_id)

    def _write(self, task_id: int) -> None:
        task = self._tasks[task_id]
        elapsed = int(time.monotonic() - self._start)
        clock = f"{elapsed // 3600}:{elapsed // 60 % 60:02d}:{elapsed % 60:02d}"
        total = "?" if task["total"] is None else f"{task['total']:g}"
        status = f" · {task['status']}" if task["status"] else ""
        line = f"[{clock}] {task['completed']:g}/{total} {task['description']}{status}"
        self._last = time.monotonic()
        if self._closed:
            return
        try:
            print(line, file=self._stream or sys.stderr, flush=True)
        except (BrokenPipeError, OSError):
            # The reader went away (``2>&1 | head -1``): a progress line is not
            # worth the run, whose results file is still to be written.
            self._closed = True


class CountingBar:
    """A :func:`problem_bar` of one count, as a context manager; without ``show``, silent.

    For work that is not a run's problems (the problems a verification
    replays, the files a leaderboard build checks and scores), so that the
    callers need not hold rich's task ids.
    """

    def __init__(self, show: bool, description: str, total: int) -> None:
        self._bar: Progress | LineProgress | None = None
        if show:
            self._bar = problem_bar()
            self._task: Any = self._bar.add_task(description, total=total)  # rich's TaskID or int

    def __enter__(self) -> CountingBar:
        if self._bar is not None:
            self._bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()

    def advance(self, done: int = 1) -> None:
        """Count ``done`` more."""
        if self._bar is not None:
            self._bar.advance(self._task, done)

    def status(self, text: str) -> None:
        """Show where a long step is (a training's iteration)."""
        if self._bar is not None:
            self._bar.update(self._task, status=text)
