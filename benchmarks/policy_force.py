"""How DRACO's, GC-AURA's and Meta-AURA's PointMaze policies push, beside the actor.

The continuous counterpart of ``policy_agreement.py``. For each goal of
``gdgr/pointmaze-aura-v0`` (Four-Rooms 11x11; ``--maze four-rooms-11x11-grenvs``:
``-v1``'s, the paper's authors' map), the goal's policy is asked for
its action distribution at every step of 10 actor trajectories toward that
goal that no suite uses (``generate_trajectory`` seeds 10000-10009, no
noise). Printed per goal, and as the mean over goals in the last row:

* force: the norm of the policy's mean action clipped to the action box, as
  the simulator clips it, beside the actor's own ``|a|``;
* std: the policy's mean action standard deviation;
* median cosine between that clipped mean and the actor's action.

The paper's Wasserstein distance compares each observed action with the
policy's samples, so a policy that pushes harder than the actor, or
elsewhere, is far from it whatever its goal (see "What the paper's
distances allow" in ``docs/results.md``).

    python benchmarks/policy_force.py --recognizer draco      # shipped policies
    python benchmarks/policy_force.py --recognizer gc-aura
    python benchmarks/policy_force.py --recognizer meta-aura [--memory-dir DIR] \\
        [--config meta_action_cost=0.1 action_cost=0.1]

DRACO and GC-AURA read their shipped memories (``--memory-dir`` for others,
which must hold every goal's policy: nothing is trained). Meta-AURA
fine-tunes each goal as its PointMaze preset does (10 TRPO iterations, about
1 min for the five goals) from the shipped meta-policy or the one in
``--memory-dir`` (a ``scripts/train_meta_aura.py --out DIR``). ``--config``
items (``key=value``, as ``gdgr-bench run --config`` takes them) override the
preset's config fields.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _four_rooms import action_box, adapted_recognizer, add_policy_arguments, four_rooms  # noqa: E402

from gdgr_bench.recognizers import parse_overrides  # noqa: E402
from gdgr_bench.suites.standard import FOUR_ROOMS_GOALS  # noqa: E402

SEEDS = range(10000, 10010)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recognizer", choices=("draco", "gc-aura", "meta-aura"), default="draco")
    add_policy_arguments(parser)
    parser.add_argument(
        "--config", nargs="*", default=[], metavar="KEY=VALUE", help="config fields to override"
    )
    args = parser.parse_args()
    try:
        overrides = parse_overrides(args.config)
    except ValueError as exc:
        parser.error(str(exc))
    torch.set_num_threads(1)
    domain = four_rooms(args.maze)
    goals = [domain.validate_goal(name) for name in FOUR_ROOMS_GOALS]
    recognizer = adapted_recognizer(args.recognizer, domain, goals, args.memory_dir, overrides)
    low, high = action_box(domain)

    print(f"{'goal':>6} {'force':>6} {'actor':>6} {'std':>5} {'cos':>6}")
    rows = []
    for goal in goals:
        steps = [s for seed in SEEDS for s in domain.generate_trajectory(goal, 0.0, seed).steps]
        views = np.stack([np.asarray(s.observation, np.float32).reshape(-1) for s in steps])
        actions = np.stack([np.asarray(s.action, np.float32) for s in steps])
        dist = recognizer.action_distribution(views, goal)
        mean = np.clip(dist.mean.numpy(), low, high)
        force = np.linalg.norm(mean, axis=1)
        actor = np.linalg.norm(actions, axis=1)
        cosine = (mean * actions).sum(1) / (force * actor + 1e-9)
        rows.append(
            (
                float(force.mean()),
                float(actor.mean()),
                float(dist.stddev.numpy().mean()),
                float(np.median(cosine)),
            )
        )
        print(_line(goal.name, rows[-1]))
    print(_line("mean", tuple(np.mean(rows, axis=0))))


def _line(label: str, figures: tuple[float, ...]) -> str:
    force, actor, std, cosine = figures
    return f"{label:>6} {force:6.2f} {actor:6.2f} {std:5.2f} {cosine:6.2f}"


if __name__ == "__main__":
    main()
