"""Shared test setup: a private suite cache per test session, one torch thread."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import pytest

# Tests must not read or pollute the user's cache; set before gdgr_bench is used.
if "GDGR_BENCH_CACHE" not in os.environ:
    os.environ["GDGR_BENCH_CACHE"] = tempfile.mkdtemp(prefix="gdgr-test-cache-")
    # Each process that made one (every xdist worker) removes its own at exit.
    atexit.register(shutil.rmtree, os.environ["GDGR_BENCH_CACHE"], ignore_errors=True)
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(autouse=True, scope="session")
def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)
