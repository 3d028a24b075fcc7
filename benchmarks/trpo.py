"""Throughput of the TorchRL-based TRPO trainer against its raw Gymnasium env.

For each env (CartPole-v1; PointMaze_UMaze-v3 when gymnasium_robotics imports)
this measures, in one process on one thread:

* raw env steps/s: ``gymnasium.make(id)`` stepped with pre-drawn uniformly
  random actions, resetting on episode end (the ceiling for collection), best
  of 3 runs;
* TRPO collection frames/s: env frames / seconds spent in ``TRPO.collect``;
* TRPO total frames/s: env frames / seconds of whole iterations (collection,
  GAE, natural-gradient step with line search, critic fit).

Target: collection >= 0.5x raw.

Usage::

    PYTHONPATH=. python3 benchmarks/trpo.py [--iterations 5] [--raw-steps 20000]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import torch

try:
    from gdgr_bench.baselines.trpo import TRPO, TRPOConfig
except ModuleNotFoundError:  # not pip-installed: run with PYTHONPATH=<repo root>
    from baselines.trpo import TRPO, TRPOConfig


def raw_steps_per_second(env_id: str, steps: int, seed: int = 0, repeats: int = 3) -> float:
    """Best of ``repeats`` timings (the machine is shared: best = least disturbed)."""
    return max(_raw_once(env_id, steps, seed) for _ in range(repeats))


def _raw_once(env_id: str, steps: int, seed: int) -> float:
    env = gym.make(env_id)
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


def trpo_rates(env_id: str, iterations: int, num_envs: int) -> dict[str, float]:
    trainer = TRPO(lambda: gym.make(env_id), TRPOConfig(seed=0, num_envs=num_envs))
    history = trainer.train(iterations)
    trainer.close()
    frames = sum(h["frames"] for h in history)
    collect = sum(h["collect_seconds"] for h in history)
    total = sum(h["seconds"] for h in history)
    return {
        "frames": frames,
        "collect_fps": frames / collect,
        "total_fps": frames / total,
        "last_return": history[-1]["mean_return"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--raw-steps", type=int, default=20000)
    parser.add_argument("--num-envs", type=int, default=20)
    args = parser.parse_args()
    torch.set_num_threads(1)

    env_ids = ["CartPole-v1"]
    try:
        from gdgr_bench.domains.pointmaze import _point_maze_env_class

        _point_maze_env_class()  # imports gymnasium_robotics without its Adroit notice
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)
        env_ids.append("PointMaze_UMaze-v3")
    except ImportError:
        print("gymnasium_robotics not importable: PointMaze skipped")

    rows = []
    for env_id in env_ids:
        raw_steps = args.raw_steps if env_id.startswith("CartPole") else args.raw_steps // 4
        raw = raw_steps_per_second(env_id, raw_steps)
        rates = trpo_rates(env_id, args.iterations, args.num_envs)
        rows.append((env_id, raw, rates))

    header = (
        f"{'env':<20} {'raw steps/s':>12} {'collect f/s':>12} {'x raw':>6} "
        f"{'total f/s':>10} {'x raw':>6} {'frames':>7} {'last return':>12}"
    )
    print(
        f"TRPO, {args.iterations} iterations x 20 episodes, {args.num_envs} env copies, "
        f"torch threads={torch.get_num_threads()}"
    )
    print(header)
    print("-" * len(header))
    for env_id, raw, r in rows:
        print(
            f"{env_id:<20} {raw:>12.0f} {r['collect_fps']:>12.0f} {r['collect_fps'] / raw:>6.2f} "
            f"{r['total_fps']:>10.0f} {r['total_fps'] / raw:>6.2f} {int(r['frames']):>7d} "
            f"{r['last_return']:>12.2f}"
        )


if __name__ == "__main__":
    main()
