"""The package type-checks: ``gdgr_bench`` ships ``py.typed``, so its annotations are API.

mypy runs with the settings of ``[tool.mypy]`` in pyproject.toml, as
``python -m mypy`` from the checkout does. About 25 s cold, 1 s with its cache.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_gdgr_bench_and_baselines_type_check():
    run = subprocess.run(
        [sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert run.returncode == 0, f"mypy found type errors:\n{run.stdout}{run.stderr}"
