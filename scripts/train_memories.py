"""Rebuild the shipped AURA memories of DRACO and GC-AURA, top to bottom, seeded.

Every policy is trained through the recognizers themselves (``adapt_domain`` /
``adapt_goals`` with ``memory_dir`` pointing at ``baselines/memories/<name>/``),
so a shipped file is exactly what a cold run with the same config and seed
would train. Stages, in priority order::

    minigrid-draco   DRACO, MiniGrid Empty 9x9 (image view), 8 goals
    panda-gc         GC-AURA, PandaReach, goal-conditioned over the workspace
    pointmaze-gc     GC-AURA, PointMaze Four-Rooms 11x11, all open cells
    pointmaze-draco  DRACO, PointMaze Four-Rooms, goals 1x9 1x6 4x9 9x1 9x9
    minigrid-gc      GC-AURA, MiniGrid Empty 9x9 (image view), all goals
    grenvs-gc        GC-AURA, the authors' Four-Rooms (pointmaze-aura-v1), all open cells
    grenvs-draco     DRACO, the authors' Four-Rooms, goals 1x9 1x6 4x9 9x1 9x9

Usage (one core; progress goes to the log), from the root of a checkout
installed with ``pip install -e .`` (see ``_checkout.py``)::

    nohup python3 scripts/train_memories.py --stage all \
        > logs/train_memories.log 2>&1 &

``--minutes-scale 0.01`` shrinks every time cap (a smoke run; GC-AURA on
PointMaze and on MiniGrid has none: their presets fix the iterations); existing
memory files of a stage are deleted first unless ``--keep`` is given.
``--checkpoint-every N`` saves each training every N iterations
(``checkpoint_every``), so the same command resumes a killed stage where it
stopped, to the same memory bit for bit (its checkpoint is not deleted
with the memory files).
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import torch
from _checkout import require_this_checkout
from gdgr_bench.baselines.deep_common import (
    PACKAGE_MEMORIES,
    PRESET_MINUTES,
    memory_stem,
    training_preset,
)
from gdgr_bench.baselines.draco import DracoConfig, DracoRecognizer
from gdgr_bench.baselines.gc_aura import GCAuraConfig, GCAuraRecognizer

from gdgr_bench.core import Budget
from gdgr_bench.domains import make_domain
from gdgr_bench.suites.standard import FOUR_ROOMS_GOALS, MINIGRID_AURA_GOALS

MINIGRID = {"family": "minigrid"}
PANDA = {"family": "panda-reach"}
FOUR_ROOMS = {"family": "pointmaze", "maze": "four-rooms-11x11"}
FOUR_ROOMS_GRENVS = {"family": "pointmaze", "maze": "four-rooms-11x11-grenvs"}
SEED = 0

#: Per stage: (recognizer, domain spec, goals or None for goal-conditioned).
STAGES = {
    "minigrid-draco": ("draco", MINIGRID, MINIGRID_AURA_GOALS),
    "panda-gc": ("gc-aura", PANDA, None),
    "pointmaze-gc": ("gc-aura", FOUR_ROOMS, None),
    "pointmaze-draco": ("draco", FOUR_ROOMS, FOUR_ROOMS_GOALS),
    "minigrid-gc": ("gc-aura", MINIGRID, None),
    "grenvs-gc": ("gc-aura", FOUR_ROOMS_GRENVS, None),
    "grenvs-draco": ("draco", FOUR_ROOMS_GRENVS, FOUR_ROOMS_GOALS),
}


def stage_config(
    recognizer: str, family: str, folder: Path, checkpoint_every: int = 0
) -> DracoConfig | GCAuraConfig:
    """The recognizer config of a stage: the shared preset, writing into ``folder``."""
    cls = DracoConfig if recognizer == "draco" else GCAuraConfig
    preset = training_preset(recognizer, family)
    return cls(**preset, memory_dir=str(folder), checkpoint_every=checkpoint_every)


def _clear(folder: Path, stems: list[str]) -> None:
    for stem in stems:
        for suffix in (".pt", ".json"):
            (folder / f"{stem}{suffix}").unlink(missing_ok=True)


def run_stage(
    name: str, scale: float, keep: bool, log: logging.Logger, checkpoint_every: int = 0
) -> dict:
    recognizer, spec, goals = STAGES[name]
    domain = make_domain(spec)
    # No cap where the preset fixes the iterations instead (GC-AURA PointMaze).
    minutes = PRESET_MINUTES.get((recognizer, domain.family))
    seconds = None if minutes is None else minutes * scale * 60
    folder = PACKAGE_MEMORIES / recognizer
    config = stage_config(recognizer, domain.family, folder, checkpoint_every)
    start = time.perf_counter()
    if goals is not None:
        if not keep:
            _clear(folder, [memory_stem(domain.domain_id, g) for g in goals])
        summaries = {}
        for goal in goals:  # one goal at a time: a time cap per goal
            rec = DracoRecognizer(config, seed=SEED)
            rec.adapt_domain(domain, Budget())
            rec.adapt_goals([goal], Budget(seconds=seconds))
            summaries[goal] = rec.trained.get((domain.domain_id, goal), "loaded")
    else:
        if not keep:
            _clear(folder, [memory_stem(domain.domain_id, None)])
        rec = GCAuraRecognizer(config, seed=SEED)
        rec.adapt_domain(domain, Budget(seconds=seconds))
        summaries = {"gc": rec.trained.get((domain.domain_id, None), "loaded")}
    out = {"stage": name, "minutes": (time.perf_counter() - start) / 60, "summaries": summaries}
    brief = {
        k: {f: v[f] for f in ("iterations", "env_steps", "seconds", "success", "stopped")}
        if isinstance(v, dict)
        else v
        for k, v in summaries.items()
    }
    log.info("stage %s finished in %.1f min: %s", name, out["minutes"], json.dumps(brief))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--stage", default="all", help=f"'all' or a comma list of: {', '.join(STAGES)}"
    )
    parser.add_argument("--minutes-scale", type=float, default=1.0)
    parser.add_argument("--keep", action="store_true", help="keep existing memory files")
    parser.add_argument(
        "--checkpoint-every",
        type=int,
        default=0,
        help="save each training every N iterations; a killed stage resumes (0: never)",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(name)s %(message)s", datefmt="%H:%M:%S"
    )
    log = logging.getLogger("train_memories")
    stages = list(STAGES) if args.stage == "all" else args.stage.split(",")
    unknown = [s for s in stages if s not in STAGES]
    if unknown:
        parser.error(f"unknown stage(s) {unknown}; choose from {', '.join(STAGES)}")
    # Before any stage deletes a memory: they must be this checkout's.
    log.info("memories go to %s", require_this_checkout(PACKAGE_MEMORIES))
    for name in stages:
        run_stage(name, args.minutes_scale, args.keep, log, args.checkpoint_every)


if __name__ == "__main__":
    main()
