"""``gdgr-bench leaderboard`` sub-commands (submit, validate, verify, build).

Every command takes ``--root``: the leaderboard directory (default: the
repository's ``leaderboard/``, found from the working directory upward).
Exit codes: 0 success, 1 rejected or failed, 2 usage error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from gdgr_bench.leaderboard.checks import SubmissionError
from gdgr_bench.leaderboard.store import Store, find_root

app = typer.Typer(
    help="Validate, verify and build the leaderboard from result submissions.",
    no_args_is_help=True,
)

RootOption = Annotated[
    Path | None,
    typer.Option(
        "--root",
        help="Leaderboard directory (default: leaderboard/ of the repository above the cwd).",
        file_okay=False,
    ),
]


def _store(root: Path | None) -> Store:
    if root is not None and not root.is_dir():  # a typo must not read as an empty board
        typer.echo(f"error: --root {root}: no such directory", err=True)
        raise typer.Exit(2)
    try:
        return Store(root if root is not None else find_root())
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def _reject(exc: SubmissionError) -> None:
    typer.echo(str(exc), err=True)
    raise typer.Exit(1)


@app.command()
def validate(
    files: Annotated[
        list[Path] | None,
        typer.Argument(help="Results files to check (default: every stored submission)."),
    ] = None,
    root: RootOption = None,
    replace: Annotated[
        bool,
        typer.Option(
            help="Check the files as `submit --replace` would: a stored row of the same "
            "recognizer name and suite is the one they replace."
        ),
    ] = False,
) -> None:
    """Check results files as submit would, without storing anything.

    A stored submission checked in place is valid if it still passes.
    """
    store = _store(root)
    if not files:
        good, bad = store.load_all()
        for exc in bad:
            typer.echo(str(exc), err=True)
        typer.echo(
            f"{len(good)} valid, {len(bad)} invalid submission(s) in {store.submissions_dir}"
        )
        raise typer.Exit(1 if bad else 0)
    failed = 0
    for path in files:
        try:
            _, doc, digest = store.check(path, replace=replace)
        except SubmissionError as exc:
            typer.echo(str(exc), err=True)
            failed += 1
            continue
        typer.echo(
            f"{path}: valid ({doc['recognizer']['name']} on {doc['suite']['id']}, "
            f"content hash {digest[:12]})"
        )
    raise typer.Exit(1 if failed else 0)


@app.command()
def submit(
    file: Annotated[Path, typer.Argument(help="A results file written by `gdgr-bench run`.")],
    root: RootOption = None,
    replace: Annotated[
        bool,
        typer.Option(
            help="Replace the stored row of the same recognizer name and suite "
            "(its file and verification are removed)."
        ),
    ] = False,
) -> None:
    """Validate a results file and add it to submissions/ under a stable name."""
    store = _store(root)
    try:
        sub = store.submit(file, replace=replace)
    except SubmissionError as exc:
        _reject(exc)
        return
    typer.echo(f"accepted: {sub.path} (content hash {sub.content_hash[:12]})")
    if sub.replaced is not None:
        typer.echo(f"replaced: {sub.replaced} (its verification report removed too)")
    build = "gdgr-bench leaderboard build" + (f" --root {root}" if root is not None else "")
    typer.echo(f"next: `{build}`, then open a pull request (see README.md).")


def _explain_cross_cpu(submitted: dict[str, Any], rerun: dict[str, Any]) -> None:
    """Say where a failing rerun ran otherwise than the submission: CPU, floating-point paths."""
    from gdgr_bench.harness.numerics import PORTABLE_ENV, numerics_differences

    if submitted.get("cpu_model") not in (None, rerun["cpu_model"]):
        typer.echo(
            f"note: the submission ran on {submitted['cpu_model']}. Trained recognizers can "
            "differ from one CPU to another, so a rerun there is the stricter check."
        )
    differences = numerics_differences(submitted.get("numerics"), rerun.get("numerics") or {})
    if differences:
        portable = " ".join(f"{k}={v}" for k, v in PORTABLE_ENV.items())
        typer.echo(
            "note: floating-point paths differ from the submission's ("
            + "; ".join(differences)
            + f"). A row made with {portable} in the environment (verify replays "
            "it so) takes oneMKL's vendor-neutral branch and one set of torch kernels."
        )


@app.command()
def verify(
    file: Annotated[Path, typer.Argument(help="A stored submission (or any results file).")],
    root: RootOption = None,
    sample: Annotated[int, typer.Option(min=1, help="Problems to rerun.")] = 4,
    every: Annotated[
        bool,
        typer.Option(
            "--all",
            help="Rerun every problem, each seed's whole sequence (in place of --sample).",
        ),
    ] = False,
    seed: Annotated[int, typer.Option(help="Seed of the sample draw.")] = 0,
    min_agreement: Annotated[
        float, typer.Option(min=0.0, max=1.0, help="Guess agreement needed to mark it verified.")
    ] = 1.0,
    record: Annotated[
        bool, typer.Option(help="Store the report in verifications/ (stored submissions only).")
    ] = True,
    workers: Annotated[
        int, typer.Option(min=1, help="Sampled seeds replayed in parallel processes.")
    ] = 1,
    replace: Annotated[
        bool,
        typer.Option(
            "--replace", help="Record a report that does not verify over a stored one that does."
        ),
    ] = False,
) -> None:
    """Rerun a sample of a submission's problems, or all, with its registered recognizer."""
    from gdgr_bench.leaderboard.verify import verify_submission

    store = _store(root)
    try:
        sub = store.load(file)
    except SubmissionError as exc:
        _reject(exc)
        return
    try:
        report = verify_submission(
            sub.doc,
            sample=None if every else sample,
            seed=seed,
            min_agreement=min_agreement,
            workers=workers,
            progress=True,
        )
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    if every:
        rerun = f"{report['agreed']}/{report['sampled']} problems (all of them)"
    else:
        rerun = (
            f"{report['agreed']}/{report['sampled']} sampled problems (of {report['record_count']})"
        )
    typer.echo(
        f"{file}: {rerun} agree "
        f"(agreement {report['agreement']:.3f}, max |posterior diff| "
        f"{report['max_posterior_diff']:.2e}) -> "
        + ("verified" if report["verified"] else "NOT verified (stays self-reported)")
    )
    for line in report["mismatches"]:
        typer.echo(f"  mismatch: {line}")
    for line in report["stored_file_differences"]:
        typer.echo(f"  stored file: {line}")
    revision = report["rerun_git_revision"]
    rerun_cpu = report["rerun_hardware"]["cpu_model"]
    typer.echo(
        f"rerun by gdgr-bench {report['rerun_package_version']}"
        + ("" if revision is None else f" at {revision[:12]}")
        + (" (tracked files changed)" if report["rerun_git_dirty"] else "")
        + f" on {rerun_cpu}"
    )
    if report["rerun_matched_settings"]:
        settings = ", ".join(
            f"{k} unset" if v is None else f"{k}={v}"
            for k, v in report["rerun_matched_settings"].items()
        )
        typer.echo(f"replayed in fresh processes started with the submission's {settings}")
    if not report["verified"]:
        _explain_cross_cpu(sub.doc.get("hardware") or {}, report["rerun_hardware"])
    if record and sub.stored:
        path = store.record_verification(sub, report, replace=replace)
        if path is None:
            typer.echo(
                "not recorded: the stored report verifies this row and is kept "
                "(--replace records this one over it)"
            )
        else:
            typer.echo(f"recorded: {path}")
    raise typer.Exit(0 if report["verified"] else 1)


@app.command()
def build(
    root: RootOption = None,
    check: Annotated[
        bool, typer.Option("--check", help="Write nothing; fail if the outputs are out of date.")
    ] = False,
) -> None:
    """Render LEADERBOARD.md and site/index.html from the submissions."""
    from gdgr_bench.harness.progress import CountingBar
    from gdgr_bench.leaderboard.builder import build as do_build
    from gdgr_bench.leaderboard.builder import work_steps

    store = _store(root)
    # Tens of seconds: every file's schema, aggregates and intervals, again.
    label = "leaderboard: check and score the submissions"
    with CountingBar(True, label, work_steps(store)) as bar:
        result = do_build(store, check=check, advance=bar.advance)
    for message in result.rejected:
        typer.echo(f"left out: {message}", err=True)
    rows = sum(len(b.rows) for b in result.boards)
    typer.echo(f"{len(result.boards)} suite(s), {rows} row(s)")
    if check:
        for path in result.stale:
            typer.echo(f"out of date: {path}", err=True)
        raise typer.Exit(1 if result.stale or result.rejected else 0)
    for path in result.written:
        typer.echo(f"wrote {path}")
    if not result.written:
        typer.echo("outputs already up to date")
    raise typer.Exit(1 if result.rejected else 0)
