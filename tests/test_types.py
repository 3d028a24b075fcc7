"""The code type-checks: ``gdgr_bench`` ships ``py.typed``, so its annotations are API,
and ``benchmarks/`` and ``scripts/`` print the figures we publish.

mypy runs with the settings of ``[tool.mypy]`` in pyproject.toml, as
``python -m mypy`` from the checkout does. About 35 s cold, 2 s with its cache.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_package_benchmarks_and_scripts_type_check():
    run = subprocess.run(
        [sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert run.returncode == 0, f"mypy found type errors:\n{run.stdout}{run.stderr}"
