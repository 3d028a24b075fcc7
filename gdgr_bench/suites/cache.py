"""On-disk cache of generated suite sequences.

One ``.npz`` file per (suite hash, split, seed), written atomically. Files are
loaded with ``allow_pickle=False`` and carry a checksum over their arrays, so a
truncated, corrupt or stale file is detected and regenerated rather than used.
"""

from __future__ import annotations

import hashlib
import io
import os
import zipfile
from pathlib import Path

import numpy as np

from gdgr_bench.files import atomic_write

__all__ = ["cache_dir", "cache_path", "load_arrays", "save_arrays"]


def cache_dir() -> Path:
    """The cache root: ``$GDGR_BENCH_CACHE``, else ``$XDG_CACHE_HOME/gdgr_bench``.

    Defaults to ``~/.cache/gdgr_bench``.
    """
    if env := os.environ.get("GDGR_BENCH_CACHE"):
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "gdgr_bench"


def cache_path(suite_id: str, suite_hash: str, split: str, seed: int) -> Path:
    """Path of the cache file for one sequence."""
    safe_id = suite_id.replace("/", "__")
    return cache_dir() / safe_id / f"{suite_hash}-{split}-seed{seed}.npz"


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    digest = hashlib.sha256()
    for name in sorted(arrays):
        array = np.ascontiguousarray(arrays[name])
        digest.update(name.encode())
        digest.update(str(array.dtype).encode())
        digest.update(str(array.shape).encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def save_arrays(path: Path, arrays: dict[str, np.ndarray], stamp: str) -> None:
    """Write ``arrays`` plus a checksum and ``stamp`` atomically to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = dict(arrays)
    payload["__stamp__"] = np.array(stamp)
    payload["__checksum__"] = np.array(_checksum(arrays))
    buffer = io.BytesIO()
    # numpy's stubs read **payload as if it could fill savez's allow_pickle.
    np.savez(buffer, **payload)  # type: ignore[arg-type]
    atomic_write(path, buffer.getvalue())


def load_arrays(path: Path, stamp: str) -> dict[str, np.ndarray] | None:
    """Load a cache file; ``None`` if absent, corrupt, or stamped for other content."""
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError):
        return None
    stored_stamp = arrays.pop("__stamp__", None)
    stored_sum = arrays.pop("__checksum__", None)
    if stored_stamp is None or stored_sum is None or str(stored_stamp) != stamp:
        return None
    if str(stored_sum) != _checksum(arrays):
        return None
    return arrays
