"""Score another recognizer's answers: a predictions file, replayed through the harness.

>>> from gdgr_bench.datasets import score_predictions
>>> results = score_predictions("my-predictions.json", out="results/mine.json")  # doctest: +SKIP

A recognizer that runs outside this package (another language, a planner
toolchain, a model trained on :func:`~gdgr_bench.datasets.write_traces`
files) reads the exported problems, answers each, and writes its answers as
one JSON file::

    {
      "format": "gdgr-bench-predictions/1",
      "suite": {"id": "gdgr/minigrid-aura-v0", "hash": "1023fcf2d6243a91"},
      "split": "test",
      "recognizer": {"name": "my-landmarks"},
      "problems": [
        {"seed": 0, "index": 0, "posterior": {"2x5": 0.1, "4x7": 0.9}},
        {"seed": 0, "index": 1, "goals": ["7x7"]},
        {"seed": 0, "index": 2, "posteriors": [[0.5, 0.5], [0.2, 0.8]]}
      ]
    }

(``split`` may be left out: the suite's default.) An ``actor`` copied from
the traces lines (their actor fingerprint) is checked against the installed
package's, so answers to trajectories another actor rolled out are refused
rather than scored on these. Each problem gives exactly one of:

* ``posterior``: the final posterior, a list in the problem's goal order or
  an object ``{goal name: probability}`` (goals left out get 0);
* ``goals``: the recognized goals, the set a planning-based recognizer
  returns: its mass is spread evenly over them (ties are broken as the
  harness breaks every tie);
* ``posteriors``: the online posteriors, one after each observed step (or
  one more, first, for the prior before any step), each as ``posterior``.

Every problem of each seed named must be there: the harness scores whole
sequences. :func:`score_predictions` checks the whole file against the suite
first and refuses it with every problem named, then replays it through
:func:`~gdgr_bench.harness.evaluate` with :class:`PredictionsReplay`, so the
results file, ``report``, ``compare``, ``plot`` and the leaderboard treat it
as any run's. Two things differ from a run of a recognizer in the package:

* Where a problem gives only a final answer, the replay's posterior is
  uniform until the last observation, so its online scores (convergence,
  online accuracy) are those of a recognizer that waits for the end.
* The harness measures no adaptation cost of a recognizer it did not run: the
  records show zero env steps, and the predictions file is named (with its
  SHA-256) as the one stored artifact the row rests on, as shipped memories
  are, whose training is not in a row's cost either.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gdgr_bench.core import Budget, Goal, ObservationStep, ProblemOutcome, validate_posterior
from gdgr_bench.harness.evaluate import MAX_SEED
from gdgr_bench.harness.results import MAX_RESULTS_BYTES
from gdgr_bench.leaderboard.checks import NAME_PATTERN, not_a_plain_name, strict_json

if TYPE_CHECKING:
    from gdgr_bench.harness.results import Results

__all__ = [
    "PREDICTIONS_FORMAT",
    "PREDICTIONS_SCHEMA_PATH",
    "PredictionsConfig",
    "PredictionsError",
    "PredictionsReplay",
    "load_predictions",
    "score_predictions",
]

#: The ``format`` a predictions file must carry.
PREDICTIONS_FORMAT = "gdgr-bench-predictions/1"
#: The file's JSON Schema (draft 2020-12), for writers in other languages. It
#: says the shape; :func:`load_predictions` also checks the answers against
#: the suite (goal names, observation counts, whole seeds).
PREDICTIONS_SCHEMA_PATH = Path(__file__).with_name("predictions.schema.json")
#: Problems a refusal lists before it says how many more there are.
_MAX_LISTED = 20
_ANSWER_FIELDS = ("posterior", "goals", "posteriors")


class PredictionsError(ValueError):
    """A predictions file that cannot be scored; ``problems`` lists every reason."""

    def __init__(self, path: str, problems: Sequence[str]) -> None:
        self.path = path
        self.problems = list(problems)
        shown = self.problems[:_MAX_LISTED]
        more = len(self.problems) - len(shown)
        lines = "\n".join(f"  {p}" for p in shown)
        tail = f"\n  ... and {more} more" if more > 0 else ""
        super().__init__(f"{path}: cannot be scored:\n{lines}{tail}")


@dataclass(frozen=True)
class Predictions:
    """A checked predictions file: per (seed, index), the posteriors to replay.

    Attributes:
        path: The file it was read from, as given.
        suite_id: The suite's id.
        split: The split.
        seeds: The seeds, in the file's order of first appearance.
        name: The recognizer name the results file and the board show.
        sha256: The file's SHA-256.
        online: Per (seed, index), the problem's goal names and the posterior
            before any observation and after each one (``n_observations + 1``
            vectors over those goals).
    """

    path: str
    suite_id: str
    split: str
    seeds: tuple[int, ...]
    name: str
    sha256: str
    online: dict[tuple[int, int], tuple[tuple[str, ...], list[list[float]]]]


def _vector(value: Any, goals: Sequence[str], where: str, found: list[str]) -> list[float] | None:
    """One posterior as a list in goal order, or ``None`` with the reason added to ``found``."""
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in goals]
        if unknown:
            found.append(f"{where}: goals {unknown} are not among the problem's {list(goals)}")
            return None
        value = [value.get(g, 0.0) for g in goals]
    if not isinstance(value, list):
        found.append(f"{where}: expected a list in goal order or {{goal name: probability}}")
        return None
    # JSON numbers only, as the schema says: numpy would read "0.5" and true as numbers.
    odd = [v for v in value if isinstance(v, bool) or not isinstance(v, int | float)]
    if odd:
        found.append(f"{where}: {odd[0]!r} is not a number (goals {list(goals)})")
        return None
    try:  # the harness's own check of a recognizer's posterior
        return validate_posterior(value, len(goals)).tolist()
    except ValueError as exc:
        found.append(f"{where}: {exc} (goals {list(goals)})")
        return None


def _online(
    entry: dict[str, Any], goals: Sequence[str], n_obs: int, where: str, found: list[str]
) -> list[list[float]] | None:
    """The ``n_obs + 1`` posteriors to replay for one problem's answer."""
    given = [f for f in _ANSWER_FIELDS if f in entry]
    if len(given) != 1:
        found.append(
            f"{where}: give exactly one of {', '.join(_ANSWER_FIELDS)}, got {given or 'none'}"
        )
        return None
    uniform = [1.0 / len(goals)] * len(goals)
    field_name = given[0]
    if field_name == "goals":
        names = entry["goals"]
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            found.append(f"{where}.goals: expected a non-empty list of goal names")
            return None
        unknown = [n for n in names if n not in goals]
        if unknown:
            found.append(f"{where}.goals: {unknown} are not among the problem's {list(goals)}")
            return None
        chosen = set(names)
        final = [1.0 / len(chosen) if g in chosen else 0.0 for g in goals]
        return [uniform] * n_obs + [final]
    if field_name == "posterior":
        vector = _vector(entry["posterior"], goals, f"{where}.posterior", found)
        return None if vector is None else [uniform] * n_obs + [vector]
    steps = entry["posteriors"]
    if not isinstance(steps, list) or len(steps) not in (n_obs, n_obs + 1):
        length = len(steps) if isinstance(steps, list) else type(steps).__name__
        found.append(
            f"{where}.posteriors: expected {n_obs} (one after each observed step) or "
            f"{n_obs + 1} (the prior first), got {length}"
        )
        return None
    vectors = [_vector(v, goals, f"{where}.posteriors[{i}]", found) for i, v in enumerate(steps)]
    if any(v is None for v in vectors):
        return None
    checked = [v for v in vectors if v is not None]
    return checked if len(checked) == n_obs + 1 else [uniform, *checked]


def _header(doc: dict[str, Any], found: list[str]) -> tuple[str, str, Any, list[Any]]:
    """The file's recognizer name, suite id, suite hash and answers, or reasons in ``found``."""
    from gdgr_bench.recognizers import RECOGNIZERS

    if doc.get("format") != PREDICTIONS_FORMAT:
        found.append(f"format: expected {PREDICTIONS_FORMAT!r}, got {doc.get('format')!r}")
    recognizer = doc.get("recognizer")
    name = recognizer.get("name") if isinstance(recognizer, dict) else None
    if not isinstance(name, str) or not name:
        found.append("recognizer.name: the name to show for these answers is missing")
        name = ""
    elif not NAME_PATTERN.match(name):
        # The leaderboard's rules, checked here so that a row is not refused later.
        found.append(f"recognizer.name: {not_a_plain_name(name)}")
    elif name in RECOGNIZERS:
        found.append(
            f"recognizer.name: {name!r} is a registered recognizer's; answers computed "
            f"elsewhere need a name of their own (e.g. {name + '-outside'!r})"
        )
    suite_doc = doc.get("suite")
    suite_doc = suite_doc if isinstance(suite_doc, dict) else {}
    suite_id = suite_doc.get("id")
    if not isinstance(suite_id, str):
        found.append("suite.id: the suite the answers are for is missing")
        suite_id = ""
    entries = doc.get("problems")
    if not isinstance(entries, list) or not entries:
        found.append("problems: expected a non-empty list of answers")
        entries = []
    return name, suite_id, suite_doc.get("hash"), entries


def _keyed(
    entries: list[Any], found: list[str]
) -> tuple[dict[tuple[int, int], tuple[int, dict[str, Any]]], list[int]]:
    """The answers by (seed, index) with their position in the file, and the seeds in order."""
    answers: dict[tuple[int, int], tuple[int, dict[str, Any]]] = {}
    seeds: list[int] = []
    for i, entry in enumerate(entries):
        seed = entry.get("seed") if isinstance(entry, dict) else None
        index = entry.get("index") if isinstance(entry, dict) else None
        if not (isinstance(entry, dict) and isinstance(seed, int) and isinstance(index, int)) or (
            isinstance(seed, bool) or isinstance(index, bool) or index < 0
        ):
            found.append(f"problems[{i}]: expected an object with integer 'seed' and 'index'")
            continue
        if not 0 <= seed <= MAX_SEED:
            found.append(f"problems[{i}]: seed {seed} is not an integer from 0 to 2**32 - 1")
            continue
        if (seed, index) in answers:
            found.append(f"problems[{i}]: seed {seed}, problem {index} is answered twice")
            continue
        answers[(seed, index)] = (i, entry)
        if seed not in seeds:
            seeds.append(seed)
    return answers, seeds


def load_predictions(
    path: str | os.PathLike[str], progress: bool = False, seed: int | None = None
) -> Predictions:
    """Read and check a predictions file against its suite (module docstring).

    Args:
        path: The predictions file.
        progress: Show a progress bar while a sequence is generated.
        seed: Check and keep only this seed's answers (the replay of one
            seed, after :func:`score_predictions` checked them all).

    Raises:
        PredictionsError: Listing every problem found: not JSON, another
            format, an unknown or changed suite, an unknown split, problems
            missing, repeated or not in the suite, answers that do not fit
            their problem.
    """
    from gdgr_bench.suites import get_suite

    where = os.fspath(path)
    try:
        size = Path(path).stat().st_size
    except OSError as exc:
        raise PredictionsError(where, [f"not a readable JSON file: {exc}"]) from None
    if size > MAX_RESULTS_BYTES:  # the results file it becomes would be refused too
        raise PredictionsError(
            where, [f"the file is {size / 2**20:.1f} MiB, over {MAX_RESULTS_BYTES // 2**20} MiB"]
        )
    try:
        # A duplicated key would keep one of two answers, silently; a NaN is
        # left to the answer's check, which names its problem.
        raw = Path(path).read_bytes()
        doc = strict_json(raw.decode("utf-8-sig"), allow_nan=True)  # a BOM, as Windows writes
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise PredictionsError(where, [f"not a readable JSON file: {exc}"]) from None
    if not isinstance(doc, dict):
        raise PredictionsError(where, ["the file must hold one JSON object"])
    found: list[str] = []
    name, suite_id, suite_hash, entries = _header(doc, found)
    if found:
        raise PredictionsError(where, found)
    try:
        suite = get_suite(suite_id)
    except KeyError as exc:
        raise PredictionsError(where, [f"suite.id: {exc.args[0]}"]) from None
    if suite_hash != suite.content_hash:
        found.append(
            f"suite.hash: {suite_hash!r} is not {suite_id}'s content hash "
            f"{suite.content_hash!r} (the answers are for another version of the suite)"
        )
    actor = doc.get("actor")
    if actor is not None and actor != suite.actor_fingerprint:
        found.append(
            f"actor: {actor!r} is not the actor this package rolls {suite_id} out with "
            f"({suite.actor_fingerprint!r}): the answers are to other trajectories"
        )
    split = doc.get("split", suite.spec.default_split)
    if not isinstance(split, str) or not split:
        found.append(f"split: {split!r} is not a split's name (a non-empty string)")
    elif split not in suite.spec.splits:
        found.append(f"split: {suite_id} has no split {split!r}; its splits: {suite.split_names}")
    answers, seeds = _keyed(entries, found)
    if found:
        raise PredictionsError(where, found)
    online: dict[tuple[int, int], tuple[tuple[str, ...], list[list[float]]]] = {}
    for s in seeds if seed is None else [seed]:
        sequence = suite.sequence(seed=s, split=split, progress=progress)
        missing = [p.index for p in sequence.problems if (s, p.index) not in answers]
        if missing:
            listed = ", ".join(map(str, missing[:10])) + (", ..." if len(missing) > 10 else "")
            found.append(
                f"seed {s}: no answer for {len(missing)} of its {len(sequence)} problems "
                f"({listed}): a seed is scored whole"
            )
        for problem in sequence.problems:
            if (s, problem.index) not in answers:
                continue
            i, entry = answers.pop((s, problem.index))
            replay = _online(
                entry, problem.goal_names, len(problem.observations), f"problems[{i}]", found
            )
            if replay is not None:
                online[(s, problem.index)] = (problem.goal_names, replay)
    for (s, index), (i, _) in sorted(answers.items()):
        if seed is None or s == seed:
            found.append(f"problems[{i}]: seed {s} has no problem {index} in split {split!r}")
    if found:
        raise PredictionsError(where, found)
    return Predictions(
        path=where,
        suite_id=suite.suite_id,
        split=split,
        seeds=tuple(seeds),
        name=name,
        sha256=hashlib.sha256(raw).hexdigest(),
        online=online,
    )


@dataclass(frozen=True)
class PredictionsConfig:
    """Parameters of :class:`PredictionsReplay`.

    Attributes:
        file: The predictions file (as given: a relative path is read from the
            working directory).
        sha256: Its SHA-256; the replay refuses a file that has changed since.
    """

    file: str = ""
    sha256: str = ""


class PredictionsReplay:
    """A recognizer that computes nothing: it replays a predictions file's posteriors.

    The harness calls it as any recognizer, one instance per seed, in
    sequence order; it takes each problem's answer by that order and checks
    the goals against it. Built with no file (as :func:`make_recognizer`
    probes a config), it holds no answers and cannot run.

    Args:
        config: A :class:`PredictionsConfig`.
        seed: The sequence seed whose answers to replay.
    """

    view = "observation"
    privileged = False
    #: The answers were computed outside the harness: no cost of theirs was measured.
    replayed = True

    def __init__(self, config: PredictionsConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else PredictionsConfig()
        self.seed = int(seed)
        self.name = "predictions"
        self.artifacts: list[dict[str, str]] = []
        self._online: dict[int, tuple[tuple[str, ...], list[list[float]]]] = {}
        self._next = 0
        self._goals: tuple[str, ...] = ()
        self._current: list[list[float]] = []
        self._step = 0
        if self.config.file:
            predictions = load_predictions(self.config.file, seed=self.seed)
            if self.config.sha256 and predictions.sha256 != self.config.sha256:
                raise ValueError(
                    f"{self.config.file} has changed since it was scored (SHA-256 "
                    f"{predictions.sha256}, expected {self.config.sha256})"
                )
            self.name = predictions.name
            self._sha256 = predictions.sha256
            self._online = {i: v for (_, i), v in predictions.online.items()}

    def init_memory(self, prior_domains: Sequence[Any], budget: Budget) -> None:
        """Name the predictions file as the artifact the answers rest on."""
        if not self.config.file:
            raise ValueError("PredictionsReplay needs config.file, the predictions to replay")
        name = f"predictions:{Path(self.config.file).name}"
        self.artifacts.append({"name": name, "sha256": self._sha256})

    def adapt_domain(self, domain: Any, budget: Budget) -> None:
        """Nothing to adapt."""

    def adapt_goals(self, goals: Sequence[Goal], budget: Budget) -> None:
        """Keep the goal names, to check each answer against."""
        self._goals = tuple(g.name for g in goals)

    def reset_problem(self) -> None:
        """Take the next problem's answer (the harness runs a seed's problems in order)."""
        index = self._next
        if index not in self._online:
            raise ValueError(
                f"the predictions hold no answer for seed {self.seed}, problem {index}"
            )
        goals, self._current = self._online[index]
        if goals != self._goals:
            raise ValueError(
                f"seed {self.seed}, problem {index}: the answer is over goals {list(goals)}, "
                f"the problem's are {list(self._goals)}"
            )
        self._next += 1
        self._step = 0

    def observe(self, step: ObservationStep) -> None:
        """Move to the posterior after this step."""
        self._step = min(self._step + 1, len(self._current) - 1)

    def posterior(self) -> np.ndarray:
        """The replayed posterior, in the problem's goal order."""
        return np.asarray(self._current[self._step], dtype=np.float64)

    def update_memory(self, outcome: ProblemOutcome) -> None:
        """No memory."""

    def get_state(self) -> dict[str, Any]:
        """Where the replay is in the sequence (for ``--resume``)."""
        return {"next": self._next, "artifacts": list(self.artifacts)}

    def set_state(self, state: dict[str, Any]) -> None:
        """Go back to where :meth:`get_state` was taken."""
        self._next = int(state["next"])
        self.artifacts = [dict(a) for a in state["artifacts"]]


def score_predictions(
    path: str | os.PathLike[str] | Predictions,
    out: str | os.PathLike[str] | None = None,
    workers: int = 1,
    progress: bool = True,
    overwrite: bool = False,
) -> Results:
    """Check a predictions file and score it through the harness (module docstring).

    Args:
        path: The predictions file, or what :func:`load_predictions` read of
            it (so a caller that checked the file does not check it again).
        out: Where to write the results file (as :func:`evaluate`'s ``out``).
        workers: Seeds replayed in parallel.
        progress: Show progress bars.
        overwrite: Replace another run's results at ``out``.

    Returns:
        The :class:`~gdgr_bench.harness.results.Results`.

    Raises:
        PredictionsError: For a file that cannot be scored, before any run.
    """
    from gdgr_bench.harness import evaluate

    if isinstance(path, Predictions):
        predictions = path
    else:
        predictions = load_predictions(path, progress=progress)
    return evaluate(
        f"{__name__}:PredictionsReplay",
        predictions.suite_id,
        seeds=predictions.seeds,
        split=predictions.split,
        workers=workers,
        out=out,
        progress=progress,
        config_overrides={"file": predictions.path, "sha256": predictions.sha256},
        overwrite=overwrite,
    )
