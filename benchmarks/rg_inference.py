"""R&G's inference time per GR problem, observations compiled into SAS+ or into PDDL.

Usage::

    python benchmarks/rg_inference.py [--suite gdgr/minigrid-aura-v0] [--seeds 0 1 2]

Runs ``rg`` on the suite twice per seed, side by side in this process, with
``compile_into="sas"`` (the default: the observations go into each goal's
translated task, so Fast Downward's translator runs once per goal) and with
``compile_into="pddl"`` (the compiled PDDL translated anew on every planner
call). Prints the inference seconds per problem (the harness's inference
phase: every ``observe`` and ``posterior``) and each route's whole run, the
ratio and whether every posterior of the two runs is the same. Target (the discrete
recognizers issue): <= 0.5 s per GR problem on this 2-core machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

TARGET_S = 0.5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="gdgr/minigrid-aura-v0")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args()

    import torch

    torch.set_num_threads(1)
    from gdgr_bench.baselines import planner

    from gdgr_bench.harness import evaluate

    seconds: dict[str, list[float]] = {"sas": [], "pddl": []}
    posteriors: dict[str, list[list[list[float]]]] = {"sas": [], "pddl": []}
    wall: dict[str, float] = {"sas": 0.0, "pddl": 0.0}
    for seed in args.seeds:
        for route in ("sas", "pddl"):
            # Each run from an empty plan cache, so neither serves the other's plans.
            planner.clear_cache()
            start = time.perf_counter()
            results = evaluate(
                "rg",
                args.suite,
                seeds=(seed,),
                progress=False,
                config_overrides={"compile_into": route},
            )
            wall[route] += time.perf_counter() - start
            for record in results.records:
                seconds[route].append(record["phases"]["inference"]["wall_s"])
                posteriors[route].append(record["posteriors"])
    same = posteriors["sas"] == posteriors["pddl"]
    print(f"R&G inference on {args.suite}, seeds {' '.join(map(str, args.seeds))}:")
    print(
        f"{'compile into':>14s} {'problems':>9s} {'mean s':>8s} {'median s':>9s} {'max s':>7s} {'run s':>7s}"
    )
    for route, values in seconds.items():
        v = np.asarray(values)
        print(
            f"{route:>14s} {v.size:9d} {v.mean():8.3f} {np.median(v):9.3f} {v.max():7.3f} {wall[route]:7.1f}"
        )
    ratio = np.mean(seconds["pddl"]) / np.mean(seconds["sas"])
    print(f"pddl / sas: {ratio:.2f}x; every posterior the same: {same}")
    mean = float(np.mean(seconds["sas"]))
    verdict = "meets" if mean <= TARGET_S else "misses"
    print(f"target <= {TARGET_S} s per problem: {mean:.3f} s ({verdict} it)")


if __name__ == "__main__":
    main()
