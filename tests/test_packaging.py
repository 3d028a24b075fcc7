"""The built wheel and sdist: what a ``pip install gdgr-bench`` user gets.

The editable install the tests run on reads every file from the checkout, so
a shipped memory or actor missing from ``[tool.setuptools.package-data]``
would pass every other test and still be absent from the wheel. The sdist is
the source release: every tracked file, so its tests run (``MANIFEST.in``).
"""

from __future__ import annotations

import importlib.metadata
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Checkout folder -> the folder it installs as (pyproject's ``package-dir``).
INSTALLED_AS = {"gdgr_bench": "gdgr_bench", "baselines": "gdgr_bench/baselines"}


def _tracked_files() -> list[str]:
    """The checkout's tracked files that exist in the working tree (relative paths)."""
    listing = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, text=True
    )
    return [name for name in listing.stdout.split("\0") if name and (ROOT / name).is_file()]


def _build_wheel(source: Path, out: Path) -> Path:
    """Build a wheel of ``source`` into ``out`` with pip, as ``pip install .`` builds it."""
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(source)]
    # Without isolation the build needs no registry: fine wherever the
    # environment's setuptools builds wheels itself (70.1 and later).
    release = importlib.metadata.version("setuptools").split(".")
    if (int(release[0]), int(release[1])) >= (70, 1):
        command.insert(4, "--no-build-isolation")
    subprocess.run(command, check=True, capture_output=True, text=True)
    (wheel,) = out.glob("gdgr_bench-*.whl")
    return wheel


def _copy_of_the_checkout(tmp_path: Path) -> tuple[Path, list[str]]:
    """A copy of the tracked files, and their names: what a clean checkout holds.

    Built from there, the build's own by-products stay out of this checkout.
    """
    if not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout: the build is compared with the tracked files")
    source = tmp_path / "source"
    tracked = _tracked_files()
    for name in tracked:
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, source / name)
    return source, tracked


def test_the_sdist_holds_every_tracked_file(tmp_path):
    source, tracked = _copy_of_the_checkout(tmp_path)
    out = tmp_path / "dist"
    build = "import sys; from setuptools import build_meta; build_meta.build_sdist(sys.argv[1])"
    subprocess.run(
        [sys.executable, "-c", build, str(out)], cwd=source, check=True, capture_output=True
    )
    (sdist,) = out.glob("gdgr[-_]bench-*.tar.gz")  # older setuptools keep the hyphen
    with tarfile.open(sdist) as archive:
        names = {name.split("/", 1)[1] for name in archive.getnames() if "/" in name}
    missing = sorted(set(tracked) - names)
    assert not missing, f"tracked files missing from the sdist: {missing}"


def test_the_wheel_holds_every_tracked_package_file_and_nothing_else(tmp_path):
    source, tracked = _copy_of_the_checkout(tmp_path)
    wheel = _build_wheel(source, tmp_path / "dist")

    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        entry_points = archive.read(next(n for n in names if n.endswith("entry_points.txt")))
    expected = {
        INSTALLED_AS[name.split("/", 1)[0]] + "/" + name.split("/", 1)[1]
        for name in tracked
        if name.split("/", 1)[0] in INSTALLED_AS
    }
    missing = sorted(expected - names)
    assert not missing, f"tracked package files missing from the wheel: {missing}"
    untracked = sorted({n for n in names if ".dist-info/" not in n} - expected)
    assert not untracked, f"files in the wheel that are not tracked: {untracked}"
    # The shipped weights the recognizers and actors load are among them.
    assert any(n.startswith("gdgr_bench/baselines/memories/meta-aura/") for n in names)
    assert any(n.startswith("gdgr_bench/actors/weights/") for n in names)
    assert b"gdgr-bench = gdgr_bench.cli:app" in entry_points
