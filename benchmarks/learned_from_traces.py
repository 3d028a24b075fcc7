"""A recognizer learned from exported traces (GRNet-style), scored as an observer-env policy.

Usage::

    python benchmarks/learned_from_traces.py [--seeds 0 1 2 3 4] [--train-seeds 200] [--epochs 30]

The route a learned recognizer takes through the package, end to end:

1. ``gdgr-bench dataset`` writes the labelled traces of
   ``gdgr/minigrid-dynamic-v0``'s ``train`` split (its stream over the
   prior's eight lava layouts) for sequence seeds ``0 .. N-1``
   (:func:`gdgr_bench.datasets.write_traces`);
2. a small recurrent network learns from the file alone, in the manner of
   Chiari et al.'s GRNet (goal recognition as a deep learning task): a GRU
   reads each observed step (cell, heading, action, time) and scores every
   candidate goal from its hidden state and the goal's offset from the
   current cell; the loss is the cross-entropy of the true goal after every
   observed step;
3. the trained network plays the observer env's observations
   (:class:`gdgr_bench.envs.adapter.PolicyRecognizer`, probabilities) and
   the harness scores it on the ``test`` split (held-out layouts, seeds 0 1
   2), beside the leaderboard rows of the same problems.

Nothing here is tuned on the test split: the network, its inputs and its
schedule are fixed before it is scored, and the figures are what they are.
Training seeds spread the score widely (``--seeds 0 1 2 3 4`` trains one
network each and prints their mean and range): report them all, not the
best. Same seeds, same figures, bit for bit on one machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import final_scores, reference_rows  # noqa: E402

from gdgr_bench.datasets import write_traces  # noqa: E402
from gdgr_bench.envs.adapter import PolicyRecognizer  # noqa: E402
from gdgr_bench.harness import evaluate  # noqa: E402

SUITE = "gdgr/minigrid-dynamic-v0"
#: Grid cells are scaled by this (MiniGrid's 9x9 room), time steps by ``max_steps``.
SIZE, MAX_STEPS = 9.0, 324.0
STEP_FEATURES = 2 + 4 + 3 + 2  # cell, heading one-hot, action one-hot, time and gap


def step_features(state: Any, action: int, t: int, previous_t: int) -> list[float]:
    """What the network reads of one observed step."""
    x, y, heading = (int(v) for v in state)
    features = [x / SIZE, y / SIZE, *np.eye(4)[heading].tolist(), *np.eye(3)[int(action)].tolist()]
    return [*features, t / MAX_STEPS, (t - previous_t) / MAX_STEPS]


class TraceRecognizerNet(nn.Module):
    """GRU over the observed steps; a shared scorer of each candidate goal."""

    def __init__(self, hidden: int = 64) -> None:
        super().__init__()
        self.gru = nn.GRU(STEP_FEATURES, hidden, batch_first=True)
        self.score = nn.Sequential(nn.Linear(hidden + 4, hidden), nn.Tanh(), nn.Linear(hidden, 1))

    def forward(
        self, steps: torch.Tensor, cells: torch.Tensor, goals: torch.Tensor, h: Any = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Logits ``(B, L, K)`` of ``K`` goals ``(B, K, 2)`` after each of ``L`` steps."""
        out, h = self.gru(steps, h)
        length, k = out.shape[1], goals.shape[1]
        offset = (goals[:, None, :, :] - cells[:, :, None, :]) / SIZE  # (B, L, K, 2)
        scaled = (goals / SIZE)[:, None, :, :].expand(-1, length, -1, -1)
        joint = torch.cat([out[:, :, None, :].expand(-1, -1, k, -1), scaled, offset], dim=-1)
        return self.score(joint).squeeze(-1), h


def examples(rows: list[dict[str, Any]]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, int]]:
    """(step features, cells, goal cells, true index) of every traces line."""
    out = []
    for row in rows:
        steps, cells, previous = [], [], 0
        for obs in row["observations"]:
            steps.append(step_features(obs["state"], obs["action"], obs["t"], previous))
            cells.append(obs["state"][:2])
            previous = obs["t"]
        goals = np.asarray(row["goal_coords"], dtype=np.float32)
        out.append(
            (np.asarray(steps, np.float32), np.asarray(cells, np.float32), goals, row["true_index"])
        )
    return out


def train(
    data: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]], epochs: int, seed: int
) -> tuple[TraceRecognizerNet, list[float]]:
    """Adam on the masked cross-entropy after every observed step, minibatches of 64."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    net = TraceRecognizerNet()
    optimiser = torch.optim.Adam(net.parameters(), lr=3e-3)
    max_goals = max(len(g) for _, _, g, _ in data)
    losses = []
    for _ in range(epochs):
        order, total = rng.permutation(len(data)), 0.0
        for start in range(0, len(data), 64):
            batch = [data[i] for i in order[start : start + 64]]
            length = max(len(s) for s, _, _, _ in batch)
            steps = torch.zeros(len(batch), length, STEP_FEATURES)
            cells = torch.zeros(len(batch), length, 2)
            goals = torch.zeros(len(batch), max_goals, 2)
            valid = torch.zeros(len(batch), length, dtype=torch.bool)
            slots = torch.zeros(len(batch), max_goals, dtype=torch.bool)
            target = torch.zeros(len(batch), dtype=torch.long)
            for b, (s, c, g, true_index) in enumerate(batch):
                steps[b, : len(s)], cells[b, : len(s)] = torch.from_numpy(s), torch.from_numpy(c)
                goals[b, : len(g)], slots[b, : len(g)] = torch.from_numpy(g), True
                valid[b, : len(s)], target[b] = True, true_index
            logits, _ = net(steps, cells, goals)
            logits = logits.masked_fill(~slots[:, None, :], -1e9)
            per_step = nn.functional.cross_entropy(
                logits.reshape(-1, max_goals), target.repeat_interleave(length), reduction="none"
            )
            loss = (per_step * valid.reshape(-1)).sum() / valid.sum()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += loss.item() * len(batch)
        losses.append(total / len(data))
    return net, losses


class TracePolicy:
    """The trained network as an observer-env policy (probabilities over the goal slots)."""

    def __init__(self, net: TraceRecognizerNet) -> None:
        self.net = net
        self.reset()

    def reset(self) -> None:
        """A new problem: forget the hidden state."""
        self._h: Any = None
        self._previous_t = 0

    def __call__(self, obs: dict[str, Any]) -> np.ndarray:
        t = int(obs["t"][0])
        features = step_features(obs["state"], int(obs["actor_action"]), t, self._previous_t)
        self._previous_t = t
        slots = obs["action_mask"].astype(bool)
        goals = torch.from_numpy(obs["candidate_goals"][slots])[None]
        cell = torch.from_numpy(np.asarray(obs["state"][:2], dtype=np.float32))[None, None]
        with torch.no_grad():
            logits, self._h = self.net(torch.tensor([[features]]), cell, goals, self._h)
        probs = torch.softmax(logits[0, -1].double(), dim=0).numpy()
        out = np.zeros(len(slots))
        out[slots] = probs / probs.sum()
        return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-seeds", type=int, default=200, help="Train-split seeds 0..N-1.")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument(
        "--seeds", type=int, nargs="+", default=[0], help="Training seeds, one network each."
    )
    parser.add_argument("--test-seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--out", type=Path, help="Also write each network's results file into this folder."
    )
    args = parser.parse_args()
    torch.set_num_threads(1)

    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        path = write_traces(
            SUITE, range(args.train_seeds), Path(folder) / "train.jsonl", split="train"
        )
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        written = time.perf_counter() - start
    data = examples(rows)
    print(f"{SUITE}: trained on the train split, seeds 0..{args.train_seeds - 1}")
    print(f"  {len(rows)} labelled traces written and read in {written:.1f} s")
    print(f"scored on the test split, seeds {' '.join(map(str, args.test_seeds))}:")
    figures = []
    for seed in args.seeds:
        start = time.perf_counter()
        net, losses = train(data, args.epochs, seed)
        trained = time.perf_counter() - start
        policy = PolicyRecognizer(TracePolicy(net), SUITE, "probabilities", name="gru-traces")
        out = None if args.out is None else args.out / f"gru-traces-seed{seed}.json"
        results = evaluate(
            policy, SUITE, seeds=args.test_seeds, split="test", out=out, progress=False
        )
        figures.append(final_scores(results.records))
        acc, f1 = figures[-1]
        print(
            f"  gru-traces, training seed {seed}: accuracy {acc:.3f}  macro F1 {f1:.3f}  "
            f"({args.epochs} epochs in {trained:.1f} s, loss {losses[0]:.3f} -> {losses[-1]:.3f})"
        )
    if len(figures) > 1:
        acc_mean, f1_mean = np.mean(figures, axis=0)
        acc_min, f1_min = np.min(figures, axis=0)
        acc_max, f1_max = np.max(figures, axis=0)
        print(
            f"  gru-traces, mean of {len(figures)}: accuracy {acc_mean:.3f} "
            f"({acc_min:.3f}-{acc_max:.3f})  macro F1 {f1_mean:.3f} ({f1_min:.3f}-{f1_max:.3f})"
        )
    for name, (_, doc) in reference_rows(SUITE, "test").items():
        records = [r for r in doc["records"] if r["seed"] in args.test_seeds]
        if len(records) == len(results.records):
            acc, f1 = final_scores(records)
            print(f"  {name:<12} accuracy {acc:.3f}  macro F1 {f1:.3f}")


if __name__ == "__main__":
    main()
