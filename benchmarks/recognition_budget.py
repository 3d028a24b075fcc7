"""Recognition against goal-adaptation budget: Meta-AURA from its meta-policy and from a fresh init.

The paper's case for Meta-AURA is that its meta-policy makes goal adaptation
short. ``adaptation_curves.py`` measures that in the domain's reward; this
script measures it where the benchmark scores, in recognition. For every
fine-tune length ``k`` in ``--iterations`` it runs ``meta-aura`` through the
harness twice, on the same problems:

* ``meta``: the family's preset from the shipped meta-policy
  (``memory="shipped"``; with ``--memory-dir DIR``, the one a
  ``scripts/train_meta_aura.py --out DIR`` trained), ``k`` TRPO iterations
  per goal;
* ``fresh``: the same fine-tune from a fresh init, a meta-policy of no
  meta-iterations (``meta_iterations=0``, its logits as they are:
  ``finetune_init_temperature=1``), so the two arms differ in the start only;

and the ``oracle`` once (the privileged ceiling). It prints, per arm and ``k``,
the top-1 accuracy (the paper's F-score) per cell of observability and goal
count with their mean, the macro F1 per observability, and the adaptation env
steps per seed (all of them goal adaptation: the shipped meta-policy and a
fresh init cost InitMemory nothing), then plots the mean accuracy against
those env steps (``<out>/<suite>/recognition_budget.png``). A meta-policy
that helps recognition puts its curve above the fresh one at equal cost.

    python benchmarks/recognition_budget.py --suite minigrid-aura \
        --seeds 10 11 12 13 --iterations 3 5 10 20 30 --workers 2

Results files go to ``<out>/<suite>/<arm>-<k>/`` and are journaled: a rerun
reuses those of the same settings (and stops with an error naming the
difference for others). Nothing is submitted to the leaderboard.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reproduce_meta import SUITES, run_one  # noqa: E402

from gdgr_bench.harness import Results  # noqa: E402
from gdgr_bench.harness.report import save_figure  # noqa: E402

#: The two starts compared, as Meta-AURA config overrides over the family preset.
ARMS: dict[str, dict[str, Any]] = {
    "meta": {"memory": "shipped"},
    "fresh": {"memory": "cold", "meta_iterations": 0, "finetune_init_temperature": 1.0},
}


def summarize(row: dict[str, Any]) -> dict[str, Any]:
    """``run_one``'s row plus the top-1 accuracy per cell and their mean.

    The cells are the harness's own groups of the results file, one per
    (observability, goal count) on these suites' single noise level; a
    failed problem counts wrong there.
    """
    by_cell = {}
    for group in Results.load(row["path"]).aggregates["groups"].values():
        tags = group["tags"]
        by_cell[float(tags["observability"]), int(tags["goal_count"])] = group["accuracy"]["mean"]
    cells = dict(sorted(by_cell.items()))
    return {**row, "cells": cells, "accuracy": float(np.mean(list(cells.values())))}


def print_table(rows: list[dict[str, Any]], oracle: dict[str, Any]) -> None:
    """One line per arm and length, then the oracle: cell accuracies, their mean, F1, cost."""
    cells = list(oracle["cells"])
    levels = list(oracle["f1"])
    head = " ".join(f"{f'{p:.0%}/{g}':>7}" for p, g in cells)
    f1_head = " ".join(f"{f'F1 {p:.0%}':>7}" for p in levels)
    header = f"{'arm':6} {'iters':>5} {head} {'mean':>6} {f1_head} {'env steps/seed':>15}"
    print(header)
    print("-" * len(header))
    for row in [*rows, oracle]:
        acc = " ".join(f"{row['cells'].get(c, float('nan')):7.3f}" for c in cells)
        f1 = " ".join(f"{row['f1'].get(p, float('nan')):7.3f}" for p in levels)
        iters = "-" if row["arm"] == "oracle" else str(row["iterations"])
        print(
            f"{row['arm']:6} {iters:>5} {acc} {row['accuracy']:6.3f} {f1} {row['env_steps']:15,.0f}"
        )
    print("(cells: observability / goal count, top-1 accuracy; mean: over the cells)")


def plot(rows: list[dict[str, Any]], oracle: dict[str, Any], title: str, path: Path) -> None:
    """Mean accuracy against env steps per seed, one line per arm, the oracle dashed (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for arm, color in (("meta", "tab:blue"), ("fresh", "tab:orange")):
        own = sorted((r for r in rows if r["arm"] == arm), key=lambda r: r["iterations"])
        if not own:
            continue
        x = [r["env_steps"] for r in own]
        y = [r["accuracy"] for r in own]
        label = "from the meta-policy" if arm == "meta" else "from a fresh init"
        ax.plot(x, y, "o-", color=color, label=label)
        for r in own:
            ax.annotate(
                str(r["iterations"]),
                (r["env_steps"], r["accuracy"]),
                textcoords="offset points",
                xytext=(4, 4),
                fontsize=8,
                color=color,
            )
    ax.axhline(oracle["accuracy"], color="grey", ls="--", label="oracle (privileged)")
    ax.set_xlabel("goal-adaptation env steps per seed (labels: TRPO iterations per goal)")
    ax.set_ylabel("top-1 accuracy, mean over cells")
    ax.set_title(title, fontsize=10)
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:.0f}k"))
    ax.legend(loc="best", fontsize=8)
    save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", choices=sorted(SUITES), default="minigrid-aura")
    parser.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12, 13])
    parser.add_argument("--iterations", type=int, nargs="+", default=[3, 5, 10, 20, 30])
    parser.add_argument("--arms", nargs="+", choices=sorted(ARMS), default=list(ARMS))
    parser.add_argument(
        "--memory-dir",
        default=None,
        help="meta arm: the meta-policy of this directory (a scripts/train_meta_aura.py "
        "--out DIR) instead of the shipped one; give the run its own --out",
    )
    parser.add_argument("--workers", type=int, default=1, help="seeds run in parallel")
    parser.add_argument("--out", default="out/recognition_budget")
    args = parser.parse_args()
    bad = [k for k in args.iterations if k < 1]
    if bad:
        parser.error(f"--iterations must be >= 1, got {bad}")
    if args.memory_dir is not None and not Path(args.memory_dir).is_dir():
        parser.error(f"--memory-dir {args.memory_dir} is not a directory")
    torch.set_num_threads(1)
    suite, split = SUITES[args.suite]
    out = Path(args.out) / args.suite
    seeds = tuple(args.seeds)

    rows = []
    for arm in args.arms:
        for k in sorted(set(args.iterations)):
            overrides = {**ARMS[arm], "finetune_iterations": k}
            if arm == "meta" and args.memory_dir is not None:
                overrides["memory_dir"] = args.memory_dir
            row = run_one(
                "meta-aura", overrides, suite, split, seeds, out / f"{arm}-{k}", args.workers
            )
            rows.append(summarize({**row, "arm": arm, "iterations": k}))
            print(
                f"{arm} {k}: accuracy {rows[-1]['accuracy']:.3f} ({row['seconds']:.0f} s)",
                flush=True,
            )
    oracle = summarize(
        {**run_one("oracle", {}, suite, split, seeds, out / "oracle"), "arm": "oracle"}
    )

    start = "the shipped meta-policy" if args.memory_dir is None else args.memory_dir
    print(f"\n{suite} ({split} split), seeds {list(seeds)}: Meta-AURA's fine-tune of k TRPO")
    print(f"iterations per goal, from {start} (meta) and from a fresh init (fresh)")
    print_table(rows, oracle)
    figure = out / "recognition_budget.png"
    plot(rows, oracle, f"{suite}, seeds {list(seeds)}", figure)
    print(f"figure: {figure}")


if __name__ == "__main__":
    main()
