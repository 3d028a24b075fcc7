"""Throughput of the TorchRL-based TRPO trainer against its raw Gymnasium env.

For each env this measures, in one process on one thread:

* raw env steps/s: the env stepped with pre-drawn uniformly random actions,
  resetting on episode end (the ceiling for collection), best of 3 runs
  before the training and 3 after it (the VM runs in slow spells: a ceiling
  timed in one could read below the collection timed outside it);
* TRPO collection frames/s: env frames / seconds spent in ``TRPO.collect``;
* TRPO total frames/s: env frames / seconds of whole iterations (collection,
  GAE, natural-gradient step with line search, critic fit);
* collect share: the part of those seconds spent collecting (what is left is
  the update: whether collection is the bottleneck);
* f/call and call us: frames a policy call serves during collection (the
  running episodes), and microseconds a call takes (forward pass and draw);
* free x raw: what collection would reach with a policy that costs nothing.
  After the training, one batch is collected again from the same reset
  seeds, with the policy call replaced by a replay of the actions it drew
  there (best of 3): the same episodes, the same frames, only the env steps
  and the collector's own bookkeeping. A row whose free x raw is below the
  target cannot meet it by any speed-up of the policy call.

The envs: CartPole-v1 and PointMaze_UMaze-v3 (plain Gymnasium ids), and the
goal envs the recognizers train in, ``domain.make_env(goal)`` of gdgr_bench's
three domains (MiniGrid Empty 9x9, PointMaze Four-Rooms, PandaReach), one
fixed goal each. Each env gets a fresh domain, so no cache carries over
between rows (MiniGrid's image cache is the domain's, shared by its envs).

Target: collection >= 0.5x raw.

With ``--against REV`` it asks another question: how much time the trainer
of this checkout takes against the one of git revision ``REV``
(``baselines/trpo.py`` there, loaded as a module of its own). Both train on
each env from the same seeds, rounds alternating which goes first, and the
table gives each one's seconds an iteration, collecting and updating, and
whether the two trained the same weights, bit for bit (a speed-up that
changes them changes every trained policy).

Usage::

    python benchmarks/trpo.py [--iterations 5] [--raw-steps 20000] [--envs NAME ...]
    python benchmarks/trpo.py --against REV [--rounds 4] [--iterations 5] [--envs NAME ...]
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import importlib.util
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gdgr_bench.baselines import trpo as trpo_now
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
    # Collection calls the policy once a loop, on the running episodes' rows:
    # time those calls (forward pass and draw) to say what a frame pays for.
    draw = trainer._sample
    calls = {"n": 0, "seconds": 0.0}

    def timed_draw(x: torch.Tensor) -> np.ndarray:
        t0 = time.perf_counter()
        actions = draw(x)
        calls["seconds"] += time.perf_counter() - t0
        calls["n"] += 1
        return actions

    trainer._sample = timed_draw  # type: ignore[method-assign]
    history = trainer.train(iterations)
    free_fps = _replayed_collect_fps(trainer, draw)
    trainer.close()
    frames = sum(h["frames"] for h in history)
    collect = sum(h["collect_seconds"] for h in history)
    total = sum(h["seconds"] for h in history)
    return {
        "frames": frames,
        "collect_fps": frames / collect,
        "total_fps": frames / total,
        "collect_share": collect / total,
        "frames_per_call": frames / calls["n"],
        "call_us": calls["seconds"] / calls["n"] * 1e6,
        "last_return": history[-1]["mean_return"],
        "free_fps": free_fps,
    }


def _next_of(replay: Iterator[np.ndarray], x: torch.Tensor) -> np.ndarray:
    return next(replay)


def _replayed_collect_fps(trainer: TRPO, draw: Callable[[torch.Tensor], np.ndarray]) -> float:
    """Frames/s of ``trainer.collect`` with the policy's draws replayed at no cost.

    Collects one batch with ``draw`` (the policy) and records its actions,
    then collects again from the same reset seeds (the trainer's generator is
    rewound) with a call that hands back those actions in order: the same
    episodes, without a forward pass or a draw. Best of 3 replays.
    """
    rng_state = trainer._np_rng.bit_generator.state
    drawn: list[np.ndarray] = []

    def recording(x: torch.Tensor) -> np.ndarray:
        drawn.append(draw(x))
        return drawn[-1]

    trainer._sample = recording  # type: ignore[method-assign]
    trainer.collect()
    best = 0.0
    for _ in range(3):
        trainer._sample = functools.partial(_next_of, iter(drawn))  # type: ignore[method-assign]
        trainer._np_rng.bit_generator.state = rng_state
        t0 = time.perf_counter()
        batch, _, _ = trainer.collect()
        best = max(best, batch.batch_size[0] / (time.perf_counter() - t0))
    trainer._sample = draw  # type: ignore[method-assign]
    return best


def trainer_at_revision(rev: str) -> ModuleType:
    """``baselines/trpo.py`` of git revision ``rev``, imported as a module of its own."""
    root = Path(__file__).resolve().parent.parent
    shown = subprocess.run(
        ["git", "-C", str(root), "show", f"{rev}:baselines/trpo.py"],
        capture_output=True,
        text=True,
    )
    if shown.returncode != 0:
        sys.exit(
            f"--against {rev}: git show found no baselines/trpo.py there: {shown.stderr.strip()}"
        )
    with tempfile.TemporaryDirectory(prefix="gdgr-trpo-") as folder:
        path = Path(folder) / "trpo_at_revision.py"
        path.write_text(shown.stdout)
        spec = importlib.util.spec_from_file_location("trpo_at_revision", path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # its dataclasses look their module up
        spec.loader.exec_module(module)
    return module


def _weights_digest(trainer: Any) -> str:
    digest = hashlib.sha256()
    for state in (trainer.policy.state_dict(), trainer.critic.state_dict()):
        for key, value in state.items():
            digest.update(key.encode())
            digest.update(value.detach().numpy().tobytes())
    return digest.hexdigest()


def seconds_per_iteration(
    module: ModuleType, make_env: EnvFn, seed: int, iterations: int, num_envs: int
) -> tuple[float, float, str]:
    """(collect, update) seconds an iteration of ``module``'s TRPO, and its weights' digest."""
    trainer = module.TRPO(make_env, module.TRPOConfig(seed=seed, num_envs=num_envs))
    history = trainer.train(iterations)
    trainer.close()
    collect = sum(h["collect_seconds"] for h in history) / iterations
    update = sum(h["update_seconds"] for h in history) / iterations
    return collect, update, _weights_digest(trainer)


def compare_with_revision(
    rev: str, envs: list[str], iterations: int, rounds: int, num_envs: int
) -> None:
    """Print this checkout's trainer against revision ``rev``'s, env by env."""
    before = trainer_at_revision(rev)
    print(
        f"TRPO of this checkout against {rev}: seconds an iteration, {rounds} rounds x "
        f"{iterations} iterations a trainer, seeds 0..{rounds - 1}, {num_envs} env copies"
    )
    header = (
        f"{'env':<20} {'collect rev / now':>18} {'update rev / now':>17} "
        f"{'total rev / now':>16} {'now / rev':>10}  weights"
    )
    print(header)
    print("-" * len(header))
    for name in envs:
        factory, _ = ENVS[name]
        times: dict[str, list[tuple[float, float]]] = {"rev": [], "now": []}
        same = True
        for seed in range(rounds):
            order = [("rev", before), ("now", trpo_now)]
            digests = {}
            for tag, module in order if seed % 2 == 0 else order[::-1]:
                collect, update, digests[tag] = seconds_per_iteration(
                    module, factory(), seed, iterations, num_envs
                )
                times[tag].append((collect, update))
            same = same and digests["rev"] == digests["now"]
        c_rev, u_rev = (float(np.mean(x)) for x in zip(*times["rev"], strict=True))
        c_now, u_now = (float(np.mean(x)) for x in zip(*times["now"], strict=True))
        print(
            f"{name:<20} {c_rev:>8.3f} / {c_now:<7.3f} {u_rev:>8.3f} / {u_now:<6.3f} "
            f"{c_rev + u_rev:>7.3f} / {c_now + u_now:<6.3f} {(c_now + u_now) / (c_rev + u_rev):>10.2f}  "
            f"{'the same' if same else 'DIFFERENT'}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--raw-steps", type=int, default=20000)
    parser.add_argument("--num-envs", type=int, default=20)
    parser.add_argument("--envs", nargs="+", choices=list(ENVS), default=list(ENVS))
    parser.add_argument(
        "--against", metavar="REV", help="time this trainer against git revision REV's"
    )
    parser.add_argument("--rounds", type=int, default=4, help="with --against: seeds a trainer")
    args = parser.parse_args()
    if args.iterations < 1 or args.rounds < 1:
        parser.error("--iterations and --rounds must be at least 1")
    torch.set_num_threads(1)
    if args.against is not None:
        compare_with_revision(args.against, args.envs, args.iterations, args.rounds, args.num_envs)
        return

    rows = []
    for name in args.envs:
        factory, share = ENVS[name]
        raw_steps = max(100, int(args.raw_steps * share))
        raw = raw_steps_per_second(factory(), raw_steps)
        rates = trpo_rates(factory(), args.iterations, args.num_envs)
        raw = max(raw, raw_steps_per_second(factory(), raw_steps))
        rows.append((name, raw, rates))

    header = (
        f"{'env':<20} {'raw steps/s':>12} {'collect f/s':>12} {'x raw':>6} "
        f"{'total f/s':>10} {'x raw':>6} {'collect share':>13} {'f/call':>6} {'call us':>7} "
        f"{'frames':>7} {'last return':>12} {'free x raw':>10}"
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
            f"{r['frames_per_call']:>6.1f} {r['call_us']:>7.0f} {int(r['frames']):>7d} "
            f"{r['last_return']:>12.2f} {r['free_fps'] / raw:>10.2f}  "
            f"{'PASS' if ratio >= 0.5 else 'FAIL'} (collect >= 0.5x raw)"
        )


if __name__ == "__main__":
    main()
