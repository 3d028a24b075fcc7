"""Results files as one flat table: a row per problem, for pandas, R or a spreadsheet.

>>> from gdgr_bench.harness.export import write_csv
>>> write_csv(["out/graql.json", "out/oracle.json"], "out/problems.csv")  # doctest: +SKIP

Each row is one record of one results file, with the run it came from
(recognizer, its config overrides as JSON, suite, split, seed), the
problem's conditions (every tag, as ``tag_<name>``), the answer and the
guess, the probability the final posterior gave the true goal, how many
goals it ranks first (ties: the *spread* of planning-based GR,
:func:`~gdgr_bench.harness.loop.top_goals`) and whether the true goal is
among them, how often the online guesses were right and when they turned
right for good (:func:`converged_at`), and each adaptation phase's cost
(empty, as the latency, for a run replayed from a predictions file: the
harness measured none of its cost). The scores a
paper reports are in the results file's aggregates (with their intervals);
this table is for analyses of one's own, and nothing in it is computed
that the records do not hold.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gdgr_bench.harness.aggregates import PHASES, guess_label
from gdgr_bench.harness.loop import top_goals
from gdgr_bench.harness.results import Results

__all__ = [
    "COST_FIELDS",
    "PROBLEM_COLUMNS",
    "RUN_COLUMNS",
    "converged_at",
    "table_rows",
    "top_goals",
    "write_csv",
]

#: What a row says of the run it came from.
RUN_COLUMNS = ("recognizer", "config_overrides", "privileged", "suite", "split", "seed")
#: What a row says of its problem and the guesses (tags and costs follow them).
PROBLEM_COLUMNS = (
    "index",
    "domain_id",
    "goals",
    "true_goal",
    "guess",
    "correct",
    "status",
    "failure_kind",
    "n_observations",
    "trajectory_length",
    "p_true",
    "top_goals",
    "true_in_top",
    "online_accuracy",
    "converged_at",
    "mean_latency_s",
)
#: Each phase's cost fields, as ``<phase>_<field>`` columns.
COST_FIELDS = ("env_steps", "wall_s", "cpu_s")

Source = str | os.PathLike[str] | Results


def converged_at(guesses: Sequence[int], true_index: int) -> float | None:
    """The share of the observations seen when the guess turned right for good.

    ``guesses[j]`` is the guess after ``j`` of the ``m`` observations (``j = 0``:
    before any), as the aggregates' online curve reads them. This is ``j / m``
    for the first ``j`` from which every guess names the true goal (the
    *convergence point* of online GR): 0 for a guess right before the first
    observation, and where there was none. ``None`` where the last guess was
    wrong or there were no guesses.
    """
    if not guesses or guesses[-1] != true_index:
        return None
    j = len(guesses) - 1
    while j > 0 and guesses[j - 1] == true_index:
        j -= 1
    observed = len(guesses) - 1
    return j / observed if observed else 0.0


def _problem(record: dict[str, Any]) -> dict[str, Any]:
    ok = record["status"] == "ok"
    guess = guess_label(record)
    posterior = record.get("final_posterior")
    guesses = record.get("guesses") or []
    steps = record["n_observations"] + 1  # the guess before any observation, then one each
    latency = record.get("latency_s") or []
    failure = record.get("failure") or {}
    top = top_goals(posterior) if ok and posterior else []
    return {
        "index": record["index"],
        "domain_id": record["domain_id"],
        "goals": "|".join(record["goals"]),
        "true_goal": record["true_goal"],
        "guess": "" if guess is None else guess,
        "correct": int(guess == record["true_goal"]),
        "status": record["status"],
        "failure_kind": failure.get("kind", ""),
        "n_observations": record["n_observations"],
        "trajectory_length": record["trajectory_length"],
        "p_true": posterior[record["true_index"]] if ok and posterior else "",
        "top_goals": len(top) if top else "",
        "true_in_top": int(record["true_index"] in top) if top else "",
        # Over every step the problem had. A failed one is wrong at every
        # step, the guesses it recorded before it failed included, and its last
        # guess is no final one: the aggregates' reading (their online curve
        # gives a crash no credit).
        "online_accuracy": (sum(g == record["true_index"] for g in guesses) / steps if ok else 0.0),
        "converged_at": (
            "" if not ok or (at := converged_at(guesses, record["true_index"])) is None else at
        ),
        "mean_latency_s": sum(latency) / len(latency) if latency else "",
    }


def table_rows(sources: Sequence[Source]) -> tuple[list[str], list[dict[str, Any]]]:
    """The columns and rows of :func:`write_csv`, files in the given order.

    Tag columns are the union of every record's tags, sorted; a record
    without one leaves it empty.

    Raises:
        ValueError: For a file that cannot be read as results.
    """
    loaded = [Results.of(s).data for s in sources]
    tags = sorted({tag for doc in loaded for r in doc["records"] for tag in r["tags"]})
    costs = [f"{phase}_{field}" for phase in PHASES for field in COST_FIELDS]
    columns = [*RUN_COLUMNS, *PROBLEM_COLUMNS, *(f"tag_{t}" for t in tags), *costs]
    rows = []
    for doc in loaded:
        replayed = Results(doc).replayed
        run = {
            "recognizer": doc["recognizer"]["name"],
            # Runs of one recognizer with other configs tell apart by it (JSON).
            "config_overrides": json.dumps(
                doc["recognizer"].get("config_overrides") or {}, sort_keys=True
            ),
            "privileged": int(bool(doc["recognizer"].get("privileged"))),
            "suite": doc["suite"]["id"],
            "split": doc["suite"]["split"],
        }
        for record in doc["records"]:
            row: dict[str, Any] = {**run, "seed": record["seed"], **_problem(record)}
            row.update({f"tag_{t}": record["tags"].get(t, "") for t in tags})
            # A replayed run's costs are the replay's: left empty, as missing.
            phases = {} if replayed else record.get("phases") or {}
            for phase in PHASES:
                cost = phases.get(phase) or {}
                row.update({f"{phase}_{f}": cost.get(f, "") for f in COST_FIELDS})
            if replayed:
                row["mean_latency_s"] = ""
            rows.append(row)
    return columns, rows


def write_csv(sources: Sequence[Source], path: str | os.PathLike[str]) -> Path:
    """Write the records of ``sources`` as one CSV table (header first); its path.

    Raises:
        ValueError: For a file that cannot be read as results.
        OSError: Where ``path`` cannot be written.
    """
    columns, rows = table_rows(sources)
    out = Path(path)
    with out.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    return out
