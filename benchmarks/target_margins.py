"""Do the issues' near-miss recognition targets hold, and can the seeds tell? A verdict each.

The issues phrase their recognition targets as top-1 accuracy (the paper's
F-score) at least the paper's value, or, where the ``oracle`` ceiling is below
the paper's value, within a margin of the oracle. On the leaderboard's three
seeds a cell holds 30 problems, and a 95% interval is about +-0.1 wide: wider
than the margins. This script runs each recognizer that misses a target by
less than the interval's width, and the oracle, on more seeds, and reads each
target against the interval rather than the point:

* against the paper's value, the recognizer's own interval (the stratified
  bootstrap of results files): ``yes`` if all of it is at or above the
  value, ``no`` if all of it is below, else ``undecided``;
* against the oracle, the paired difference ``ours - oracle`` on the same
  problems (:mod:`gdgr_bench.harness.compare`, ``gdgr-bench compare``):
  ``yes`` if all of its interval is at or above ``-margin``, and so on.

The rule is the issue's: the paper's value, or the oracle less the margin
where the oracle's point estimate is below the paper's value (and the oracle
less the margin alone where the issue names no paper value). The deep
recognizers use their shipped memories. Meta-AURA is left out: it misses its
targets by 0.2 to 0.45, far outside any interval.

The default seeds, 30-49, are used by no figure of docs/results.md and no
choice of a preset (the rows use 0-2; presets were chosen on 10-21).

    python benchmarks/target_margins.py [--seeds $(seq 30 49)] [--workers 2] \\
        [--targets graql rg draco-minigrid gc-aura-pointmaze gc-aura-panda] [--out DIR]

Results files go to ``--out`` (default ``out/target_margins``), one per
recognizer and suite; a rerun with the same seeds reuses them (``resume``).
About 15 minutes for the default seeds on 2 cores, GRAQL's Q-learning most of it.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import torch

torch.set_num_threads(1)
sys.path.insert(0, str(Path(__file__).resolve().parent))

from reproduce_continuous import PAPER as DEEP_PAPERS  # noqa: E402
from reproduce_minigrid import PAPER as TABLE2  # noqa: E402

from gdgr_bench.harness import Results, evaluate  # noqa: E402
from gdgr_bench.harness.compare import compare_results  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
#: The paper's DRACO on MiniGrid, as reproduce_continuous.py prints it.
DRACO_MINIGRID = DEEP_PAPERS[("minigrid", "draco")]


@dataclass(frozen=True)
class Cells:
    """Some cells of a suite, pooled: the conditions that pick them and the paper's value."""

    label: str
    where: tuple[str, ...]
    paper: float | None


@dataclass(frozen=True)
class Target:
    """One issue's target for one recognizer on one suite."""

    issue: str
    recognizer: str
    suite: str
    cells: tuple[Cells, ...]
    margin: float | None  # within this of the oracle, where the oracle is below the paper
    shipped: bool = False  # load the shipped memories (the deep recognizers)


def _table2(name: str) -> tuple[Cells, ...]:
    return tuple(
        Cells(f"{obs:g} / {goals}", (f"obs={obs}", f"goals={goals}"), value)
        for (obs, goals), value in TABLE2[name].items()
    )


TARGETS: dict[str, Target] = {
    "graql": Target("#4", "graql", "gdgr/minigrid-aura-v0", _table2("graql"), 0.05),
    "rg": Target("#4", "rg", "gdgr/minigrid-aura-v0", _table2("rg"), None),
    "draco-minigrid": Target(
        "#5",
        "draco",
        "gdgr/minigrid-aura-v0",
        # The issue's target cells: 10% only.
        tuple(
            Cells(
                f"0.1 / {goals}",
                ("obs=0.1", f"goals={goals}"),
                DRACO_MINIGRID[f"obs=0.1|goals={goals}"],
            )
            for goals in (2, 3)
        ),
        0.05,
        shipped=True,
    ),
    "gc-aura-pointmaze": Target(
        "#5",
        "gc-aura",
        "gdgr/pointmaze-aura-v0",
        (
            Cells("all", (), None),
            Cells("0.01", ("obs=0.01",), None),
            Cells("0.03", ("obs=0.03",), None),
        ),
        0.1,
        shipped=True,
    ),
    "gc-aura-panda": Target(
        "#5",
        "gc-aura",
        "gdgr/panda-reach-aura-v0",
        # The issue's value (the paper's figure shows 1.00 after 600 iterations).
        (Cells("noise 0.0-0.5", ("noise<=0.5",), 0.95),),
        0.05,
        shipped=True,
    ),
}


def _run(name: str, suite: str, seeds: list[int], workers: int, out: Path, shipped: bool) -> Path:
    path = out / f"{suite.replace('/', '__')}__{name}.json"
    if path.exists() and Results.load(path).data.get("seeds") != seeds:
        path.unlink()  # another seed list: not resumable
    print(f"{name} on {suite}, seeds {seeds[0]}-{seeds[-1]}", flush=True)
    evaluate(
        name,
        suite,
        seeds=seeds,
        workers=workers,
        out=path,
        resume=True,  # a finished file is loaded; an interrupted run continues
        config_overrides={"memory": "shipped"} if shipped else None,
        preset=True,
    )
    return path


def _against(value: float, low: float, high: float) -> str:
    return "yes" if low >= value else "no" if high < value else "undecided"


def verdict_rows(target: Target, ours: Path, oracle: Path) -> list[list[str]]:
    """One table row per cell group of ``target``."""
    rows = []
    for cells in target.cells:
        diff = compare_results(ours, oracle, where=cells.where).rows[0].scores["accuracy"]
        point, low, high = diff.a, diff.a_low, diff.a_high
        by_oracle = target.margin is not None and (cells.paper is None or diff.b < cells.paper)
        if by_oracle:
            assert target.margin is not None
            rule, verdict = f"oracle - {target.margin:g}", diff.verdict(target.margin)
        else:
            assert cells.paper is not None
            rule, verdict = f"paper {cells.paper:.2f}", _against(cells.paper, low, high)
        rows.append(
            [
                target.issue,
                f"{target.recognizer}, {target.suite.removeprefix('gdgr/')}",
                cells.label,
                f"{point:.3f} [{low:.3f}, {high:.3f}]",
                "-" if cells.paper is None else f"{cells.paper:.2f}",
                f"{diff.b:.3f}",
                f"{diff.mean:+.3f} [{diff.low:+.3f}, {diff.high:+.3f}]",
                rule,
                verdict,
            ]
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs="+", type=int, default=list(range(30, 50)))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--targets", nargs="+", choices=sorted(TARGETS), default=list(TARGETS))
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "target_margins")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = sorted(set(args.seeds))
    table = []
    for key in args.targets:
        target = TARGETS[key]
        ours = _run(target.recognizer, target.suite, seeds, args.workers, args.out, target.shipped)
        oracle = _run("oracle", target.suite, seeds, args.workers, args.out, False)
        table += verdict_rows(target, ours, oracle)
    head = ["issue", "recognizer, suite", "cells", "ours [95%]", "paper", "oracle"]
    head += ["ours - oracle [95%]", "rule", "holds?"]
    print(f"\nTop-1 accuracy on seeds {seeds[0]}-{seeds[-1]} ({len(seeds)} seeds)")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for row in table:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
