"""``verify``: rerun a sample of a submission's problems (or all of them) and compare.

A recognizer carries memory from problem to problem (``update_memory``, the
adaptation phases), so problem ``k`` of a seed is only reproducible after
problems ``0..k-1`` of that seed. For each sampled seed the rerun therefore
replays the prefix of its sequence up to the last sampled problem with the
harness's own :class:`~gdgr_bench.harness.loop.SeedRunner` and a fresh
recognizer built from the registry with the submission's config overrides;
only the sampled problems are compared. When a rerun disagrees and the
submission's records name the stored memories they read (``artifacts``), the
mismatch line also names any file the rerun read with another SHA-256, or
read where the submission's run did not (or the other way round); the report
lists such files even where the records agree.

The rerun uses the submission's torch thread count and, where the submission
recorded them (``hardware.numerics``), its floating-point settings
(:data:`~gdgr_bench.harness.numerics.NUMERICS_ENV`). Those are read once per
process, so where this process's differ the seeds are replayed in fresh
processes started with the submission's.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from gdgr_bench.status import status_sink

__all__ = ["POSTERIOR_ATOL", "verify_submission"]

#: Largest difference between recorded and rerun posteriors that still agrees.
POSTERIOR_ATOL = 1e-6


def _sample(doc: dict[str, Any], sample: int | None, seed: int) -> list[int]:
    n = len(doc["records"])
    if sample is None:
        return list(range(n))
    rng = np.random.default_rng(seed)
    return sorted(rng.choice(n, size=min(sample, n), replace=False).tolist())


def _comparable_config(built: Any, submitted: Any) -> Any:
    """The rebuilt config as JSON, less fields added since the submission.

    A config field the submitted config lacks is dropped when the rebuilt
    value is that field's default: a field added later with a default that
    keeps the old behaviour (the way configs grow here). Nested configs (a
    DRACO config's ``trpo``) are compared the same way, field by field. Any
    other difference is kept and fails the comparison.
    """
    from gdgr_bench.harness.results import json_value

    return _without_later_defaults(built, json_value(built), submitted)


def _without_later_defaults(built: Any, config: Any, submitted: Any) -> Any:
    """``config`` (``built`` as JSON) less the fields that ``submitted`` lacks at their default."""
    from gdgr_bench.harness.results import json_value

    if not isinstance(submitted, dict) or not dataclasses.is_dataclass(built):
        return config
    for f in dataclasses.fields(built):
        if f.name not in config:
            continue
        if f.name in submitted:
            config[f.name] = _without_later_defaults(
                getattr(built, f.name), config[f.name], submitted[f.name]
            )
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            continue
        if config[f.name] == json_value(default):
            del config[f.name]
    return config


def _match_torch_threads(threads: Any) -> None:
    """Rerun with the submission's torch thread count (``hardware.torch_threads``).

    Float sums, and so the training of learned recognizers, are bit-identical
    only at equal thread counts.
    """
    if isinstance(threads, int) and threads > 0:
        import torch

        torch.set_num_threads(threads)


def _rerun_seed(
    name: str,
    overrides: dict[str, Any],
    suite_id: str,
    split: str,
    run_seed: int,
    indices: list[int],
    threads: Any,
    on_problem: Callable[[], None] | None = None,
    on_status: Callable[[str], None] | None = None,
) -> tuple[dict[int, dict[str, Any]], dict[str, Any]]:
    """Replay one seed's sequence up to its last wanted problem.

    A module-level function so that a process pool can run one seed per worker.
    ``on_problem`` is called after each problem replayed, ``on_status`` with
    what a long phase reports (:func:`~gdgr_bench.status.report_status`; both
    in-process only).

    Returns:
        ``{index: rerun record}``, and the floating-point paths the replay
        took (:func:`~gdgr_bench.harness.numerics.numerics_info`).
    """
    from gdgr_bench.harness.loop import SeedRunner
    from gdgr_bench.harness.numerics import numerics_info
    from gdgr_bench.recognizers import make_recognizer
    from gdgr_bench.suites import get_suite

    _match_torch_threads(threads)
    recognizer = make_recognizer(name, overrides or None, seed=run_seed)
    sequence = get_suite(suite_id).sequence(seed=run_seed, split=split)
    runner = SeedRunner(recognizer, sequence, lambda _msg: None)
    wanted = set(indices)
    reruns: dict[int, dict[str, Any]] = {}
    read: list[dict[str, str]] = []
    statuses = contextlib.nullcontext() if on_status is None else status_sink(on_status)
    with statuses:
        for problem, key, spec in list(sequence)[: max(wanted) + 1]:
            rerun = runner.run_problem(problem, key, spec)
            read.extend(rerun.get("artifacts", []))
            if problem.index in wanted:
                # The files read up to this problem, earlier problems' included:
                # a memory loaded once serves the problems after it.
                reruns[problem.index] = {**rerun, "artifacts_so_far": list(read)}
            if on_problem is not None:
                on_problem()
    return reruns, numerics_info()


def _settings_to_match(doc: dict[str, Any]) -> dict[str, str | None]:
    """The submission's floating-point settings that this process's differ from.

    ``{name: value}``, ``None`` for a setting the submission ran without;
    ``{}`` where there are none, or the submission recorded none (a file
    made before they were recorded).
    """
    from gdgr_bench.harness.numerics import NUMERICS_ENV

    recorded = ((doc.get("hardware") or {}).get("numerics") or {}).get("env")
    if not isinstance(recorded, dict):
        return {}
    wanted = {name: recorded.get(name) for name in NUMERICS_ENV}
    return {name: value for name, value in wanted.items() if os.environ.get(name) != value}


@contextlib.contextmanager
def _environment(settings: dict[str, str | None]) -> Iterator[None]:
    """``settings`` in ``os.environ`` (``None``: unset) for processes started inside."""
    before = {name: os.environ.get(name) for name in settings}
    try:
        for name, value in settings.items():
            _set_env(name, value)
        yield
    finally:
        for name, value in before.items():
            _set_env(name, value)


def _set_env(name: str, value: str | None) -> None:
    if value is None:
        os.environ.pop(name, None)
    else:
        os.environ[name] = value


def _artifacts_so_far(doc: dict[str, Any], run_seed: int, index: int) -> list[dict[str, str]]:
    """The files a submission's records of ``run_seed`` read up to problem ``index``."""
    records = sorted(
        (r for r in doc["records"] if int(r["seed"]) == run_seed and int(r["index"]) <= index),
        key=lambda r: int(r["index"]),
    )
    return [a for r in records for a in r.get("artifacts", [])]


def _artifact_differences(recorded: list[dict[str, str]], rerun: list[dict[str, str]]) -> list[str]:
    """Which stored files the rerun read otherwise than the submission's run (one line each)."""
    before = {a["name"]: a["sha256"] for a in recorded}
    after = {a["name"]: a["sha256"] for a in rerun}
    notes = []
    for name in sorted(before.keys() | after.keys()):
        if name not in after:
            notes.append(f"the submission's run read {name}, the rerun did not")
        elif name not in before:
            notes.append(f"the rerun read {name}, the submission's run did not")
        elif before[name] != after[name]:
            notes.append(
                f"{name} has SHA-256 {after[name][:12]}... here, "
                f"{before[name][:12]}... in the submission's run"
            )
    return notes


def verify_submission(
    doc: dict[str, Any],
    sample: int | None = 4,
    seed: int = 0,
    min_agreement: float = 1.0,
    workers: int = 1,
    progress: bool = False,
) -> dict[str, Any]:
    """Rerun ``sample`` random problems of a validated results document.

    Args:
        doc: A results document that passed :func:`~gdgr_bench.leaderboard.checks.check_document`.
        sample: How many (seed, problem) records to rerun; ``None``: every
            record, the whole run replayed (each seed's sequence to its end).
        seed: Seed of the draw of the sample.
        min_agreement: Fraction of sampled problems whose status, guesses and
            final posterior (within :data:`POSTERIOR_ATOL`) must match.
        workers: Sampled seeds replayed side by side in spawned processes
            (each seed's replay is independent; the report is the same).
        progress: Show a bar of the problems replayed (with ``workers``, a
            seed's count as its replay ends).

    Returns:
        A JSON-able report: ``verified``, ``agreement``, ``agreed``,
        ``sampled``, ``record_count`` (the submission's), ``records``
        (indices into ``records``),
        ``max_posterior_diff``, ``mismatches`` (one line each),
        ``stored_file_differences`` (every stored file the reruns read
        otherwise than the submission's run, whether or not their records
        agree: other weights can reproduce a row), the draw seed, and what
        reran them: the package's version, git revision and whether its
        tracked files differed from it, and the hardware (a rerun can differ
        from one CPU to the next) with the floating-point paths the replays
        took, and ``rerun_matched_settings``: the submission's settings the
        replays were started with, where this process's differed.

    Raises:
        ValueError: If the recognizer is not registered, or its registered
            config does not reproduce the submission's.
    """
    from gdgr_bench.harness.progress import CountingBar
    from gdgr_bench.harness.results import combined_package, hardware_info, package_info
    from gdgr_bench.recognizers import make_recognizer, registered_target
    from gdgr_bench.suites import get_suite

    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if sample is not None and sample < 1:
        raise ValueError(f"sample must be at least 1 (None: every record), got {sample}")
    rec_meta = doc["recognizer"]
    threads = (doc.get("hardware") or {}).get("torch_threads")
    _match_torch_threads(threads)
    name = rec_meta["name"]
    if registered_target(rec_meta) is None:
        raise ValueError(
            f"recognizer.name: {name!r} (target {rec_meta.get('target')!r}) is not a registered "
            "recognizer, so it cannot be rerun here; the submission stays self-reported"
        )
    suite = get_suite(doc["suite"]["id"])
    split = doc["suite"]["split"]
    chosen = _sample(doc, sample, seed)
    by_seed: dict[int, list[int]] = {}
    for i in chosen:
        by_seed.setdefault(int(doc["records"][i]["seed"]), []).append(i)

    overrides = dict(rec_meta.get("config_overrides") or {})
    package_at_start = package_info()  # and at the end: replays can outlive a commit
    agreed = 0
    max_diff = 0.0
    mismatches: list[str] = []
    # The results file records the config as built for the first seed (each seed
    # builds its own instance, and a recognizer may keep its seed in its config).
    try:
        first = make_recognizer(name, overrides or None, seed=int(doc["seeds"][0]))
    except Exception as exc:  # a user's overrides may not rebuild: say so, don't crash
        raise ValueError(
            f"recognizer.config_overrides: {name!r} cannot be rebuilt from the submitted "
            f"overrides ({type(exc).__name__}: {exc}); the submission stays self-reported"
        ) from None
    config = _comparable_config(first.config, rec_meta["config"])
    if config != rec_meta["config"]:
        raise ValueError(
            f"recognizer.config: the registered {name!r} with overrides {overrides} has "
            f"config {config}, not the submitted {rec_meta['config']}"
        )
    wanted = {
        run_seed: {int(doc["records"][i]["index"]): i for i in rows}
        for run_seed, rows in sorted(by_seed.items())
    }
    jobs = {
        run_seed: (name, overrides, suite.suite_id, split, run_seed, sorted(rows), threads)
        for run_seed, rows in wanted.items()
    }
    # Each seed replays its sequence up to its last wanted problem.
    replayed = {run_seed: max(rows) + 1 for run_seed, rows in wanted.items()}
    # The bar counts problems replayed, not only the sampled ones: a seed's
    # sampled problem k needs its problems 0..k-1 replayed first.
    label = f"verify {name} on {suite.suite_id}: replayed to reach the {len(chosen)} compared"
    bar = CountingBar(progress, label, sum(replayed.values()))
    matched = _settings_to_match(doc)
    if matched or (workers > 1 and len(jobs) > 1):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        # Longest replay first, so that the last seed to start is a short one.
        longest_first = sorted(jobs, key=lambda s: -replayed[s])
        pool_size = min(workers, len(jobs))
        spawn = mp.get_context("spawn")
        # The workers start inside _environment: with the submission's settings.
        with bar, _environment(matched), ProcessPoolExecutor(pool_size, mp_context=spawn) as pool:
            futures = {pool.submit(_rerun_seed, *jobs[s]): s for s in longest_first}
            done: dict[int, tuple[dict[int, dict[str, Any]], dict[str, Any]]] = {}
            for future in as_completed(futures):
                done[futures[future]] = future.result()
                bar.advance(replayed[futures[future]])
        replays = {s: done[s] for s in jobs}
    else:
        with bar:
            replays = {
                s: _rerun_seed(*job, on_problem=bar.advance, on_status=bar.status)
                for s, job in jobs.items()
            }
    reruns = {s: records for s, (records, _) in replays.items()}
    # Every replay ran under the same settings: the first says which paths.
    rerun_numerics = next(iter(replays.values()))[1] if replays else None
    names_files = any("artifacts" in r for r in doc["records"])
    file_differences: set[str] = set()
    for run_seed, rows in wanted.items():
        for index, i in sorted(rows.items()):
            rerun = reruns[run_seed][index]
            ok, diff, why = _compare(doc["records"][i], rerun)
            max_diff = max(max_diff, diff)
            files: list[str] = []
            if names_files:
                files = _artifact_differences(
                    _artifacts_so_far(doc, run_seed, index), rerun["artifacts_so_far"]
                )
                file_differences.update(files)
            if ok:
                agreed += 1
                continue
            if files:
                why += f" (stored files differ: {'; '.join(files)})"
            mismatches.append(f"records[{i}] (seed {run_seed}, problem {index}): {why}")
    agreement = agreed / len(chosen) if chosen else 0.0
    package = combined_package([package_at_start, package_info()])
    hardware = hardware_info()
    if rerun_numerics is not None:
        hardware["numerics"] = rerun_numerics
    return {
        # At least one agreeing: --min-agreement 0 must not verify a row none reproduces.
        "verified": agreed > 0 and agreement >= min_agreement,
        "agreement": agreement,
        "agreed": agreed,
        "sampled": len(chosen),
        "record_count": len(doc["records"]),
        "records": chosen,
        "min_agreement": min_agreement,
        "max_posterior_diff": max_diff,
        "mismatches": mismatches,
        "stored_file_differences": sorted(file_differences),
        "sample_seed": seed,
        "rerun_package_version": package["version"],
        "rerun_git_revision": package["git_revision"],
        "rerun_git_dirty": package["git_dirty"],
        "rerun_hardware": hardware,
        "rerun_matched_settings": matched,
    }


def _compare(recorded: dict[str, Any], rerun: dict[str, Any]) -> tuple[bool, float, str]:
    """Whether a rerun record reproduces a recorded one: ``(ok, max |diff|, reason)``."""
    if recorded["status"] != rerun["status"]:
        return False, 0.0, f"status {recorded['status']!r} but rerun gives {rerun['status']!r}"
    problem_fields = ("goals", "true_index", "tags", "n_observations", "trajectory_length")
    differing = [k for k in problem_fields if recorded.get(k) != rerun[k]]
    if differing:
        return False, 0.0, f"the problem itself differs ({', '.join(differing)})"
    if rerun["status"] != "ok":
        return True, 0.0, ""
    if recorded["guess"] != rerun["guess"]:  # what is scored, not only the online record
        return False, 0.0, f"guess {recorded['guess']} but rerun gives {rerun['guess']}"
    a = np.asarray(recorded["final_posterior"], dtype=np.float64)
    b = np.asarray(rerun["final_posterior"], dtype=np.float64)
    diff = float(np.max(np.abs(a - b))) if a.shape == b.shape else float("inf")
    if recorded["guesses"] != rerun["guesses"]:
        return False, diff, f"guesses {recorded['guesses']} but rerun gives {rerun['guesses']}"
    if diff > POSTERIOR_ATOL:
        return False, diff, f"final posterior differs by {diff:.2e} (> {POSTERIOR_ATOL:g})"
    return True, diff, ""
