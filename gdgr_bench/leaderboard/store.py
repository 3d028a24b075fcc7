"""The leaderboard directory: submissions, verification records, built output.

Layout of a leaderboard root (``leaderboard/`` in the repository)::

    submissions/<suite>__<recognizer>__<hash12>.json   results files, verbatim
    verifications/<same stem>.json                     written by ``verify --record``
    LEADERBOARD.md, site/index.html                    written by ``build``

Every write goes to a temporary file in the target directory first and is
then linked or renamed into place, so a crash or a rejected file never leaves
a half-written or replaced submission behind.
"""

from __future__ import annotations

import datetime as _dt
import json
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gdgr_bench.files import atomic_write
from gdgr_bench.leaderboard.checks import (
    MAX_BYTES,
    SubmissionError,
    check_document,
    content_hash,
    parse_submission,
)

__all__ = [
    "Store",
    "Submission",
    "atomic_write",
    "find_root",
    "read_submission",
]


def find_root(start: Path | None = None) -> Path:
    """Find the repository's ``leaderboard/`` directory from ``start`` (default: cwd) upward.

    Raises:
        ValueError: If no parent holds both ``leaderboard/`` and ``pyproject.toml``.
    """
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / "leaderboard").is_dir() and (folder / "pyproject.toml").is_file():
            return folder / "leaderboard"
    raise ValueError(
        f"no leaderboard/ directory found above {here}; run inside the gdgr_bench "
        "repository or pass --root"
    )


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", text).strip("-").lower() or "x"


@dataclass(frozen=True)
class Submission:
    """One accepted results file.

    Attributes:
        name: Stable file stem, ``<suite>__<recognizer>__<hash12>``.
        path: Where it lives.
        doc: The parsed results document.
        content_hash: SHA-256 of its canonical JSON.
        stored: Whether it lives in the store's ``submissions/``.
        replaced: The stored file of the same row that its submission removed.
    """

    name: str
    path: Path
    doc: dict[str, Any]
    content_hash: str
    stored: bool = True
    replaced: Path | None = None


def read_submission(path: Path) -> tuple[bytes, dict[str, Any]]:
    """Read and strictly parse a results file, refusing oversized files before reading them.

    Raises:
        SubmissionError: If the file is missing, too large or not strict JSON.
    """
    source = str(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise SubmissionError(source, [f"(root): cannot read file: {exc.strerror}"]) from None
    if size > MAX_BYTES:
        raise SubmissionError(
            source, [f"(root): file is {size} bytes, over the {MAX_BYTES}-byte limit"]
        )
    try:
        raw = path.read_bytes()
    except OSError as exc:  # a folder, no permission: stat() passed them
        raise SubmissionError(source, [f"(root): cannot read file: {exc.strerror}"]) from None
    return raw, parse_submission(raw, source)


def stable_name(doc: dict[str, Any], digest: str) -> str:
    """File stem for an accepted document: ``<suite>__<recognizer>__<hash12>``."""
    return f"{_slug(doc['suite']['id'])}__{_slug(doc['recognizer']['name'])}__{digest[:12]}"


def _row_key(doc: dict[str, Any]) -> tuple[Any, ...] | None:
    """What makes one row of the board: suite, split and recognizer name.

    ``None`` where a file lacks them (an invalid file makes no row).
    """
    suite, recognizer = doc.get("suite"), doc.get("recognizer")
    if not isinstance(suite, dict) or not isinstance(recognizer, dict):
        return None
    key = (suite.get("id"), suite.get("split"), recognizer.get("name"))
    return key if None not in (key[0], key[2]) else None


def _same_row_error(doc: dict[str, Any], stored: Path) -> str:
    name, suite = doc["recognizer"]["name"], doc["suite"]["id"]
    return (
        f"recognizer.name: {stored} already holds {name!r} on {suite} "
        f"(split {doc['suite'].get('split')!r}); the board keeps one row per recognizer "
        "and suite: to replace that row, submit with --replace (or remove its file in the "
        "same pull request); to keep both, give one another name"
    )


def report_errors(report: dict[str, Any], record_count: int) -> list[str]:
    """What is wrong with a verification report of a submission of ``record_count`` records.

    ``verified`` must be a bool, and the counts the page shows whole numbers
    that a rerun of that submission could give: ``1 <= sampled <=
    record_count``, ``0 <= agreed <= sampled``, at least one agreeing where it
    says verified. ``record_count``, where recorded, must be the submission's.
    """
    errors = []
    if not isinstance(report.get("verified"), bool):
        errors.append(f"verified: {report.get('verified')!r} is not true or false")
    counts = {}
    for key in ("sampled", "agreed", "record_count"):
        if key not in report:
            continue
        value = report[key]
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            errors.append(f"{key}: {value!r} is not a whole number")
        else:
            counts[key] = value
    if counts.get("record_count", record_count) != record_count:
        errors.append(
            f"record_count: {counts['record_count']}, the submission holds {record_count}"
        )
    sampled = counts.get("sampled")
    if sampled is not None and not 1 <= sampled <= record_count:
        errors.append(f"sampled: {sampled} problems of a submission of {record_count}")
    agreed = counts.get("agreed")
    if agreed is not None and sampled is not None and agreed > sampled:
        errors.append(f"agreed: {agreed} of {sampled} sampled")
    if report.get("verified") is True and agreed == 0:
        errors.append("verified: true, but none of the problems rerun agrees")
    return errors


class Store:
    """A leaderboard root directory.

    Args:
        root: The ``leaderboard/`` directory.
    """

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.submissions_dir = self.root / "submissions"
        self.verifications_dir = self.root / "verifications"

    def submission_paths(self) -> list[Path]:
        """Submission files, sorted by name (temporary files excluded)."""
        if not self.submissions_dir.is_dir():
            return []
        return sorted(p for p in self.submissions_dir.glob("*.json") if not p.name.startswith("."))

    def load_all(
        self, advance: Callable[[int], None] | None = None
    ) -> tuple[list[Submission], list[SubmissionError]]:
        """Parse and re-check every stored submission.

        A file that makes a row another file already makes (same suite, split
        and recognizer name; copied in by hand, past :meth:`check`) is invalid.

        Args:
            advance: Called with 1 after each file (a progress bar's count).

        Returns:
            The valid submissions and one error per invalid file (never raised:
            one bad file must not hide the others).
        """
        good: list[Submission] = []
        bad: list[SubmissionError] = []
        rows: dict[tuple[Any, ...] | None, Path] = {}
        for path in self.submission_paths():
            # Named from the root: the built page must not depend on how the
            # root was spelt, nor show a maintainer's home folder.
            source = str(path.relative_to(self.root))
            try:
                _, doc = read_submission(path)
                errors = check_document(doc)
                first = path if errors else rows.setdefault(_row_key(doc), path)
                if first != path:  # added by hand, past submit's check
                    errors = [_same_row_error(doc, first.relative_to(self.root))]
                if errors:
                    raise SubmissionError(source, errors)
            except SubmissionError as exc:
                bad.append(SubmissionError(source, exc.errors))
            except Exception as exc:  # noqa: BLE001 - a check's own bug stays this file's
                bad.append(
                    SubmissionError(
                        source, [f"(root): cannot be checked: {type(exc).__name__}: {exc}"]
                    )
                )
            else:
                good.append(Submission(path.stem, path, doc, content_hash(doc)))
            if advance is not None:
                advance(1)
        return good, bad

    def _stored(self) -> Iterator[tuple[Path, dict[str, Any]]]:
        """Every stored submission that parses, with its document (the others are skipped)."""
        for path in self.submission_paths():
            try:
                _, doc = read_submission(path)
            except SubmissionError:
                continue
            yield path, doc

    def find_duplicate(self, digest: str) -> Path | None:
        """The stored submission with this content hash, if any.

        Every file is hashed, not just the one whose name carries the hash, so a
        hand-renamed copy is still caught.
        """
        return next((path for path, doc in self._stored() if content_hash(doc) == digest), None)

    def load(self, path: Path) -> Submission:
        """Read and check a results file; find its stored copy if it has one.

        Raises:
            SubmissionError: If it is invalid.
        """
        _, doc = read_submission(Path(path))
        errors = check_document(doc)
        if errors:
            raise SubmissionError(str(path), errors)
        digest = content_hash(doc)
        stored = self.find_duplicate(digest)
        if stored is not None:
            return Submission(stored.stem, stored, doc, digest, stored=True)
        return Submission(stable_name(doc, digest), Path(path), doc, digest, stored=False)

    def check(self, path: Path, *, replace: bool = False) -> tuple[bytes, dict[str, Any], str]:
        """Validate a results file as :meth:`submit` would, without storing it.

        A stored submission checked in place is not its own duplicate, nor a
        second file of its own row.

        Args:
            path: The results file.
            replace: As :meth:`submit`'s: a stored submission of the same row
                is the one it would replace, not a reason to refuse it.

        Returns:
            Its bytes, parsed document and content hash.

        Raises:
            SubmissionError: With every problem found (field paths included),
                if an identical submission is already stored, or if a stored
                submission makes the same row (unless ``replace``).
        """
        raw, doc, digest, _ = self._check(Path(path), replace=replace, in_place=True)
        return raw, doc, digest

    def _check(
        self, path: Path, *, replace: bool, in_place: bool = False
    ) -> tuple[bytes, dict[str, Any], str, Path | None]:
        """:meth:`check`, and the stored file of the same row (refused unless ``replace``).

        ``in_place``: the file itself, where it is stored, is skipped.
        """
        raw, doc = read_submission(path)
        errors = check_document(doc)
        if errors:
            raise SubmissionError(str(path), errors)
        digest = content_hash(doc)
        key = _row_key(doc)
        same_row: Path | None = None
        itself = path.resolve() if in_place else None
        # One pass over the stored files for both: each is parsed once.
        for stored_path, stored in self._stored():
            if stored_path.resolve() == itself:
                continue
            if content_hash(stored) == digest:
                raise SubmissionError(
                    str(path),
                    [
                        f"(root): duplicate of {stored_path.relative_to(self.root)} "
                        f"(content hash {digest[:12]})"
                    ],
                )
            if same_row is None and key is not None and _row_key(stored) == key:
                same_row = stored_path
        if same_row is not None and not replace:
            # A rerun of a stored row has other timings, so another hash: it
            # would stand beside the first as a second row of one name.
            raise SubmissionError(
                str(path), [_same_row_error(doc, same_row.relative_to(self.root))]
            )
        return raw, doc, digest, same_row

    def find_row(self, doc: dict[str, Any]) -> Path | None:
        """The stored submission of the same recognizer name on the same suite and split."""
        key = _row_key(doc)
        if key is None:
            return None
        return next((path for path, stored in self._stored() if _row_key(stored) == key), None)

    def submit(self, path: Path, *, replace: bool = False) -> Submission:
        """Validate a results file and add it under its stable name.

        The board keeps one row per recognizer name, suite and split. A file
        whose row a stored submission already makes is refused, unless
        ``replace``: then it is stored and that submission and its
        verification report are removed. The file's bytes are stored verbatim;
        nothing else in ``submissions/`` is touched, and nothing at all is
        written if it is rejected.

        Raises:
            SubmissionError: If it is invalid, a duplicate, or (without
                ``replace``) of a stored row.
        """
        raw, doc, digest, same_row = self._check(Path(path), replace=replace)
        name = stable_name(doc, digest)
        target = self.submissions_dir / f"{name}.json"
        try:
            atomic_write(target, raw, overwrite=False)
        except FileExistsError:
            raise SubmissionError(
                str(path), [f"(root): {target.relative_to(self.root)} already exists"]
            ) from None
        if same_row is not None:
            # Only once the new file is in place: a failed write loses no row.
            same_row.unlink()
            (self.verifications_dir / same_row.name).unlink(missing_ok=True)
        return Submission(name, target, doc, digest, stored=True, replaced=same_row)

    def verification(self, submission: Submission) -> dict[str, Any] | None:
        """The recorded verification of a submission, if it matches its content hash.

        Raises:
            SubmissionError: If the report of this very submission says what no
                rerun could (see :func:`report_errors`): it is a file anyone
                can write, and the page reads it.
        """
        path = self.verifications_dir / f"{submission.name}.json"
        if not path.is_file():
            return None
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(record, dict) or record.get("content_hash") != submission.content_hash:
            return None
        errors = report_errors(record, len(submission.doc["records"]))
        if errors:
            raise SubmissionError(str(path.relative_to(self.root)), errors)
        return record

    def record_verification(
        self, submission: Submission, report: dict[str, Any], *, replace: bool = False
    ) -> Path | None:
        """Store a verification report beside the submission (atomically), with its time.

        A report that does not verify the row is not written over a stored one
        that does, unless ``replace``: a rerun on another CPU can differ where
        the submitter's machine reran it exactly, and that report is kept.

        Returns:
            The report's path, or ``None`` where the stored report was kept.
        """
        try:
            kept = self.verification(submission)
        except SubmissionError:  # a report no rerun could write is no report to keep
            kept = None
        if kept is not None and kept.get("verified") and not report["verified"] and not replace:
            return None
        path = self.verifications_dir / f"{submission.name}.json"
        recorded_at = _dt.datetime.now(tz=_dt.UTC).isoformat(timespec="seconds")
        body = dict(
            report,
            content_hash=submission.content_hash,
            submission=submission.name,
            recorded_at=recorded_at,
        )
        atomic_write(path, (json.dumps(body, indent=2, sort_keys=True) + "\n").encode())
        return path
