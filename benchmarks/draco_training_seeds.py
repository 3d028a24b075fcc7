"""DRACO's MiniGrid policies over training seeds, and under other TRPO objectives.

Trains DRACO's 8 per-goal policies of Empty 9x9 (the goals of
``gdgr/minigrid-aura-v0``) once per training seed, with the training preset
the shipped policies were trained with, into
``--out/<variant>/seed<k>/`` (policies already there are reused, not
retrained). It then scores them on the same suite seeds through the harness
and prints, per training seed and per set of suite seeds, the mean top-1
accuracy over the four observability / goal-count cells, the macro F1 and
the env steps the training took. Training seed 0 retrains the shipped
policies.

``--gamma G`` trains with ``TRPOConfig.gamma=G`` and ``--entropy-coeff C``
with ``TRPOConfig.entropy_coeff=C`` (an entropy bonus in the surrogate, in
reward units: the policy heads for ``pi ~ exp(A / C)``), ``--batch-episodes
B`` with B episodes an iteration (the paper's 20), and ``--iterations N``
with N TRPO iterations a goal instead of the paper's 350 (the preset's
per-goal wall-clock cap grows with the iterations and the batch, so that it
still only guards against a stall; ``--max-minutes M`` sets it, for a slow or
shared machine); each defaults to the preset's. A policy stopped by the cap
(its sidecar's ``training.stopped``) is named in a warning. The
folder's name says which were set (``-gamma<G>``, ``-ent<C>``,
``-batch<B>``, ``-it<N>``).

    python benchmarks/draco_training_seeds.py --train-seeds 0 1 2 \\
        --suite-seeds 10 11 12 13 --suite-seeds 14 15 16 17
    python benchmarks/draco_training_seeds.py --train-seeds 0 \\
        --gamma 0.99 --entropy-coeff 0 --suite-seeds 0 1 2

One training takes 2-8 min here (8 goals of 350 iterations; the entropy
bonus lengthens the episodes), its scoring a few seconds a suite seed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from distance_ceiling import cell_accuracy  # noqa: E402
from gc_aura_training_seeds import (  # noqa: E402
    add_scoring_options,
    add_trpo_options,
    batch_scaled_cap,
    log_training_progress,
    print_seed_table,
    score,
    trpo_from_options,
)
from gdgr_bench.baselines.deep_common import memory_stem, training_preset
from gdgr_bench.baselines.draco import DracoConfig, DracoRecognizer

from gdgr_bench.core import Budget
from gdgr_bench.domains import make_domain
from gdgr_bench.suites.standard import MINIGRID_AURA_GOALS


def train(config: DracoConfig, seed: int, folder: Path, minutes: float | None) -> int:
    """Train (or find) the 8 goals' policies for one training seed; the env steps they took.

    The steps are read from the policies' sidecars, so policies found in
    ``folder`` report what their training took too. ``minutes`` caps each
    goal's training (``None``: no cap).
    """
    domain = make_domain({"family": "minigrid"})
    steps = 0
    for goal in MINIGRID_AURA_GOALS:  # one goal at a time: the preset's cap is per goal
        recognizer = DracoRecognizer(replace(config, memory_dir=str(folder)), seed=seed)
        recognizer.adapt_domain(domain, Budget())
        recognizer.adapt_goals([goal], Budget(seconds=None if minutes is None else minutes * 60))
        sidecar = folder / f"{memory_stem(domain.domain_id, goal)}.json"
        training = json.loads(sidecar.read_text())["training"]
        steps += int(training["env_steps"])
        if training.get("stopped") == "seconds":
            print(
                f"warning: {goal}'s policy in {folder} stopped on the wall-clock cap after "
                f"{training['iterations']} iterations (--max-minutes raises it; delete its "
                "files to retrain)",
                file=sys.stderr,
            )
    return steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--iterations", type=int, default=None, help="TRPO iterations a goal (preset: 350)"
    )
    parser.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="wall-clock cap of one goal's training (default: the preset's, grown with "
        "--iterations and --batch-episodes)",
    )
    add_trpo_options(parser)
    add_scoring_options(parser, Path("out/draco_training_seeds"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    log_training_progress()
    sets = args.suite_seeds or [[10, 11, 12, 13], [14, 15, 16, 17]]
    preset = training_preset("draco", "minigrid")
    trpo, suffix = trpo_from_options(preset["trpo"], args)
    options: dict[str, Any] = {"trpo": trpo}
    minutes = preset.get("max_minutes")
    if args.iterations is not None:
        if args.iterations < 1:
            parser.error(f"--iterations must be at least 1, got {args.iterations}")
        options["iterations"] = args.iterations
        suffix += f"-it{args.iterations}"
        if minutes is not None:
            minutes *= args.iterations / preset["iterations"]
    minutes = batch_scaled_cap(minutes, trpo, preset["trpo"])
    if args.max_minutes is not None:
        if args.max_minutes <= 0:
            parser.error(f"--max-minutes must be positive, got {args.max_minutes}")
        minutes = args.max_minutes
    if minutes is not None:
        options["max_minutes"] = minutes  # the config's cap, which the phase budget cannot lift
    config = DracoConfig(**{**preset, **options})
    variant = "minigrid" + suffix
    rows = []
    for seed in args.train_seeds:
        start = time.perf_counter()
        folder = args.out / variant / f"seed{seed}"
        folder.mkdir(parents=True, exist_ok=True)
        steps = train(config, seed, folder, minutes)
        scores = {}
        for suite_seeds in sets:
            results = score("draco", "minigrid", folder, suite_seeds, options)
            accuracy = float(np.mean(list(cell_accuracy(results, "minigrid").values())))
            f1 = float(results.aggregates["overall"]["f1"]["mean"])
            scores[" ".join(map(str, suite_seeds))] = (accuracy, f1)
        rows.append((seed, scores))
        print(
            json.dumps({"train_seed": seed, "training_env_steps": steps, "accuracy, f1": scores})
            + f"  ({time.perf_counter() - start:.0f} s)",
            flush=True,
        )
    labels = [" ".join(map(str, s)) for s in sets]
    title = (
        f"gdgr/minigrid-aura-v0: DRACO ({variant}: {config.iterations} iterations, gamma "
        f"{trpo.gamma:g}, entropy_coeff {trpo.entropy_coeff:g}, {trpo.batch_episodes} episodes "
        "an iteration) mean accuracy over the "
        "cells / macro F1 per training seed"
    )
    print_seed_table(title, labels, rows, lambda score: f"{score[0]:.3f} / {score[1]:.3f}")


if __name__ == "__main__":
    main()
