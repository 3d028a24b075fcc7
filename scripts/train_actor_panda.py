"""Train the shipped PandaReach actor by behaviour cloning + DAgger (seeded, ~1-2 min, CPU).

Expert: a proportional controller with smooth saturation,
``action = tanh(u*)``, ``u* = clip(10 * (goal - ee), -2.5, 2.5)``
(see ``gdgr_bench.actors.panda.expert_loc``). The actor's pre-squash Gaussian
``N(loc, scale)`` is fitted by maximum likelihood to noisy expert targets
``u* + EXPERT_STD * z``, so ``loc`` learns ``u*`` and the state-independent
``scale`` learns ``EXPERT_STD``: a stochastic but competent actor, whose
actions say something about its goal without being deterministic.

Round 0 collects states under the expert with random-action exploration;
each DAgger round rolls the current learner out (with some uniform noise, as
the benchmark's noisy actors do) and relabels the visited states with the
expert. Run from the repository root, writing to ``--out PATH`` (or over the
shipped ``gdgr_bench/actors/weights/panda.pt`` with ``--write-shipped``):

    PYTHONPATH=. python3 scripts/train_actor_panda.py --out panda.pt
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch

from gdgr_bench.actors.panda import WEIGHTS_PATH, PandaActor, PandaActorNet, evaluate_actor
from gdgr_bench.actors.panda import expert_loc as expert
from gdgr_bench.domains.panda import PandaReachDomain, PandaReachGoalEnv

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _checkout import actor_weights_out  # noqa: E402

OUT = actor_weights_out(Path(WEIGHTS_PATH), __doc__)

SEED = 0
EXPERT_STD = 0.3  # std of the expert's pre-squash action
EPISODES_PER_ROUND = 400
DAGGER_ROUNDS = 3
ROLLOUT_NOISE = (0.0, 0.2, 0.5)  # uniform-action probabilities used while collecting
TRAIN_STEPS = 2500
BATCH = 256
LR = 3e-3

torch.set_num_threads(1)
torch.manual_seed(SEED)
rng = np.random.default_rng(SEED)
domain = PandaReachDomain()
env = PandaReachGoalEnv()  # uncounted: training the benchmark's actor is not a recognizer's cost
start = time.perf_counter()


def collect(policy_net: PandaActorNet | None, episodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Visit states with the expert (``None``) or the learner; return (obs, goal) arrays."""
    actor = None if policy_net is None else PandaActor(policy_net)
    observations, goals = [], []
    for _ in range(episodes):
        noise = ROLLOUT_NOISE[rng.integers(len(ROLLOUT_NOISE))]
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        goal = obs["desired_goal"].astype(np.float64)
        for _ in range(domain.max_episode_steps):
            o = obs["observation"]
            observations.append(o)
            goals.append(goal)
            if rng.random() < noise:
                action = rng.uniform(-1.0, 1.0, size=3)
            elif actor is None:
                action = np.tanh(
                    expert(o[None], goal[None])[0] + EXPERT_STD * rng.standard_normal(3)
                )
            else:
                loc, scale = actor.action_distribution(o[None], goal[None])
                action = np.tanh(loc[0] + scale[0] * rng.standard_normal(3))
            obs, _, terminated, truncated, _ = env.step(action.astype(np.float32))
            if terminated or truncated:
                break
    return np.asarray(observations, np.float32), np.asarray(goals, np.float32)


def fit(net: PandaActorNet, observations: np.ndarray, goals: np.ndarray) -> float:
    """Maximum-likelihood fit of N(loc, scale) to noisy expert targets; return the last NLL."""
    obs_t = torch.from_numpy(observations)
    goal_t = torch.from_numpy(goals)
    target_loc = torch.from_numpy(expert(observations, goals).astype(np.float32))
    optimizer = torch.optim.Adam(net.parameters(), lr=LR)
    generator = torch.Generator().manual_seed(int(rng.integers(2**31)))
    nll = torch.zeros(())
    for _ in range(TRAIN_STEPS):
        index = torch.randint(len(obs_t), (BATCH,), generator=generator)
        target = target_loc[index] + EXPERT_STD * torch.randn(BATCH, 3, generator=generator)
        loc, scale = net(obs_t[index], goal_t[index])
        nll = (0.5 * ((target - loc) / scale) ** 2 + scale.log()).sum(-1).mean()
        optimizer.zero_grad()
        nll.backward()
        optimizer.step()
    return float(nll.detach())


net = PandaActorNet()
observations, goals = collect(None, EPISODES_PER_ROUND)
print(f"round 0: {len(observations)} expert states, nll {fit(net, observations, goals):.3f}")
for round_index in range(1, DAGGER_ROUNDS + 1):
    new_obs, new_goals = collect(net, EPISODES_PER_ROUND)
    observations = np.concatenate([observations, new_obs])
    goals = np.concatenate([goals, new_goals])
    nll = fit(net, observations, goals)
    print(f"round {round_index}: {len(observations)} states, nll {nll:.3f}")
env.close()

state = {k: v.detach().clone() for k, v in net.state_dict().items()}
torch.save(state, OUT)
scale = net.log_std.exp().tolist()
print(f"saved {OUT} ({OUT.stat().st_size} bytes), scale {scale}")
print(f"training took {time.perf_counter() - start:.1f} s")

report = evaluate_actor(PandaReachDomain(), n_goals=100, seed=1)
print("evaluation (100 goals, noise 0):", {k: round(v, 4) for k, v in report.items()})
