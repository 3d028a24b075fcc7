"""Harness benchmarks: per-observation overhead, parallel speedup, peak RSS.

Usage::

    PYTHONPATH=. python benchmarks/harness.py            # everything
    PYTHONPATH=. python benchmarks/harness.py --part {overhead,speedup,rss}

Targets: overhead <= 20 us per observation beyond the recognizer's own time
(``uniform``); workers=2 at least 1.7x faster than workers=1 (on a machine
with 2 free cores); peak RSS of a full suite run <= 2 GiB.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def overhead(suite_id: str, repeats: int) -> None:
    import torch

    torch.set_num_threads(1)
    from gdgr_bench.harness import evaluate
    from gdgr_bench.recognizers import make_recognizer
    from gdgr_bench.suites import get_suite

    suite = get_suite(suite_id)
    seq = suite.sequence(seed=0)
    n_obs = sum(len(p.observations) for p in seq.problems)
    # the recognizer's own time per observe + posterior, in a bare loop
    rec = make_recognizer("uniform")
    own = []
    for problem in seq.problems:
        rec.adapt_goals(problem.goals, None)
        rec.reset_problem()
        t0 = time.perf_counter()
        for step in problem.observations:
            rec.observe(step)
            rec.posterior()
        own.append(time.perf_counter() - t0)
    own_per_obs = sum(own) / n_obs
    inference, whole = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = evaluate("uniform", suite, seeds=(0,), progress=False)
        whole.append(time.perf_counter() - t0)
        inference.append(sum(r["phases"]["inference"]["wall_s"] for r in res.records))
    inf = float(np.median(inference))
    print(f"[overhead] suite={suite_id} problems={len(seq)} observations={n_obs}")
    print(f"  uniform own time per observation (bare loop): {1e6 * own_per_obs:.2f} us")
    print(
        f"  harness inference phase per observation: {1e6 * inf / n_obs:.2f} us "
        f"-> overhead {1e6 * (inf / n_obs - own_per_obs):.2f} us/obs (target <= 20)"
    )
    print(
        f"  whole evaluate() per problem (all phases, records, aggregates): "
        f"{1e3 * float(np.median(whole)) / len(seq):.2f} ms"
    )


class BusyOracle:
    """``oracle`` plus a fixed CPU burn per observation, standing in for the
    inference cost of a learned recognizer (the shipped floors and ceiling
    are too cheap for process parallelism to pay off)."""

    def __init__(self, work_ms: float = 20.0) -> None:
        from gdgr_bench.recognizers.oracle import OracleRecognizer

        self._inner = OracleRecognizer()
        self.work_ms = work_ms
        self.name = "busy-oracle"
        self.view = "observation"
        self.privileged = True
        self.config = self._inner.config

    def __getattr__(self, item):
        return getattr(self._inner, item)

    def observe(self, step) -> None:
        self._inner.observe(step)
        deadline = time.process_time() + self.work_ms / 1e3
        a = np.ones((64, 64))
        while time.process_time() < deadline:
            a = np.tanh(a @ a / 64.0)


def _timed_run(
    suite_id: str, recognizer: str, seeds: int, workers: int, work_ms: float
) -> tuple[float, str]:
    """Wall seconds of one evaluate() in a fresh process (imports and warm-up included,
    as a user of ``gdgr-bench run`` pays them), and the digest of its results."""
    code = (
        "import sys, time, json, hashlib, functools, torch; torch.set_num_threads(1)\n"
        f"sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})\n"
        "t0 = time.perf_counter()\n"
        "from gdgr_bench.harness import evaluate\n"
        "from harness import BusyOracle\n"
        f"target = functools.partial(BusyOracle, {work_ms!r}) if {work_ms!r} else {recognizer!r}\n"
        f"res = evaluate(target, {suite_id!r}, seeds=range({seeds}), workers={workers}, "
        "progress=False)\n"
        "wall = time.perf_counter() - t0\n"
        "digest = hashlib.sha256(json.dumps(res.comparable()['records'], sort_keys=True)"
        ".encode()).hexdigest()[:12]\n"
        "print(json.dumps([wall, digest]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    wall, digest = json.loads(out.stdout.strip().splitlines()[-1])
    return float(wall), str(digest)


def speedup(suite_id: str, recognizer: str, seeds: int, work_ms: float = 0.0) -> None:
    from gdgr_bench.suites import get_suite

    suite = get_suite(suite_id)
    for s in range(seeds):
        suite.sequence(seed=s)  # warm the disk cache: generation is not the harness's cost
    label = f"{recognizer} + {work_ms:g} ms CPU per observation" if work_ms else recognizer
    w1, d1 = _timed_run(suite_id, recognizer, seeds, 1, work_ms)
    w2, d2 = _timed_run(suite_id, recognizer, seeds, 2, work_ms)
    print(f"[speedup] {label} on {suite_id}, seeds={seeds}, fresh process each")
    print(
        f"  workers=1: {w1:.2f} s   workers=2: {w2:.2f} s   speedup {w1 / w2:.2f}x "
        f"(target >= 1.7)   identical results: {d1 == d2}"
    )


def rss(suite_id: str, recognizer: str) -> None:
    code = (
        "import torch, resource, json; torch.set_num_threads(1)\n"
        "from gdgr_bench.harness import evaluate\n"
        f"evaluate({recognizer!r}, {suite_id!r}, seeds=(0,), progress=False)\n"
        "print(json.dumps(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    kib = json.loads(out.stdout.strip().splitlines()[-1])
    print(
        f"[rss] {recognizer} on {suite_id} (one seed, fresh process): "
        f"peak RSS {kib / 2**20:.2f} GiB (target <= 2)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--part", choices=["overhead", "speedup", "rss", "all"], default="all")
    parser.add_argument("--overhead-suite", default="gdgr/pointmaze-aura-v0")
    parser.add_argument("--speedup-suite", default="gdgr/minigrid-aura-v0")
    # A reference recognizer with real work: the floors and the oracle are too
    # cheap for process parallelism to pay for the children's imports.
    parser.add_argument("--speedup-recognizer", default="graql")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument(
        "--work-ms",
        type=float,
        default=0.0,
        help="also time the oracle with this many CPU ms added per observation (0: skip)",
    )
    parser.add_argument("--rss-suite", default="gdgr/minigrid-aura-v0")
    parser.add_argument("--rss-recognizer", default="oracle")
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    if args.part in ("overhead", "all"):
        overhead(args.overhead_suite, repeats=3)
    if args.part in ("speedup", "all"):
        speedup(args.speedup_suite, args.speedup_recognizer, args.seeds, 0.0)
        if args.work_ms:
            speedup(args.speedup_suite, args.speedup_recognizer, args.seeds, args.work_ms)
    if args.part in ("rss", "all"):
        rss(args.rss_suite, args.rss_recognizer)


if __name__ == "__main__":
    main()
