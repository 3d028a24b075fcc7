"""Do the exported PDDL archives hold all a planning-based recognizer needs?

Usage::

    python benchmarks/pddl_archives.py [--suite gdgr/minigrid-aura-v0] [--seeds 0 1 2]

Writes the suite's problems as plan-recognition-as-planning archives
(:func:`gdgr_bench.datasets.write_pddl_dataset`), then recognizes from the
files alone, as a recognizer outside the package would: for each archive,
each line of ``hyps.dat`` goes into ``template.pddl``'s ``<HYPOTHESIS>``, the
actions of ``obs.dat`` are compiled into the task (Ramirez & Geffner 2010:
``c(G, O)`` and ``c(G, not O)``), Fast Downward solves both, and the
posterior is R&G's Boltzmann one with the ``beta`` of the reference ``rg``
row. The final posteriors go into a predictions file, scored by
:func:`gdgr_bench.datasets.score_predictions`, and are compared record by
record with the ``rg`` row in ``leaderboard/submissions/`` (or ``--reference
FILE``), made by the ``rg`` recognizer, which reads the domain objects, not
files. Equal guesses and posteriors within 1e-9 say the
archives lose nothing R&G uses.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import final_scores, reference_rows  # noqa: E402

from gdgr_bench.datasets import score_predictions, write_pddl_dataset  # noqa: E402
from gdgr_bench.datasets.pddl import HYPOTHESIS  # noqa: E402
from gdgr_bench.datasets.predictions import PREDICTIONS_FORMAT  # noqa: E402
from gdgr_bench.domains.minigrid_pddl import compile_observations  # noqa: E402
from gdgr_bench.harness import load_results  # noqa: E402
from gdgr_bench.suites import get_suite  # noqa: E402

TOLERANCE = 1e-9


def _text(tar: tarfile.TarFile, member: tarfile.TarInfo) -> str:
    handle = tar.extractfile(member)
    if handle is None:
        raise ValueError(f"{member.name} is not a file")
    return handle.read().decode("utf-8")


def rg_posterior(files: dict[str, str], beta: float) -> list[float]:
    """R&G 2010's posterior over ``hyps.dat`` from an archive's files alone."""
    from gdgr_bench.baselines.planner import plan

    hypotheses = files["hyps.dat"].splitlines()
    observed = files["obs.dat"].splitlines()
    if not observed:
        return [1.0 / len(hypotheses)] * len(hypotheses)
    log_lik = []
    for hypothesis in hypotheses:
        problem = files["template.pddl"].replace(HYPOTHESIS, "\n".join(hypothesis.split(",")))
        with_obs = plan(*compile_observations(files["domain.pddl"], problem, observed))
        without = plan(*compile_observations(files["domain.pddl"], problem, observed, negate=True))
        if not with_obs.solvable:
            log_lik.append(-math.inf)
        elif not without.solvable:
            log_lik.append(0.0)
        else:
            log_lik.append(-float(np.logaddexp(0.0, beta * (with_obs.cost - without.cost))))
    values = np.asarray(log_lik)
    if not np.isfinite(values).any():
        return [1.0 / len(hypotheses)] * len(hypotheses)
    weights = np.where(np.isfinite(values), np.exp(values - values[np.isfinite(values)].max()), 0.0)
    return (weights / weights.sum()).tolist()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="gdgr/minigrid-aura-v0")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--out", type=Path, help="Keep the archives in this folder (default: a temporary one)."
    )
    parser.add_argument(
        "--reference",
        type=Path,
        help="The rg results file to compare with (default: the suite's row in "
        "leaderboard/submissions/); it must hold the seeds.",
    )
    args = parser.parse_args()

    if args.reference is None:
        split = get_suite(args.suite).spec.default_split
        row = reference_rows(args.suite, split).get("rg")
        if row is None:
            sys.exit(f"leaderboard/submissions/ holds no rg row of {args.suite} [{split}]")
        args.reference = row[0]
    reference = load_results(args.reference)
    if reference["suite"]["id"] != args.suite or reference["recognizer"]["name"] != "rg":
        sys.exit(f"{args.reference} is not an rg results file of {args.suite}")
    if not set(args.seeds) <= set(reference["seeds"]):
        sys.exit(f"{args.reference} holds seeds {reference['seeds']}, not all of {args.seeds}")
    formulation = reference["recognizer"]["config"]["formulation"]
    if formulation != 2010:
        sys.exit(f"the rg row uses the {formulation} formulation; this script has 2010")

    folder = args.out or Path(tempfile.mkdtemp(prefix="gdgr-pddl-"))
    try:
        report(args, folder, reference, args.reference.name)
    finally:
        if args.out is None:
            shutil.rmtree(folder, ignore_errors=True)


def report(args: argparse.Namespace, folder: Path, reference: Any, row_name: str) -> None:
    """Write the archives into ``folder``, recognize from them, score and compare."""
    config = reference["recognizer"]["config"]
    by_problem = {(r["seed"], r["index"]): r for r in reference["records"]}
    start = time.perf_counter()
    index = json.loads(
        write_pddl_dataset(
            args.suite, args.seeds, folder, split=reference["suite"]["split"], progress=False
        ).read_text()
    )
    written = time.perf_counter() - start
    answers = []
    start = time.perf_counter()
    for entry in index["problems"]:
        with tarfile.open(folder / entry["archive"]) as tar:
            files = {m.name: _text(tar, m) for m in tar.getmembers()}
        answers.append(
            {
                "seed": entry["seed"],
                "index": entry["index"],
                "posterior": rg_posterior(files, float(config["beta"])),
            }
        )
    recognized = time.perf_counter() - start
    predictions = {
        "format": PREDICTIONS_FORMAT,
        "suite": index["suite"],
        "actor": index["actor"],
        "split": index["split"],
        "recognizer": {"name": "rg-from-archives"},
        "problems": answers,
    }
    path = folder / "predictions.json"
    path.write_text(json.dumps(predictions))
    scored = score_predictions(path, progress=False)

    same_guess, worst = 0, 0.0
    theirs = [by_problem[(r["seed"], r["index"])] for r in scored.records]
    for record, other in zip(scored.records, theirs, strict=True):
        same_guess += record["guess"] == other["guess"]
        diff = np.abs(np.subtract(record["final_posterior"], other["final_posterior"])).max()
        worst = max(worst, float(diff))
    n = len(scored.records)
    print(f"{args.suite}, seeds {' '.join(map(str, args.seeds))}: {n} archives")
    print(f"  written in {written:.1f} s; R&G from the files alone in {recognized:.1f} s")
    print(f"  same final guess as the rg row ({row_name}): {same_guess} of {n}")
    print(f"  max |final posterior difference|: {worst:.3g} (tolerance {TOLERANCE:g})")
    for label, records in (("from the archives", scored.records), ("the rg row", theirs)):
        acc, f1 = final_scores(records)
        print(f"  {label}, these {n} problems: accuracy {acc:.3f}, macro F1 {f1:.3f}")
    held = same_guess == n and worst <= TOLERANCE
    print(f"the archives hold what R&G uses: {'PASS' if held else 'FAIL'}")
    if not held:
        sys.exit(1)


if __name__ == "__main__":
    main()
