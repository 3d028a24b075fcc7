"""Guard for the scripts that write shipped memories into ``baselines/memories``.

An editable install maps ``gdgr_bench.baselines`` to the ``baselines/`` of the
checkout that was installed, and ``PYTHONPATH=.`` does not change that
mapping. Run from another clone, ``train_memories.py`` would first delete and
then rewrite the *installed* checkout's shipped memories, not its own.
"""

from __future__ import annotations

from pathlib import Path

#: The checkout these scripts belong to.
REPO_ROOT = Path(__file__).resolve().parents[1]


def require_this_checkout(folder: str | Path, root: Path = REPO_ROOT) -> Path:
    """``folder``, resolved, if it lies inside ``root``.

    Raises:
        SystemExit: If it lies elsewhere (another install's package), with the
            install command that fixes it.
    """
    resolved = Path(folder).resolve()
    if not resolved.is_relative_to(root.resolve()):
        raise SystemExit(
            f"refusing to write into {resolved}: it is not in this checkout ({root}), "
            f"because gdgr_bench.baselines is imported from another install. "
            f"Install this checkout first: pip install --no-deps -e {root}"
        )
    return resolved


def actor_weights_out(shipped: Path, doc: str) -> Path:
    """Where an actor training script writes: ``--out PATH``, or with ``--write-shipped``
    the shipped weights file of this checkout.

    One of the two is required, so a run (``--help`` included) never overwrites
    the shipped actor by accident: its weights make every suite's trajectories
    (the trajectory cache is keyed by their hash), and a retrain on another CPU
    gives other weights.

    Raises:
        SystemExit: From argparse (``--help``, neither or both given) or if the
            shipped file is not this checkout's (:func:`require_this_checkout`).
    """
    import argparse

    parser = argparse.ArgumentParser(description=doc.strip().splitlines()[0])
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--out", type=Path, help="write the trained weights to this file")
    target.add_argument(
        "--write-shipped",
        action="store_true",
        help=f"overwrite the shipped {shipped.name} (the actor every suite is generated with)",
    )
    args = parser.parse_args()
    out = require_this_checkout(shipped) if args.write_shipped else Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return out
