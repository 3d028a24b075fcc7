"""GC-AURA on PandaReach over training seeds: how much of its score is the seed's.

Trains GC-AURA's goal-conditioned policy once per training seed, with the
Panda training preset the shipped policy was trained with, into
``--out/seed<k>/`` (a policy already there is reused, not retrained). It then
scores every policy on the same suite seeds through the harness and prints the
mean top-1 accuracy over noise 0.0-0.5 (the issue's headline) per training
seed and per set of suite seeds. Training seed 0 retrains the shipped policy.

    python benchmarks/gc_aura_training_seeds.py --train-seeds 0 1 2 3 4 \\
        --suite-seeds 0 1 2 --suite-seeds 10 11 12 13

Each training takes 2-2.5 min here; each policy's scoring about 10 s a suite seed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from distance_ceiling import cell_accuracy  # noqa: E402
from gdgr_bench.baselines.deep_common import PRESET_MINUTES, training_preset
from gdgr_bench.baselines.gc_aura import GCAuraConfig, GCAuraRecognizer

from gdgr_bench.core import Budget
from gdgr_bench.domains import make_domain
from gdgr_bench.harness import evaluate

SUITE = "gdgr/panda-reach-aura-v0"
#: The headline's noise levels (the issue: mean over noise 0.0-0.5).
MAX_NOISE = 0.5


def train(seed: int, folder: Path) -> dict:
    """Train (or find) the goal-conditioned Panda policy of one training seed."""
    folder.mkdir(parents=True, exist_ok=True)
    domain = make_domain({"family": "panda-reach"})
    config = GCAuraConfig(**training_preset("gc-aura", "panda-reach"), memory_dir=str(folder))
    recognizer = GCAuraRecognizer(config, seed=seed)
    minutes = PRESET_MINUTES[("gc-aura", "panda-reach")]
    recognizer.adapt_domain(domain, Budget(seconds=minutes * 60))
    summary = recognizer.trained.get((domain.domain_id, None), "loaded")
    if isinstance(summary, dict):
        keys = ("iterations", "env_steps", "seconds", "success", "stopped")
        return {k: summary[k] for k in keys}
    return {"policy": summary}


def headline(folder: Path, suite_seeds: list[int]) -> float:
    """Mean top-1 accuracy over noise <= 0.5 of the policy in ``folder``."""
    results = evaluate(
        "gc-aura",
        SUITE,
        seeds=tuple(suite_seeds),
        progress=False,
        config_overrides={"memory": "cold", "memory_dir": str(folder)},
        preset=True,
    )
    per_noise = cell_accuracy(results, "panda")  # {(noise,): accuracy}
    return float(np.mean([acc for (noise,), acc in per_noise.items() if noise <= MAX_NOISE]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument(
        "--suite-seeds",
        type=int,
        nargs="+",
        action="append",
        help="a set of suite seeds, scored together (repeat for more sets)",
    )
    parser.add_argument("--out", type=Path, default=Path("out/gc_aura_training_seeds"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    sets = args.suite_seeds or [[0, 1, 2], [10, 11, 12, 13]]
    rows = []
    for seed in args.train_seeds:
        start = time.perf_counter()
        folder = args.out / f"seed{seed}"
        trained = train(seed, folder)
        scores = {" ".join(map(str, s)): headline(folder, s) for s in sets}
        rows.append((seed, scores))
        print(
            json.dumps({"train_seed": seed, "training": trained, "accuracy": scores})
            + f"  ({time.perf_counter() - start:.0f} s)",
            flush=True,
        )
    labels = [" ".join(map(str, s)) for s in sets]
    print(f"\n{SUITE}: GC-AURA mean accuracy over noise 0.0-{MAX_NOISE} per training seed")
    print("| training seed | " + " | ".join(f"suite seeds {label}" for label in labels) + " |")
    print("|---" * (len(labels) + 1) + "|")
    for seed, scores in rows:
        print(f"| {seed} | " + " | ".join(f"{scores[label]:.3f}" for label in labels) + " |")
    means = [np.mean([scores[label] for _, scores in rows]) for label in labels]
    print("| mean | " + " | ".join(f"{m:.3f}" for m in means) + " |")


if __name__ == "__main__":
    main()
