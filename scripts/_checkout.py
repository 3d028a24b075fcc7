"""Guard for the scripts that write shipped memories into ``baselines/memories``.

An editable install maps ``gdgr_bench.baselines`` to the ``baselines/`` of the
checkout that was installed, and ``PYTHONPATH=.`` does not change that
mapping. Run from another clone, ``train_memories.py`` would first delete and
then rewrite the *installed* checkout's shipped memories, not its own.
"""

from __future__ import annotations

from pathlib import Path

#: The checkout these scripts belong to.
REPO_ROOT = Path(__file__).resolve().parents[1]


def require_this_checkout(folder: str | Path, root: Path = REPO_ROOT) -> Path:
    """``folder``, resolved, if it lies inside ``root``.

    Raises:
        SystemExit: If it lies elsewhere (another install's package), with the
            install command that fixes it.
    """
    resolved = Path(folder).resolve()
    if not resolved.is_relative_to(root.resolve()):
        raise SystemExit(
            f"refusing to write into {resolved}: it is not in this checkout ({root}), "
            f"because gdgr_bench.baselines is imported from another install. "
            f"Install this checkout first: pip install --no-deps -e {root}"
        )
    return resolved
