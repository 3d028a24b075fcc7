"""Shared test setup: a private suite cache per test session, one torch thread."""

from __future__ import annotations

import os
import tempfile

import pytest

# Tests must not read or pollute the user's cache; set before gdgr_bench is used.
os.environ.setdefault("GDGR_BENCH_CACHE", tempfile.mkdtemp(prefix="gdgr-test-cache-"))
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(autouse=True, scope="session")
def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)
