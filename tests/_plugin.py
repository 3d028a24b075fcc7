"""A package of a user's, installed as pip leaves one, and the CLI run beside it.

The entry points a plugin declares are read from a ``*.dist-info`` folder on
the path: the real mechanism, without a pip install in the tests.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path


def install_plugin(folder: Path, module: str, source: str, entry_points: str) -> dict[str, str]:
    """Write ``module.py`` and a distribution declaring ``entry_points``; the env to run in."""
    (folder / f"{module}.py").write_text(textwrap.dedent(source))
    info = folder / f"{module}-0.1.dist-info"
    info.mkdir()
    name = module.replace("_", "-")
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent(entry_points))
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), *sys.path])}


def run_cli(
    folder: Path, env: dict[str, str], *args: str, expect: int = 0
) -> subprocess.CompletedProcess[str]:
    """``gdgr-bench ARGS`` in ``folder``; the test fails, with its output, on another exit code."""
    run = subprocess.run(
        [sys.executable, "-m", "gdgr_bench.cli", *args],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == expect, run.stdout + run.stderr
    return run
