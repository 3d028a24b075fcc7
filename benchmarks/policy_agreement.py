"""How closely DRACO's (GC-AURA's, Meta-AURA's) MiniGrid policies follow the actor, per goal.

For each goal of ``gdgr/minigrid-aura-v0``, the DRACO policy (image view) is
asked for its action distribution at every step of 40 actor trajectories per
goal that no suite uses (``generate_trajectory`` seeds 10000-10039, no noise);
with ``--recognizer gc-aura``, GC-AURA's one goal-conditioned policy fed that
goal; with ``--recognizer meta-aura``, the goal's copy of the meta-policy
after Meta-AURA's fine-tune (its MiniGrid preset, seed 0), from the shipped
meta-policy or, with ``--meta-iterations N``, from a cold meta-training of N
iterations (0: a fresh init), its logits divided by ``--init-temperature``
before the fine-tune (default: the preset's, 1), fine-tuned for
``--finetune-iterations`` (default: the config's 10). Printed per goal:

* top-1 agreement: how often the policy's most likely action is the actor's,
  on the actor's trajectories toward the policy's own goal;
* optimal mass: the policy's probability on shortest-path actions (the
  domain's BFS distance table), on those same trajectories;
* off-route optimal mass: the same on the trajectories toward the *other*
  goals, the states where a recognizer compares this goal's policy with an
  actor heading elsewhere.
* entropy: the policy's mean entropy (nats; at most ``log 3 = 1.10``) on
  its own goal's trajectories and, off-route, on the others'. The paper's KL
  against a one-hot pseudo-policy pays a policy for leaving ties open (see
  :func:`~gdgr_bench.baselines.distances.kl_divergence`).

High own-route figures, a low off-route one and low recognition mean the
policies are right on their own routes and untrained elsewhere (a policy
trained from the domain's one start never visits most states; see
``DracoConfig.exploring_starts``).

    python benchmarks/policy_agreement.py [--recognizer gc-aura] [--memory-dir DIR] \
        [--exploring-starts SHARE]
    python benchmarks/policy_agreement.py --recognizer meta-aura \
        [--meta-iterations 0 | --memory-dir DIR] [--init-temperature T] \
        [--finetune-iterations K]

``--fixed-point`` (DRACO) adds the same figures for the policies
DRACO's objective converges to, ``pi = softmax(Q^pi / c)`` with the preset's
gamma and entropy bonus ``c`` (``distance_ceiling.pg_entropy_fixed_point``,
solved on the symbolic grid), and per goal the mean ``KL(learned || fixed
point)`` on own and other routes: how far the training is from its own
target.

Without ``--memory-dir`` the shipped memories are used; with it, the policies
found there are loaded and missing ones trained (with the recognizer's
MiniGrid preset, its exploring starts replaced by ``--exploring-starts`` if
given) and saved there. For Meta-AURA, which fine-tunes its goals in the run
(about 3 s each), ``--memory-dir`` names the meta-policy to start from (a
``scripts/train_meta_aura.py --out DIR``). The last row is the mean over the
goals. For Meta-AURA each goal's fine-tune success per iteration follows.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from gdgr_bench.baselines.deep_common import training_preset
from gdgr_bench.baselines.draco import DracoConfig, DracoRecognizer
from gdgr_bench.baselines.gc_aura import GCAuraConfig, GCAuraRecognizer
from gdgr_bench.baselines.meta_aura import MetaAuraConfig, MetaAuraRecognizer

from gdgr_bench.core import Budget
from gdgr_bench.domains import make_domain
from gdgr_bench.domains.minigrid import MiniGridDomain
from gdgr_bench.suites.standard import MINIGRID_AURA_GOALS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from distance_ceiling import pg_entropy_fixed_point  # noqa: E402

SEEDS = range(10_000, 10_040)
#: ``probs(goal name, steps) -> (N, 3)``: a policy's action probabilities along steps.
ProbsOf = Callable[[str, list], np.ndarray]


def other_routes(routes: dict[str, list], name: str) -> list:
    """The actor's runs toward every goal but ``name``: where ``name``'s policy meets other actors."""
    return [steps for other, runs in routes.items() if other != name for steps in runs]


def route_figures(
    domain: MiniGridDomain, name: str, steps_lists: list, probs_of: ProbsOf
) -> tuple[float, float, float]:
    """Top-1 agreement with the actor, shortest-path mass and entropy along the runs."""
    goal = domain.validate_goal(name)
    agree, optimal, entropy = [], [], []
    for steps in steps_lists:
        states = np.array([domain.step_state(s) for s in steps])
        cost = domain.distances_after(states, goal)
        best = cost == cost.min(axis=1, keepdims=True)
        p = probs_of(name, steps)
        agree.extend(p.argmax(axis=1) == np.array([int(s.action) for s in steps]))
        optimal.extend((p * best).sum(axis=1))
        entropy.extend(-(p * np.log(np.clip(p, 1e-30, 1.0))).sum(axis=1))
    return float(np.mean(agree)), float(np.mean(optimal)), float(np.mean(entropy))


def print_table(domain: MiniGridDomain, routes: dict[str, list], probs_of: ProbsOf) -> None:
    """One row per goal (own and off-route figures), then the mean row."""
    print(
        f"{'goal':>5} {'top-1 agreement':>16} {'optimal mass':>13} {'off-route optimal':>18}"
        f" {'entropy':>8} {'off-route entropy':>18}"
    )
    rows = []
    for name in MINIGRID_AURA_GOALS:
        agree, optimal, entropy = route_figures(domain, name, routes[name], probs_of)
        others = other_routes(routes, name)
        _, off_route, off_entropy = route_figures(domain, name, others, probs_of)
        rows.append((name, agree, optimal, off_route, entropy, off_entropy))
    rows.append(("mean", *np.mean([row[1:] for row in rows], axis=0)))
    for name, agree, optimal, off_route, entropy, off_entropy in rows:
        print(
            f"{name:>5} {agree:16.3f} {optimal:13.3f} {off_route:18.3f}"
            f" {entropy:8.3f} {off_entropy:18.3f}"
        )


def print_distance_to(
    routes: dict[str, list], learned: ProbsOf, target: ProbsOf, label: str
) -> None:
    """Per goal, the mean ``KL(learned || target)`` on own and other goals' routes."""
    print(f"\n{'goal':>5} {'KL(learned || ' + label + ')':>34} {'off-route':>10}")
    rows: list[tuple[str, float, float]] = []
    for name in MINIGRID_AURA_GOALS:
        means = []
        others = other_routes(routes, name)
        for steps_lists in (routes[name], others):
            kl = []
            for steps in steps_lists:
                p, q = learned(name, steps), target(name, steps)
                kl.extend((p * np.log(np.clip(p, 1e-30, 1.0) / q)).sum(axis=1))
            means.append(float(np.mean(kl)))
        rows.append((name, means[0], means[1]))
    own_mean, off_mean = np.mean([row[1:] for row in rows], axis=0)
    rows.append(("mean", float(own_mean), float(off_mean)))
    for name, own, off in rows:
        print(f"{name:>5} {own:34.4f} {off:10.4f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recognizer", choices=("draco", "gc-aura", "meta-aura"), default="draco")
    parser.add_argument("--memory-dir", default=None)
    parser.add_argument("--exploring-starts", type=float, default=None)
    parser.add_argument(
        "--meta-iterations",
        type=int,
        default=None,
        help="meta-aura: meta-train this many iterations cold (0: a fresh init) "
        "instead of loading the shipped meta-policy",
    )
    parser.add_argument(
        "--init-temperature",
        type=float,
        default=None,
        help="meta-aura: MetaAuraConfig.finetune_init_temperature (each goal's "
        "fine-tune starts from the meta-policy with its logits divided by this; "
        "default: the MiniGrid preset's, 1)",
    )
    parser.add_argument(
        "--finetune-iterations",
        type=int,
        default=None,
        help="meta-aura: TRPO fine-tune iterations per goal (default: the config's 10)",
    )
    parser.add_argument(
        "--fixed-point",
        action="store_true",
        help="draco: also the fixed point pi = softmax(Q^pi / c) of the preset's "
        "objective, and each policy's KL from it",
    )
    args = parser.parse_args()
    meta = args.recognizer == "meta-aura"
    if meta and args.exploring_starts is not None:
        parser.error("--exploring-starts is for draco and gc-aura")
    if args.meta_iterations is not None and args.memory_dir is not None:
        parser.error("--meta-iterations (a cold meta-training) and --memory-dir exclude each other")
    for flag in ("meta_iterations", "init_temperature", "finetune_iterations"):
        if not meta and getattr(args, flag) is not None:
            parser.error(f"--{flag.replace('_', '-')} is for meta-aura")
    if args.fixed_point and args.recognizer != "draco":
        # Only DRACO's preset trains with the entropy bonus whose fixed point this is.
        parser.error("--fixed-point is for draco")
    torch.set_num_threads(1)
    domain = make_domain({"family": "minigrid"})
    assert isinstance(domain, MiniGridDomain)
    config_cls, recognizer_cls = {
        "draco": (DracoConfig, DracoRecognizer),
        "gc-aura": (GCAuraConfig, GCAuraRecognizer),
        "meta-aura": (MetaAuraConfig, MetaAuraRecognizer),
    }[args.recognizer]
    fields = training_preset(args.recognizer, "minigrid")
    if meta and args.meta_iterations is not None:
        fields["meta_iterations"] = args.meta_iterations
    elif meta or args.memory_dir is None:
        # Meta-AURA's meta-policy from --memory-dir if given, else the shipped
        # one; DRACO's and GC-AURA's shipped policies.
        fields["memory"] = "shipped"
        if args.memory_dir is not None:
            fields["memory_dir"] = args.memory_dir
    else:
        fields["memory_dir"] = args.memory_dir
        if args.exploring_starts is not None:
            fields["exploring_starts"] = args.exploring_starts
    if args.init_temperature is not None:
        fields["finetune_init_temperature"] = args.init_temperature
    if args.finetune_iterations is not None:
        fields["finetune_iterations"] = args.finetune_iterations
    recognizer = recognizer_cls(config_cls(**fields), seed=0)
    if meta:  # the preset's meta_prior replaces this empty prior
        recognizer.init_memory((), Budget())
    recognizer.adapt_domain(domain, Budget())
    recognizer.adapt_goals(list(MINIGRID_AURA_GOALS), Budget())
    routes = {
        name: [domain.generate_trajectory(domain.validate_goal(name), 0.0, s).steps for s in SEEDS]
        for name in MINIGRID_AURA_GOALS
    }

    def learned(name: str, steps: list) -> np.ndarray:
        views = np.stack([s.observation for s in steps])
        dist = recognizer.action_distribution(views, domain.validate_goal(name))
        return dist.probs.detach().numpy().astype(np.float64)

    print_table(domain, routes, learned)
    if args.fixed_point:
        trpo = fields["trpo"]
        gamma, coeff = trpo.gamma, trpo.entropy_coeff
        tables = {
            name: pg_entropy_fixed_point(domain, domain.validate_goal(name), gamma, coeff)
            for name in MINIGRID_AURA_GOALS
        }

        def fixed_point(name: str, steps: list) -> np.ndarray:
            states = np.array([domain.step_state(s) for s in steps])
            return tables[name][states[:, 0], states[:, 1], states[:, 2]]

        print(f"\nthe fixed point pi = softmax(Q^pi / {coeff:g}) at gamma {gamma:g}")
        print_table(domain, routes, fixed_point)
        print_distance_to(routes, learned, fixed_point, "fixed point")
    if meta:
        # A copy whose episodes reach its goal from the first iteration has
        # little for its few TRPO steps to sharpen: it stays as unsure as the
        # meta-policy it started from.
        assert isinstance(recognizer, MetaAuraRecognizer)
        window = recognizer.config.finetune_success_window
        print(
            "\nfine-tune success per iteration (share of the episodes of the last "
            f"{window} iterations that reached the goal)"
        )
        for key, history in recognizer.finetune_histories.items():
            print(f"{key[1]:>5} " + " ".join(f"{point['success']:.2f}" for point in history))


if __name__ == "__main__":
    main()
