"""The gdgr_bench leaderboard: validated result submissions, verification and the built table.

>>> from gdgr_bench.leaderboard import Store, build, find_root
>>> store = Store(find_root())              # the repository's leaderboard/
>>> store.submit("my-results.json")         # raises SubmissionError with field paths
>>> build(store)                            # LEADERBOARD.md + site/index.html

Modules: :mod:`~.checks` (what a submission must pass, on top of the
harness's ``validate_results``), :mod:`~.store` (the directory, atomic
writes, duplicates), :mod:`~.scoring` (scores from the records),
:mod:`~.render` (Markdown, HTML, SVG), :mod:`~.builder`, :mod:`~.verify`,
:mod:`~.cli` (``gdgr-bench leaderboard ...``).
"""

from __future__ import annotations

from typing import Any

from gdgr_bench.leaderboard.checks import (
    MAX_BYTES,
    SubmissionError,
    check_document,
    content_hash,
    parse_submission,
)
from gdgr_bench.leaderboard.store import Store, Submission, atomic_write, find_root

__all__ = [
    "MAX_BYTES",
    "Store",
    "Submission",
    "SubmissionError",
    "atomic_write",
    "build",
    "check_document",
    "content_hash",
    "find_root",
    "parse_submission",
    "verify_submission",
]


def __getattr__(name: str) -> Any:
    # build and verify pull in numpy, the harness and the recognizers: load on use.
    if name == "build":
        from gdgr_bench.leaderboard.builder import build

        return build
    if name == "verify_submission":
        from gdgr_bench.leaderboard.verify import verify_submission

        return verify_submission
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
