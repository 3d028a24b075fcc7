"""Paper-style tables and figures from results files.

Tables: one per suite, rows observability x goal count (x noise), one column
per recognizer with ``mean [low, high]`` of the 95% intervals of macro F1 and
accuracy, the suite's headline score first (:func:`~gdgr_bench.harness.metrics.ranking_metric`:
accuracy where goals are continuous, as on the leaderboard). Floors
(``uniform``, ``proximity``) come first and privileged ceilings (``oracle``)
last, so every method is read between them. The figures plot the same
headline score.
"""

from __future__ import annotations

import io
import os
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gdgr_bench.harness import metrics as M
from gdgr_bench.harness.aggregates import (
    ADAPTATION_PHASES,
    domain_scores,
    group_tags,
    guess_label,
)
from gdgr_bench.harness.results import Results, stored_files

__all__ = [
    "FLOORS",
    "domain_labels",
    "short_spec_value",
    "domain_tables",
    "order_results",
    "report_tables",
    "render_report",
    "plot_results",
    "save_figure",
]

#: Recognizers shown as floors in reports.
FLOORS = ("uniform", "proximity")


def _role(results: Results) -> str:
    if results.privileged:
        return "ceiling"
    return "floor" if results.recognizer_name in FLOORS else "method"


def order_results(results: Sequence[Results]) -> list[Results]:
    """Floors first, then methods, then privileged ceilings (stable within each)."""
    rank = {"floor": 0, "method": 1, "ceiling": 2}

    def key(r: Results) -> tuple[int, int]:
        role = _role(r)
        return rank[role], FLOORS.index(r.recognizer_name) if role == "floor" else 0

    return sorted(results, key=key)


def _fmt(interval: dict[str, Any] | None) -> str:
    """``"0.75 [0.57, 0.87]"``: the mean and its interval's bounds.

    Not ``mean ± half-width``: the basic bootstrap intervals of macro F1 are
    skewed (one of 0.75 runs from 0.57 to 0.87), and where the replicates are
    biased the interval can even lie wholly on one side of the point (the
    README's "Metrics"); a half-width would place it elsewhere.
    """
    if not interval or interval.get("mean") is None:
        return "n/a"
    mean, low, high = interval["mean"], interval.get("low"), interval.get("high")
    if low is None or high is None:
        return f"{mean:.2f}"
    return f"{mean:.2f} \\[{low:.2f}, {high:.2f}]"


_SHORT = {"f1": "F1", "accuracy": "Acc"}
#: The score shown second, beside the headline one.
_OTHER: dict[str, M.Metric] = {"f1": "accuracy", "accuracy": "f1"}


def _cell(block: dict[str, Any] | None, metric: M.Metric) -> str:
    if block is None:
        return "-"
    return "\n".join(f"{_SHORT[m]} {_fmt(block[m])}" for m in (metric, _OTHER[metric]))


def _suite_metric(results: Sequence[Results]) -> M.Metric:
    """The headline score of the runs' suites (macro F1 unless all are continuous-goal)."""
    metrics = {M.ranking_metric(r.data["suite"]["id"]) for r in results}
    return "accuracy" if metrics == {"accuracy"} else "f1"


def _by_suite(results: Sequence[Results]) -> list[tuple[str, list[Results], M.Metric]]:
    """``(title, runs in report order, headline score)`` per suite, in first-seen order.

    One table per suite split and version (content hash), as ``compare``
    pairs them: a train-split run beside a test-split one would read as a
    second recognizer. The title is the suite id and split, with the hash
    where two versions of one suite are reported.
    """
    groups: dict[tuple[str, str, str], list[Results]] = {}
    for r in results:
        suite = r.data["suite"]
        groups.setdefault((suite["id"], suite["split"], suite["content_hash"]), []).append(r)
    versions: dict[str, set[str]] = {}
    for suite_id, _, content_hash in groups:
        versions.setdefault(suite_id, set()).add(content_hash)
    out = []
    for (suite_id, split, content_hash), runs in groups.items():
        version = f" {content_hash}" if len(versions[suite_id]) > 1 else ""
        title = f"{suite_id} [{split}]{version}"
        out.append((title, order_results(runs), M.ranking_metric(suite_id)))
    return out


def _suite_table(
    title: str, runs: Sequence[Results], metric: M.Metric, what: str, keys: Sequence[str]
) -> Any:
    """An empty table: title (:func:`_by_suite`'s), the ``keys`` columns, then one column a run."""
    from rich.markup import escape
    from rich.table import Table

    names = [M.METRIC_NAMES[m] for m in (metric, _OTHER[metric])]
    # Escaped, like every name from a file: rich reads a bare "[test]" as a
    # markup tag and drops it.
    head = escape(f"{title}{what}")
    table = Table(title=f"{head}: {names[0]} and {names[1]}, mean \\[95% CI]")
    for key in keys:
        table.add_column(key, justify="left" if key == "domain" else "right")
    for label in run_labels(runs):
        table.add_column(escape(label), justify="center")
    return table


def _label(results: Results) -> str:
    role = _role(results)
    suffix = {"floor": " (floor)", "ceiling": " (ceiling, privileged)", "method": ""}[role]
    return results.recognizer_name + suffix


def run_labels(runs: Sequence[Results], roles: bool = True) -> list[str]:
    """Each run's name in a table or legend (with its role: floor, ceiling); repeats told apart.

    Two runs of a recognizer (other configs, say) would read as one column
    twice: where names repeat, each gets its config overrides
    (``graql [env_steps=5000]``), or its place among them (``#2``) where
    those repeat too.
    """
    labels = [_label(r) if roles else r.recognizer_name for r in runs]
    overrides = []
    for r in runs:
        given = r.data["recognizer"].get("config_overrides") or {}
        overrides.append(", ".join(f"{k}={v}" for k, v in sorted(given.items())))
    out = list(labels)
    for label in set(labels):
        twins = [i for i, other in enumerate(labels) if other == label]
        if len(twins) == 1:
            continue
        own = Counter(overrides[i] for i in twins)
        numbered = [i for i in twins if not (overrides[i] and own[overrides[i]] == 1)]
        for i in twins:
            mark = f"#{numbered.index(i) + 1}" if i in numbered else f"[{overrides[i]}]"
            out[i] = f"{label} {mark}"
    return out


def _adaptation_wall(results: Results) -> float | None:
    """Wall seconds a seed of every phase but inference; ``None`` for a replayed run.

    A run replayed from a predictions file timed the replay, not the
    recognizer: it has no adaptation cost to show or to plot.
    """
    if results.replayed:
        return None
    cost = results.aggregates["cost"]
    return float(sum(cost[p]["wall_s"] for p in ADAPTATION_PHASES))


def _stored_memories(results: Results) -> str:
    """``"8 read"``: distinct stored files the records name (``artifacts``), or ``""``.

    A run replayed from a predictions file read that file alone: ``"predictions file"``.
    """
    if results.replayed:
        return "predictions file"
    files = stored_files(results.records)
    return f"{len(files)} read" if files else ""


def report_tables(results: Sequence[Results]) -> list[Any]:
    """One :class:`rich.table.Table` per suite."""
    tables = []
    for title, runs, metric in _by_suite(results):
        table = _suite_table(title, runs, metric, "", ("observability", "goals", "noise"))
        keys: list[str] = []
        for r in runs:
            keys += [k for k in r.aggregates["groups"] if k not in keys]
        keys.sort(key=lambda k: [float(v.split("=")[1]) if _isnum(v) else 0 for v in k.split("|")])
        for key in keys:
            tags = group_tags(key)
            table.add_row(
                tags.get("obs", "?"),
                tags.get("goals", "?"),
                tags.get("noise", "?"),
                *[_cell(r.aggregates["groups"].get(key), metric) for r in runs],
                end_section=True,
            )
        table.add_row("all", "", "", *[_cell(r.aggregates["overall"], metric) for r in runs])
        table.add_row(
            "IQM F1",
            "",
            "",
            *[_fmt(r.aggregates["iqm_f1"]) for r in runs],
        )
        failed = [str(r.aggregates["n_failed"]) for r in runs]
        table.add_row("failed", "", "", *failed)
        cost = []
        for r in runs:
            wall = _adaptation_wall(r)
            if wall is None:
                cost.append("not measured\n(replayed)")
                continue
            lat = r.aggregates["cost"]["latency_s"]["median"]
            cost.append(f"adapt {wall:.1f} s/seed\ninfer {1e3 * (lat or 0):.2f} ms/obs")
        table.add_row("cost", "", "", *cost)
        stored = [_stored_memories(r) for r in runs]
        if any(stored):  # trained beforehand: their cost is not in the row above
            table.add_row("memories", "", "", *[s or "–" for s in stored])
        tables.append(table)
    return tables


def _domain_label(spec: dict[str, Any]) -> str:
    """A short readable name of a domain spec: ``"four-rooms-11x11"``, ``"9x9, lava 3x5 6x1"``."""
    if spec.get("maze"):
        return str(spec["maze"])
    if spec.get("maze_map"):
        rows = spec["maze_map"]
        return f"{len(rows)}x{len(rows[0])} maze"
    if spec.get("family") == "minigrid":
        size = spec.get("size", "?")
        lava = " ".join(f"{x}x{y}" for x, y in spec.get("lava") or [])
        return f"{size}x{size}, " + (f"lava {lava}" if lava else "no lava")
    rest = [f"{k}={short_spec_value(v)}" for k, v in spec.items() if k != "family"]
    return ", ".join([str(spec.get("family", "?")), *rest])


def short_spec_value(value: Any) -> Any:
    """A domain spec's value for a table: a grid by its size only.

    A grid is a list of more than four rows, each a list (PointMaze's
    ``maze_map``) or a string (the FrozenLake example's ``desc``).
    """
    if isinstance(value, list) and len(value) > 4 and all(isinstance(r, list | str) for r in value):
        return f"{len(value)}x{len(value[0]) if value else 0} grid"
    return value


def domain_labels(suite_id: str) -> dict[str, str]:
    """``{domain_id: readable name}`` for the domains of an installed suite.

    Empty when the suite is not installed (a user's own suite): reports then
    show the ids.
    """
    from gdgr_bench.domains import make_domain
    from gdgr_bench.suites import get_suite

    try:
        suite = get_suite(suite_id)
    except KeyError:
        return {}
    labels: dict[str, str] = {}
    seen: set[str] = set()
    for split in suite.split_names:
        for spec in suite.problem_specs(split):
            key = repr(sorted(spec.domain.items()))
            if key in seen:
                continue
            seen.add(key)
            domain = make_domain(spec.domain)
            labels[domain.domain_id] = _domain_label(domain.spec)
    for domain in suite.prior():
        labels.setdefault(domain.domain_id, _domain_label(domain.spec))
    return labels


def domain_tables(results: Sequence[Results]) -> list[Any]:
    """One :class:`rich.table.Table` per suite, rows domain x observability.

    The scores of :func:`~gdgr_bench.harness.aggregates.domain_scores`, derived
    from the records; domains in the order the stream first shows them.
    """
    from rich.markup import escape

    tables = []
    for title, runs, metric in _by_suite(results):
        columns = ("domain", "observability", "problems")
        table = _suite_table(title, runs, metric, " per domain", columns)
        scores = [domain_scores(r.records, r.aggregates["bootstrap"]["seed"]) for r in runs]
        keys: list[tuple[str, str]] = []
        for part in scores:
            keys += [k for k in part if k not in keys]
        labels = domain_labels(runs[0].data["suite"]["id"])
        for key in keys:
            domain_id, obs = key
            label = labels.get(domain_id)
            counts = {str(part[key]["n"]) for part in scores if key in part}
            table.add_row(
                escape(f"{label} ({domain_id})" if label else domain_id),
                obs,
                "/".join(sorted(counts)),
                *[_cell(part.get(key), metric) for part in scores],
                end_section=True,
            )
        tables.append(table)
    return tables


def _isnum(part: str) -> bool:
    try:
        float(part.split("=")[1])
    except (IndexError, ValueError):
        return False
    return True


def render_report(results: Sequence[Results], width: int = 160, by_domain: bool = False) -> str:
    """The report tables as plain text; ``by_domain`` adds :func:`domain_tables`."""
    from rich.console import Console

    # Printed into memory, exported as text: no file handle to leak.
    console = Console(width=width, record=True, file=io.StringIO())
    tables = report_tables(results)
    if by_domain:
        tables += domain_tables(results)
    for table in tables:
        console.print(table)
    return console.export_text()


def _score_by(
    records: list[dict[str, Any]], tag: str, metric: M.Metric
) -> tuple[list[float], list[float]]:
    values: dict[float, list[int]] = {}
    for i, r in enumerate(records):
        values.setdefault(float(r["tags"][tag]), []).append(i)
    xs, ys = [], []
    for x in sorted(values):
        rows = [records[i] for i in values[x]]
        true = [r["true_goal"] for r in rows]
        guess = [guess_label(r) for r in rows]
        xs.append(x)
        ys.append(M.macro_prf(true, guess)[2] if metric == "f1" else M.accuracy(true, guess))
    return xs, ys


def save_figure(fig: Any, path: Path) -> Path:
    """Lay ``fig`` out, write it to ``path`` as a 120-dpi PNG (folders made) and close it.

    The one way the package's and the benchmark scripts' figures are saved.
    """
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_results(results: Sequence[Results], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write PNG figures (matplotlib Agg) and return their paths.

    * ``f1_vs_observability.png``: the headline score (macro F1, or accuracy
      for continuous-goal suites) per observability level;
    * ``f1_vs_noise.png``: the same per noise level, when the runs have several;
    * ``online_accuracy.png``: accuracy vs fraction of observations seen;
    * ``f1_vs_adaptation_cost.png``: the overall headline score vs adaptation
      seconds per seed (without the runs replayed from predictions files,
      whose cost was not measured).

    The file names stay the same whichever score is plotted.

    Raises:
        ValueError: For runs of more than one suite split or version: their
            lines would share axes and a score, under labels alike.
    """
    suites = [title for title, _, _ in _by_suite(results)]
    if len(suites) > 1:
        raise ValueError(
            f"the files hold runs of {len(suites)} suites ({'; '.join(suites)}); "
            "plot each suite's files into a folder of its own"
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = order_results(results)
    labels = run_labels(runs)  # one name a run, the same in every figure
    metric = _suite_metric(runs)
    paths = []

    tags = ["observability"]
    noise_levels = {rec["tags"].get("noise") for r in runs for rec in r.records}
    if len(noise_levels) > 1:
        tags.append("noise")
    for tag in tags:
        fig, ax = plt.subplots(figsize=(6, 4))
        for r, label in zip(runs, labels, strict=True):
            xs, ys = _score_by(r.records, tag, metric)
            style = "--" if _role(r) != "method" else "-"
            ax.plot(xs, ys, marker="o", label=label, linestyle=style)
        ax.set_xlabel(tag)
        ax.set_ylabel(M.METRIC_NAMES[metric])
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=8)
        ax.set_title(f"{M.METRIC_NAMES[metric]} vs {tag}")
        paths.append(save_figure(fig, out / f"f1_vs_{tag}.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    for r, label in zip(runs, labels, strict=True):
        fractions = r.aggregates["online_fractions"]
        acc = [np.nan if v is None else v for v in r.aggregates["overall"]["online_accuracy"]]
        ax.plot(fractions, acc, marker=".", label=label)
    ax.set_xlabel("fraction of the observation sequence seen")
    ax.set_ylabel("accuracy")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8)
    ax.set_title("Online convergence")
    paths.append(save_figure(fig, out / "online_accuracy.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    for r, label in zip(runs, labels, strict=True):
        wall = _adaptation_wall(r)
        if wall is None:
            continue
        score = r.aggregates["overall"][metric]["mean"] or 0.0
        ax.scatter([max(wall, 1e-4)], [score])
        ax.annotate(label, (max(wall, 1e-4), score), fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("adaptation wall seconds per seed (log)")
    ax.set_ylabel(M.METRIC_NAMES[metric])
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{M.METRIC_NAMES[metric]} vs adaptation cost")
    paths.append(save_figure(fig, out / "f1_vs_adaptation_cost.png"))
    return paths
