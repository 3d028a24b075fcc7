"""Train the shipped MiniGrid actor by behaviour cloning of the shortest-path expert.

The expert is stochastic: uniform over the actions that start a shortest path
(BFS over (x, y, direction), walls and lava respected). Data: every state x
goal of the empty 9x9 room and of random layouts with 0-4 lava tiles (the
paper's meta-training distribution). Loss: cross-entropy to the expert's
distribution. Prints held-out accuracy and rollout quality, then saves the
weights to ``--out PATH``, or over the shipped
``gdgr_bench/actors/weights/minigrid.pt`` with ``--write-shipped``.

Run: ``PYTHONPATH=. python3 scripts/train_actor_minigrid.py --out minigrid.pt``
(about a minute on one core).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch

from gdgr_bench.actors import WEIGHTS_DIR
from gdgr_bench.actors.minigrid import MiniGridActor, actor_features, evaluate_actor
from gdgr_bench.domains.minigrid import MiniGridDomain

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _checkout import actor_weights_out  # noqa: E402

OUT = actor_weights_out(WEIGHTS_DIR / "minigrid.pt", __doc__)

SEED = 0
SIZE = 9
TRAIN_LAYOUTS = 60
TEST_LAYOUTS = 20
STEPS = 3000
BATCH = 2048
LR = 3e-3

torch.set_num_threads(1)
torch.manual_seed(SEED)
rng = np.random.default_rng(SEED)
t0 = time.perf_counter()


def random_layout(rng: np.random.Generator) -> MiniGridDomain:
    """A 9x9 domain with 0-4 lava tiles away from the start (retry if nothing is reachable)."""
    inner = [(x, y) for y in range(1, SIZE - 1) for x in range(1, SIZE - 1) if (x, y) != (1, 1)]
    while True:
        k = int(rng.integers(0, 5))
        picks = rng.choice(len(inner), size=k, replace=False)
        try:
            return MiniGridDomain(size=SIZE, lava=[list(inner[i]) for i in picks])
        except ValueError:
            continue


def expert_dataset(domains: list[MiniGridDomain]) -> tuple[np.ndarray, np.ndarray]:
    """Features (M, 3, F) and expert targets (M, 3) over every valid state x goal."""
    feats, targets = [], []
    for domain in domains:
        n = domain.size
        grid = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(4), indexing="ij"))
        states = grid.reshape(3, -1).T
        for goal in domain.all_goals():
            dist = domain.distance_table(goal)
            d_now = dist[states[:, 0], states[:, 1], states[:, 2]]
            keep = np.isfinite(d_now) & (d_now > 0)  # reachable, not already at the goal
            s = states[keep]
            d_next = domain.distances_after(s, goal)
            optimal = d_next == (d_now[keep] - 1)[:, None]
            feats.append(actor_features(domain, s, goal))
            targets.append(optimal / optimal.sum(axis=1, keepdims=True))
    return np.concatenate(feats), np.concatenate(targets).astype(np.float32)


# ---------------------------------------------------------------- data
train_domains = [MiniGridDomain(size=SIZE)] + [random_layout(rng) for _ in range(TRAIN_LAYOUTS)]
test_domains = [random_layout(rng) for _ in range(TEST_LAYOUTS)]
x_train, y_train = expert_dataset(train_domains)
x_test, y_test = expert_dataset(test_domains)
print(f"train rows {len(x_train)}, test rows {len(x_test)} ({time.perf_counter() - t0:.1f}s)")

# --------------------------------------------------------------- train
actor = MiniGridActor(hidden=(32, 32))
optimizer = torch.optim.Adam(actor.net.parameters(), lr=LR)
scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, STEPS)
xt, yt = torch.from_numpy(x_train), torch.from_numpy(y_train)
gen = torch.Generator().manual_seed(SEED)
for step in range(STEPS):
    idx = torch.randint(len(xt), (BATCH,), generator=gen)
    logp = torch.log_softmax(actor.net(xt[idx]), dim=-1)
    loss = -(yt[idx] * logp).sum(-1).mean()
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    scheduler.step()
    if step % 500 == 0 or step == STEPS - 1:
        print(f"step {step:5d}  loss {loss.item():.4f}")


def accuracy(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(argmax is an optimal action, mean probability mass on optimal actions)."""
    with torch.no_grad():
        probs = torch.softmax(actor.net(torch.from_numpy(x)), dim=-1).numpy()
    optimal = y > 0
    argmax_ok = optimal[np.arange(len(y)), probs.argmax(1)].mean()
    mass = (probs * optimal).sum(1).mean()
    return float(argmax_ok), float(mass)


acc, mass = accuracy(x_train, y_train)
print(f"train: argmax optimal {acc:.4%}, optimal mass {mass:.4%}")
acc, mass = accuracy(x_test, y_test)
print(f"test (held-out lava layouts): argmax optimal {acc:.4%}, optimal mass {mass:.4%}")

# ------------------------------------------------------------- rollouts
actor.net.eval()
seeds = range(5)
empty = evaluate_actor(MiniGridDomain(size=SIZE), seeds, actor=actor)
print(f"empty 9x9 rollouts: {empty}")
for domain in test_domains[:3]:
    print(f"lava {domain.lava}: {evaluate_actor(domain, seeds, actor=actor)}")

# ---------------------------------------------------------------- save
torch.save(actor.weights(), OUT)
print(f"saved {OUT} ({OUT.stat().st_size} bytes) in {time.perf_counter() - t0:.1f}s total")
