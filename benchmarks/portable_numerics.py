"""What the floating-point settings change in a trained recognizer, and what they cost.

Each setting of ``gdgr_bench.harness.numerics.NUMERICS_ENV`` is read once per
process, so every configuration runs in a fresh Python process with its
environment set before start. Each process trains DRACO's policies for two
goals of one domain (TRPO from scratch, ``--iterations`` a goal, one torch
thread) and prints a hash of the trained weights (policy and critic) and the
training time. Printed per configuration and domain:

* the weights' hash, and whether it equals the default configuration's: a
  setting that changes it picks another floating-point path on this CPU;
* whether ``--repeats`` runs give the same hash (determinism under it);
* the median training time, and its ratio to the default's in the same run.

One CPU cannot show that two CPUs agree: that needs a rerun on the other
one. What this shows is which settings move the bits here, and the cost of
the portable ones (``PORTABLE_ENV``).

    python benchmarks/portable_numerics.py [--iterations 12] [--repeats 2] \\
        [--families minigrid pointmaze]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from typing import Any

from gdgr_bench.harness.numerics import NUMERICS_ENV, PORTABLE_ENV

#: Configurations compared: name -> the environment settings it adds.
CONFIGS: dict[str, dict[str, str]] = {
    "default": {},
    "MKL_CBWR=COMPATIBLE": {"MKL_CBWR": "COMPATIBLE"},
    "MKL_CBWR=AVX2": {"MKL_CBWR": "AVX2"},
    "ATEN_CPU_CAPABILITY=avx2": {"ATEN_CPU_CAPABILITY": "avx2"},
    "ATEN_CPU_CAPABILITY=default": {"ATEN_CPU_CAPABILITY": "default"},
    "portable": dict(PORTABLE_ENV),
}

#: Two goals per domain, far apart.
DOMAINS: dict[str, tuple[dict[str, Any], tuple[str, str]]] = {
    "minigrid": ({"family": "minigrid"}, ("7x1", "1x7")),
    "pointmaze": ({"family": "pointmaze", "maze": "four-rooms-11x11"}, ("9x9", "1x9")),
}


def train_and_hash(family: str, iterations: int) -> dict[str, Any]:
    """In this process: train two goals' DRACO policies; their weights' hash and the time."""
    import torch

    torch.set_num_threads(1)
    from gdgr_bench.baselines.draco import DracoConfig, DracoRecognizer
    from gdgr_bench.baselines.trpo import TRPOConfig

    from gdgr_bench.core import Budget
    from gdgr_bench.domains import make_domain
    from gdgr_bench.harness.numerics import numerics_info

    spec, goal_names = DOMAINS[family]
    domain = make_domain(spec)
    trpo = TRPOConfig(batch_episodes=8, num_envs=4, max_episode_steps=60)
    recognizer = DracoRecognizer(DracoConfig(iterations=iterations, trpo=trpo), seed=3)
    recognizer.adapt_domain(domain, Budget())
    goals = [domain.validate_goal(name) for name in goal_names]
    start = time.perf_counter()
    recognizer.adapt_goals(goals, Budget())
    seconds = time.perf_counter() - start
    digest = hashlib.sha256()
    for name in goal_names:
        state = recognizer.scorer(name).trainer.state_dict()
        for part in ("policy", "critic"):
            for key, tensor in sorted(state[part].items()):
                digest.update(key.encode())
                digest.update(tensor.detach().contiguous().numpy().tobytes())
    return {"hash": digest.hexdigest()[:16], "seconds": seconds, "numerics": numerics_info()}


def run_child(family: str, iterations: int, settings: dict[str, str]) -> dict[str, Any]:
    """:func:`train_and_hash` in a fresh process whose environment holds ``settings`` only."""
    env = {k: v for k, v in os.environ.items() if k not in NUMERICS_ENV}
    env.update(settings)
    command = [sys.executable, __file__, "--child", family, "--iterations", str(iterations)]
    out = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{family} under {settings} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=12, help="TRPO iterations a goal")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--families", nargs="+", choices=sorted(DOMAINS), default=sorted(DOMAINS))
    parser.add_argument("--configs", nargs="+", choices=list(CONFIGS), default=list(CONFIGS))
    parser.add_argument("--child", choices=sorted(DOMAINS), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(train_and_hash(args.child, args.iterations)))
        return
    if "default" not in args.configs:
        args.configs.insert(0, "default")
    from tqdm import tqdm

    jobs = [(c, f, r) for f in args.families for c in args.configs for r in range(args.repeats)]
    runs: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for config, family, _ in tqdm(jobs, desc="processes", file=sys.stderr):
        runs.setdefault((config, family), []).append(
            run_child(family, args.iterations, CONFIGS[config])
        )
    cpu = runs[("default", args.families[0])][0]["numerics"]
    print(
        f"CPU vendor {cpu['cpu_vendor']}, torch kernels {cpu['torch_cpu_capability']} by default; "
        f"DRACO, 2 goals x {args.iterations} TRPO iterations, {args.repeats} processes each"
    )
    header = ("domain", "configuration", "torch kernels", "weights", "= default", "repeats equal")
    print(
        f"{header[0]:10s} {header[1]:28s} {header[2]:13s} {header[3]:16s} {header[4]:9s} "
        f"{header[5]:13s} train s   x default"
    )
    for family in args.families:
        base = runs[("default", family)]
        base_seconds = statistics.median(r["seconds"] for r in base)
        for config in args.configs:
            done = runs[(config, family)]
            hashes = {r["hash"] for r in done}
            seconds = statistics.median(r["seconds"] for r in done)
            print(
                f"{family:10s} {config:28s} {done[0]['numerics']['torch_cpu_capability']:13s} "
                f"{done[0]['hash']:16s} {str(done[0]['hash'] == base[0]['hash']):9s} "
                f"{str(len(hashes) == 1):13s} {seconds:7.2f}   {seconds / base_seconds:5.2f}"
            )


if __name__ == "__main__":
    main()
