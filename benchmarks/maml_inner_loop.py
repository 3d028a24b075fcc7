"""MAML's own adaptation, on the held-out goals and on tasks of the meta-training prior.

Meta-AURA's meta-policy is meta-trained (MAML-TRPO, :mod:`gdgr_bench.baselines.maml`)
for one adaptation: ``adapt_steps`` SGD steps, each on ``adapt_bsz`` fresh
episodes. The meta-objective is the return *after* that adaptation, so it can
only teach the init something on tasks where some of those episodes earn the
reward. This script runs exactly that adaptation
(:meth:`~gdgr_bench.baselines.maml.MAMLTRPO.sample_task`, the meta-policy's own
hyper-parameters from its sidecar) from the shipped meta-policy and from a
fresh initialisation, and prints per task the share of each batch's episodes
that reach the goal and their mean return in the domain's own reward. Batch 0
is before adaptation; the last is MAML's validation batch, after the last step.

Three sets of tasks, every episode from the domain's start:

* ``held-out``: the goals of :mod:`adaptation_curves` in the family's test
  domain (PointMaze Four-Rooms 11x11: 1x9, 1x6, 4x9, 9x1, 9x9; MiniGrid Empty
  9x9: 7x7, 7x1, 4x7), which Meta-AURA is scored on;
* ``test``: every (domain, goal) of the test split (seed 0) of the suite the
  meta-policy's prior comes from, other than the held-out domain (PointMaze:
  two held-out mazes of the prior's sizes; MiniGrid: four lava layouts);
* ``prior``: ``--prior-tasks`` tasks (domain, goal) of the prior the
  meta-policy was meta-trained on (the suite its sidecar names), drawn by
  meta-training's own :func:`~gdgr_bench.baselines.meta_aura.draw_task` from a
  fixed generator.

The training aids are the meta-training's (its sidecar's
``meta_reward_shaping``; shipped: PointMaze none, MiniGrid 1.0) unless
``--reward-shaping`` says otherwise; the success rates never depend on them.
The fresh init is the one :class:`~gdgr_bench.baselines.maml.MAMLTRPO` builds
from the config's seed.

Usage::

    python benchmarks/maml_inner_loop.py --family pointmaze --seeds 8 --prior-tasks 20  # 15 min
    python benchmarks/maml_inner_loop.py --family minigrid --seeds 8 --prior-tasks 20   # 3 min

Results go to ``<out>/<family>_inner_loop.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from adaptation_curves import SETTINGS, DomainReturns  # noqa: E402
from gdgr_bench.baselines.deep_common import training_env
from gdgr_bench.baselines.maml import MAMLTRPO, MAMLConfig
from gdgr_bench.baselines.meta_aura import MEMORY_DIR, draw_task, load_memory
from tqdm import tqdm

from gdgr_bench.core import Goal
from gdgr_bench.domains import make_domain
from gdgr_bench.suites import get_suite

ARMS = ("meta", "scratch")


def adapt_once(
    domain: Any,
    goal: Goal,
    arm: str,
    seed: int,
    config: MAMLConfig,
    state: dict[str, torch.Tensor],
    shaping: float,
) -> tuple[np.ndarray, np.ndarray]:
    """One inner loop on ``(domain, goal)``.

    Returns:
        ``(success, returns)``, each ``(adapt_steps + 1,)``: the share of each
        batch's episodes that reached the goal and their mean domain return.
    """
    returns: list[float] = []
    successes: list[bool] = []
    monitors: list[DomainReturns] = []

    def make_env() -> gym.Env:
        # DomainReturns sits under the shaping: it logs the task's own reward.
        monitors.append(DomainReturns(domain.make_env(goal), returns, successes))
        return training_env(monitors[-1], domain, goal, shaping, config.gamma, 0.0)

    maml = MAMLTRPO(lambda _rng: make_env, config)
    if arm == "meta":
        maml.load_policy_state_dict(state)
    maml.sample_task(make_env, seed)
    for monitor in monitors:
        monitor.flush()
    # Episodes are logged batch by batch: a batch's cut episodes are flushed
    # when the next batch resets their envs, before any of its episodes end.
    shape = (config.adapt_steps + 1, config.adapt_bsz)
    if len(returns) != shape[0] * shape[1]:
        raise RuntimeError(f"logged {len(returns)} episodes, expected {shape[0] * shape[1]}")
    success = np.asarray(successes, dtype=float).reshape(shape).mean(axis=1)
    return success, np.asarray(returns).reshape(shape).mean(axis=1)


def task_list(
    family: str, meta: dict[str, Any], prior_tasks: int, test_tasks: int | None
) -> list[dict[str, Any]]:
    """The held-out goals, the test split's other tasks, then draws from the prior.

    Args:
        family: A key of :data:`adaptation_curves.SETTINGS`.
        meta: The meta-policy's sidecar (its ``suite_id`` names the prior).
        prior_tasks: Tasks drawn from the prior.
        test_tasks: At most this many (domain, goal) pairs of the suite's test
            split (seed 0) whose domain is not the held-out one, in stream
            order (``None``: all of them).
    """
    test = make_domain(SETTINGS[family]["domain"])
    tasks = [
        {"set": "held-out", "domain": test, "goal": test.validate_goal(g), "name": g}
        for g in SETTINGS[family]["goals"]
    ]
    suite = get_suite(meta["suite_id"])
    seen: set[str] = set()
    for problem, _, _ in suite.sequence(0, split="test"):
        domain = problem.domain
        if domain.spec == test.spec:
            continue
        for goal in problem.goals:
            key = json.dumps([domain.spec, goal.name], sort_keys=True)
            if key in seen or (test_tasks is not None and len(seen) >= test_tasks):
                continue
            seen.add(key)
            name = f"test[{domain.domain_id.split('/')[1][:6]}] {goal.name}"
            tasks.append({"set": "test", "domain": domain, "goal": goal, "name": name})
    prior = list(suite.prior())
    rng = np.random.default_rng(0)
    for _ in range(prior_tasks):
        index, goal = draw_task(prior, rng)
        name = f"prior[{index}] {goal.name}"
        tasks.append({"set": "prior", "domain": prior[index], "goal": goal, "name": name})
    return tasks


def _row(label: str, values: np.ndarray, fmt: str) -> str:
    return f"{label} " + " ".join(format(v, fmt) for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=("minigrid", "pointmaze"), default="pointmaze")
    parser.add_argument("--seeds", type=int, default=8, help="inner loops per task and arm")
    parser.add_argument("--prior-tasks", type=int, default=20)
    parser.add_argument(
        "--test-tasks", type=int, default=None, help="at most this many test-split tasks"
    )
    parser.add_argument("--arms", nargs="+", choices=ARMS, default=list(ARMS))
    parser.add_argument("--memory-dir", default=str(MEMORY_DIR))
    parser.add_argument(
        "--reward-shaping",
        type=float,
        default=None,
        help="shaping of every task (default: the meta-training's, from the sidecar)",
    )
    parser.add_argument("--out", default="out/maml_inner_loop")
    args = parser.parse_args()
    torch.set_num_threads(1)
    state, meta = load_memory(Path(args.memory_dir), args.family)
    config = MAMLConfig.from_dict(meta["maml_config"])
    shaping = args.reward_shaping
    if shaping is None:
        shaping = float(meta.get("meta_reward_shaping") or 0.0)
    tasks = task_list(args.family, meta, args.prior_tasks, args.test_tasks)
    print(
        f"{args.family}: meta-policy of {meta.get('meta_iterations')} MAML-TRPO iterations on "
        f"{meta['suite_id']}; inner loop {config.adapt_steps} steps x {config.adapt_bsz} "
        f"episodes (adapt_lr {config.adapt_lr}, episodes cut at "
        f"{config.max_episode_steps or 'the env limit'}), shaping {shaping}, "
        f"{args.seeds} seeds per task and arm"
    )
    results: list[dict[str, Any]] = []
    start = time.perf_counter()
    jobs = [(t, arm) for t in tasks for arm in args.arms]
    for task, arm in tqdm(jobs, desc="inner loops", unit="task"):
        runs = [
            adapt_once(task["domain"], task["goal"], arm, 1000 + s, config, state, shaping)
            for s in range(args.seeds)
        ]
        success = np.mean([r[0] for r in runs], axis=0)
        returns = np.mean([r[1] for r in runs], axis=0)
        results.append(
            {
                "set": task["set"],
                "task": task["name"],
                "arm": arm,
                "success": success.tolist(),
                "return": returns.tolist(),
            }
        )
        tqdm.write(
            f"{task['set']:>8} {task['name']:<22} {arm:>7}  "
            + _row("success", success, ".3f")
            + "  "
            + _row("return", returns, "8.2f")
        )
    print("mean over tasks, batch 0 (before) .. last (after adaptation):")
    for task_set in ("held-out", "test", "prior"):
        for arm in args.arms:
            rows = [r for r in results if r["set"] == task_set and r["arm"] == arm]
            if not rows:
                continue
            success = np.mean([r["success"] for r in rows], axis=0)
            returns = np.mean([r["return"] for r in rows], axis=0)
            reached = np.mean([max(r["success"]) > 0 for r in rows])
            print(
                f"  {task_set:>8} {arm:>7} ({len(rows)} tasks): "
                + _row("success", success, ".3f")
                + "  "
                + _row("return", returns, "8.2f")
                + f"; tasks where some episode reached the goal: {reached:.0%}"
            )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{args.family}_inner_loop.json"
    payload = {
        "family": args.family,
        "memory": {k: meta.get(k) for k in ("suite_id", "meta_iterations", "prior_hash")},
        "maml_config": meta["maml_config"],
        "reward_shaping": shaping,
        "seeds": args.seeds,
        "results": results,
    }
    path.write_text(json.dumps(payload, indent=1))
    print(f"{time.perf_counter() - start:.0f} s; results: {path}")


if __name__ == "__main__":
    main()
