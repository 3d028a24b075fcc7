"""How closely DRACO's shipped MiniGrid policies follow the actor, per goal.

For each goal of ``gdgr/minigrid-aura-v0``, the shipped DRACO policy (image
view) is asked for its action distribution at every step of 40 actor
trajectories that no suite uses (``generate_trajectory`` seeds 10000-10039,
no noise). Printed per goal:

* top-1 agreement: how often the policy's most likely action is the actor's;
* optimal mass: the policy's probability on shortest-path actions (the
  domain's BFS distance table).

High figures here and low recognition mean the policies are right on their
own routes and wrong elsewhere (off-route states decide between goals).

    python benchmarks/policy_agreement.py
"""

from __future__ import annotations

import numpy as np
import torch
from gdgr_bench.baselines.draco import DracoConfig, DracoRecognizer

from gdgr_bench.core import Budget
from gdgr_bench.domains import make_domain
from gdgr_bench.suites.standard import MINIGRID_AURA_GOALS

SEEDS = range(10_000, 10_040)


def main() -> None:
    torch.set_num_threads(1)
    domain = make_domain({"family": "minigrid"})
    recognizer = DracoRecognizer(DracoConfig(memory="shipped"), seed=0)
    recognizer.adapt_domain(domain, Budget())
    recognizer.adapt_goals(list(MINIGRID_AURA_GOALS), Budget())
    print(f"{'goal':>5} {'top-1 agreement':>16} {'optimal mass':>13}")
    for name in MINIGRID_AURA_GOALS:
        goal = domain.validate_goal(name)
        trainer = recognizer.scorer(goal).trainer
        agree, optimal = [], []
        for seed in SEEDS:
            steps = domain.generate_trajectory(goal, noise=0.0, seed=seed).steps
            views = np.stack([s.observation for s in steps]).astype(np.float32)
            probs = trainer.action_distribution(views.reshape(len(steps), -1)).probs
            states = np.array([[int(v) for v in s.state] for s in steps])
            cost = domain.distances_after(states, goal)
            best = cost == cost.min(axis=1, keepdims=True)
            p = probs.detach().numpy()
            agree.extend(p.argmax(axis=1) == np.array([int(s.action) for s in steps]))
            optimal.extend((p * best).sum(axis=1))
        print(f"{name:>5} {np.mean(agree):16.2f} {np.mean(optimal):13.2f}")


if __name__ == "__main__":
    main()
