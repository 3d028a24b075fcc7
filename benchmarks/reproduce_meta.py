"""Meta-AURA's recognition runs: meta-aura (shipped memory) vs draco and gc-aura vs the oracle.

Runs, through the harness (``gdgr_bench.harness.evaluate``), on
``gdgr/minigrid-aura-v0``, ``gdgr/pointmaze-aura-v0`` and ``-v1`` (the
authors' Four-Rooms map) and the test splits of ``gdgr/minigrid-dynamic-v0``
and ``gdgr/pointmaze-dynamic-v0``:

* ``meta-aura`` with ``memory="shipped"`` (the MAML-TRPO meta-policy of
  ``baselines/memories/meta-aura/``; InitMemory costs nothing) and
  ``--meta-iterations`` TRPO fine-tuning iterations per goal;
* ``draco``, TRPO from scratch per goal, ``--draco-iterations``
  iterations (by default the same budget as Meta-AURA, so the table compares
  equal fine-tuning budgets, not the paper's 350 / 1000 iterations);
* ``gc-aura`` (MiniGrid suites only, unless named in ``--recognizers``: a
  PointMaze policy trains for 30 min a maze), cold: DomainAdaptation trains
  one goal-conditioned policy per new domain, its preset's 600 iterations
  (about 1 min), and every goal is zero-shot;
* ``oracle``, the privileged Bayes ceiling (exact actor likelihood).

Prints one table: top-1 accuracy and macro F1 (final guess) per
observability level, the total adaptation cost (env steps of every phase but
inference, mean over seeds) and, on the paper's suites, the paper's
Meta-AURA F-score beside the accuracy (MiniGrid 0.90 at 10%, 1.00 at 30%;
PointMaze 0.90 at 1%, 1.00 at 3%; the dynamic suites are not the paper's and
get none). Results files are written to ``--out`` (journaled: a rerun resumes
or reuses them, and stops with an error naming the difference if they belong to
a run with other settings) and then submitted to the leaderboard store
(``leaderboard/submissions/<suite>__<recognizer>__<hash12>.json``, validated),
replacing the earlier reference row of that suite and recognizer unless the
run lacks one of that row's seeds (``--no-submit`` to skip). Only the rows this script makes are submitted: every
Meta-AURA row, and DRACO, GC-AURA and the oracle on the dynamic suites
(:func:`owns_row`); on the paper's suites their rows come from
``reproduce_continuous.py`` and ``reproduce_minigrid.py``.

Usage::

    PYTHONPATH=. python3 benchmarks/reproduce_meta.py --suites minigrid-aura minigrid-dynamic
    PYTHONPATH=. python3 benchmarks/reproduce_meta.py --suites pointmaze-dynamic \
        --seeds 0 1 --workers 2
    PYTHONPATH=. python3 benchmarks/reproduce_meta.py --suites minigrid-dynamic \
        --seeds 0 1 2 --workers 2 --recognizers gc-aura
    PYTHONPATH=. python3 benchmarks/reproduce_meta.py --suites pointmaze-aura \
        --seeds 10 11 12 13 --workers 2 --recognizers meta-aura,draco \
        --meta-iterations 100 --until-success 0.95
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import submit_reference  # noqa: E402
from gdgr_bench.baselines.meta_aura import MEMORY_DIR, MetaAuraConfig, load_memory  # noqa: E402
from gdgr_bench.baselines.trpo import TRPOConfig  # noqa: E402

from gdgr_bench.harness import evaluate  # noqa: E402
from gdgr_bench.harness.aggregates import ADAPTATION_PHASES, point_scores  # noqa: E402
from gdgr_bench.harness.compare import compare_results  # noqa: E402
from gdgr_bench.suites import get_suite  # noqa: E402

SUITES = {
    "minigrid-aura": ("gdgr/minigrid-aura-v0", "test"),
    "minigrid-dynamic": ("gdgr/minigrid-dynamic-v0", "test"),
    "pointmaze-aura": ("gdgr/pointmaze-aura-v0", "test"),
    "pointmaze-aura-v1": ("gdgr/pointmaze-aura-v1", "test"),
    "pointmaze-dynamic": ("gdgr/pointmaze-dynamic-v0", "test"),
}
#: The paper's Meta-AURA F-score per observability (Tables 2 and 3): one score
#: a problem, 1 if its guess is right, so top-1 accuracy is its like.
_TABLE_3_META = {0.01: 0.90, 0.03: 1.00}
PAPER = {
    "gdgr/minigrid-aura-v0": {0.1: 0.90, 0.3: 1.00},
    "gdgr/pointmaze-aura-v0": _TABLE_3_META,
    "gdgr/pointmaze-aura-v1": _TABLE_3_META,  # the paper's Four-Rooms is its authors' map
}
#: The recognizers compared, in table order.
ARMS = ("meta-aura", "draco", "gc-aura", "oracle")
#: ``--until-success``'s window, Meta-AURA's default; DRACO gets the same window
#: and waits for it to fill, as Meta-AURA's fine-tune does.
SUCCESS_WINDOW = MetaAuraConfig().finetune_success_window


def scores_by_observability(records: list[dict]) -> dict[float, tuple[float, float]]:
    """Top-1 accuracy and macro F1 of the final guesses per observability level.

    The harness's point values (:func:`point_scores`) of each level's records:
    a failed problem counts wrong, against its true goal's recall alone.
    """
    levels: dict[float, list[dict]] = {}
    for r in records:
        levels.setdefault(float(r["tags"]["observability"]), []).append(r)
    scores = {p: point_scores(rows)["overall"] for p, rows in sorted(levels.items())}
    return {p: (block["accuracy"], block["f1"]) for p, block in scores.items()}


def total_env_steps(aggregates: dict) -> float:
    """Env steps a seed of every phase but inference."""
    cost = aggregates["cost"]
    return float(sum(cost[p]["env_steps"] for p in ADAPTATION_PHASES if p in cost))


def run_one(name: str, overrides: dict, suite: str, split: str, seeds, out: Path, workers: int = 1):
    start = time.perf_counter()
    path = out / f"{name}__{suite.replace('/', '_')}.json"
    # resume=True loads a finished file only if it is this very run (suite,
    # seeds, config); one from other overrides is a ValueError naming the
    # difference, never silently reused.
    results = evaluate(
        name,
        suite,
        seeds=seeds,
        split=split,
        out=path,
        resume=True,
        progress=False,
        workers=workers,
        config_overrides=overrides or None,
        preset=True,
    )
    data = results.to_dict()
    by_level = scores_by_observability(data["records"])
    return {
        "recognizer": name,
        "suite": suite,
        "accuracy": {p: acc for p, (acc, _) in by_level.items()},
        "f1": {p: f1 for p, (_, f1) in by_level.items()},
        "f1_overall": data["aggregates"]["overall"]["f1"]["mean"],
        "env_steps": total_env_steps(data["aggregates"]),
        "adapt_goals_iterations": data["aggregates"]["cost"]["adapt_goals"]["grad_updates"],
        "failed": data["aggregates"]["n_failed"],
        "n": data["aggregates"]["n_problems"],
        "seconds": time.perf_counter() - start,
        "path": str(path),
    }


def owns_row(suite_key: str, name: str) -> bool:
    """Whether this script makes the reference row of ``name`` on that suite.

    It makes every Meta-AURA row and the DRACO, GC-AURA and oracle rows of
    the dynamic suites. On the paper's suites those rows come from
    ``reproduce_continuous.py`` (DRACO's and GC-AURA's shipped policies) and
    ``reproduce_minigrid.py``; the DRACO arm here (as many fine-tune
    iterations as Meta-AURA) and the cold GC-AURA arm are comparisons,
    printed, not submitted: they would replace rows of another config.
    """
    return name == "meta-aura" or suite_key.endswith("-dynamic")


def submit(root: Path, path: Path) -> str:
    """Store a results file as the reference row of its suite and recognizer.

    Returns the stored name, or why it was not stored.
    """
    from gdgr_bench.leaderboard.store import SubmissionError

    try:
        return str(submit_reference(path, root))
    except SubmissionError as exc:
        return f"not submitted: {exc}"


def paired_lines(rows: list[dict]) -> list[str]:
    """Per suite, each other recognizer's difference from Meta-AURA on the same problems.

    Macro F1 over all problems, ``meta-aura - other``, with the paired interval
    of ``gdgr-bench compare`` (the same problems drawn for both).
    """
    lines = []
    for suite in dict.fromkeys(row["suite"] for row in rows):
        arms = {r["recognizer"]: r["path"] for r in rows if r["suite"] == suite}
        meta = arms.pop("meta-aura", None)
        if meta is None:
            continue
        for name, path in arms.items():
            d = compare_results(meta, path).rows[0].scores["f1"]
            lines.append(
                f"{suite}: meta-aura - {name}, macro F1 on the same problems: "
                f"{d.mean:+.3f} [{d.low:+.3f}, {d.high:+.3f}] (paired 95%)"
            )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suites", nargs="+", choices=sorted(SUITES), default=sorted(SUITES))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--meta-iterations", type=int, default=10)
    parser.add_argument("--draco-iterations", type=int, default=None, help="default: same")
    parser.add_argument(
        "--recognizers",
        default=None,
        help="comma list of meta-aura, draco, gc-aura, oracle (default: all four on "
        "MiniGrid suites, all but gc-aura on PointMaze)",
    )
    parser.add_argument(
        "--draco-memory",
        choices=("cold", "shipped"),
        default="cold",
        help="cold: DRACO trains (and pays for) every goal; shipped: its stored policies",
    )
    parser.add_argument(
        "--until-success",
        type=float,
        default=None,
        metavar="RATE",
        help="both arms fine-tune each goal until its training episodes of the last "
        f"{SUCCESS_WINDOW} iterations reach the goal at RATE (DRACO's PointMaze rule: "
        "0.95), at most the iterations above; compares what each init needs to get there "
        "(rows not submitted)",
    )
    parser.add_argument("--workers", type=int, default=1, help="seeds run in parallel")
    parser.add_argument("--out", default="out/reproduce_meta")
    parser.add_argument("--leaderboard", default="leaderboard", help="'' to skip submitting")
    parser.add_argument(
        "--no-submit", action="store_true", help="do not touch leaderboard/ (as --leaderboard '')"
    )
    args = parser.parse_args()
    if args.no_submit:
        args.leaderboard = ""
    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    draco_iterations = args.draco_iterations or args.meta_iterations
    until = args.until_success
    if until is not None and not 0 < until <= 1:
        parser.error(f"--until-success must lie in (0, 1], got {until}")
    wanted = args.recognizers.split(",") if args.recognizers else None
    unknown = sorted(set(wanted or ()) - set(ARMS))
    if unknown:
        parser.error(f"unknown recognizer(s) {unknown}; choose from {', '.join(ARMS)}")

    def names_for(suite_key: str) -> list[str]:
        if wanted is not None:
            return [name for name in ARMS if name in wanted]
        # A GC-AURA PointMaze policy trains for about 30 min a maze.
        return [n for n in ARMS if n != "gc-aura" or suite_key.startswith("minigrid")]

    def overrides_for(name: str, suite_key: str) -> dict:
        # This run's budgets, over the suite family's training preset that
        # run_one starts from (PointMaze: reward shaping in fine-tuning;
        # MiniGrid: random starts in meta-training, which the shipped
        # memory skips).
        if name == "meta-aura":
            meta = {"memory": "shipped", "finetune_iterations": args.meta_iterations}
            if until is not None:
                meta["finetune_success_target"] = until
            return meta
        if name == "draco":
            # No exploring starts (MiniGrid DRACO's preset at its 350
            # iterations): like the meta-policy's fine-tunes, every arm starts
            # from the domain's start. At 10 iterations random starts are not
            # learned: F1 0.27 / 0.69 against 0.63 / 0.76 on minigrid-dynamic.
            draco = {
                "iterations": draco_iterations,
                "memory": args.draco_memory,
                "exploring_starts": 0.0,
            }
            if suite_key.startswith("minigrid"):
                # The paper's surrogate and discount, as in Meta-AURA's
                # fine-tunes (and the MiniGrid preset's TRPO before its
                # entropy bonus, so this arm's leaderboard row stands). The
                # preset's bonus and gamma 0.9 are for DRACO's 350
                # iterations: the Boltzmann fixed point takes that long.
                draco["trpo"] = TRPOConfig(num_envs=10)
            if until is not None:
                # Meta-AURA's rule exactly: its minimum is the 10-iteration
                # window (DRACO's PointMaze preset waits for 30).
                draco |= {
                    "success_target": until,
                    "success_window": SUCCESS_WINDOW,
                    "min_iterations": SUCCESS_WINDOW,
                }
            return draco
        if name == "gc-aura":
            # Cold: its DomainAdaptation is the cost this table compares.
            return {"memory": "cold"}
        return {}

    rows = []
    for key in args.suites:
        suite, split = SUITES[key]
        for name in names_for(key):
            overrides = overrides_for(name, key)
            row = run_one(name, overrides, suite, split, tuple(args.seeds), out, args.workers)
            if args.leaderboard and owns_row(key, name) and until is None:
                row["submitted"] = submit(Path(args.leaderboard), Path(row["path"]))
            rows.append(row)
            print(json.dumps(row), flush=True)
    print()
    at_most = "" if until is None else "at most "
    print(
        f"Meta-AURA fine-tune: {at_most}{args.meta_iterations} TRPO iterations per goal "
        f"(shipped meta-policy); DRACO: {at_most}{draco_iterations} iterations from scratch "
        f"(memory {args.draco_memory}); GC-AURA: cold, one goal-conditioned policy per "
        f"domain, goals zero-shot; seeds {args.seeds}"
    )
    header = (
        f"{'suite':28} {'recognizer':10} {'obs':>5} {'acc':>6} {'paper':>6} {'F1':>6} "
        f"{'env steps':>11}"
    )
    print(header)
    print("-" * len(header))
    for row in rows:
        for i, (p, f1) in enumerate(row["f1"].items()):
            on_paper = row["recognizer"] == "meta-aura" and row["suite"] in PAPER
            paper = PAPER[row["suite"]].get(p) if on_paper else None
            steps = f"{row['env_steps']:11.0f}" if i == 0 else " " * 11
            print(
                f"{row['suite'] if i == 0 else '':28} {row['recognizer'] if i == 0 else '':10} "
                f"{p:5.2f} {row['accuracy'][p]:6.3f} {'' if paper is None else f'{paper:.2f}':>6} "
                f"{f1:6.3f} {steps}"
            )
    print(
        "(acc: top-1 accuracy; paper: Meta-AURA's published F-score at that observability, "
        "one score a problem, so accuracy's like; F1: macro F1 over the goals)"
    )
    for line in paired_lines(rows):
        print(line)
    if until is not None:
        print(
            f"Each goal fine-tuned until {until:.0%} training success over "
            f"{SUCCESS_WINDOW} iterations."
        )
        for suite in dict.fromkeys(row["suite"] for row in rows):
            arm = {
                r["recognizer"]: r["adapt_goals_iterations"] for r in rows if r["suite"] == suite
            }
            meta, draco = arm.get("meta-aura"), arm.get("draco")
            if meta and draco:  # DRACO's shipped memory trains nothing: no ratio
                print(
                    f"{suite}: goal adaptation from the meta-policy took {meta / draco:.2f}x "
                    f"the TRPO iterations of scratch ({meta:.1f} against {draco:.1f} a seed)"
                )
    # The shipped memory skips InitMemory, so its one-off cost is not in the
    # env-steps column; a cold run pays it once, in its first problem.
    for family in sorted({get_suite(row["suite"]).spec.family for row in rows}):
        _, sidecar = load_memory(MEMORY_DIR, family)
        print(
            f"(Meta-AURA's shipped {family} meta-policy: InitMemory not in the column, a "
            f"one-off {sidecar['meta_env_steps']:,} env steps, {sidecar['meta_iterations']} "
            f"MAML-TRPO iterations, {sidecar['meta_seconds'] / 60:.0f} min when trained)"
        )


if __name__ == "__main__":
    main()
