"""Resumable training: a TRPO run's whole state on disk every few iterations.

A long training (GC-AURA's PointMaze policy runs up to 2048 TRPO iterations,
1-2 h here) that is interrupted would otherwise start again from iteration 0.
With a :class:`TrainingCheckpoint`,
:func:`~gdgr_bench.baselines.deep_common.train_policy` writes the trainer's
state (policy, critic, critic optimiser, its three RNGs, counters) and its own
(success window, training curve, seconds so far) every ``every`` iterations,
and a later run of the same training resumes from it. Every episode of a TRPO
batch starts from a reset seed drawn from the trainer's generator, so nothing
else carries over from one iteration to the next, and a resumed run is the
uninterrupted run, bit for bit (``tests/test_checkpoint.py`` checks it).

The file is torch, read with ``torch.load(weights_only=True)`` (tensors and
plain values only), and written atomically (:func:`save_atomically`): a kill
mid-write leaves the previous checkpoint whole.

It records a fingerprint of what decides the run's course (the TRPO config
with its seed, the domain, the goal, the training aids). A checkpoint with
another fingerprint is refused with an error naming what differs, and is left
where it is. The iteration cap, the time and env-step budgets and the success
target are not part of it: resumed with a larger cap, the same run goes on.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from gdgr_bench.core import leaf_differences

__all__ = ["CHECKPOINT_FORMAT", "TrainingCheckpoint", "save_atomically"]

#: The ``format`` field of a checkpoint file.
CHECKPOINT_FORMAT = "gdgr_bench.train_checkpoint/1"


def save_atomically(obj: Any, path: Path) -> str:
    """``torch.save`` ``obj`` to ``path`` atomically; returns the file's SHA-256.

    torch names an archive's records after its file, so the temporary copy
    has the final name, in a private folder beside it: the bytes are those a
    direct save would write (a shipped memory's digest stays reproducible),
    ``os.replace`` stays on one file system, and two writers of one path
    never share a temporary file. A kill mid-write leaves ``path`` as it was.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    private = Path(tempfile.mkdtemp(dir=path.parent, prefix=".tmp-"))
    try:
        staged = private / path.name
        torch.save(obj, staged)
        digest = hashlib.sha256(staged.read_bytes()).hexdigest()
        os.replace(staged, path)
    finally:
        shutil.rmtree(private, ignore_errors=True)
    return digest


def _canonical(fingerprint: dict[str, Any]) -> dict[str, Any]:
    """``fingerprint`` as JSON reads it back (tuples become lists), for comparing."""
    return json.loads(json.dumps(fingerprint, sort_keys=True))


def _short(value: Any, width: int = 60) -> str:
    """``repr(value)``, cut at ``width`` characters (a whole config dict is no help in an error)."""
    text = repr(value)
    return text if len(text) <= width else text[: width - 1] + "…"


def _differences(stored: dict[str, Any], current: dict[str, Any]) -> list[str]:
    """``"key: stored -> current"`` for every leaf that differs (nested dicts by dotted key)."""
    return [
        f"{key}: {_short(was)} -> {_short(now)}"
        for key, was, now in leaf_differences(stored, current)
    ]


@dataclass(frozen=True)
class TrainingCheckpoint:
    """Where and how often one training run saves its state.

    Attributes:
        path: The checkpoint file (its folder is created on the first save).
        every: Save after every ``every``-th iteration.
        fingerprint: JSON-able description of the run's course (see the
            module docstring); a stored checkpoint resumes only a run with an
            equal one.
        bill: Called, on resume, with the env steps the earlier process
            trained (:meth:`~gdgr_bench.domains.base.Domain.bill_env_steps`
            of the training's domain), so that a resumed run costs what an
            uninterrupted one does; ``None``: nobody meters them.
    """

    path: Path
    every: int
    fingerprint: dict[str, Any]
    bill: Callable[[int], None] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.every, bool) or int(self.every) < 1:
            raise ValueError(f"a checkpoint period must be >= 1 iteration, got {self.every!r}")

    def load(self, max_iterations: int | None = None) -> dict[str, Any] | None:
        """The stored checkpoint, or ``None`` if there is none.

        Args:
            max_iterations: The run's iteration cap. A checkpoint past it is
                refused: resuming would hand the run a longer training than
                it asked for (a larger cap goes on with the same run).

        Returns:
            ``{"trainer": TRPO.state_dict(), "progress": {...}}`` as saved.

        Raises:
            ValueError: If the file cannot be read as a checkpoint, is one of
                another run (the message names the fields that differ), or is
                past ``max_iterations``. The file is left in place either way.
        """
        if not self.path.exists():
            return None
        try:
            data = torch.load(self.path, weights_only=True)
        except Exception as exc:  # a torn or foreign file: say which, keep it
            raise ValueError(
                f"training checkpoint {self.path} cannot be read ({type(exc).__name__}: {exc}); "
                "move it away to train from the start"
            ) from exc
        if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ValueError(
                f"{self.path} is not a training checkpoint (format {found!r}, "
                f"expected {CHECKPOINT_FORMAT!r})"
            )
        stored = json.loads(str(data["fingerprint"]))
        differences = _differences(stored, _canonical(self.fingerprint))
        if differences:
            listed = "; ".join(differences[:6])
            if len(differences) > 6:
                listed += f"; {len(differences) - 6} more"
            raise ValueError(
                f"training checkpoint {self.path} is of another training run ({listed}); "
                "delete it to train this one from the start, or resume it with the "
                "settings it records"
            )
        done = data["trainer"].get("iteration") if isinstance(data["trainer"], dict) else None
        if max_iterations is not None and isinstance(done, int) and done > max_iterations:
            raise ValueError(
                f"training checkpoint {self.path} holds {done} iterations, more than the "
                f"{max_iterations} this run asks for; delete it, or ask for {done} or more"
            )
        return {"trainer": data["trainer"], "progress": data["progress"]}

    def resumed(self, env_steps: int) -> None:
        """Bill the ``env_steps`` an earlier process trained (see :attr:`bill`)."""
        if self.bill is not None:
            self.bill(env_steps)

    def save(self, trainer_state: dict[str, Any], progress: dict[str, Any]) -> None:
        """Write ``trainer_state`` and ``progress`` atomically over any earlier checkpoint."""
        payload = {
            "format": CHECKPOINT_FORMAT,
            "fingerprint": json.dumps(self.fingerprint, sort_keys=True),
            "trainer": trainer_state,
            "progress": progress,
        }
        save_atomically(payload, self.path)

    def discard(self) -> None:
        """Remove the checkpoint (once the trained policy is safely kept)."""
        self.path.unlink(missing_ok=True)
