"""Train the shipped PointMaze actor by behaviour cloning with DAgger.

Reads top to bottom: collect expert rollouts on Four-Rooms and random 6x6-11x11
mazes (random starts and goals, some uniform-random actions so that off-path states
are covered), fit the TanhNormal actor by maximum likelihood of the expert's action,
then run DAgger rounds (roll out the clone, label its states with the expert, refit
on everything). Writes the weights to ``--out PATH`` (or over the shipped
``gdgr_bench/actors/weights/pointmaze.pt`` with ``--write-shipped``) and prints
the actor's quality on Four-Rooms.

    PYTHONPATH=. python3 scripts/train_actor_pointmaze.py --out pointmaze.pt   # ~3 min, 1 core
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from gdgr_bench.actors.pointmaze import (
    NUM_FEATURES,
    WEIGHTS_PATH,
    PointMazeActor,
    evaluate_actor,
    expert_action,
)
from gdgr_bench.domains.pointmaze import PointMazeDomain, random_maze

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _checkout import actor_weights_out  # noqa: E402


@dataclass
class Args:
    seed: int = 0
    """Seed of every random choice (mazes, rollouts, initialisation, batches)."""
    mazes: int = 24
    """Random mazes besides Four-Rooms."""
    episodes_per_round: int = 300
    """Rollouts collected in each round."""
    dagger_rounds: int = 3
    """Rounds of rolling out the clone after the expert round."""
    random_action_prob: float = 0.2
    """Probability of a uniform action in a rollout (labels stay the expert's)."""
    epochs: int = 20
    batch_size: int = 512
    lr: float = 3e-3
    out: Path = WEIGHTS_PATH


args = Args(out=actor_weights_out(Path(WEIGHTS_PATH), __doc__))
torch.set_num_threads(1)
torch.manual_seed(args.seed)
rng = np.random.default_rng(args.seed)
t_start = time.perf_counter()

# ------------------------------------------------------------------ domains
domains = [PointMazeDomain()]
for _ in range(args.mazes):
    size = int(rng.integers(6, 12))
    grid = random_maze(size, rng, float(rng.uniform(0.0, 0.3)))
    open_cells = [(r, c) for r in range(size) for c in range(size) if grid[r][c] == 0]
    start = open_cells[int(rng.integers(len(open_cells)))]
    domains.append(PointMazeDomain(maze_map=grid, start=list(start)))
envs = [d.make_goal_conditioned_env() for d in domains]


def rollout(policy: PointMazeActor | None) -> tuple[np.ndarray, np.ndarray]:
    """One episode in a random domain toward a random goal; features and expert labels."""
    index = int(rng.integers(len(domains)))
    domain, env = domains[index], envs[index]
    goal = domain.sample_goal(rng)
    cell = (int(goal.coords[0]), int(goal.coords[1]))
    obs, _ = env.reset(seed=int(rng.integers(2**31)), options={"goal_cell": cell})
    noisy = rng.random() < 0.5  # half the episodes with random actions mixed in
    feats, labels = [], []
    for _ in range(domain.max_episode_steps):
        f = domain.planner.features(obs["observation"][None], cell)
        expert = expert_action(f)[0]
        feats.append(f[0])
        labels.append(expert)
        if noisy and rng.random() < args.random_action_prob:
            action = rng.uniform(-1.0, 1.0, 2)
        elif policy is None:
            action = expert
        else:
            mean, std = policy.distribution_from_features(f)
            action = np.tanh(mean[0] + std[0] * rng.standard_normal(2))
        obs, _, terminated, truncated, _ = env.step(action.astype(np.float32))
        if terminated or truncated:
            break
    return np.asarray(feats), np.asarray(labels)


def collect(policy: PointMazeActor | None) -> tuple[np.ndarray, np.ndarray]:
    parts = [rollout(policy) for _ in range(args.episodes_per_round)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def fit(actor: PointMazeActor, feats: np.ndarray, labels: np.ndarray) -> float:
    """Maximise the TanhNormal log-likelihood of the expert's (slightly shrunk) actions."""
    x = torch.as_tensor(feats, dtype=torch.float32)
    # atanh(+-1) is infinite; targets at +-0.995 are the bounded mean's reach.
    u = torch.atanh(torch.as_tensor(np.clip(labels, -0.995, 0.995), dtype=torch.float32))
    optim = torch.optim.Adam(actor.net.parameters(), lr=args.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(optim, args.epochs)
    gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
    loss = torch.zeros(())
    for _ in range(args.epochs):
        for idx in torch.randperm(len(x), generator=gen).split(args.batch_size):
            loc, scale = actor.net(x[idx])
            # Gaussian NLL in pre-tanh space (the tanh Jacobian does not depend on the net).
            loss = (0.5 * ((u[idx] - loc) / scale) ** 2 + scale.log()).sum(-1).mean()
            optim.zero_grad()
            loss.backward()
            optim.step()
        sched.step()
    actor.refresh()
    return float(loss.detach())


# ------------------------------------------------------ expert round + DAgger
actor = PointMazeActor()
feats, labels = collect(None)
print(f"expert round: {len(feats)} samples, loss {fit(actor, feats, labels):.3f}")
for round_ in range(args.dagger_rounds):
    new_feats, new_labels = collect(actor)
    feats = np.concatenate([feats, new_feats])
    labels = np.concatenate([labels, new_labels])
    loss = fit(actor, feats, labels)
    print(f"dagger round {round_ + 1}: {len(feats)} samples, loss {loss:.3f}")
assert feats.shape[1] == NUM_FEATURES
print("learned std (pre-tanh):", actor._scale.round(3).tolist())

# -------------------------------------------------------------------- save
args.out.parent.mkdir(parents=True, exist_ok=True)
torch.save(actor.net.state_dict(), args.out)
PointMazeActor._shipped = None  # reload the file just written
report = evaluate_actor(PointMazeDomain(), seeds=(0,))
print(f"Four-Rooms success over all goals: {report['success_rate']:.3f}")
print(f"saved {args.out} ({args.out.stat().st_size} bytes) in {time.perf_counter() - t_start:.0f}s")
