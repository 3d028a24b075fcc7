"""``build``: submissions in, ``LEADERBOARD.md`` and ``site/index.html`` out."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gdgr_bench.leaderboard.render import render_html, render_markdown
from gdgr_bench.leaderboard.scoring import SuiteBoard, build_boards, score_submission
from gdgr_bench.leaderboard.store import Store, SubmissionError, atomic_write

__all__ = ["BuildResult", "build", "render", "work_steps"]


@dataclass(frozen=True)
class BuildResult:
    """What a build produced.

    Attributes:
        boards: One board per suite (id, hash).
        markdown: Text of ``LEADERBOARD.md``.
        html: Text of ``site/index.html``.
        rejected: One message per stored file that failed its checks (left out).
        written: Files written (empty for ``check`` builds or when unchanged).
        stale: Output files whose content differs from this build.
    """

    boards: list[SuiteBoard]
    markdown: str
    html: str
    rejected: list[str]
    written: list[Path]
    stale: list[Path]


def render(
    store: Store, advance: Callable[[int], None] | None = None
) -> tuple[list[SuiteBoard], str, str, list[str]]:
    """Score every valid stored submission and render both outputs (writes nothing).

    ``advance`` counts the work for a progress bar, two steps a stored file
    (:func:`work_steps`): checked, then scored (an invalid file's second step
    is counted when it is left out).
    """
    count = advance or (lambda _: None)
    submissions, bad = store.load_all(count)
    count(len(bad))
    rows = []
    for s in submissions:
        try:
            report = store.verification(s)
        except SubmissionError as exc:  # the row stands, self-reported; the report is refused
            bad.append(exc)
            report = None
        rows.append(score_submission(s.name, s.doc, s.content_hash, report))
        count(1)
    boards = build_boards(rows)
    rejected = [str(e) for e in bad]
    return boards, render_markdown(boards), render_html(boards, rejected), rejected


def work_steps(store: Store) -> int:
    """How many steps :func:`build` counts to its ``advance``: two a stored file."""
    return 2 * len(store.submission_paths())


def build(
    store: Store, check: bool = False, advance: Callable[[int], None] | None = None
) -> BuildResult:
    """Rebuild the leaderboard outputs from the submissions.

    Args:
        store: The leaderboard root.
        check: Only compare with the files on disk (for CI): write nothing.
        advance: Called as the files are checked and scored (:func:`render`).

    Returns:
        The :class:`BuildResult`; ``stale`` lists outputs that differ.
    """
    boards, markdown, page, rejected = render(store, advance)
    outputs = {
        store.root / "LEADERBOARD.md": markdown,
        store.root / "site" / "index.html": page,
    }
    stale = [
        p for p, text in outputs.items() if not p.is_file() or p.read_text(encoding="utf-8") != text
    ]
    written: list[Path] = []
    if not check:
        for path in stale:
            atomic_write(path, text_bytes(outputs[path]))
            written.append(path)
    return BuildResult(boards, markdown, page, rejected, written, stale)


def text_bytes(text: str) -> bytes:
    """UTF-8 bytes of ``text``."""
    return text.encode("utf-8")
