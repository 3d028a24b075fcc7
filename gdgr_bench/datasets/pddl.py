"""A suite's GR problems in the plan-recognition-as-planning format.

>>> from gdgr_bench.datasets import write_pddl_dataset
>>> write_pddl_dataset("gdgr/minigrid-aura-v0", [0, 1, 2], "minigrid-aura-pddl")  # doctest: +SKIP

Ramirez & Geffner's benchmarks, and the goal and plan recognition datasets
built on them (Pereira, Oren & Meneguzzi), hold one GR problem per
``.tar.bz2`` archive of five files, which the planning-based recognizers of
that line read as they are:

* ``domain.pddl``: the domain's PDDL model (:meth:`Domain.to_pddl`);
* ``template.pddl``: the problem (objects, initial state) with the goal left
  as a ``<HYPOTHESIS>`` line;
* ``hyps.dat``: the candidate goals, one per line, each a comma-separated
  conjunction of atoms, in the problem's goal order;
* ``obs.dat``: the observed actions, one grounded action per line, in order
  (:meth:`Domain.pddl_action`, what R&G compiles);
* ``real_hyp.dat``: the true goal, one line of ``hyps.dat`` (left out with
  ``labels=False``).

Archives go to ``<out>/seed<seed>/problem<index>.tar.bz2``, and
``<out>/index.json`` lists them with each problem's id, conditions and goal
names (and the suite's hash, the actor's fingerprint and the package that
wrote them), so a recognizer's answers can come back keyed by (seed, index)
(:mod:`gdgr_bench.datasets.predictions`). An observed step the model cannot
hold (MiniGrid's model has no lava: a step into it ends the episode) has no
line in ``obs.dat``; ``index.json`` counts such steps per problem. The
archives are byte-identical from run to run (fixed member order, times and
owners).

Only domains with a PDDL model (``supports_pddl``) can be written: MiniGrid's
and the FrozenLake example's deterministic lakes.
"""

from __future__ import annotations

import io
import json
import os
import re
import tarfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gdgr_bench.core import GRProblem
from gdgr_bench.datasets.traces import suite_sequences
from gdgr_bench.domains.minigrid_pddl import format_sexpr, parse_sexpr
from gdgr_bench.suites import Suite

__all__ = ["HYPOTHESIS", "PDDL_INDEX_FORMAT", "goal_atoms", "problem_files", "write_pddl_dataset"]

#: The placeholder line of ``template.pddl`` that a recognizer fills with a goal.
HYPOTHESIS = "<HYPOTHESIS>"
#: The ``format`` of ``index.json``.
PDDL_INDEX_FORMAT = "gdgr-bench-pddl-dataset/1"


_PROBLEM_NAME = re.compile(r"\(\s*define\s*\(\s*problem\s+([^\s()]+)", re.IGNORECASE)


def _renamed(problem_text: str, name: str) -> str:
    """The problem with its ``(problem NAME)`` set to ``name`` (one name for every goal)."""
    match = _PROBLEM_NAME.search(problem_text)
    if match is None:
        raise ValueError("the PDDL problem has no (define (problem NAME) ...) header")
    return problem_text[: match.start(1)] + name + problem_text[match.end(1) :]


def _closing(text: str, start: int) -> int:
    """Index just past the parenthesis that closes the one at ``start``."""
    depth = 0
    for i in range(start, len(text)):
        if text[i] == "(":
            depth += 1
        elif text[i] == ")":
            depth -= 1
            if depth == 0:
                return i + 1
    raise ValueError(f"unbalanced parentheses after position {start}")


def _goal_span(problem_text: str) -> tuple[int, int]:
    """``(start, end)`` of the problem's ``(:goal ...)`` section in its text."""
    start = problem_text.lower().find("(:goal")
    if start < 0:
        raise ValueError("the PDDL problem has no (:goal ...) section")
    return start, _closing(problem_text, start)


def goal_atoms(problem_text: str) -> list[str]:
    """The atoms of a PDDL problem's goal: the conjuncts of an ``(and ...)``, else the formula.

    Each is one line of text (:func:`~gdgr_bench.domains.minigrid_pddl.format_sexpr`),
    as ``hyps.dat`` holds them.

    Raises:
        ValueError: For a problem without a goal section.
    """
    start, end = _goal_span(problem_text)
    (section,) = parse_sexpr(problem_text[start:end])  # [":goal", formula]
    formula = section[1]
    if isinstance(formula, list) and formula and formula[0] == "and":
        return [format_sexpr(atom) for atom in formula[1:]]
    return [format_sexpr(formula)]


def problem_files(
    problem: GRProblem, true_index: int | None, name: str = "gdgr-problem"
) -> tuple[dict[str, str], int]:
    """The files of one problem's archive, and how many observed steps have no action.

    Args:
        problem: The GR problem; its domain must have a PDDL model.
        true_index: The true goal's index for ``real_hyp.dat``; ``None``
            leaves the file out.
        name: The PDDL problem name of ``template.pddl`` (the model names
            its problems after their goal, which the template must not).

    Raises:
        ValueError: For a domain without a PDDL model, or one whose model
            differs between goals in anything but the goal.
    """
    domain = problem.domain
    if not getattr(domain, "supports_pddl", False):
        raise ValueError(
            f"domain {domain.domain_id} ({domain.family}) has no PDDL model (supports_pddl is "
            "False): write its problems as traces instead (--format traces, write_traces)"
        )
    domain_text, template, hypotheses = "", "", []
    for goal in problem.goals:
        this_domain, problem_text = domain.to_pddl(goal)
        problem_text = _renamed(problem_text, name)
        start, end = _goal_span(problem_text)
        this_template = problem_text[:start] + f"(:goal (and\n{HYPOTHESIS}\n))" + problem_text[end:]
        if domain_text and (this_domain != domain_text or this_template != template):
            raise ValueError(
                f"domain {domain.domain_id}: its PDDL for goal {goal.name} differs from the "
                "first goal's in more than the goal, so one template cannot hold them"
            )
        domain_text, template = this_domain, this_template
        hypotheses.append(",".join(goal_atoms(problem_text)))
    actions = [domain.pddl_action(step) for step in problem.observations]
    observed = [a for a in actions if a is not None]
    files = {
        "domain.pddl": domain_text.rstrip() + "\n",
        "template.pddl": template.rstrip() + "\n",
        "hyps.dat": "\n".join(hypotheses) + "\n",
        "obs.dat": "".join(f"{a}\n" for a in observed),
    }
    if true_index is not None:
        files["real_hyp.dat"] = hypotheses[true_index] + "\n"
    return files, len(actions) - len(observed)


def _archive(files: dict[str, str]) -> bytes:
    """A ``.tar.bz2`` of ``files``, the same bytes for the same files."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:bz2", format=tarfile.USTAR_FORMAT) as tar:
        for name in sorted(files):
            data = files[name].encode("utf-8")
            info = tarfile.TarInfo(name)
            info.size, info.mode, info.mtime = len(data), 0o644, 0
            tar.addfile(info, io.BytesIO(data))
    return buffer.getvalue()


def write_pddl_dataset(
    suite: str | Suite,
    seeds: Sequence[int],
    out: str | os.PathLike[str],
    split: str | None = None,
    labels: bool = True,
    progress: bool = True,
) -> Path:
    """Write every problem of ``seeds`` as an archive, and ``index.json`` (module docstring).

    Every problem is checked before anything is written, so a suite with a
    domain that has no PDDL model leaves ``out`` as it was.

    Args:
        suite: A suite id or :class:`~gdgr_bench.suites.Suite`.
        seeds: The sequence seeds.
        out: The folder to write into (created if needed).
        split: The split (the suite's default when ``None``).
        labels: Write ``real_hyp.dat`` and the true goals in ``index.json``.
        progress: Show a progress bar while a sequence is generated.

    Returns:
        The path of ``index.json``.

    Raises:
        KeyError: For an unknown suite id or split.
        ValueError: For bad seeds (:func:`~gdgr_bench.harness.evaluate.check_seeds`),
            or a problem whose domain has no PDDL model (naming it).
    """
    from gdgr_bench.files import atomic_write
    from gdgr_bench.harness.results import package_info

    suite, checked, sequences = suite_sequences(suite, seeds, split, progress)
    archives: dict[str, bytes] = {}
    entries: list[dict[str, Any]] = []
    for sequence in sequences:
        seed = sequence.seed
        for problem, key, _spec in sequence:
            try:
                files, dropped = problem_files(
                    problem,
                    key.true_index if labels else None,
                    f"gdgr-seed{seed}-problem{problem.index}",
                )
            except ValueError as exc:
                raise ValueError(f"seed {seed}, problem {problem.index}: {exc}") from None
            name = f"seed{seed}/problem{problem.index:03d}.tar.bz2"
            archives[name] = _archive(files)
            entry: dict[str, Any] = {
                "archive": name,
                "seed": seed,
                "index": problem.index,
                "domain_id": problem.domain.domain_id,
                "goals": list(problem.goal_names),
                "observability": float(problem.observability),
                "noise": float(problem.noise),
                "n_observations": len(problem.observations),
                "n_unmodelled_observations": dropped,
            }
            if labels:
                entry["true_goal"] = key.true_goal.name
            entries.append(entry)
    folder = Path(out)
    for name, data in archives.items():
        atomic_write(folder / name, data)
    index = {
        "format": PDDL_INDEX_FORMAT,
        "suite": {"id": suite.suite_id, "hash": suite.content_hash},
        "actor": suite.actor_fingerprint,
        "package": package_info(),
        "split": split or suite.spec.default_split,
        "seeds": checked,
        "labels": labels,
        "problems": entries,
    }
    path = folder / "index.json"
    atomic_write(path, (json.dumps(index, indent=1) + "\n").encode("utf-8"))
    _remove_stale_archives(folder, set(archives))
    return path


_ARCHIVE_NAME = re.compile(r"^seed\d+/problem\d+\.tar\.bz2$")


def _remove_stale_archives(folder: Path, kept: set[str]) -> None:
    """Delete the archives an earlier dataset left in ``folder`` (a replaced one).

    Only files named as this module names archives go, after the new index
    is written: a labelled archive left beside a blind dataset would hand
    out its answers, and a tool that globs the folder would score problems
    the dataset does not hold.
    """
    for archive in folder.glob("seed*/problem*.tar.bz2"):
        name = archive.relative_to(folder).as_posix()
        if _ARCHIVE_NAME.match(name) and name not in kept:
            archive.unlink()
    for seed_folder in folder.glob("seed*"):
        if seed_folder.is_dir() and not any(seed_folder.iterdir()):
            seed_folder.rmdir()
