"""Observer-env throughput, streaming from the suite cache, beside the raw domain env.

Target: >= 100,000 observer steps/s through ``gymnasium.make``. For scale, the
same loop over a bare Gymnasium env that streams cached arrays is printed too.
Each figure is the median of ROUNDS timed rounds, with their range beside it:
on a shared machine one round can run at half speed.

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
ROUNDS, DURATION = 5, 0.5  # seconds a round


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


def steps_per_second(env: gym.Env, action_fn) -> tuple[float, float, float]:
    """Median, lowest and highest steps/s over ROUNDS rounds of DURATION seconds.

    One more round runs first, untimed: this VM's CPUs take a second or two of
    load to come up to speed (a bare Python loop here speeds up 1.5x).
    """
    env.reset(seed=0)
    rates = []
    for _ in range(ROUNDS + 1):
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < DURATION:
            for _ in range(100):  # PandaReach runs ~300 raw steps/s
                _, _, terminated, truncated, _ = env.step(action_fn())
                steps += 1
                if terminated or truncated:
                    env.reset()
        rates.append(steps / (time.perf_counter() - start))
    rates = rates[1:]  # the warm-up round
    return float(np.median(rates)), min(rates), max(rates)


def _rate(rates: tuple[float, float, float]) -> str:
    median, low, high = rates
    return f"{median:,.0f} [{low:,.0f}-{high:,.0f}]"


def main() -> None:
    # The same "module:Class" entry point the package's envs register with.
    gym.register("Bench-BareStream-v0", entry_point=f"{__name__}:BareStreamEnv")
    bare = steps_per_second(gym.make("Bench-BareStream-v0"), lambda: 0)
    print(
        f"{'env':22s} {'observer steps/s [range]':>30s} {'raw domain steps/s [range]':>30s} {'ratio':>7s}"
    )
    print(f"{'bare stream (ref)':22s} {_rate(bare):>30s}")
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
        verdict = "PASS" if observer[0] >= 100_000 else "FAIL"
        print(
            f"{env_id:22s} {_rate(observer):>30s} {_rate(raw):>30s} "
            f"{observer[0] / raw[0]:7.1f}x  {verdict} (median >= 100k)"
        )


if __name__ == "__main__":
    import argparse

    # No options; --help says what the script measures instead of running it.
    argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    ).parse_args()
    main()
