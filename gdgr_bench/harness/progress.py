"""The progress bar of long runs: problems done of all, time elapsed and left."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.progress import Progress


def problem_bar() -> Progress:
    """A rich bar (not started) that counts problems, as ``run`` and ``verify`` show it.

    After the times comes the task's ``status`` field, if any: where a long
    phase is (:func:`gdgr_bench.status.report_status`), last so that a long
    line is cut rather than the bar squeezed.
    """
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        ProgressColumn,
        Task,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.text import Text

    class StatusColumn(ProgressColumn):
        def render(self, task: Task) -> Text:
            return Text(str(task.fields.get("status", "")), overflow="ellipsis", no_wrap=True)

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(bar_width=20),  # leaves the status room on an 80-column terminal
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        StatusColumn(),
        transient=False,
    )
