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

SEEDS = range(10_000, 10_040)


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
    args = parser.parse_args()
    meta = args.recognizer == "meta-aura"
    if meta and args.exploring_starts is not None:
        parser.error("--exploring-starts is for draco and gc-aura")
    if args.meta_iterations is not None and args.memory_dir is not None:
        parser.error("--meta-iterations (a cold meta-training) and --memory-dir exclude each other")
    for flag in ("meta_iterations", "init_temperature", "finetune_iterations"):
        if not meta and getattr(args, flag) is not None:
            parser.error(f"--{flag.replace('_', '-')} is for meta-aura")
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

    def figures(name: str, steps_lists: list) -> tuple[float, float, float]:
        goal = domain.validate_goal(name)
        agree, optimal, entropy = [], [], []
        for steps in steps_lists:
            views = np.stack([s.observation for s in steps])
            dist = recognizer.action_distribution(views, goal)
            states = np.array([domain.step_state(s) for s in steps])
            cost = domain.distances_after(states, goal)
            best = cost == cost.min(axis=1, keepdims=True)
            p = dist.probs.detach().numpy()
            agree.extend(p.argmax(axis=1) == np.array([int(s.action) for s in steps]))
            optimal.extend((p * best).sum(axis=1))
            entropy.extend(dist.entropy().detach().numpy())
        return float(np.mean(agree)), float(np.mean(optimal)), float(np.mean(entropy))

    print(
        f"{'goal':>5} {'top-1 agreement':>16} {'optimal mass':>13} {'off-route optimal':>18}"
        f" {'entropy':>8} {'off-route entropy':>18}"
    )
    rows = []
    for name in MINIGRID_AURA_GOALS:
        agree, optimal, entropy = figures(name, routes[name])
        others = [steps for other, runs in routes.items() if other != name for steps in runs]
        _, off_route, off_entropy = figures(name, others)
        rows.append((name, agree, optimal, off_route, entropy, off_entropy))
    rows.append(("mean", *np.mean([row[1:] for row in rows], axis=0)))
    for name, agree, optimal, off_route, entropy, off_entropy in rows:
        print(
            f"{name:>5} {agree:16.3f} {optimal:13.3f} {off_route:18.3f}"
            f" {entropy:8.3f} {off_entropy:18.3f}"
        )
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
