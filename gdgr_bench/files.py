"""Writing files whole: what every results file, cache, dataset and memory is written with."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write"]


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def atomic_write(path: Path, data: bytes, *, overwrite: bool = True) -> None:
    """Write ``data`` to ``path`` atomically: a reader sees the old file or the new, whole.

    A temporary file in the same folder, flushed to disk, then renamed over
    ``path``; it is readable as any file the process creates is (``mkstemp``
    alone makes it private to its owner).

    Args:
        path: Destination.
        data: Bytes to write.
        overwrite: If false, fail instead of replacing an existing file.

    Raises:
        FileExistsError: If ``overwrite`` is false and ``path`` exists.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            # link() fails if the name exists: no window where two writers race.
            os.link(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
