r"""The ``gdgr-bench`` command: list, run, report, plot, validate, leaderboard.

Examples::

    gdgr-bench list
    gdgr-bench show gdgr/minigrid-aura-v0
    gdgr-bench demo
    gdgr-bench run                      # GRAQL on gdgr/minigrid-aura-v0, seed 0
    gdgr-bench run --suite gdgr/minigrid-tiny-v0 --recognizer proximity --seeds 0 1 2 \\
        --workers 2 --out out/proximity.json
    gdgr-bench report out/uniform.json out/proximity.json out/oracle.json
    gdgr-bench plot out/*.json --out out/figures
    gdgr-bench export out/*.json --out out/problems.csv
    gdgr-bench validate out/proximity.json
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, cast

import typer
from rich.console import Console
from rich.markup import escape

from gdgr_bench.leaderboard.cli import app as leaderboard_app

if TYPE_CHECKING:
    import gymnasium as gym

# One torch thread unless the user says otherwise (set before torch is imported):
# small MLPs run up to 20x slower on two threads here, and results are only
# bit-identical across runs (and `leaderboard verify`) at the same thread count.
os.environ.setdefault("OMP_NUM_THREADS", "1")

app = typer.Typer(
    help="GDGR benchmark: evaluate goal recognizers on versioned suites.",
    no_args_is_help=True,
    add_completion=False,
)
app.add_typer(leaderboard_app, name="leaderboard")

_console = Console()
_err = Console(stderr=True)

#: The README's main job: the best reference recognizer on the paper's MiniGrid table.
DEFAULT_SUITE = "gdgr/minigrid-aura-v0"
DEFAULT_RECOGNIZER = "graql"


def _print_version(value: bool) -> None:
    if value:
        from gdgr_bench import __version__

        typer.echo(f"gdgr-bench {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Options before the command (the app's help is the Typer's)."""


def _fail(message: str, code: int = 2) -> typer.Exit:
    _err.print(f"[red]error:[/red] {escape(message)}", highlight=False)
    return typer.Exit(code)


def _reason(exc: Exception) -> str:
    """An exception's message as the user should read it.

    A ``KeyError``'s ``str()`` quotes its message; its first argument does not.
    """
    return str(exc.args[0]) if exc.args else str(exc)


@contextlib.contextmanager
def _folder_for(folder: Path | None, what: str) -> Iterator[None]:
    """Create ``folder`` for ``what`` before the work in the block, or fail saying why.

    A run, a merge or a plot found out at its end that it could not write,
    with a traceback; checked first, nothing is computed for nothing. If the
    block then fails (an unknown suite, a refused domain), the folders made
    here are taken back while still empty, so a failed command leaves none.
    ``None``: the command writes nothing this time (no ``--pictures``, no ``--plot``).
    """
    if folder is None:
        yield
        return
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise _fail(f"{existing} is a file, not a folder for {what}")
    created = [p for p in (folder, *folder.parents) if not p.exists()]  # deepest first
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = exc.strerror or exc
        raise _fail(f"cannot create the folder {folder} for {what}: {reason}") from None
    try:
        if not os.access(folder, os.W_OK | os.X_OK):
            raise _fail(f"cannot write {what} into {folder}: permission denied")
        yield
    except BaseException:
        for made in created:
            try:
                made.rmdir()
            except OSError:  # something was written into it: keep it and its parents
                break
        raise


def _write_failed(path: Path, exc: OSError, hint: str = "") -> typer.Exit:
    return _fail(f"cannot write {path}: {exc.strerror or exc}{hint}")


@app.command("list")
def list_cmd() -> None:
    """List domains, suites and recognizers."""
    from gdgr_bench.domains import BUILTIN_FAMILIES, domain_class, domain_families
    from gdgr_bench.recognizers import RECOGNIZERS
    from gdgr_bench.suites import get_suite, list_suites

    families = []
    for family in domain_families():
        try:
            if family not in BUILTIN_FAMILIES:  # theirs: load it to say if it is broken
                domain_class(family)
            families.append(family)
        except (KeyError, ValueError) as exc:  # an installed package's broken family
            families.append(f"{family} (cannot be loaded: {_reason(exc)})")
    typer.echo("Domains: " + ", ".join(families))
    typer.echo("\nSuites:")
    for suite_id in list_suites():
        try:
            suite = get_suite(suite_id)
        except (KeyError, ValueError) as exc:  # an installed package's broken suite
            typer.echo(f"  {suite_id}  (cannot be loaded: {_reason(exc)})")
            continue
        counts = ", ".join(f"{k}: {len(v)} problems" for k, v in suite.spec.splits.items())
        typer.echo(f"  {suite_id}  ({counts})")
        typer.echo(f"      {suite.spec.description}")
    roles = {"uniform": "floor", "proximity": "floor", "oracle": "ceiling, privileged"}
    typer.echo("\nRecognizers:")
    for name in RECOGNIZERS.names():
        typer.echo(f"  {name}" + (f"  ({roles[name]})" if name in roles else ""))


@app.command("check-recognizer")
def check_recognizer_cmd(
    recognizer: Annotated[
        str,
        typer.Argument(help="Registry name or import path (mypkg.mod:MyRecognizer)."),
    ],
    suite: Annotated[str, typer.Option(help="Suite whose problems it plays.")] = (
        "gdgr/minigrid-tiny-v0"
    ),
    problems: Annotated[int, typer.Option(help="How many problems to play.")] = 4,
    seed: Annotated[int, typer.Option(help="Sequence seed.")] = 0,
) -> None:
    """Check a recognizer against the Protocol on real problems (check_recognizer)."""
    from gdgr_bench.recognizers import RecognizerCheckError, check_recognizer

    try:
        played = check_recognizer(recognizer, suite, seed=seed, max_problems=problems)
    except RecognizerCheckError as exc:
        raise _fail(str(exc), code=1) from None
    except (KeyError, ValueError) as exc:  # an unknown name, path or suite
        raise _fail(_reason(exc)) from None
    typer.echo(f"{recognizer} passes check_recognizer on {played} problems of {suite}")


@app.command("check-domain")
def check_domain_cmd(
    domain: Annotated[
        str,
        typer.Argument(
            help='A family name ("frozen-lake") or a domain spec as JSON '
            '(\'{"family": "minigrid", "lava": [[4, 4]]}\').'
        ),
    ],
    seed: Annotated[int, typer.Option(help="Seed of the goals and trajectories drawn.")] = 0,
) -> None:
    """Check a domain against the contract the benchmark relies on (check_domain)."""
    import json

    from gdgr_bench.domains import DomainCheckError, check_domain, make_domain
    from gdgr_bench.harness.evaluate import check_seeds

    try:
        spec = json.loads(domain) if domain.lstrip().startswith("{") else {"family": domain}
        built = make_domain(spec)
    except (KeyError, ValueError, TypeError) as exc:  # JSON's errors are ValueErrors
        raise _fail(f"cannot build the domain {domain!r}: {_reason(exc)}") from None
    try:
        check_seeds([seed])
    except ValueError as exc:
        raise _fail(_reason(exc)) from None
    try:
        check_domain(built, seed=seed)
    except DomainCheckError as exc:
        raise _fail(str(exc), code=1) from None
    typer.echo(f"{built.domain_id} ({type(built).__qualname__}) passes check_domain")


@app.command()
def show(
    suite: Annotated[str, typer.Argument(help="Suite id.")],
    split: Annotated[str | None, typer.Option(help="Split (default: the suite's).")] = None,
    answers: Annotated[
        bool, typer.Option(help="Also each problem's true goal (what recognizers never see).")
    ] = False,
) -> None:
    """Print a suite's problems: domain, candidate goals, observability, noise, tags."""
    import json

    from rich.table import Table

    from gdgr_bench.harness.report import short_spec_value
    from gdgr_bench.suites import get_suite

    try:
        found = get_suite(suite)
        problems = found.problem_specs(split)
    except (KeyError, ValueError) as exc:
        raise _fail(_reason(exc)) from None
    spec = found.spec
    split = split or spec.default_split
    typer.echo(f"{found.suite_id} (content hash {found.content_hash}), family {spec.family}")
    typer.echo(f"{spec.description}")
    typer.echo(
        f"prior: {len(spec.prior_domains)} domain(s); splits: "
        + ", ".join(f"{name} ({len(ps)} problems)" for name, ps in spec.splits.items())
    )
    table = Table(title=f"split {split}")
    for column in ("#", "domain", "goals", *(["true goal"] if answers else []), "obs", "noise"):
        table.add_column(column, justify="right" if column in ("#", "obs", "noise") else "left")
    table.add_column("tags")
    shown_tags = {"observability", "noise"}
    for i, problem in enumerate(problems):
        layout = {k: short_spec_value(v) for k, v in problem.domain.items() if k != "family"}
        tags = ", ".join(f"{k}={v}" for k, v in problem.tags.items() if k not in shown_tags)
        table.add_row(
            str(i),
            json.dumps(layout) if layout else "(defaults)",
            " ".join(problem.goals),
            *([problem.true_goal] if answers else []),
            f"{problem.observability:g}" + (" prefix" if problem.consecutive else ""),
            f"{problem.noise:g}",
            tags,
        )
    _console.print(table)


def _split_extras(
    extras: list[str], seeds: str | None, config: list[str] | None
) -> tuple[list[int], list[str]]:
    """Seeds and ``key=value`` items from ``--seeds 0 1 2 --config a=1 b=2``.

    Click takes one value per option; the following bare words arrive as extra
    arguments, integers belonging to ``--seeds`` and ``key=value`` to ``--config``.
    """
    seed_words = [] if seeds is None else [w for w in seeds.replace(",", " ").split() if w]
    config_items = list(config or [])
    for word in extras:
        if "=" in word and config is not None:
            config_items.append(word)
        elif seeds is not None and word.lstrip("-").isdigit():
            seed_words.append(word)
        elif seeds is not None and "=" not in word:
            raise ValueError(f"--seeds takes integers, got {word!r}")
        else:
            raise ValueError(f"unexpected argument {word!r}")
    if seeds is not None and not seed_words:
        raise ValueError("--seeds was given no seed")
    try:
        seed_list = [int(w) for w in seed_words] if seed_words else [0]
    except ValueError:
        raise ValueError(f"--seeds takes integers, got {seed_words}") from None
    return seed_list, config_items


def preset_overrides(recognizer: str, suite: str) -> dict[str, Any]:
    """The training preset of ``recognizer`` for ``suite``'s domain family (``{}``: none).

    See :func:`gdgr_bench.recognizers.training_preset`: a cold run then
    trains what the shipped memories hold (PointMaze DRACO and GC-AURA learn
    nothing without its reward shaping).
    """
    from gdgr_bench.recognizers import training_preset
    from gdgr_bench.suites import get_suite

    return training_preset(recognizer, get_suite(suite).spec.family)


@app.command(context_settings={"allow_extra_args": True})
def run(
    ctx: typer.Context,
    suite: Annotated[str, typer.Option(help="Suite id.")] = DEFAULT_SUITE,
    recognizer: Annotated[
        str, typer.Option(help="Registry name or import path 'pkg.mod:Class'.")
    ] = DEFAULT_RECOGNIZER,
    out: Annotated[
        Path | None,
        typer.Option(help="Results JSON to write (default: results/<suite>__<recognizer>.json)."),
    ] = None,
    seeds: Annotated[
        list[str] | None,
        typer.Option(help="Seeds: --seeds 0 1 2 (or 0,1,2; repeated, all count). Default: 0."),
    ] = None,
    workers: Annotated[int, typer.Option(help="Seeds run in parallel processes.")] = 1,
    resume: Annotated[bool, typer.Option(help="Continue an interrupted run.")] = False,
    force: Annotated[
        bool,
        typer.Option(
            help="Start afresh even where --out holds another run's results or the "
            "journal of an interrupted run (refused without it)."
        ),
    ] = False,
    problem_timeout: Annotated[
        float | None, typer.Option(help="Seconds one problem may take before it fails.")
    ] = None,
    split: Annotated[str | None, typer.Option(help="Split (default: the suite's).")] = None,
    config: Annotated[
        list[str] | None, typer.Option(help="Config overrides: --config key=value ...")
    ] = None,
    memory: Annotated[
        str | None,
        typer.Option(
            help="'shipped' or 'cold': sets the recognizer's 'memory' config field "
            "(recognizers without one ignore it). Unset, the config's own: 'cold' for "
            "draco, gc-aura and meta-aura, which train everything and bill the cost."
        ),
    ] = None,
    preset: Annotated[
        bool,
        typer.Option(
            help="Start from the recognizer's training preset for the suite's domain "
            "family, the config its shipped memories were trained with (PointMaze: "
            "reward shaping); --config items override it. --no-preset: the config's "
            "own defaults."
        ),
    ] = True,
    progress: Annotated[bool, typer.Option(help="Show the progress bar.")] = True,
) -> None:
    """Evaluate a recognizer on a suite and write a results file.

    With no options: the embedded default, GRAQL on gdgr/minigrid-aura-v0, seed 0.
    """
    import warnings

    from gdgr_bench.harness import CheckoutChangedWarning, PresetWarning, evaluate
    from gdgr_bench.recognizers import make_recognizer, parse_overrides

    if out is None:
        out = _default_out(suite, recognizer)
    with _harness_errors(resumable=True):
        seed_list, items = _split_extras(list(ctx.args), _joined(seeds), config)
        overrides = parse_overrides(items)
        if preset:
            base = preset_overrides(recognizer, suite)
            if base:
                _err.print(
                    escape(
                        f"note: {recognizer!r} starts from its training preset for this suite's "
                        f"family ({', '.join(sorted(base))}); --no-preset for the config defaults"
                    )
                )
        if memory is not None:
            if memory not in ("shipped", "cold"):
                raise ValueError(f"--memory must be 'shipped' or 'cold', got {memory!r}")
            import dataclasses

            probe = make_recognizer(recognizer)
            own: Any = getattr(probe, "config", None)  # a dataclass, or whatever a user's is
            is_config = dataclasses.is_dataclass(own) and not isinstance(own, type)
            fields = {f.name for f in dataclasses.fields(own)} if is_config else set()
            if "memory" in fields:
                overrides["memory"] = memory
            else:
                _err.print(
                    escape(f"note: {recognizer!r} has no 'memory' config field; --memory ignored")
                )
        # catch_warnings restores showwarning too
        with _folder_for(out.parent, "the results file"), warnings.catch_warnings():
            # --no-preset asked for the config defaults: no need to warn of them.
            warnings.simplefilter("ignore", PresetWarning)
            warnings.showwarning = _show_warning(warnings.showwarning, CheckoutChangedWarning)
            results = evaluate(
                recognizer,
                suite,
                seeds=seed_list,
                split=split,
                workers=workers,
                out=out,
                resume=resume,
                problem_timeout=problem_timeout,
                progress=progress,
                config_overrides=overrides or None,
                preset=preset,
                overwrite=force,
            )
    _print_run(results, out)


@contextlib.contextmanager
def _harness_errors(resumable: bool) -> Iterator[None]:
    """A harness run's errors as ``run`` and ``score`` say them.

    Bad input (``KeyError``, ``ValueError``) exits 2. A run the harness could
    not finish (a worker that died between problems, a failed replay, a fatal
    error: ``RuntimeError``) is said in the harness's own words, exit 1, where
    a traceback panel buried them; a terminated one (SIGTERM) exits 143.
    """
    from gdgr_bench.harness.evaluate import RunTerminated

    try:
        yield
    except (KeyError, ValueError) as exc:
        raise _fail(_reason(exc)) from None
    except typer.Exit:  # a RuntimeError too: the command's own, already said
        raise
    except RunTerminated:
        then = (
            "the same command with --resume goes on from them"
            if resumable
            else "the same command with --force starts it over"
        )
        raise _fail(
            f"the run was terminated (SIGTERM); its finished problems are kept in its "
            f"journal: {then}",
            code=RunTerminated.exit_code,
        ) from None
    except RuntimeError as exc:
        raise _fail(str(exc), code=1) from None


def _default_out(suite: str, recognizer: str) -> Path:
    """``results/<suite>__<recognizer>.json``, path separators made dashes."""
    stem = f"{suite.replace('/', '-')}__{recognizer.replace(':', '-').replace('/', '-')}"
    return Path("results") / f"{stem}.json"


def _joined(seeds: list[str] | None) -> str | None:
    """Every ``--seeds`` given, as one: a repeated option keeps them all."""
    return " ".join(seeds) if seeds else None


def _print_run(results: Any, out: Path) -> None:
    """The report of a finished run, its failures (one line per kind) and where it went.

    Exits 1 (the file written) where every problem failed: a script must not
    read a recognizer that never ran as a run.
    """
    from gdgr_bench.harness.report import render_report

    typer.echo(render_report([results]))
    for i, line in enumerate(failure_summary(results.records)):
        _err.print(("[yellow]warning:[/yellow] " if i == 0 else "") + escape(line), highlight=False)
    _console.print(escape(f"wrote {out}"))
    if results.records and all(r.get("failure") for r in results.records):
        _err.print("[red]error:[/red] every problem failed", highlight=False)
        raise typer.Exit(1)


def _show_warning(fallback: Any, *mine: type[Warning]) -> Any:
    """A ``warnings.showwarning`` that prints ``mine`` as the CLI's own warning lines.

    Python's default display adds the file and line of the call, which say
    nothing to a user of the command; other warnings keep it.
    """

    def show(message: Any, category: type[Warning], *rest: Any, **kwargs: Any) -> None:
        if issubclass(category, mine):
            _err.print(f"[yellow]warning:[/yellow] {escape(str(message))}", highlight=False)
        else:
            fallback(message, category, *rest, **kwargs)

    return show


def failure_summary(records: list[dict[str, Any]], width: int = 400) -> list[str]:
    """Lines that say how many problems failed and why, one per distinct failure.

    The report's ``failed`` row only counts them; a run whose every problem
    failed (a recognizer that cannot start) should say why without the
    reader opening the results file. Messages are cut at ``width`` characters.
    """
    failed = [r for r in records if r.get("failure")]
    if not failed:
        return []
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for record in failed:
        failure = record["failure"]
        key = (str(failure.get("phase")), str(failure.get("kind")), str(failure.get("message")))
        groups.setdefault(key, []).append(record)
    lines = [f"{len(failed)} of {len(records)} problems failed (records[].failure has each):"]
    for (phase, kind, message), members in sorted(groups.items(), key=lambda g: -len(g[1])):
        first = members[0]
        text = message if len(message) <= width else message[: width - 1] + "…"
        lines.append(
            f"  {len(members)} x {phase} ({kind}), first seed {first['seed']} problem "
            f"{first['index']}: {text}"
        )
    return lines


def _count(n: int, noun: str) -> str:
    """``"1 actor step"``, ``"4 actor steps"``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


@app.command()
def demo(
    seed: Annotated[int, typer.Option(help="Sequence instance of each suite.")] = 0,
    recognizer: Annotated[str, typer.Option(help="Recognizer that guesses.")] = "proximity",
    pictures: Annotated[
        Path | None,
        typer.Option(help="Also save each step's top-down picture (rgb_array) as PNG here."),
    ] = None,
    suite: Annotated[
        list[str] | None,
        typer.Option(
            help="Stream a problem of this suite instead (repeatable; any registered suite, "
            "a user's family's too)."
        ),
    ] = None,
) -> None:
    """Stream one GR problem of each domain: the observer's view, the guesses, the true goal."""
    import gymnasium as gym
    import numpy as np

    from gdgr_bench.envs import OBSERVER_ENV_IDS
    from gdgr_bench.envs.observer import ObserverEnv
    from gdgr_bench.harness.evaluate import MAX_SEED
    from gdgr_bench.recognizers import make_recognizer
    from gdgr_bench.suites import get_suite

    if not 0 <= seed <= MAX_SEED:
        raise _fail(f"--seed must be an integer from 0 to 2**32 - 1, got {seed}")
    try:
        make_recognizer(recognizer, seed=seed)  # a bad name fails before any env starts
    except (KeyError, ValueError) as exc:
        raise _fail(_reason(exc)) from None
    render_mode = None if pictures is None else "rgb_array"
    envs: dict[str, Callable[[], gym.Env]]
    if suite:
        try:
            envs = {
                s: functools.partial(
                    ObserverEnv, suite=get_suite(s).suite_id, render_mode=render_mode
                )
                for s in suite
            }
        except (KeyError, ValueError) as exc:
            raise _fail(_reason(exc)) from None
    else:
        # One env a family: the first id registered for it
        # (GDGR-PointMaze-GREnvs-v0 holds GDGR-PointMaze-v0's problems on another map).
        first_of_family: dict[str, str] = {}
        for env_id, kwargs in OBSERVER_ENV_IDS.items():
            first_of_family.setdefault(str(kwargs["family"]), env_id)
        envs = {
            env_id: functools.partial(gym.make, env_id, render_mode=render_mode)
            for env_id in first_of_family.values()
        }
    np.set_printoptions(precision=2, suppress=True, linewidth=120)
    with _folder_for(pictures, "the pictures"):
        for label, make_env in envs.items():
            _demo_stream(label, make_env(), recognizer, seed, pictures)


def _demo_stream(
    label: str, env: gym.Env, recognizer: str, seed: int, pictures: Path | None
) -> None:
    """Stream problem 0 of ``env``'s sequence ``seed``: each step, the guess, the verdict."""
    from gdgr_bench.envs.adapter import RecognizerAgent
    from gdgr_bench.envs.observer import ObserverEnv
    from gdgr_bench.recognizers import make_recognizer

    observer = cast(ObserverEnv, env.unwrapped)
    obs, info = env.reset(seed=seed)
    _console.rule(
        escape(f"{label}  (problem {info['problem_index']} of {observer.suite.suite_id})")
    )
    typer.echo(
        f"domain {info['domain'].domain_id}, candidate goals {list(info['goal_names'])}, "
        f"observability {info['observability']:.0%}, noise {info['noise']}"
    )
    agent = RecognizerAgent(make_recognizer(recognizer, seed=seed), seed=seed)
    agent.begin(info, observer.problem)
    done = False
    frames = []
    while not done:
        if pictures is not None:
            frames.append(env.render())
        view = obs["observation"] if obs["observation"].size <= 8 else obs["observation"][-1:]
        state = f" state={tuple(int(v) for v in obs['state'])}" if "state" in obs else ""
        guess = agent.act(obs)
        typer.echo(
            f"  t={int(obs['t'][0]):4d}{state} obs={view} actor_action={obs['actor_action']}"
            f"  -> {recognizer} guesses {info['goal_names'][guess]}"
        )
        obs, reward, done, _, step_info = env.step(guess)
    verdict = "right" if step_info["correct"] else "wrong"
    typer.echo(
        f"  true goal {step_info['true_goal']} after "
        f"{_count(step_info['trajectory_length'], 'actor step')}, "
        f"{step_info['num_observations']} of them observed: the final guess was {verdict}"
    )
    if pictures is not None:
        frames.append(env.render())  # the last: the true goal starred
        _save_pictures(frames, pictures / label.replace("/", "__"))
    env.close()


def _save_pictures(frames: list[Any], stem: Path) -> None:
    """Write ``<stem>_<k>.png``, one per frame, and say where."""
    import matplotlib.image

    for k, frame in enumerate(frames):
        path = stem.with_name(f"{stem.name}_{k:03d}.png")
        try:
            matplotlib.image.imsave(path, frame)
        except OSError as exc:
            raise _write_failed(path, exc) from None
    _console.print(escape(f"  wrote {len(frames)} pictures: {stem}_*.png"))


def _lacks_field(exc: KeyError) -> typer.Exit:
    """``_fail`` for a KeyError deep in a results file that passed ``_load_all``."""
    return _fail(f"a results file lacks the field {exc}; run 'validate' on it")


def _load_all(files: list[Path]) -> list:
    """The files as Results, or a clear error naming the first that is not one.

    Runs :func:`~gdgr_bench.harness.results.quick_check` on each (fields,
    records, the stored headline against the records; milliseconds), not the
    whole of ``validate`` (the schema and every interval recomputed: seconds
    on a big file), so that ``report`` and ``plot`` name the file and its
    fault instead of raising deep inside, or showing figures the records do
    not give. A run's journal gets a hint to finish it.
    """
    from gdgr_bench.harness import Results
    from gdgr_bench.harness.evaluate import JOURNAL_SUFFIX
    from gdgr_bench.harness.results import quick_check

    loaded = []
    for f in files:
        if f.name.endswith(JOURNAL_SUFFIX):
            raise _fail(
                f"{f} is the journal of an unfinished run, not a results file; finish the "
                "run with the same 'gdgr-bench run' command and --resume"
            )
        try:
            results = Results.load(f)
        except ValueError as exc:
            raise _fail(str(exc)) from None
        faults = quick_check(results.data)
        if faults:
            more = f" (and {len(faults) - 1} more)" if len(faults) > 1 else ""
            raise _fail(
                f"{f} is not a valid results file: {faults[0]}{more}; run 'gdgr-bench validate {f}'"
            )
        loaded.append(results)
    return loaded


@app.command()
def report(
    files: Annotated[list[Path], typer.Argument(help="Results files, shown side by side.")],
    by_domain: Annotated[
        bool, typer.Option(help="Also a table per domain and observability (GDGR streams).")
    ] = False,
) -> None:
    """Print the paper-style table of one or more results files."""
    from gdgr_bench.harness.report import render_report

    try:
        text = render_report(_load_all(files), by_domain=by_domain)
    except KeyError as exc:
        raise _lacks_field(exc) from None
    typer.echo(text)


@app.command()
def compare(
    a: Annotated[Path, typer.Argument(help="Results file of recognizer A.")],
    b: Annotated[Path, typer.Argument(help="Results file of recognizer B, same suite.")],
    where: Annotated[
        list[str] | None,
        typer.Option(help="Count only problems where TAG OP VALUE, e.g. --where 'noise<=0.5'."),
    ] = None,
    within: Annotated[
        float | None, typer.Option(help="Also say whether A - B >= -WITHIN (e.g. 0.05).")
    ] = None,
    resample: Annotated[
        str, typer.Option(help="'problems' (within seeds, as results files) or 'seeds'.")
    ] = "problems",
    by_seed: Annotated[bool, typer.Option(help="Also each seed's accuracies.")] = False,
    plot: Annotated[
        Path | None, typer.Option(help="Also a forest plot of the differences (PNG).")
    ] = None,
) -> None:
    """A - B on the problems both files hold: paired differences with bootstrap intervals."""
    from gdgr_bench.harness.compare import compare_results, plot_comparison, render_comparison

    if within is not None and not (math.isfinite(within) and within >= 0):
        raise _fail(f"--within {within}: the margin must be a finite number >= 0")
    if plot is not None and plot.suffix.lower() not in ("", ".png"):
        raise _fail(f"--plot {plot}: the forest plot is a PNG (name it .png)")
    if plot is not None and not plot.suffix:
        plot = plot.with_suffix(".png")  # what matplotlib writes, and so what is said
    with _folder_for(None if plot is None else plot.parent, "the forest plot"):
        try:
            comparison = compare_results(a, b, where=where or (), resample=cast(Any, resample))
            text = render_comparison(comparison, within=within, by_seed=by_seed)
        except ValueError as exc:
            raise _fail(str(exc)) from None
        typer.echo(text)
        if plot is not None:
            try:
                written = plot_comparison(comparison, plot, within=within)
            except OSError as exc:
                raise _write_failed(plot, exc) from None
            _console.print(escape(f"wrote {written}"))


@app.command()
def plot(
    files: Annotated[list[Path], typer.Argument(help="Results files.")],
    out: Annotated[Path, typer.Option(help="Folder for the PNG figures.")],
) -> None:
    """Write score-vs-observability, online-accuracy and score-vs-cost figures.

    The score is the suite's headline: macro F1, or accuracy where goals are
    continuous (PandaReach).
    """
    from gdgr_bench.harness.report import plot_results

    with _folder_for(out, "the figures"):
        try:
            paths = plot_results(_load_all(files), out)
        except KeyError as exc:
            raise _lacks_field(exc) from None
        except ValueError as exc:  # runs of several suites
            raise _fail(_reason(exc)) from None
        except OSError as exc:
            raise _write_failed(out, exc) from None
    for path in paths:
        _console.print(escape(f"wrote {path}"))


@app.command()
def export(
    files: Annotated[list[Path], typer.Argument(help="Results files, stacked in this order.")],
    out: Annotated[Path, typer.Option(help="CSV file to write: one row per problem.")],
    force: Annotated[bool, typer.Option(help="Replace --out if it exists.")] = False,
) -> None:
    """Write every problem of the files as one CSV table (for pandas, R, a spreadsheet)."""
    from gdgr_bench.harness.export import write_csv

    if out.exists() and not force:
        raise _fail(f"{out} exists; pass --force to replace it")
    with _folder_for(out.parent, "the table"):
        loaded = _load_all(files)
        try:
            write_csv(loaded, out)
        except KeyError as exc:
            raise _lacks_field(exc) from None
        except OSError as exc:
            raise _write_failed(out, exc) from None
    rows = sum(len(r.records) for r in loaded)
    typer.echo(f"wrote {out}: {rows} problems from {len(loaded)} file(s)")


@app.command(context_settings={"allow_extra_args": True})
def dataset(
    ctx: typer.Context,
    suite: Annotated[str, typer.Option(help="Suite id.")],
    out: Annotated[
        Path,
        typer.Option(help="A .jsonl file (--format traces) or a folder (--format pddl)."),
    ],
    seeds: Annotated[
        list[str] | None,
        typer.Option(help="Seeds: --seeds 0 1 2 (or 0,1,2; repeated, all count). Default: 0."),
    ] = None,
    split: Annotated[str | None, typer.Option(help="Split (default: the suite's).")] = None,
    format: Annotated[
        str,
        typer.Option(
            help="'traces': one JSON line per problem, any domain; 'pddl': plan recognition "
            "as planning archives (domain.pddl, template.pddl, hyps.dat, obs.dat, "
            "real_hyp.dat), for domains with a PDDL model."
        ),
    ] = "traces",
    labels: Annotated[
        bool, typer.Option(help="Write the true goals (--no-labels: for a blind run).")
    ] = True,
    force: Annotated[bool, typer.Option(help="Replace --out if it exists.")] = False,
    progress: Annotated[bool, typer.Option(help="Show the progress bar.")] = True,
) -> None:
    """Write a suite's problems as files, for recognizers outside Python (then: score).

    A traces line follows gdgr_bench/datasets/traces.schema.json; the PDDL
    archives hold domain.pddl, template.pddl, hyps.dat, obs.dat and
    real_hyp.dat, listed in index.json.
    """
    from gdgr_bench.datasets import write_pddl_dataset, write_traces

    if format not in ("traces", "pddl"):
        raise _fail(f"--format must be 'traces' or 'pddl', got {format!r}")
    existing = out / "index.json" if format == "pddl" else out
    if existing.exists() and not force:
        raise _fail(f"{existing} exists; pass --force to replace it")
    if format == "pddl" and out.exists() and not out.is_dir():
        raise _fail(f"{out} is a file; --format pddl writes a folder")
    try:
        seed_list, _ = _split_extras(list(ctx.args), _joined(seeds), None)
        write = write_pddl_dataset if format == "pddl" else write_traces
        with _folder_for(out if format == "pddl" else out.parent, "the dataset"):
            path = write(suite, seed_list, out, split=split, labels=labels, progress=progress)
    except (KeyError, ValueError) as exc:
        raise _fail(_reason(exc)) from None
    except OSError as exc:
        raise _write_failed(out, exc) from None
    typer.echo(f"wrote {path}: {suite}, seeds {' '.join(map(str, seed_list))}")


@app.command()
def score(
    predictions: Annotated[
        Path, typer.Argument(help="Predictions file: answers to a suite's problems.")
    ],
    out: Annotated[
        Path | None,
        typer.Option(help="Results JSON to write (default: results/<suite>__<name>.json)."),
    ] = None,
    workers: Annotated[int, typer.Option(help="Seeds replayed in parallel processes.")] = 1,
    force: Annotated[
        bool, typer.Option(help="Replace --out where it holds another run's results.")
    ] = False,
    progress: Annotated[bool, typer.Option(help="Show the progress bar.")] = True,
) -> None:
    """Score a predictions file (another recognizer's answers) into a results file.

    The file follows gdgr_bench/datasets/predictions.schema.json: the suite's
    id and hash, a recognizer name, and per problem of each seed a posterior,
    a set of recognized goals or online posteriors. It is checked whole
    against the suite before anything runs.
    """
    from gdgr_bench.datasets import load_predictions, score_predictions

    with _harness_errors(resumable=False):
        checked = load_predictions(predictions)
        if out is None:
            out = _default_out(checked.suite_id, checked.name)
        with _folder_for(out.parent, "the results file"):
            results = score_predictions(
                checked, out=out, workers=workers, progress=progress, overwrite=force
            )
    _print_run(results, out)


@app.command()
def validate(
    file: Annotated[Path, typer.Argument(help="Results file.")],
    check_suite: Annotated[
        bool, typer.Option(help="Compare the suite hash with the installed suite.")
    ] = True,
) -> None:
    """Check a results file: schema, suite hash, aggregates re-derived from records."""
    from gdgr_bench.harness import validate_results

    errors = validate_results(file, check_suite=check_suite)
    if errors:
        for e in errors:
            _err.print(f"[red]✗[/red] {escape(e)}", highlight=False)
        raise typer.Exit(1)
    _console.print(escape(f"{file}: valid"))


@app.command()
def merge(
    files: Annotated[
        list[Path], typer.Argument(help="Results files of one run, each over its own seeds.")
    ],
    out: Annotated[Path, typer.Option(help="Merged results file to write.")],
    force: Annotated[bool, typer.Option(help="Replace --out if it exists.")] = False,
    check_suite: Annotated[
        bool, typer.Option(help="Compare each suite hash with the installed suite.")
    ] = True,
) -> None:
    """Merge the results files of one recognizer on one suite, run over disjoint seeds."""
    from gdgr_bench.harness.merge import merge_results

    if out.exists() and not force:
        raise _fail(f"{out} exists; pass --force to replace it")
    with _folder_for(out.parent, "the merged file"):
        try:
            merged = merge_results(files, check_suite=check_suite)
        except ValueError as exc:
            raise _fail(str(exc)) from None
        try:
            merged.save(out)
        except OSError as exc:
            raise _write_failed(out, exc) from None
    seeds = ", ".join(map(str, merged.data["seeds"]))
    typer.echo(f"wrote {out}: {len(files)} files, seeds {seeds}, {len(merged.records)} problems")


if __name__ == "__main__":
    app()
