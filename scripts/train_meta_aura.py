"""Train and ship Meta-AURA's MAML-TRPO meta-policy for one domain family.

Runs exactly what a cold ``MetaAuraRecognizer.init_memory`` runs (same
:func:`meta_train`, same per-family hyper-parameters of the paper) on a suite's
prior domains, and writes ``baselines/memories/meta-aura/<family>.pt`` (a torch
state_dict) + ``<family>.json`` (config, suite id and hash, prior hash, seed,
cost, per-iteration returns). The memory is rewritten every ``--checkpoint``
iterations, so a run stopped early still leaves a usable meta-policy, and a
training checkpoint beside it (``<family>.s<seed>.checkpoint.pt``) lets the same
command resume an interrupted run where it stopped, to the uninterrupted
meta-policy bit for bit; it is removed once the run is done.

Usage, from the root of a checkout installed with ``pip install -e .`` (the
memory goes into that checkout's ``baselines/``; see ``_checkout.py``)::

    nohup python3 scripts/train_meta_aura.py --suite gdgr/minigrid-dynamic-v0 \
        --minutes 40 > /tmp/meta_minigrid.log 2>&1 &

``--random-mazes N`` (PointMaze) meta-trains on N random mazes of the prior's
kind instead of the suite's 8, as a cold run with ``meta_random_mazes=N``
does; ``--random-layouts N`` (MiniGrid) likewise on N random 9x9 layouts of
0-4 lava tiles (``meta_random_layouts=N``). Both are experiments: the sidecar
records that prior's hash, which a shipped run checks with the same option.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import torch
from _checkout import require_this_checkout
from gdgr_bench.baselines.deep_common import training_preset
from gdgr_bench.baselines.maml import MAMLTRPO
from gdgr_bench.baselines.meta_aura import (
    MEMORY_DIR,
    META_TRAINING_AIDS,
    MetaAuraConfig,
    maml_config_for,
    meta_policy_sidecar,
    meta_train,
    meta_training_checkpoint,
    prior_hash,
    random_prior,
    save_memory,
)

from gdgr_bench.suites import get_suite


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="gdgr/minigrid-dynamic-v0")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--iterations",
        type=int,
        default=None,
        help="default: the family's training preset, else the paper's (150 / 50)",
    )
    parser.add_argument("--minutes", type=float, default=60.0, help="wall-clock cap")
    parser.add_argument("--checkpoint", type=int, default=10)
    parser.add_argument("--out", default=str(MEMORY_DIR))
    parser.add_argument(
        "--meta-reward-shaping",
        type=float,
        default=None,
        help="MetaAuraConfig.meta_reward_shaping (default: the family's training preset)",
    )
    parser.add_argument(
        "--meta-exploring-starts",
        type=float,
        default=None,
        help="MetaAuraConfig.meta_exploring_starts (default: the family's training preset)",
    )
    parser.add_argument(
        "--meta-action-cost",
        type=float,
        default=None,
        help="MetaAuraConfig.meta_action_cost (continuous actions; default: the family's "
        "training preset)",
    )
    parser.add_argument(
        "--override", action="append", default=[], help="MAMLConfig field=JSON value (repeatable)"
    )
    parser.add_argument(
        "--random-mazes",
        type=int,
        default=0,
        help="MetaAuraConfig.meta_random_mazes (PointMaze): meta-train on this many "
        "random 6x6-9x9 mazes (from --seed) instead of the suite's prior",
    )
    parser.add_argument(
        "--random-layouts",
        type=int,
        default=0,
        help="MetaAuraConfig.meta_random_layouts (MiniGrid): meta-train on this many "
        "random 9x9 layouts of 0-4 lava tiles (from --seed) instead of the suite's prior",
    )
    args = parser.parse_args()
    random_flag = {"pointmaze": args.random_mazes, "minigrid": args.random_layouts}
    flag_names = {"pointmaze": "--random-mazes", "minigrid": "--random-layouts"}
    asked = [family for family, count in random_flag.items() if count]
    if len(asked) > 1:
        parser.error("--random-mazes and --random-layouts exclude each other")
    if Path(args.out).resolve() == MEMORY_DIR.resolve():  # the package's own folder
        if asked:
            parser.error(
                f"{flag_names[asked[0]]} is an experiment: give --out a folder of your own "
                "(the shipped meta-policy is trained on the suite's prior)"
            )
        require_this_checkout(MEMORY_DIR)
    torch.set_num_threads(1)

    suite = get_suite(args.suite)
    prior = suite.sequence(seed=0).prior_domains
    family = prior[0].family
    if asked and asked[0] != family:
        parser.error(f"{flag_names[asked[0]]} needs a {asked[0]} suite; {args.suite} is {family}")
    # Start from the config a cold InitMemory under `gdgr-bench run` uses (the
    # family preset), so the default run retrains what is shipped; flags given
    # override it, --override items on top of the preset's meta_overrides.
    preset = MetaAuraConfig(**training_preset("meta-aura", family))
    overrides = dict(preset.meta_overrides)
    for item in args.override:
        key, _, value = item.partition("=")
        overrides[key] = json.loads(value)  # numbers, true/false, null
    flags = {
        "meta_iterations": args.iterations,
        "meta_reward_shaping": args.meta_reward_shaping,
        "meta_exploring_starts": args.meta_exploring_starts,
        "meta_action_cost": args.meta_action_cost,
        "meta_random_mazes": args.random_mazes or None,
        "meta_random_layouts": args.random_layouts or None,
        "seed": args.seed,
    }
    config = replace(
        preset,
        meta_overrides=overrides,
        **{name: value for name, value in flags.items() if value is not None},
    )
    drawn = random_prior(config)
    if drawn is not None:
        prior = drawn[0]
    maml_config = maml_config_for(family, config, args.seed)
    print(f"{family}: {len(prior)} prior domains, {maml_config}", flush=True)
    start = time.perf_counter()
    checkpoint = meta_training_checkpoint(
        args.out, family, prior_hash(prior), maml_config, config, args.checkpoint
    )

    def save(maml_obj: MAMLTRPO) -> None:
        extra = {
            "suite_id": suite.suite_id,
            "suite_hash": suite.content_hash,
            "history": [
                {k: round(h[k], 4) for k in ("iteration", "pre_return", "post_return", "accepted")}
                for h in maml_obj.history
            ],
            "trained_by": "scripts/train_meta_aura.py",
        }
        for name in ("meta_random_mazes", "meta_random_layouts"):
            if getattr(config, name):
                extra[name] = getattr(config, name)
        sidecar = meta_policy_sidecar(
            maml_obj.config,
            seed=args.seed,
            prior_hash=prior_hash(prior),
            aids={name: getattr(config, name) for name in META_TRAINING_AIDS},
            iterations=maml_obj.iteration,
            env_steps=maml_obj.total_frames,
            seconds=maml_obj.resumed_seconds + time.perf_counter() - start,
            extra=extra,
        )
        save_memory(args.out, family, maml_obj.policy_state_dict(), sidecar)

    def callback(maml_obj: MAMLTRPO, stats: dict[str, float]) -> bool:
        print(
            f"it {int(stats['iteration']):4d}  pre {stats['pre_return']:9.4f}  "
            f"post {stats['post_return']:9.4f}  acc {stats['accepted']:.0f} "
            f"frac {stats['step_fraction']:.3f}  kl {stats['kl']:.4f}  "
            f"frames {int(stats['total_frames'])}  {stats['seconds']:.1f}s  "
            f"elapsed {(time.perf_counter() - start) / 60:.1f}min",
            flush=True,
        )
        if int(stats["iteration"]) % args.checkpoint == 0:
            save(maml_obj)
        return False

    maml = meta_train(
        prior,
        maml_config,
        seconds=args.minutes * 60.0,
        callback=callback,
        reward_shaping=config.meta_reward_shaping,
        exploring_starts=config.meta_exploring_starts,
        action_cost=config.meta_action_cost,
        checkpoint=checkpoint,
    )
    save(maml)
    checkpoint.discard()  # the memory is the product; nothing left to resume
    print(
        f"done: {maml.iteration} iterations, {maml.total_frames} env steps, "
        f"{(time.perf_counter() - start) / 60:.1f} min -> {Path(args.out) / family}.pt",
        flush=True,
    )


if __name__ == "__main__":
    main()
