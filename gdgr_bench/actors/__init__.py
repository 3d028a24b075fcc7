"""Shipped actor policies: goal-conditioned TorchRL modules, one module per domain.

The actors generate the benchmark's trajectories and define the ``oracle``
likelihood. They are never a recognizer's own policy. Their weights ship in
``gdgr_bench/actors/weights/<name>.pt`` (small files, trained by the scripts in
``scripts/``) and load with ``torch.load(..., weights_only=True)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["WEIGHTS_DIR", "load_weights"]

#: Folder of the shipped weight files.
WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"


def load_weights(name: str) -> dict[str, Any]:
    """Load the shipped weights ``weights/<name>.pt`` (tensors and plain data only).

    Raises:
        ValueError: If ``name`` is not a plain file name or no such weights ship.
    """
    import torch

    if not name or Path(name).name != name or name.startswith("."):
        raise ValueError(f"actor weights name {name!r} must be a plain name like 'minigrid'")
    path = WEIGHTS_DIR / f"{name}.pt"
    if not path.is_file():
        shipped = sorted(p.stem for p in WEIGHTS_DIR.glob("*.pt"))
        raise ValueError(f"no shipped actor weights {name!r} at {path}; shipped: {shipped}")
    data = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(data, dict):
        raise ValueError(f"actor weights {path} hold a {type(data).__name__}, expected a dict")
    return data
