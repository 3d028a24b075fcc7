"""Meta-AURA's adaptation figures: TRPO fine-tuning from the meta-policy vs from scratch.

For each goal, TRPO (the paper's fine-tuning hyper-parameters, the same config
for both arms) is trained for ``--iterations`` iterations from the shipped
MAML-TRPO meta-policy (``baselines/memories/meta-aura/<family>.pt``) and from a
fresh initialisation, over ``--seeds``. The mean episode return of every
iteration's batch is plotted per goal (mean over seeds, shaded +- one std),
one PNG per family. Settings (all held out of the meta-training prior):

* MiniGrid: Empty 9x9 (no lava; the prior's layouts all have 1-4 lava tiles),
  goals 7x7, 7x1, 4x7 (the paper's Figures 5 and 9);
* ``minigrid-lava``: the same goals on a held-out test layout of
  ``gdgr/minigrid-dynamic-v0`` (lava 3x5, 6x1, 6x3, 7x4);
* PointMaze: Four-Rooms 11x11, goals 1x9, 1x6, 4x9, 9x1, 9x9 (Figures 6, 10, 11);
* ``pointmaze-grenvs``: the same goals on the paper's authors' Four-Rooms
  (GREnvs' map, ``gdgr/pointmaze-aura-v1``'s).

The curves show the domain's own reward (MiniGrid ``1 - 0.9 t / T`` at the
goal, PointMaze ``-1`` per step). Both arms are fine-tuned as Meta-AURA's
GoalsAdaptation fine-tunes: with the family preset's ``reward_shaping``
(:func:`~gdgr_bench.baselines.deep_common.training_preset`; PointMaze 20 steps
per cell, MiniGrid none), or with ``--reward-shaping``, the meta arm from the
meta-policy widened by the preset's ``finetune_init_temperature`` (1 for
both families since the MiniGrid preset's entropy-bonus meta-training: the
meta-policy as it is) or by ``--init-temperature``, and
with episodes cut
where the shipped meta-training cut them (PointMaze 300 steps, MiniGrid the
env's limit; :func:`~gdgr_bench.baselines.meta_aura.finetune_config`).

Printed per curve (on the mean over seeds): the final reward (mean of the last
5 iterations), the first iteration reaching 90% of the way from the task's
floor (0 for MiniGrid, minus the episode length for PointMaze's -1-per-step
reward) to that final reward, the same for the meta curve's final reward as a
common target, and the scratch/meta ratio of those iterations. On MiniGrid it
also prints the mean episode length over the BFS shortest path at the first and
last iterations, and the first iteration within 1.25x of it (plotted in a
second row): the reward there barely depends on the path length, so a
goal-agnostic policy that follows the walls scores about 0.96 on border goals.

Usage::

    PYTHONPATH=. python3 benchmarks/adaptation_curves.py --family minigrid \
        --iterations 100 --seeds 0 1
    PYTHONPATH=. python3 benchmarks/adaptation_curves.py --family pointmaze \
        --iterations 30 --seeds 0
    PYTHONPATH=. python3 benchmarks/adaptation_curves.py --family pointmaze-grenvs \
        --iterations 30 --seeds 0
    PYTHONPATH=. python3 benchmarks/adaptation_curves.py --plot-only --family minigrid

Raw curves go to ``<out>/<family>_curves.json`` (rewritten after every run,
reused by ``--plot-only`` and by a rerun, which skips finished runs; runs split
over processes with different ``--out`` join one figure with ``--merge``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, SupportsFloat, TypedDict

import gymnasium as gym
import numpy as np
import torch
from gdgr_bench.baselines.deep_common import reached_goal, training_env, training_preset
from gdgr_bench.baselines.maml import MAMLConfig
from gdgr_bench.baselines.meta_aura import (
    MEMORY_DIR,
    MetaAuraConfig,
    finetune_config,
    load_memory,
    start_from_meta_policy,
)
from gdgr_bench.baselines.trpo import TRPO

from gdgr_bench.domains import make_domain
from gdgr_bench.domains.minigrid import MiniGridDomain
from gdgr_bench.domains.pointmaze import PointMazeDomain
from gdgr_bench.harness.report import save_figure


class CurveSetting(TypedDict):
    """One family's curves: the test domain, its label, the goals and the plot floor."""

    domain: dict[str, Any]
    label: str
    goals: tuple[str, ...]
    #: The lowest return an episode can have (``None``: minus the episode length).
    floor: float | None


SETTINGS: dict[str, CurveSetting] = {
    "minigrid": {
        "domain": {"family": "minigrid"},
        "label": "MiniGrid Empty 9x9",
        "goals": ("7x7", "7x1", "4x7"),
        "floor": 0.0,
    },
    "minigrid-lava": {
        # The third held-out test layout of gdgr/minigrid-dynamic-v0: lava on 6x1
        # blocks the straight corridor to 7x1.
        "domain": {"family": "minigrid", "lava": [[3, 5], [6, 1], [6, 3], [7, 4]]},
        "label": "MiniGrid 9x9 held-out lava layout",
        "goals": ("7x7", "7x1", "4x7"),
        "floor": 0.0,
    },
    "pointmaze": {
        "domain": {"family": "pointmaze", "maze": "four-rooms-11x11"},
        "label": "PointMaze Four-Rooms 11x11",
        "goals": ("1x9", "1x6", "4x9", "9x1", "9x9"),
        "floor": None,  # minus the fine-tuning episodes' length
    },
    "pointmaze-grenvs": {
        "domain": {"family": "pointmaze", "maze": "four-rooms-11x11-grenvs"},
        "label": "PointMaze Four-Rooms 11x11 (authors' map)",
        "goals": ("1x9", "1x6", "4x9", "9x1", "9x9"),
        "floor": None,
    },
}


class DomainReturns(gym.Wrapper):
    """Logs each finished episode's return in the domain's own reward.

    Sits under :class:`~gdgr_bench.baselines.deep_common.PotentialShaping`, so
    the curves show the task's reward whatever the learner was trained on.
    An episode the trainer cuts at ``max_episode_steps`` ends without a
    ``truncated`` this wrapper sees: it is logged at the env's next reset, or
    by :meth:`flush` once the batch is collected (every episode of a batch
    has ended by then). With ``successes``, whether each logged episode
    reached the goal is appended there too
    (:func:`~gdgr_bench.baselines.deep_common.reached_goal`; a cut episode did
    not).
    """

    def __init__(self, env: gym.Env, log: list[float], successes: list[bool] | None = None) -> None:
        super().__init__(env)
        self._log = log
        self._successes = successes
        self._total = 0.0
        self._open = False  # an episode has steps that are not logged yet

    def _end(self, success: bool) -> None:
        self._log.append(self._total)
        if self._successes is not None:
            self._successes.append(success)
        self._open = False

    def flush(self) -> None:
        """Log the episode in progress, if any (the trainer cut it)."""
        if self._open:
            self._end(False)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self.flush()
        self._total = 0.0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._total += float(reward)
        self._open = True
        if terminated or truncated:
            self._end(reached_goal(info, terminated))
        return obs, reward, terminated, truncated, info


def run_curve(
    family: str,
    goal: str,
    arm: str,
    seed: int,
    iterations: int,
    memory_dir: Path,
    shaping: float,
    init_temperature: float = 1.0,
) -> dict[str, Any]:
    """Train one arm (``"meta"`` or ``"scratch"``) for one goal and seed.

    Both arms fine-tune with ``shaping``; the meta arm starts as the
    recognizer's fine-tunes do
    (:func:`~gdgr_bench.baselines.meta_aura.start_from_meta_policy`), widened
    by ``init_temperature``. ``main`` passes the Meta-AURA preset's values.
    """
    domain = make_domain(SETTINGS[family]["domain"])
    state, meta = load_memory(memory_dir, domain.family)
    maml = MAMLConfig.from_dict(meta["maml_config"])
    cfg = finetune_config(MetaAuraConfig(finetune_iterations=iterations), maml, seed)
    target = domain.validate_goal(goal)
    finished: list[float] = []
    monitors: list[DomainReturns] = []

    def make_env() -> gym.Env:
        # DomainReturns sits under the shaping: the curves show the task's reward.
        monitors.append(DomainReturns(domain.make_env(target), finished))
        return training_env(monitors[-1], domain, target, shaping, cfg.gamma, exploring_starts=0.0)

    trainer = TRPO(make_env, cfg)
    if arm == "meta":
        start_from_meta_policy(trainer, state, init_temperature)
    start = time.perf_counter()
    returns, frames, lengths = [], [], []
    for _ in range(iterations):
        before = len(finished)
        stats = trainer.train_iteration()
        for monitor in monitors:
            monitor.flush()
        returns.append(float(np.mean(finished[before:])))
        frames.append(stats["frames"])
        lengths.append(float(stats["mean_length"]))
    trainer.close()
    return {
        "family": family,
        "goal": goal,
        "arm": arm,
        "seed": seed,
        "returns": returns,
        "frames": frames,
        "lengths": lengths,
        "seconds": time.perf_counter() - start,
        "meta_iterations": meta.get("meta_iterations"),
        # Which meta-policy the meta arm started from (its weights' sha256):
        # a rerun with another --memory-dir must not reuse these curves.
        "meta_policy": meta.get("sha256") if arm == "meta" else None,
        "reward_shaping": shaping,
        "init_temperature": init_temperature,
        "max_episode_steps": cfg.max_episode_steps,
    }


def fine_tune_horizon(meta: dict) -> int | None:
    """Episode cut of both arms: the meta-training's, as Meta-AURA fine-tunes (``None``: the env's).

    Args:
        meta: The meta-policy's sidecar (:func:`load_memory`).
    """
    maml = MAMLConfig.from_dict(meta["maml_config"])
    return finetune_config(MetaAuraConfig(), maml, seed=0).max_episode_steps


def _curve_key(run: dict) -> tuple[str, str, int, float | None, int | None, float, str | None]:
    """One curve: ``(goal, arm, seed, reward_shaping, max_episode_steps,
    init_temperature, meta_policy)``.

    Curves recorded before ``init_temperature`` existed started from the
    meta-policy as is (1); a meta curve recorded before ``meta_policy`` names
    no meta-policy and matches none (it is made again).
    """
    return (
        run["goal"],
        run["arm"],
        run["seed"],
        run.get("reward_shaping"),
        run.get("max_episode_steps"),
        run.get("init_temperature", 1.0),
        run.get("meta_policy"),
    )


def _first_iterations(run: dict, iterations: int) -> dict:
    """``run`` cut to its first ``iterations`` fine-tune iterations."""
    cut = {key: run[key][:iterations] for key in ("returns", "frames", "lengths") if key in run}
    return {**run, **cut}


def reach_iteration(curve: np.ndarray, floor: float, target: float) -> int | None:
    """First 1-based iteration whose value is >= 90% of the way from ``floor`` to ``target``."""
    if target - floor <= 1e-9:  # the curve never rose above the floor: nothing reached
        return None
    threshold = floor + 0.9 * (target - floor)
    hits = np.flatnonzero(curve >= threshold)
    return int(hits[0]) + 1 if hits.size else None


def frames_to(curves: list[dict], iteration: int | None) -> str:
    """Mean env steps spent up to and including ``iteration`` (``-`` if never reached)."""
    if iteration is None:
        return "-"
    return str(int(np.mean([sum(c["frames"][:iteration]) for c in curves])))


def summarize(runs: list[dict], family: str, floor: float) -> list[str]:
    lines = [
        f"{'goal':>6} {'arm':>8} {'seeds':>5} {'start':>9} {'final':>9} "
        f"{'it90_own':>8} {'it90_meta':>9} {'steps90_meta':>12} {'frames':>10}"
    ]
    ratios = []
    bounds = set()  # "<=" / ">=": which ratios entered the median as bounds
    for goal in SETTINGS[family]["goals"]:
        row: dict[str, dict] = {}
        for arm in ("meta", "scratch"):
            curves = [r for r in runs if r["goal"] == goal and r["arm"] == arm]
            if not curves:
                continue
            n = min(len(c["returns"]) for c in curves)
            mean = np.mean([c["returns"][:n] for c in curves], axis=0)
            final = float(np.mean(mean[-5:]))
            row[arm] = {"mean": mean, "final": final, "n": len(curves), "curves": curves}
            row[arm]["frames"] = int(np.mean([sum(c["frames"][:n]) for c in curves]))
        if "meta" not in row:
            continue
        meta_final = row["meta"]["final"]
        its = {}
        for arm, r in row.items():
            own = reach_iteration(r["mean"], floor, r["final"])
            common = reach_iteration(r["mean"], floor, meta_final)
            its[arm] = (own, common)
            lines.append(
                f"{goal:>6} {arm:>8} {r['n']:>5} {r['mean'][0]:9.3f} {r['final']:9.3f} "
                f"{own if own else '-':>8} {common if common else '>' + str(len(r['mean'])):>9} "
                f"{frames_to(r['curves'], common):>12} {r['frames']:>10}"
            )
        if "scratch" in its:
            s_own, s_common = its["scratch"]
            m_own, m_common = its["meta"]
            n_iter = len(row["scratch"]["mean"])
            ratio_own = (s_own / m_own) if (s_own and m_own) else float("nan")
            ratio_common = ((s_common or n_iter) / m_common) if m_common else float("nan")
            if m_common is None and s_own:
                # The meta arm never left the floor where scratch learned: it
                # needs more than n_iter iterations for scratch's 90%, so the
                # ratio is at most s_own / (n_iter + 1). Left out, the median
                # would leave out exactly the goals that go against the meta arm.
                ratio_common = s_own / (n_iter + 1)
                more = (
                    f" (the meta curve never rose above the floor; scratch reached its own 90% "
                    f"at {s_own}: ratio <=)"
                )
                bounds.add("<=")
            elif m_common is None:
                more = " (neither curve rose above the floor: no ratio)"
            elif s_common is None:
                more = f" (scratch never reached it in {n_iter}: ratio >=)"
                bounds.add(">=")
            else:
                more = ""
            lines.append(
                f"{goal:>6} ratio scratch/meta: own-90% {ratio_own:.1f}x, "
                f"meta-final-90% {ratio_common:.1f}x{more}"
            )
            ratios.append(ratio_common)
    if ratios:
        # A median of upper bounds is an upper bound (of lower bounds, a lower
        # one); with both kinds it is neither.
        kind = {frozenset({"<="}): "<= ", frozenset({">="}): ">= "}.get(frozenset(bounds), "")
        note = " (bounds of both kinds entered it: neither bound)" if len(bounds) == 2 else ""
        lines.append(f"median ratio (meta-final target): {kind}{np.nanmedian(ratios):.1f}x{note}")
    return lines


#: A mean episode this close to the BFS shortest path counts as heading for the goal.
NEAR_SHORTEST = 1.25


def first_within(ratio: np.ndarray, bound: float) -> int | None:
    """First 1-based iteration whose value is <= ``bound`` (``None``: never)."""
    hits = np.flatnonzero(ratio <= bound)
    return int(hits[0]) + 1 if hits.size else None


def length_ratios(runs: list[dict], family: str) -> dict[tuple[str, str], np.ndarray]:
    """MiniGrid: ``(goal, arm)`` -> mean episode length per iteration over the shortest path.

    Empty for families without a BFS distance table. Runs saved before lengths
    were recorded are skipped.
    """
    domain = make_domain(SETTINGS[family]["domain"])
    if not isinstance(domain, MiniGridDomain):
        return {}
    out = {}
    for goal in SETTINGS[family]["goals"]:
        shortest = float(domain.distance_table(goal)[domain.start_state])
        for arm in ("meta", "scratch"):
            curves = [r for r in runs if r["goal"] == goal and r["arm"] == arm and r.get("lengths")]
            if curves:
                n = min(len(c["lengths"]) for c in curves)
                out[goal, arm] = np.mean([c["lengths"][:n] for c in curves], axis=0) / shortest
    return out


def path_lines(ratios: dict[tuple[str, str], np.ndarray]) -> list[str]:
    """MiniGrid: episode length over the shortest path, first and last iterations.

    MiniGrid's reward ``1 - 0.9 t / T`` (``T = 324`` on 9x9) separates a 16-step
    route from a 10-step one by 0.017, so a goal-agnostic policy that sweeps
    along the walls scores about 0.96 on border goals; the path ratio shows
    whether a policy heads for *its* goal, and ``it_near`` is the first
    iteration whose mean episode is within :data:`NEAR_SHORTEST` of it.
    """
    if not ratios:
        return []
    lines = [f"{'goal':>6} {'arm':>8} {'first/shortest':>15} {'final/shortest':>15} {'it_near':>8}"]
    near: dict[tuple[str, str], int | None] = {}
    for (goal, arm), ratio in ratios.items():
        near[goal, arm] = first_within(ratio, NEAR_SHORTEST)
        shown = near[goal, arm] or f">{len(ratio)}"
        lines.append(f"{goal:>6} {arm:>8} {ratio[0]:15.2f} {np.mean(ratio[-5:]):15.2f} {shown:>8}")
    for goal in dict.fromkeys(g for g, _ in ratios):
        if (goal, "meta") not in ratios or (goal, "scratch") not in ratios:
            continue
        meta, scratch = near[goal, "meta"], near[goal, "scratch"]
        n_iter = len(ratios[goal, "scratch"])
        if meta is None:
            lines.append(f"{goal:>6} ratio scratch/meta, it_near: - (the meta arm never got there)")
            continue
        more = "" if scratch else f" (scratch never got there in {n_iter}: ratio >=)"
        lines.append(
            f"{goal:>6} ratio scratch/meta, it_near: {(scratch or n_iter) / meta:.1f}x{more}"
        )
    return lines


def _tick(value: float, _: object) -> str:
    return f"{value:g}"


def _minor_tick(value: float, _: object) -> str:
    """Label 2, 3 and 5 of each decade of a log axis, not all eight minor ticks."""
    leading = round(value / 10 ** np.floor(np.log10(value)))
    return f"{value:g}" if leading in (2, 3, 5) else ""


def plot(
    runs: list[dict],
    family: str,
    path: Path,
    ratios: dict[tuple[str, str], np.ndarray],
) -> None:
    """Reward per iteration per goal (shaded over seeds); MiniGrid adds the path-length row."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    goals = SETTINGS[family]["goals"]
    rows = 2 if ratios else 1
    fig, axes = plt.subplots(
        rows, len(goals), figsize=(4.2 * len(goals), 3.4 * rows), squeeze=False
    )
    colors = {"meta": "tab:orange", "scratch": "tab:blue"}
    for ax, goal in zip(axes[0], goals, strict=True):
        for arm, color in colors.items():
            curves = [r for r in runs if r["goal"] == goal and r["arm"] == arm]
            if not curves:
                continue
            n = min(len(c["returns"]) for c in curves)
            data = np.array([c["returns"][:n] for c in curves])
            x = np.arange(1, n + 1)
            mean, std = data.mean(axis=0), data.std(axis=0)
            label = "from meta-policy" if arm == "meta" else "from scratch"
            ax.plot(
                x, mean, color=color, label=f"{label} ({len(curves)} seed{'s' * (len(curves) > 1)})"
            )
            ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.25)
        ax.set_title(f"{SETTINGS[family]['label']}, goal {goal}", fontsize=9)
        ax.set_xlabel("TRPO fine-tune iteration")
        ax.set_ylabel("mean episode reward")
        ax.grid(alpha=0.3)
    if ratios:
        for ax, goal in zip(axes[1], goals, strict=True):
            for arm, color in colors.items():
                if (goal, arm) in ratios:
                    ratio = ratios[goal, arm]
                    ax.plot(np.arange(1, len(ratio) + 1), ratio, color=color)
            ax.axhline(NEAR_SHORTEST, color="grey", linestyle="--", linewidth=0.8)
            ax.set_yscale("log")
            ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(_tick))
            ax.yaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(_minor_tick))
            ax.set_xlabel("TRPO fine-tune iteration")
            ax.set_ylabel("episode length / shortest path")
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=sorted(SETTINGS), default="minigrid")
    parser.add_argument("--iterations", type=int, default=100)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--goals", nargs="+", default=None, help="subset of the family's goals")
    parser.add_argument("--arms", nargs="+", default=["meta", "scratch"])
    parser.add_argument("--memory-dir", default=str(MEMORY_DIR))
    parser.add_argument(
        "--reward-shaping",
        type=float,
        default=None,
        help="fine-tuning shaping of both arms (default: the Meta-AURA preset's)",
    )
    parser.add_argument(
        "--init-temperature",
        type=float,
        default=None,
        help="the meta arm starts from the meta-policy's logits divided by this "
        "(Gaussian: its std multiplied; default: the Meta-AURA preset's, 1)",
    )
    parser.add_argument("--out", default="out/adaptation")
    parser.add_argument("--plot-only", action="store_true")
    parser.add_argument(
        "--merge", nargs="*", default=[], help="more output dirs whose curves join the plot"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    family = args.family
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    raw = out / f"{family}_curves.json"
    runs: list[dict] = json.loads(raw.read_text()) if raw.exists() else []
    # Both arms fine-tune as the recognizer's preset does, unless told otherwise.
    preset = MetaAuraConfig(**training_preset("meta-aura", SETTINGS[family]["domain"]["family"]))
    shaping = args.reward_shaping
    if shaping is None:
        shaping = preset.reward_shaping
    _, sidecar = load_memory(Path(args.memory_dir), SETTINGS[family]["domain"]["family"])
    horizon = fine_tune_horizon(sidecar)
    meta_policy = sidecar.get("sha256")
    temperature = args.init_temperature
    if temperature is None:
        temperature = preset.finetune_init_temperature
    elif not temperature > 0:
        parser.error(f"--init-temperature must be positive, got {temperature}")
    if not args.plot_only:
        goals = args.goals or SETTINGS[family]["goals"]
        for goal in goals:
            for seed in args.seeds:
                for arm in args.arms:
                    started = meta_policy if arm == "meta" else None
                    key = (goal, arm, seed, shaping, horizon, temperature, started)
                    same = [r for r in runs if _curve_key(r) == key]
                    if any(len(r["returns"]) >= args.iterations for r in same):
                        continue
                    runs = [r for r in runs if _curve_key(r) != key]
                    run = run_curve(
                        family,
                        goal,
                        arm,
                        seed,
                        args.iterations,
                        Path(args.memory_dir),
                        shaping,
                        temperature,
                    )
                    runs.append(run)
                    raw.write_text(json.dumps(runs))
                    print(
                        f"{family} {goal} {arm:>7} seed {seed}: start {run['returns'][0]:.3f} "
                        f"end {np.mean(run['returns'][-5:]):.3f} ({run['seconds']:.0f}s, "
                        f"{int(sum(run['frames']))} frames)",
                        flush=True,
                    )
    for extra in args.merge:
        more = Path(extra) / f"{family}_curves.json"
        if more.exists():
            seen = {_curve_key(r) for r in runs}
            runs += [r for r in json.loads(more.read_text()) if _curve_key(r) not in seen]
    unnamed = sum(1 for r in runs if r["arm"] == "meta" and "meta_policy" not in r)
    if unnamed:
        print(
            f"{unnamed} stored meta-arm curves name no meta-policy (recorded before curves "
            "said which) and are left out: run without --plot-only to make them again"
        )
    # Curves of another shaping, episode length, init temperature or
    # meta-policy stay in the raw file but are not compared.
    runs = [
        r
        for r in runs
        if _curve_key(r)[3:]
        == (shaping, horizon, temperature, meta_policy if r["arm"] == "meta" else None)
    ]
    # A stored curve longer than asked is compared over the iterations asked,
    # so each arm's "final" reward is that of their last five.
    runs = [_first_iterations(r, args.iterations) for r in runs]
    floor = SETTINGS[family]["floor"]
    if floor is None:  # -1 per step over a whole episode (PointMaze's reward)
        maze = make_domain(SETTINGS[family]["domain"])
        assert isinstance(maze, PointMazeDomain), family
        floor = -float(horizon or maze.max_episode_steps)
    figure = out / f"{family}_adaptation.png"
    ratios = length_ratios(runs, family)
    plot(runs, family, figure, ratios)
    for line in summarize(runs, family, floor):
        print(line)
    lengths = path_lines(ratios)
    if lengths:
        print(
            "mean episode length over the shortest path (1.00: straight to the goal; "
            f"it_near: first iteration within {NEAR_SHORTEST}x):"
        )
        for line in lengths:
            print(line)
    print(f"figure: {figure}")


if __name__ == "__main__":
    main()
