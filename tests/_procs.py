"""Processes found by reading ``/proc``, for the tests that check what a run leaves behind.

No ``pgrep``: an image without procps would fail those tests for want of a tool.
"""

from __future__ import annotations

from pathlib import Path


def _stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/<pid>/stat`` after the command name, or ``None`` if it is gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def running(pid: int) -> bool:
    """Whether a process is alive (a zombie, dead but not yet reaped, is not)."""
    stat = _stat(pid)
    return stat is not None and stat[0] != "Z"


def parent(pid: int) -> int | None:
    """The parent's pid, or ``None`` if the process is gone."""
    stat = _stat(pid)
    return None if stat is None else int(stat[1])


def matching(text: str) -> set[int]:
    """The live processes whose command line holds ``text``."""
    found = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in command and running(int(entry.name)):
            found.add(int(entry.name))
    return found


def children(pid: int) -> set[int]:
    """The live processes whose parent is ``pid``."""
    found = set()
    for entry in Path("/proc").iterdir():
        stat = _stat(int(entry.name)) if entry.name.isdigit() else None
        # One read a process: its state (not a zombie) and its parent.
        if stat is not None and stat[0] != "Z" and int(stat[1]) == pid:
            found.add(int(entry.name))
    return found
