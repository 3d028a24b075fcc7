"""Observer-env throughput, streaming from the suite cache, beside the raw domain env.

Target: >= 100,000 observer steps/s through ``gymnasium.make``. For scale, the
same loop over a bare Gymnasium env that streams cached arrays is printed too.

    python benchmarks/envs.py
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import torch

import gdgr_bench  # noqa: F401  (registers the envs)
from gdgr_bench.envs import OBSERVER_ENV_IDS
from gdgr_bench.envs.observer import ObserverEnv

torch.set_num_threads(1)
DURATION = 2.0


class BareStreamEnv(gym.Env):
    """The least a streaming env can do: hand out rows of a cached array."""

    def __init__(self, rows: int = 1000, width: int = 148) -> None:
        self.data = np.zeros((rows, width), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (width,), np.float32)
        self.action_space = gym.spaces.Discrete(3)
        self.i = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.i = 0
        return self.data[0].copy(), {}

    def step(self, action):
        self.i += 1
        done = self.i >= len(self.data) - 1
        return self.data[self.i].copy(), 0.0, done, False, {}


def steps_per_second(env: gym.Env, action_fn) -> float:
    env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < DURATION:
        for _ in range(1000):
            _, _, terminated, truncated, _ = env.step(action_fn())
            steps += 1
            if terminated or truncated:
                env.reset()
    return steps / (time.perf_counter() - start)


def main() -> None:
    # The same "module:Class" entry point the package's envs register with.
    gym.register("Bench-BareStream-v0", entry_point=f"{__name__}:BareStreamEnv")
    bare = steps_per_second(gym.make("Bench-BareStream-v0"), lambda: 0)
    print(f"{'env':22s} {'observer steps/s':>16s} {'raw domain steps/s':>18s} {'ratio':>7s}")
    print(f"{'bare stream (ref)':22s} {bare:16,.0f}")
    for env_id in OBSERVER_ENV_IDS:
        env = gym.make(env_id)
        env.reset(seed=0)  # generate/load the cache outside the timing
        observer = steps_per_second(env, lambda: 0)
        observer_env = env.unwrapped
        assert isinstance(observer_env, ObserverEnv), observer_env
        problem = observer_env.problem
        raw_env = problem.domain.make_env(problem.goals[0])
        raw_env.action_space.seed(0)
        action = raw_env.action_space.sample()
        raw = steps_per_second(raw_env, lambda a=action: a)
        verdict = "PASS" if observer >= 100_000 else "FAIL"
        print(
            f"{env_id:22s} {observer:16,.0f} {raw:18,.0f} {observer / raw:7.1f}x  {verdict} (>= 100k)"
        )


if __name__ == "__main__":
    import argparse

    # No options; --help says what the script measures instead of running it.
    argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    ).parse_args()
    main()
