"""The training scripts' guard against writing into another checkout's memories."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from _loader import load_module

ROOT = Path(__file__).resolve().parents[1]


def _checkout_module():
    return load_module("scripts/_checkout.py")


def test_memories_inside_the_checkout_pass():
    guard = _checkout_module()
    folder = ROOT / "baselines" / "memories"
    assert guard.require_this_checkout(folder) == folder.resolve()


def test_memories_of_another_install_are_refused(tmp_path):
    guard = _checkout_module()
    with pytest.raises(SystemExit, match="not in this checkout.*pip install --no-deps -e"):
        guard.require_this_checkout(tmp_path / "baselines" / "memories")


def test_train_memories_refuses_before_deleting_anything(tmp_path):
    # A copy of the script outside this checkout: the installed package's
    # memories are then "another checkout's", and nothing may be deleted.
    scripts = tmp_path / "clone" / "scripts"
    scripts.mkdir(parents=True)
    for name in ("_checkout.py", "train_memories.py"):
        (scripts / name).write_text((ROOT / "scripts" / name).read_text())
    shipped = sorted((ROOT / "baselines" / "memories").rglob("*.pt"))
    run = subprocess.run(
        [sys.executable, str(scripts / "train_memories.py"), "--stage", "minigrid-gc"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode != 0
    assert "not in this checkout" in run.stderr
    assert sorted((ROOT / "baselines" / "memories").rglob("*.pt")) == shipped


@pytest.mark.parametrize(
    ("suite", "flag", "family"),
    [
        ("gdgr/pointmaze-dynamic-v0", "--random-mazes", "pointmaze"),
        ("gdgr/minigrid-dynamic-v0", "--random-layouts", "minigrid"),
    ],
)
def test_random_priors_never_overwrite_the_shipped_meta_policy(suite, flag, family):
    weights = ROOT / "baselines" / "memories" / "meta-aura" / f"{family}.pt"
    shipped = weights.read_bytes()
    run = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train_meta_aura.py"), "--suite", suite, flag, "3"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2 and f"{flag} is an experiment" in run.stderr
    assert weights.read_bytes() == shipped


def test_an_actor_script_trains_nothing_unless_told_where_to_write(tmp_path, monkeypatch):
    guard = _checkout_module()
    shipped = ROOT / "gdgr_bench" / "actors" / "weights" / "minigrid.pt"
    monkeypatch.setattr(sys, "argv", ["train_actor_minigrid.py", "--out", str(tmp_path / "a.pt")])
    assert guard.actor_weights_out(shipped, "Train.") == tmp_path / "a.pt"
    monkeypatch.setattr(sys, "argv", ["train_actor_minigrid.py", "--write-shipped"])
    assert guard.actor_weights_out(shipped, "Train.") == shipped.resolve()
    # Neither: argparse refuses before the script's training code runs.
    before = shipped.read_bytes()
    run = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train_actor_minigrid.py")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2 and "--out --write-shipped is required" in run.stderr
    assert shipped.read_bytes() == before
