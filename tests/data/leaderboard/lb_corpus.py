"""Results documents for the leaderboard tests: plausible ones and a corpus of bad ones.

The plausible documents are built from a real released suite's problem specs,
with per-problem records in the harness's record layout and aggregates from
the harness's own :func:`~gdgr_bench.harness.aggregates.compute_aggregates`,
so they pass :func:`~gdgr_bench.harness.validate_results` exactly as a file
from ``gdgr-bench run`` would. The bad ones are generated at test time (the
huge file in particular is never committed).
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gdgr_bench.harness.aggregates import compute_aggregates
from gdgr_bench.suites import get_suite

SUITE = "gdgr/minigrid-aura-v0"


def _peaked(goal: int, num_goals: int) -> list[float]:
    post = np.full(num_goals, 0.2 / max(num_goals - 1, 1))
    post[goal] = 0.8
    return post.tolist()


def _record(
    seed: int,
    spec: Any,
    index: int,
    correct: bool,
    rng: np.random.Generator,
    adapt_steps: int,
    adapt_seconds: float,
    first: bool,
) -> dict[str, Any]:
    goals = list(spec.goals)
    true_index = goals.index(spec.true_goal)
    if correct:
        guess = true_index
    else:
        guess = int(rng.choice([i for i in range(len(goals)) if i != true_index]))
    n_obs = 3
    guesses = [int(rng.integers(len(goals))) for _ in range(n_obs)] + [guess]
    # Each online guess is its posterior's clear favourite, as the harness's pick would be.
    posteriors = [_peaked(g, len(goals)) for g in guesses]
    phases = {
        "adapt_goals": {
            "wall_s": adapt_seconds,
            "cpu_s": adapt_seconds,
            "env_steps": adapt_steps,
            "grad_updates": None,
        },
        "reset_problem": {"wall_s": 0.0, "cpu_s": 0.0, "env_steps": 0, "grad_updates": None},
        "inference": {"wall_s": 0.001, "cpu_s": 0.001, "env_steps": 0, "grad_updates": None},
        "update_memory": {"wall_s": 0.0, "cpu_s": 0.0, "env_steps": 0, "grad_updates": None},
    }
    if first:
        phases["adapt_domain"] = {
            "wall_s": adapt_seconds,
            "cpu_s": adapt_seconds,
            "env_steps": adapt_steps,
            "grad_updates": None,
        }
    tags = {str(k): str(v) for k, v in spec.tags.items()}
    tags.update(
        observability=f"{spec.observability:g}",
        noise=f"{spec.noise:g}",
        goal_count=str(len(goals)),
        consecutive=str(spec.consecutive).lower(),
    )
    return {
        "seed": seed,
        "index": index,
        "domain_id": "minigrid-empty-9x9",
        "tags": tags,
        "goals": goals,
        "true_goal": spec.true_goal,
        "true_index": true_index,
        "actor_success": True,
        "n_observations": n_obs,
        "trajectory_length": 10,
        "status": "ok",
        "failure": None,
        "guess": guess,
        "final_posterior": posteriors[-1],
        "guesses": guesses,
        "posteriors": posteriors,
        "latency_s": [0.0003] * n_obs,
        "phases": phases,
    }


def make_results(
    recognizer: str,
    skill: float,
    *,
    suite_id: str = SUITE,
    seeds: tuple[int, ...] = (0, 1, 2),
    privileged: bool = False,
    adapt_steps: int = 0,
    adapt_seconds: float = 0.0,
    rng_seed: int = 0,
    config: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """A valid results document whose final guesses are right with probability ``skill``."""
    suite = get_suite(suite_id)
    split = suite.spec.default_split
    specs = suite.spec.splits[split]
    rng = np.random.default_rng(rng_seed)
    records = []
    for seed in seeds:
        for index, spec in enumerate(specs):
            correct = bool(rng.random() < skill)
            records.append(
                _record(
                    seed, spec, index, correct, rng, adapt_steps, adapt_seconds, first=index == 0
                )
            )
    return wrap(
        recognizer,
        suite_id,
        suite.content_hash,
        split,
        seeds,
        records,
        privileged=privileged,
        config=config or {"name": recognizer},
    )


def wrap(
    recognizer: str,
    suite_id: str,
    suite_hash: str,
    split: str,
    seeds: tuple[int, ...],
    records: list[dict[str, Any]],
    *,
    privileged: bool,
    config: dict[str, Any],
) -> dict[str, Any]:
    """The top-level results layout around a list of records."""
    return {
        "format": "gdgr-bench-results",
        "schema_version": 1,
        "package": {"name": "gdgr-bench", "version": "0.1.0", "git_revision": None},
        "suite": {"id": suite_id, "content_hash": suite_hash, "split": split},
        "recognizer": {
            "name": recognizer,
            "target": recognizer,
            "config": config,
            "privileged": privileged,
            "view": "symbolic",
            "config_overrides": {},
        },
        "seeds": list(seeds),
        "hardware": {
            "cpu_model": "test-cpu",
            "cpu_count": 2,
            "torch_threads": 1,
            "platform": "linux",
            "python": "3.11",
        },
        "run": {
            "started_at": "2026-01-01T00:00:00+00:00",
            "finished_at": "2026-01-01T00:01:00+00:00",
            "workers": 1,
            "problem_timeout": None,
            "resumed": False,
        },
        "records": records,
        "aggregates": compute_aggregates(records),
    }


def write(path: Path, doc: Any) -> Path:
    """Write a document as JSON."""
    path.write_text(json.dumps(doc, indent=1), encoding="utf-8")
    return path


# ------------------------------------------------------------------ bad corpus

#: name -> (how to forge it from a valid document, a fragment the error must contain)
Forge = Callable[[dict[str, Any], Path], Path]


def _broken_json(doc: dict[str, Any], out: Path) -> Path:
    text = json.dumps(doc)
    out.write_text(text[: len(text) // 2], encoding="utf-8")
    return out


def _missing_field(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    del bad["hardware"]
    return write(out, bad)


def _wrong_hash(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["suite"]["content_hash"] = "0123456789abcdef"
    return write(out, bad)


def _unknown_suite(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["suite"]["id"] = "gdgr/made-up-v9"
    return write(out, bad)


def _aggregate_disagrees(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["aggregates"]["overall"]["f1"]["mean"] = 0.999
    return write(out, bad)


def _record_forged(doc: dict[str, Any], out: Path) -> Path:
    # Turn every final guess into the truth, online record and all, but keep the
    # old aggregates: the records no longer support the aggregates.
    bad = copy.deepcopy(doc)
    for r in bad["records"]:
        r["guess"] = r["guesses"][-1] = r["true_index"]
        r["final_posterior"] = r["posteriors"][-1] = _peaked(r["true_index"], len(r["goals"]))
    return write(out, bad)


def _guess_edited(doc: dict[str, Any], out: Path) -> Path:
    # Only the scored guess, aggregates recomputed: a rerun would still agree.
    bad = copy.deepcopy(doc)
    for r in bad["records"]:
        r["guess"] = r["true_index"]
    bad["aggregates"] = compute_aggregates(bad["records"])
    return write(out, bad)


def _online_guess_edited(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    r = bad["records"][0]
    r["guesses"][0] = (r["guesses"][0] + 1) % len(r["goals"])
    bad["aggregates"] = compute_aggregates(bad["records"])
    return write(out, bad)


def _not_a_posterior(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    r = bad["records"][0]
    r["posteriors"][1] = [-7.0] * len(r["goals"])
    return write(out, bad)


def _problems_dropped(doc: dict[str, Any], out: Path) -> Path:
    # Keep only the right guesses: a perfect score over the problems left.
    bad = copy.deepcopy(doc)
    bad["records"] = [r for r in bad["records"] if r["guess"] == r["true_index"]]
    bad["aggregates"] = compute_aggregates(bad["records"])
    return write(out, bad)


def _problem_invented(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    extra = copy.deepcopy(bad["records"][-1])
    extra["index"] += 1000
    bad["records"].append(extra)
    bad["aggregates"] = compute_aggregates(bad["records"])
    return write(out, bad)


def _tags_edited(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["records"][0]["tags"]["observability"] = "full"
    bad["aggregates"] = compute_aggregates(bad["records"])
    return write(out, bad)


def _score_out_of_range(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["aggregates"]["overall"]["accuracy"]["mean"] = 1.7
    return write(out, bad)


def _nan_score(doc: dict[str, Any], out: Path) -> Path:
    text = json.dumps(doc).replace('"log_loss": ', '"log_loss": NaN, "x_": ', 1)
    out.write_text(text, encoding="utf-8")
    return out


def _huge_number(doc: dict[str, Any], out: Path) -> Path:
    # Valid JSON, but Python reads it as inf.
    text = json.dumps(doc).replace('"wall_s": ', '"wall_s": 1e999, "x_": ', 1)
    out.write_text(text, encoding="utf-8")
    return out


def _recognizer_as(name: str, target: str, privileged: bool) -> Callable[..., Path]:
    def forge(doc: dict[str, Any], out: Path) -> Path:
        bad = copy.deepcopy(doc)
        bad["recognizer"].update(name=name, target=target, privileged=privileged)
        return write(out, bad)

    return forge


def _other_split(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["suite"]["split"] = "train"
    return write(out, bad)


def _suite_not_an_object(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["suite"] = bad["suite"]["id"]
    return write(out, bad)


def _duplicate_key(doc: dict[str, Any], out: Path) -> Path:
    text = json.dumps(doc)
    out.write_text(text[:-1] + ', "seeds": [99]}', encoding="utf-8")
    return out


def _html_name(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["recognizer"]["name"] = '<script>alert("x")</script>'
    return write(out, bad)


def _huge(doc: dict[str, Any], out: Path) -> Path:
    from gdgr_bench.leaderboard.checks import MAX_BYTES

    bad = copy.deepcopy(doc)
    bad["hardware"]["platform"] = "x" * (MAX_BYTES + 1)
    return write(out, bad)


def _not_object(doc: dict[str, Any], out: Path) -> Path:
    return write(out, [doc])


def _empty_seeds(doc: dict[str, Any], out: Path) -> Path:
    bad = copy.deepcopy(doc)
    bad["seeds"] = []
    return write(out, bad)


def _deep(doc: dict[str, Any], out: Path) -> Path:
    out.write_text("[" * 100_000 + "]" * 100_000, encoding="utf-8")
    return out


def _binary(doc: dict[str, Any], out: Path) -> Path:
    out.write_bytes(b"\xff\xfe\x00garbage")
    return out


BAD: dict[str, tuple[Forge, str]] = {
    "broken-json": (_broken_json, "broken JSON"),
    "missing-field": (_missing_field, "hardware"),
    "wrong-suite-hash": (_wrong_hash, "suite.content_hash"),
    "unknown-suite": (_unknown_suite, "suite.id"),
    "aggregate-disagrees": (_aggregate_disagrees, "aggregates"),
    "records-forged": (_record_forged, "aggregates"),
    "guess-edited": (_guess_edited, "but the last online guess is"),
    "online-guess-edited": (_online_guess_edited, "but its posterior's guess is"),
    "not-a-posterior": (_not_a_posterior, "posterior holds negative values"),
    "problems-dropped": (_problems_dropped, "lacks"),
    "problem-invented": (_problem_invented, "is not a problem of split"),
    "tags-edited": (_tags_edited, "records[0].tags"),
    "privileged-forged": (_recognizer_as("graql", "graql", True), "is not privileged"),
    "privileged-cleared": (_recognizer_as("oracle", "oracle", False), "is privileged"),
    "foreign-ceiling": (
        _recognizer_as("my-ceiling", "mypkg.ceil:Ceiling", True),
        "not a registered recognizer",
    ),
    "other-split": (_other_split, "ranks the default split"),
    "huge-number": (_huge_number, "out of the float range"),
    "suite-not-an-object": (_suite_not_an_object, "is not of type 'object'"),
    "score-out-of-range": (_score_out_of_range, "aggregates"),
    "nan-score": (_nan_score, "NaN"),
    "duplicate-key": (_duplicate_key, "duplicate key"),
    "html-in-name": (_html_name, "recognizer.name"),
    "huge-file": (_huge, "limit"),
    "not-an-object": (_not_object, "expected a JSON object"),
    "empty-seeds": (_empty_seeds, "seeds"),
    "deeply-nested": (_deep, "nested too deeply"),
    "not-utf8": (_binary, "UTF-8"),
}
