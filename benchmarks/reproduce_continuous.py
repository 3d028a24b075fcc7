"""Reproduce the AURA paper's deep-RL recognition results through the harness.

Runs GC-AURA, DRACO and the floors/ceiling (``uniform``, ``proximity``,
``oracle``) on the paper's suites and prints our scores beside the paper's:
top-1 accuracy first, the like of the paper's per-problem F-score, and macro
F1 in brackets:

* ``gdgr/panda-reach-aura-v0`` -- per noise level 0.0-0.9 and the mean over
  0.0-0.5 (paper: GC-AURA perfect F-score);
* ``gdgr/pointmaze-aura-v0`` -- at 1% / 3% observability by goal count
  (paper Table 3: DRACO 0.40 / 0.90 for 2 and 3 goals);
* ``gdgr/pointmaze-aura-v1`` (``--suites pointmaze-v1``) -- the same problems
  on the paper's authors' Four-Rooms map (GREnvs'), the paper's values beside;
* ``gdgr/minigrid-aura-v0`` -- DRACO and GC-AURA on the image view, 10% / 30%
  (paper Table 2: DRACO 1.00 / 0.90 at 10%, 1.00 / 1.00 at 30%; the paper
  has no GC-AURA on MiniGrid).

DRACO and GC-AURA run with the training presets of the shipped memories
(``evaluate(..., preset=True)``, :func:`gdgr_bench.recognizers.training_preset`); ``--memory
shipped`` (default) loads ``baselines/memories/``, ``--memory cold`` trains
everything from scratch (hours on 2 cores). DRACO on PandaReach (80 goals per
suite seed, a policy each, none shipped) runs only with ``--with-draco-panda``
(``--memory cold --seeds 0``: 44 minutes here). Results files go through
the leaderboard store into ``leaderboard/submissions/`` (``--no-submit`` to skip).

    PYTHONPATH=. python3 benchmarks/reproduce_continuous.py [--memory shipped] \
        [--suites panda,pointmaze,pointmaze-v1,minigrid] [--seeds 0]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import torch

torch.set_num_threads(1)
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _reference import submit_reference  # noqa: E402

from gdgr_bench.harness import evaluate  # noqa: E402
from gdgr_bench.harness.aggregates import ADAPTATION_PHASES, group_tags  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SUITES = {
    "panda": "gdgr/panda-reach-aura-v0",
    "pointmaze": "gdgr/pointmaze-aura-v0",
    "pointmaze-v1": "gdgr/pointmaze-aura-v1",
    "minigrid": "gdgr/minigrid-aura-v0",
}
_POINTMAZE = ("gc-aura", "draco", "oracle", "proximity", "uniform")
RECOGNIZERS = {
    "panda": ["gc-aura", "oracle", "proximity", "uniform"],
    "pointmaze": list(_POINTMAZE),
    "pointmaze-v1": list(_POINTMAZE),  # v0's problems on the authors' map: the same rows
    "minigrid": ["draco", "gc-aura", "oracle", "proximity", "uniform"],
}
#: The paper's F-score (Table 2, Table 3, PandaReach figure) keyed like our
#: groups: one score a problem, 1 if its guess is right, so top-1 accuracy is
#: its like (its Table 3 gives DRACO's 3-goal F-score 0.40 beside an accuracy
#: of 0.60, one-vs-rest: 0.40 + 0.60 / 3).
_TABLE_3_DRACO = {
    "obs=0.01|goals=2": 0.40,
    "obs=0.01|goals=3": 0.40,
    "obs=0.03|goals=2": 0.90,
    "obs=0.03|goals=3": 0.90,
}
PAPER = {
    ("pointmaze", "draco"): _TABLE_3_DRACO,
    # The paper's Four-Rooms is its authors' map: v1's.
    ("pointmaze-v1", "draco"): _TABLE_3_DRACO,
    ("minigrid", "draco"): {
        "obs=0.1|goals=2": 1.00,
        "obs=0.1|goals=3": 0.90,
        "obs=0.3|goals=2": 1.00,
        "obs=0.3|goals=3": 1.00,
    },
    ("panda", "gc-aura"): {f"noise={n / 10:g}": 1.00 for n in range(10)},
}


def _group_scores(results, keep) -> dict[str, tuple[float, float]]:
    """``label -> (accuracy, macro F1)`` over the groups selected and relabelled by ``keep``."""
    out = {}
    for key, block in results.aggregates["groups"].items():
        label = keep(group_tags(key))
        if label is not None:
            out[label] = (block["accuracy"]["mean"], block["f1"]["mean"])
    return out


def run(suite_key: str, name: str, memory: str, seeds: list[int], submit: bool) -> dict:
    suite_id = SUITES[suite_key]
    # The deep recognizers start from their family training preset (the
    # shipped memories' config); "memory" picks shipped files or a cold run.
    overrides = {"memory": memory} if name in ("draco", "gc-aura") else None
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "results.json"
        start = time.perf_counter()
        results = evaluate(
            name,
            suite_id,
            seeds=seeds,
            out=out,
            progress=False,
            config_overrides=overrides,
            preset=True,
        )
        minutes = (time.perf_counter() - start) / 60
        stored = None
        if submit:
            from gdgr_bench.leaderboard.store import SubmissionError

            try:
                stored = submit_reference(out)
            except SubmissionError as exc:  # a rejection must not stop the run
                print(f"  (not submitted: {exc})")
    if suite_key == "panda":
        groups = _group_scores(results, lambda t: f"noise={t['noise']}")
    else:
        groups = _group_scores(results, lambda t: f"obs={t['obs']}|goals={t['goals']}")
    cost = results.aggregates["cost"]
    return {
        "groups": groups,
        "overall": {m: results.aggregates["overall"][m]["mean"] for m in ("f1", "accuracy")},
        "failed": results.aggregates["n_failed"],
        "minutes": minutes,
        "adapt_env_steps": sum(cost[p]["env_steps"] for p in ADAPTATION_PHASES),
        "stored": stored,
    }


def print_table(suite_key: str, rows: dict[str, dict]) -> None:
    """Per group: top-1 accuracy, macro F1 in brackets, the paper's F-score after '|'.

    Accuracy comes first because it is the paper's F-score's like (:data:`PAPER`);
    the leaderboard ranks the grid suites by macro F1, which is stricter.
    """
    suite_id = SUITES[suite_key]
    labels = sorted({g for r in rows.values() for g in r["groups"]}, key=_label_order)
    print(f"\n== {suite_id}  (accuracy, macro F1 in brackets; paper F-score after '|')")
    head = f"{'group':22s}" + "".join(f"{n:>22s}" for n in rows)
    print(head)

    def cell(pair: tuple[float, float]) -> str:
        return f"{pair[0]:.2f} ({pair[1]:.2f})"

    for label in labels:
        line = f"{label:22s}"
        for name, r in rows.items():
            pair = r["groups"].get(label, (float("nan"), float("nan")))
            paper = PAPER.get((suite_key, name), {}).get(label)
            text = cell(pair) + (f" | {paper:.2f}" if paper is not None else "")
            line += f"{text:>22s}"
        print(line)
    if suite_key == "panda":
        line = f"{'mean noise 0.0-0.5':22s}"
        for name, r in rows.items():
            keys = [f"noise={n / 10:g}" for n in range(6)]
            low = [r["groups"][k] for k in keys if k in r["groups"]]
            paper_text = " | 1.00" if name == "gc-aura" else ""
            text = "n/a"
            if low:
                text = cell(tuple(sum(v[i] for v in low) / len(low) for i in (0, 1)))
            line += f"{text + paper_text:>22s}"
        print(line)
    for metric, name in (("accuracy", "accuracy"), ("f1", "macro F1")):
        line = f"{'overall ' + name:22s}" + "".join(
            f"{r['overall'][metric]:>22.2f}" for r in rows.values()
        )
        print(line)
    line = f"{'adaptation env steps':22s}" + "".join(
        f"{r['adapt_env_steps']:>22.0f}" for r in rows.values()
    )
    print(line)
    line = f"{'minutes / failed':22s}" + "".join(
        f"{r['minutes']:>17.1f} / {r['failed']:<2d}" for r in rows.values()
    )
    print(line)


def _label_order(label: str) -> tuple:
    return tuple(float(p.split("=")[1]) for p in label.split("|"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--memory", choices=["shipped", "cold"], default="shipped")
    parser.add_argument(
        "--suites",
        default="panda,pointmaze,pointmaze-v1,minigrid",
        help=f"comma list of: {', '.join(SUITES)}",
    )
    parser.add_argument("--recognizers", default=None, help="comma list (default: per suite)")
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--with-draco-panda", action="store_true")
    parser.add_argument("--no-submit", action="store_true")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    suite_keys = args.suites.split(",")
    unknown = [k for k in suite_keys if k not in SUITES]
    if unknown:
        parser.error(f"unknown suite(s) {unknown}; choose from {', '.join(SUITES)}")
    for suite_key in suite_keys:
        names = list(RECOGNIZERS[suite_key])
        if suite_key == "panda" and args.with_draco_panda:
            names.insert(1, "draco")
        if args.recognizers:
            wanted = args.recognizers.split(",")
            names = [n for n in names if n in wanted]
        rows = {}
        for name in names:
            suite_id = SUITES[suite_key]
            print(f"running {name} on {suite_id} (memory={args.memory}) ...", flush=True)
            rows[name] = run(suite_key, name, args.memory, seeds, not args.no_submit)
            if rows[name]["stored"] is not None:
                print(f"  results: {rows[name]['stored'].relative_to(ROOT)}")
        print_table(suite_key, rows)


if __name__ == "__main__":
    main()
