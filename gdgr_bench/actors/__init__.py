"""Shipped actor policies: goal-conditioned TorchRL modules, one module per domain.

The actors generate the benchmark's trajectories and define the ``oracle``
likelihood. They are never a recognizer's own policy. Their weights ship in
``gdgr_bench/actors/weights/<name>.pt`` (small files, trained by the scripts in
``scripts/``) and load with ``torch.load(..., weights_only=True)``.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

__all__ = ["WEIGHTS_DIR", "load_into", "load_weights", "read_weights"]

#: Folder of the shipped weight files.
WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"


def read_weights(path: str | Path) -> dict[str, Any]:
    """Load a weights file (tensors and plain data only) as a dict.

    Raises:
        ValueError: Naming the file, if it is missing, cannot be read as a
            ``weights_only`` file (damaged, truncated, or holding other
            objects) or holds no dict. torch's own message for a file it
            refuses suggests ``weights_only=False``, which would run whatever
            the file holds: that advice is not passed on.
    """
    import torch

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no actor weights file at {path}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise ValueError(
            f"actor weights {path} are not a weights-only torch file: it is no torch "
            "file, or it holds objects other than tensors and plain data, which are "
            "not loaded (reinstall the package, or retrain with the script in scripts/)"
        ) from None
    except Exception as exc:  # noqa: BLE001 - torch raises many kinds for one bad file
        raise ValueError(
            f"actor weights {path} cannot be read ({type(exc).__name__}: "
            f"{_one_line(exc)}): the file is damaged (reinstall the package, or "
            "retrain with the script in scripts/)"
        ) from None
    if not isinstance(data, dict):
        raise ValueError(f"actor weights {path} hold a {type(data).__name__}, expected a dict")
    return data


def load_weights(name: str) -> dict[str, Any]:
    """Load the shipped weights ``weights/<name>.pt`` (see :func:`read_weights`).

    Raises:
        ValueError: If ``name`` is not a plain file name, no such weights ship,
            or the file cannot be read.
    """
    if not name or Path(name).name != name or name.startswith("."):
        raise ValueError(f"actor weights name {name!r} must be a plain name like 'minigrid'")
    path = WEIGHTS_DIR / f"{name}.pt"
    if not path.is_file():
        shipped = sorted(p.stem for p in WEIGHTS_DIR.glob("*.pt"))
        raise ValueError(f"no shipped actor weights {name!r} at {path}; shipped: {shipped}")
    return read_weights(path)


def load_into(module: Any, state: Any, source: str | Path) -> None:
    """``module.load_state_dict(state)``, with an error that names ``source``.

    Raises:
        ValueError: If ``state`` is not the module's state dict (missing or
            extra keys, other shapes).
    """
    try:
        module.load_state_dict(state)
    except (RuntimeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(
            f"actor weights {source} do not fit {type(module).__name__}: {_one_line(exc)}"
        ) from None


def _one_line(exc: BaseException, limit: int = 300) -> str:
    """An exception's message on one line, at most ``limit`` characters."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."
