"""A GC-AURA training killed and resumed from its checkpoint, against one run straight.

Trains GC-AURA's goal-conditioned policy for one domain family three ways,
each into its own memory folder, with the family's training preset and
``--iterations`` iterations:

* **straight**: in this process, no checkpoint;
* **checkpointed**: in this process, ``checkpoint_every=--every``, each
  save timed (what checkpoints cost);
* **killed + resumed**: in a child process with the same checkpoint, killed
  with SIGKILL once its checkpoint holds ``--kill-at`` iterations or more,
  then trained again in this process, which resumes from the checkpoint.

It prints, for each, the SHA-256 of the trained weights (the memory's
``.pt``), the env steps billed to the domain in this process and the wall
time, then whether the resumed weights and billed env steps equal the
straight run's (same seed, same machine: they must), and the checkpoint
saves' time against the training's.

    python benchmarks/resume_check.py [--family minigrid] [--iterations 120] \\
        [--every 10] [--kill-at 50]

MiniGrid takes about a minute here; ``--family pointmaze`` about 4 s an
iteration.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch
from gdgr_bench.baselines.checkpoint import TrainingCheckpoint
from gdgr_bench.baselines.deep_common import (
    checkpoint_path,
    goal_seed,
    memory_stem,
    training_preset,
)
from gdgr_bench.baselines.gc_aura import GCAuraConfig, GCAuraRecognizer

from gdgr_bench.core import Budget
from gdgr_bench.domains import make_domain

#: ``--family`` -> the domain GC-AURA's shipped policy of that family was trained in.
DOMAINS = {
    "minigrid": {"family": "minigrid"},
    "pointmaze": {"family": "pointmaze", "maze": "four-rooms-11x11"},
    "panda-reach": {"family": "panda-reach"},
}

#: The child: the same training, with a checkpoint, until it is killed.
CHILD = textwrap.dedent(
    """
    import json, sys
    import torch
    torch.set_num_threads(1)
    sys.path.insert(0, sys.argv[1])
    from resume_check import train
    train(json.loads(sys.argv[2]), sys.argv[3], int(sys.argv[4]), int(sys.argv[5]))
    """
)


def config_for(family: str, folder: str, iterations: int, every: int) -> GCAuraConfig:
    """The family's preset, ``iterations`` iterations, no early stop, writing into ``folder``."""
    preset = {**training_preset("gc-aura", family), "iterations": iterations}
    preset.update(success_target=None, max_minutes=None)
    return GCAuraConfig(**preset, memory_dir=folder, checkpoint_every=every)


def train(spec: dict[str, Any], folder: str, iterations: int, every: int) -> dict[str, Any]:
    """Train (or resume) into ``folder``: the weights' SHA-256, the env steps billed, the time."""
    domain = make_domain(spec)
    recognizer = GCAuraRecognizer(config_for(domain.family, folder, iterations, every), seed=0)
    start = time.perf_counter()
    recognizer.adapt_domain(domain, Budget())
    seconds = time.perf_counter() - start
    sidecar = Path(folder) / f"{memory_stem(domain.domain_id, None)}.json"
    meta = json.loads(sidecar.read_text())
    return {
        "sha256": meta["sha256"],
        "billed_env_steps": domain.env_steps,
        "resumed_at": meta["training"].get("resumed_at", 0),
        "seconds": seconds,
    }


def checkpoint_iteration(path: Path) -> int:
    """The iteration a checkpoint holds (-1: none yet, or caught while it is replaced)."""
    try:
        return int(torch.load(path, weights_only=True)["trainer"]["iteration"])
    except (FileNotFoundError, RuntimeError, EOFError, KeyError):
        return -1


def kill_at(spec: dict[str, Any], folder: str, iterations: int, every: int, at: int) -> int:
    """Run the training in a child, SIGKILL it once its checkpoint holds ``at``; that iteration."""
    domain = make_domain(spec)
    path = checkpoint_path(folder, domain.domain_id, None, goal_seed(0, domain.domain_id, None))
    args = [json.dumps(spec), folder, str(iterations), str(every)]
    here = str(Path(__file__).resolve().parent)
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, here, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        while child.poll() is None:
            if checkpoint_iteration(path) >= at:
                child.send_signal(signal.SIGKILL)
                child.wait()
                return checkpoint_iteration(path)
            time.sleep(0.2)
    finally:
        if child.poll() is None:
            child.kill()
    raise RuntimeError(f"the child ended (code {child.returncode}) before iteration {at}")


@contextlib.contextmanager
def timed_saves(seconds: list[float]) -> Iterator[None]:
    """Time every :meth:`TrainingCheckpoint.save` inside the block into ``seconds``."""
    save = TrainingCheckpoint.save

    def timed(self: TrainingCheckpoint, *args: Any) -> None:
        start = time.perf_counter()
        save(self, *args)
        seconds.append(time.perf_counter() - start)

    TrainingCheckpoint.save = timed  # type: ignore[method-assign]
    try:
        yield
    finally:
        TrainingCheckpoint.save = save  # type: ignore[method-assign]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=sorted(DOMAINS), default="minigrid")
    parser.add_argument("--iterations", type=int, default=120)
    parser.add_argument("--every", type=int, default=10, help="checkpoint period (iterations)")
    parser.add_argument("--kill-at", type=int, default=50)
    args = parser.parse_args()
    if not 0 < args.every <= args.kill_at < args.iterations:
        parser.error("need 0 < --every <= --kill-at < --iterations")
    torch.set_num_threads(1)
    spec = DOMAINS[args.family]
    with tempfile.TemporaryDirectory(prefix="resume-check-") as tmp:
        straight = train(spec, f"{tmp}/straight", args.iterations, 0)
        saves: list[float] = []
        with timed_saves(saves):
            saved = train(spec, f"{tmp}/checkpointed", args.iterations, args.every)
        killed_at = kill_at(spec, f"{tmp}/resumed", args.iterations, args.every, args.kill_at)
        resumed = train(spec, f"{tmp}/resumed", args.iterations, args.every)
    rows = {"straight": straight, "checkpointed": saved, "killed + resumed": resumed}
    print(f"GC-AURA, {args.family}, {args.iterations} iterations, checkpoint every {args.every}")
    print(f"the child was killed with its checkpoint at iteration {killed_at}")
    print(
        f"{'run':18s} {'weights sha256':18s} {'env steps billed':>17s} {'resumed at':>11s} {'s':>7s}"
    )
    for name, row in rows.items():
        print(
            f"{name:18s} {row['sha256'][:16]:18s} {row['billed_env_steps']:17d} "
            f"{row['resumed_at']:11d} {row['seconds']:7.1f}"
        )
    same = all(
        row["sha256"] == straight["sha256"]
        and row["billed_env_steps"] == straight["billed_env_steps"]
        for row in rows.values()
    )
    print(f"weights and billed env steps equal the straight run's: {same}")
    total = sum(saves)
    print(
        f"checkpoint saves: {len(saves)}, {1000 * total / len(saves):.1f} ms "
        f"each, {100 * total / saved['seconds']:.2f}% of the checkpointed run's time"
    )
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
