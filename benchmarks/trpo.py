"""Throughput of the TorchRL-based TRPO trainer against its raw Gymnasium env.

For each env this measures, in one process on one thread:

* raw env steps/s: the env stepped with pre-drawn uniformly random actions,
  resetting on episode end (the ceiling for collection), best of 3 runs;
* TRPO collection frames/s: env frames / seconds spent in ``TRPO.collect``;
* TRPO total frames/s: env frames / seconds of whole iterations (collection,
  GAE, natural-gradient step with line search, critic fit);
* collect share: the part of those seconds spent collecting (what is left is
  the update: whether collection is the bottleneck).

The envs: CartPole-v1 and PointMaze_UMaze-v3 (plain Gymnasium ids), and the
goal envs the recognizers train in, ``domain.make_env(goal)`` of gdgr_bench's
three domains (MiniGrid Empty 9x9, PointMaze Four-Rooms, PandaReach), one
fixed goal each. Each env gets a fresh domain, so no cache carries over
between rows (MiniGrid's image cache is the domain's, shared by its envs).

Target: collection >= 0.5x raw.

Usage::

    python benchmarks/trpo.py [--iterations 5] [--raw-steps 20000] [--envs NAME ...]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch
from gdgr_bench.baselines.trpo import TRPO, TRPOConfig

EnvFn = Callable[[], gym.Env]


def raw_steps_per_second(make_env: EnvFn, steps: int, seed: int = 0, repeats: int = 3) -> float:
    """Best of ``repeats`` timings (the machine is shared: best = least disturbed)."""
    return max(_raw_once(make_env, steps, seed) for _ in range(repeats))


def _raw_once(make_env: EnvFn, steps: int, seed: int) -> float:
    env = make_env()
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - t0
    env.close()
    return steps / elapsed


def _gym_id(env_id: str) -> Callable[[], EnvFn]:
    def factory() -> EnvFn:
        if env_id.startswith("PointMaze"):
            from gdgr_bench.domains.pointmaze import _point_maze_env_class

            _point_maze_env_class()  # imports gymnasium_robotics without its Adroit notice
            import gymnasium_robotics

            gym.register_envs(gymnasium_robotics)
        return lambda: gym.make(env_id)

    return factory


def _domain(family: str) -> Callable[[], EnvFn]:
    def factory() -> EnvFn:
        from gdgr_bench.domains import make_domain

        domain = make_domain(family)
        goal = domain.sample_goal(np.random.default_rng(0))
        return lambda: domain.make_env(goal)

    return factory


# name -> (a factory of env makers, raw steps as a share of --raw-steps)
ENVS: dict[str, tuple[Callable[[], EnvFn], float]] = {
    "CartPole-v1": (_gym_id("CartPole-v1"), 1.0),
    "PointMaze_UMaze-v3": (_gym_id("PointMaze_UMaze-v3"), 0.25),
    "gdgr-minigrid": (_domain("minigrid"), 0.5),
    "gdgr-pointmaze": (_domain("pointmaze"), 0.25),
    "gdgr-panda-reach": (_domain("panda-reach"), 0.025),  # ~300 raw steps/s
}


def trpo_rates(make_env: EnvFn, iterations: int, num_envs: int) -> dict[str, float]:
    trainer = TRPO(make_env, TRPOConfig(seed=0, num_envs=num_envs))
    history = trainer.train(iterations)
    trainer.close()
    frames = sum(h["frames"] for h in history)
    collect = sum(h["collect_seconds"] for h in history)
    total = sum(h["seconds"] for h in history)
    return {
        "frames": frames,
        "collect_fps": frames / collect,
        "total_fps": frames / total,
        "collect_share": collect / total,
        "last_return": history[-1]["mean_return"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--raw-steps", type=int, default=20000)
    parser.add_argument("--num-envs", type=int, default=20)
    parser.add_argument("--envs", nargs="+", choices=list(ENVS), default=list(ENVS))
    args = parser.parse_args()
    torch.set_num_threads(1)

    rows = []
    for name in args.envs:
        factory, share = ENVS[name]
        raw = raw_steps_per_second(factory(), max(100, int(args.raw_steps * share)))
        rates = trpo_rates(factory(), args.iterations, args.num_envs)
        rows.append((name, raw, rates))

    header = (
        f"{'env':<20} {'raw steps/s':>12} {'collect f/s':>12} {'x raw':>6} "
        f"{'total f/s':>10} {'x raw':>6} {'collect share':>13} {'frames':>7} {'last return':>12}"
    )
    print(
        f"TRPO, {args.iterations} iterations x 20 episodes, {args.num_envs} env copies, "
        f"torch threads={torch.get_num_threads()}"
    )
    print(header)
    print("-" * len(header))
    for name, raw, r in rows:
        ratio = r["collect_fps"] / raw
        print(
            f"{name:<20} {raw:>12.0f} {r['collect_fps']:>12.0f} {ratio:>6.2f} "
            f"{r['total_fps']:>10.0f} {r['total_fps'] / raw:>6.2f} {r['collect_share']:>13.2f} "
            f"{int(r['frames']):>7d} "
            f"{r['last_return']:>12.2f}  {'PASS' if ratio >= 0.5 else 'FAIL'} (collect >= 0.5x raw)"
        )


if __name__ == "__main__":
    main()
