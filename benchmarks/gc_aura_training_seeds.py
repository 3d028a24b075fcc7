"""GC-AURA over training seeds: how much of its score is the seed's.

Trains GC-AURA's goal-conditioned policy once per training seed, with the
training preset the shipped policy was trained with, into
``--out/<suite>[-relative][-cost<C>]/seed<k>/`` (a policy already there is reused, not
retrained). It then scores every policy on the same suite seeds through the
harness and prints its headline per training seed and per set of suite seeds:
on PandaReach the mean top-1 accuracy over noise 0.0-0.5 (the issue's), on
PointMaze and MiniGrid (image view) the mean over the four
observability / goal-count cells. Training seed 0 retrains the shipped
policy. ``--relative-goal`` / ``--no-relative-goal`` trains and scores with
``relative_goal`` set (the goal's offset from the actor in the input),
``--action-cost C`` with ``action_cost=C`` (a control cost in the training
reward), ``--exploring-starts S`` with ``exploring_starts=S`` (that share of
training episodes from a random state), ``--iterations N`` with at most N
training iterations, ``--gamma G`` / ``--entropy-coeff C`` with those
``TRPOConfig`` fields (the discount; an entropy bonus in the surrogate, in
reward units); each defaults to the preset's. The folder's name says which
were on or changed (``-relative``, ``-cost<C>``, ``-starts<S>``, ``-it<N>``,
``-gamma<G>``, ``-ent<C>``). ``--checkpoint-every N`` saves each training
there every N iterations, and the same command resumes an interrupted one
where it stopped, to the same policy bit for bit.

    python benchmarks/gc_aura_training_seeds.py --train-seeds 0 1 2 3 4 \\
        --suite-seeds 0 1 2 --suite-seeds 10 11 12 13
    python benchmarks/gc_aura_training_seeds.py --suite pointmaze \\
        --train-seeds 0 10 --suite-seeds 10 11 12 13 --suite-seeds 14 15 16 17 \\
        [--no-relative-goal] [--action-cost 0]
    python benchmarks/gc_aura_training_seeds.py --suite minigrid \\
        --train-seeds 0 1 --suite-seeds 10 11 12 13 [--exploring-starts 1]

A Panda training takes 2-2.5 min here, its scoring about 10 s a suite seed; a
PointMaze training 20-51 min (at most 2048 iterations, stopping at 95%
success), its scoring about 30 s a seed;
a MiniGrid training 1-2.5 min (600 iterations), its scoring a few seconds a seed.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from distance_ceiling import cell_accuracy  # noqa: E402
from gdgr_bench.baselines.deep_common import PRESET_MINUTES, training_preset
from gdgr_bench.baselines.gc_aura import GCAuraConfig, GCAuraRecognizer
from gdgr_bench.baselines.trpo import TRPOConfig

from gdgr_bench.core import Budget
from gdgr_bench.harness import evaluate
from gdgr_bench.suites import get_suite

#: ``--suite`` -> suite id; its prior's one domain is the one the shipped policy was trained in.
SUITES = {
    "panda": "gdgr/panda-reach-aura-v0",
    "pointmaze": "gdgr/pointmaze-aura-v0",
    "pointmaze-v1": "gdgr/pointmaze-aura-v1",  # the paper's authors' Four-Rooms
    "minigrid": "gdgr/minigrid-aura-v0",
}
#: GCAuraConfig fields given as ``--<field>`` options over the preset, with their types.
CONFIG_OPTIONS = {"action_cost": float, "exploring_starts": float, "iterations": int}
#: TRPOConfig fields given as ``--<field>`` options over the preset's ``trpo``.
TRPO_OPTIONS: dict[str, tuple[str, type]] = {
    "gamma": ("gamma", float),
    "entropy_coeff": ("ent", float),
    "batch_episodes": ("batch", int),
}
#: The Panda headline's noise levels (the issue: mean over noise 0.0-0.5).
MAX_NOISE = 0.5


def add_trpo_options(parser: argparse.ArgumentParser) -> None:
    """``--gamma``, ``--entropy-coeff``, ``--batch-episodes``: :data:`TRPO_OPTIONS` over the preset's ``trpo``."""
    for field, (_, kind) in TRPO_OPTIONS.items():
        parser.add_argument(
            "--" + field.replace("_", "-"),
            type=kind,
            default=None,
            help=f"TRPOConfig.{field} (default: the preset's)",
        )


def add_scoring_options(parser: argparse.ArgumentParser, out: Path) -> None:
    """``--suite-seeds`` (repeatable: one set of suite seeds per use) and ``--out``."""
    parser.add_argument(
        "--suite-seeds",
        type=int,
        nargs="+",
        action="append",
        help="a set of suite seeds, scored together (repeat for more sets)",
    )
    parser.add_argument("--out", type=Path, default=out)


def log_training_progress() -> None:
    """Training progress to stderr: the recognizers' log lines, every 10 TRPO iterations.

    A PointMaze training runs for an hour or more; without these lines it
    shows nothing until it ends.
    """
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S", stream=sys.stderr
    )


def print_seed_table(
    title: str,
    labels: list[str],
    rows: list[tuple[int, dict[str, Any]]],
    cell: Callable[[Any], str],
) -> None:
    """``title``, then one markdown row per training seed and the mean row.

    ``rows`` holds ``(training seed, {label: score})``; a score is a number or
    a tuple of numbers (averaged element-wise), printed by ``cell``.
    """
    print(f"\n{title}")
    print("| training seed | " + " | ".join(f"suite seeds {label}" for label in labels) + " |")
    print("|---" * (len(labels) + 1) + "|")
    for seed, scores in rows:
        print(f"| {seed} | " + " | ".join(cell(scores[label]) for label in labels) + " |")
    means = [np.mean([scores[label] for _, scores in rows], axis=0) for label in labels]
    print("| mean | " + " | ".join(cell(m) for m in means) + " |")


def batch_scaled_cap(
    minutes: float | None, trpo: TRPOConfig, preset_trpo: TRPOConfig
) -> float | None:
    """A preset's wall-clock cap grown with the batch: larger batches lengthen each iteration.

    The cap only guards against a stall, so a run with more episodes an
    iteration than the preset's gets proportionally longer (``None``: no cap).
    """
    if minutes is None:
        return None
    return minutes * trpo.batch_episodes / preset_trpo.batch_episodes


def trpo_from_options(trpo: TRPOConfig, args: argparse.Namespace) -> tuple[TRPOConfig, str]:
    """``trpo`` with the options given, and the folder-name suffix that says which."""
    given = {f: getattr(args, f) for f in TRPO_OPTIONS if getattr(args, f) is not None}
    trpo = replace(trpo, **given)
    return trpo, "".join(f"-{TRPO_OPTIONS[f][0]}{getattr(trpo, f):g}" for f in given)


def train(
    domain: Any, config: GCAuraConfig, seed: int, folder: Path, checkpoint_every: int = 0
) -> dict:
    """Train (or find) ``domain``'s goal-conditioned policy for one training seed, into ``folder``.

    With ``checkpoint_every`` > 0 the training saves itself there that often
    and an interrupted one resumes (``GCAuraConfig.checkpoint_every``).
    """
    folder.mkdir(parents=True, exist_ok=True)
    preset_trpo = training_preset("gc-aura", domain.family).get("trpo", GCAuraConfig().trpo)
    minutes = batch_scaled_cap(
        PRESET_MINUTES.get(("gc-aura", domain.family)), config.trpo, preset_trpo
    )
    config = replace(
        config, memory_dir=str(folder), checkpoint_every=checkpoint_every, max_minutes=minutes
    )
    recognizer = GCAuraRecognizer(config, seed=seed)
    recognizer.adapt_domain(domain, Budget(seconds=None if minutes is None else minutes * 60))
    summary = recognizer.trained.get((domain.domain_id, None), "loaded")
    if isinstance(summary, dict):
        keys = ("iterations", "env_steps", "seconds", "success", "stopped", "resumed_at")
        return {k: summary[k] for k in keys}
    return {"policy": summary}


def score(
    recognizer: str, suite: str, folder: Path, suite_seeds: list[int], options: dict[str, Any]
) -> Any:
    """The harness's results of ``recognizer`` with the policies in ``folder`` (preset + ``options``)."""
    return evaluate(
        recognizer,
        SUITES[suite],
        seeds=tuple(suite_seeds),
        progress=False,
        config_overrides={
            "memory": "cold",
            "memory_dir": str(folder),
            **options,
        },
        preset=True,
    )


def headline(suite: str, folder: Path, suite_seeds: list[int], options: dict[str, Any]) -> float:
    """The suite's headline accuracy of the policy in ``folder`` (see the module doc)."""
    results = score("gc-aura", suite, folder, suite_seeds, options)
    per_cell = cell_accuracy(results, suite)  # Panda {(noise,): acc}, else {(obs, goals): acc}
    if suite == "panda":
        return float(np.mean([acc for (noise,), acc in per_cell.items() if noise <= MAX_NOISE]))
    return float(np.mean(list(per_cell.values())))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", choices=sorted(SUITES), default="panda")
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument(
        "--relative-goal",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="relative_goal (default: the preset's)",
    )
    for field, kind in CONFIG_OPTIONS.items():
        parser.add_argument(
            "--" + field.replace("_", "-"),
            type=kind,
            default=None,
            help=f"{field} (default: the preset's)",
        )
    parser.add_argument(
        "--checkpoint-every",
        type=int,
        default=0,
        help="save each training every N iterations and resume an interrupted one (0: never)",
    )
    add_trpo_options(parser)
    add_scoring_options(parser, Path("out/gc_aura_training_seeds"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    log_training_progress()
    sets = args.suite_seeds or [[0, 1, 2], [10, 11, 12, 13]]
    given = {field: getattr(args, field) for field in ("relative_goal", *CONFIG_OPTIONS)}
    options = {key: value for key, value in given.items() if value is not None}
    (domain,) = get_suite(SUITES[args.suite]).prior()
    preset = training_preset("gc-aura", domain.family)
    trpo, trpo_suffix = trpo_from_options(GCAuraConfig(**preset).trpo, args)
    if trpo_suffix:
        options["trpo"] = trpo
    # The preset with the options on top: what every training seed trains.
    config = GCAuraConfig(**{**preset, **options})
    variant = args.suite + ("-relative" if config.relative_goal else "")
    variant += f"-cost{config.action_cost:g}" if config.action_cost > 0 else ""
    variant += f"-starts{config.exploring_starts:g}" if config.exploring_starts > 0 else ""
    variant += f"-it{config.iterations}" if args.iterations is not None else ""
    variant += trpo_suffix
    rows = []
    for seed in args.train_seeds:
        start = time.perf_counter()
        folder = args.out / variant / f"seed{seed}"
        trained = train(domain, config, seed, folder, args.checkpoint_every)
        scores = {" ".join(map(str, s)): headline(args.suite, folder, s, options) for s in sets}
        rows.append((seed, scores))
        print(
            json.dumps({"train_seed": seed, "training": trained, "accuracy": scores})
            + f"  ({time.perf_counter() - start:.0f} s)",
            flush=True,
        )
    labels = [" ".join(map(str, s)) for s in sets]
    what = f"over noise 0.0-{MAX_NOISE}" if args.suite == "panda" else "over the cells"
    title = f"{SUITES[args.suite]}: GC-AURA ({variant}) mean accuracy {what} per training seed"
    print_seed_table(title, labels, rows, lambda score: f"{score:.3f}")


if __name__ == "__main__":
    main()
