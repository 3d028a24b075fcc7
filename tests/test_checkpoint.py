"""Resumable training: DRACO, GC-AURA and Meta-AURA resume from their checkpoints, bit for bit."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch
from gdgr_bench.baselines.checkpoint import TrainingCheckpoint
from gdgr_bench.baselines.deep_common import (
    CHECKPOINT_SUFFIX,
    EpisodeMonitor,
    checkpoint_path,
    goal_seed,
    memory_stem,
    train_policy,
)
from gdgr_bench.baselines.draco import DracoConfig, DracoRecognizer
from gdgr_bench.baselines.gc_aura import GCAuraConfig, GCAuraRecognizer
from gdgr_bench.baselines.meta_aura import MetaAuraConfig, MetaAuraRecognizer
from gdgr_bench.baselines.trpo import TRPOConfig

from gdgr_bench.core import Budget
from gdgr_bench.domains import make_domain
from gdgr_bench.domains.base import process_env_steps

torch.set_num_threads(1)

GOAL = "4x4"
#: DRACO with both training aids that draw per episode, so the test covers their RNGs too.
CONFIG = {
    "iterations": 6,
    "trpo": {"batch_episodes": 8, "num_envs": 4, "max_episode_steps": 60},
    "exploring_starts": 0.5,
    "reward_shaping": 1.0,
    "checkpoint_every": 2,
}

#: Trains DRACO's policy for GOAL and dies (os._exit, no clean-up) at the first
#: episode that starts after the checkpoint of iteration 2 is on disk.
KILLED_RUN = textwrap.dedent(
    """
    import json, os, sys
    import gymnasium as gym
    import torch
    torch.set_num_threads(1)
    from gdgr_bench.baselines.draco import DracoConfig, DracoRecognizer
    from gdgr_bench.core import Budget
    from gdgr_bench.domains import make_domain

    folder, checkpoint, goal, config = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]

    class DieAfterCheckpoint(gym.Wrapper):
        def reset(self, **kwargs):
            if os.path.exists(checkpoint):
                os._exit(17)
            return self.env.reset(**kwargs)

    domain = make_domain({"family": "minigrid"})
    make_env = domain.make_env
    domain.make_env = lambda g: DieAfterCheckpoint(make_env(g))
    rec = DracoRecognizer(DracoConfig(**json.loads(config), memory_dir=folder), seed=5)
    rec.adapt_domain(domain, Budget())
    rec.adapt_goals([domain.validate_goal(goal)], Budget())
    sys.exit(0)
    """
)


def _draco(folder) -> DracoRecognizer:
    return DracoRecognizer(DracoConfig(**CONFIG, memory_dir=str(folder)), seed=5)


def _train(rec: DracoRecognizer, domain) -> tuple[dict, int]:
    """The sidecar of ``rec``'s policy for GOAL, and the env steps billed to ``domain``."""
    before = domain.env_steps
    rec.adapt_domain(domain, Budget())
    rec.adapt_goals([domain.validate_goal(GOAL)], Budget())
    sidecar = Path(str(rec.config.memory_dir)) / f"{memory_stem(domain.domain_id, GOAL)}.json"
    return json.loads(sidecar.read_text()), domain.env_steps - before


def test_a_killed_training_resumes_to_the_uninterrupted_weights(tmp_path):
    domain = make_domain({"family": "minigrid"})
    killed = tmp_path / "killed"
    trpo_seed = goal_seed(5, domain.domain_id, GOAL)  # DRACO's, at seed 5
    checkpoint = checkpoint_path(killed, domain.domain_id, GOAL, trpo_seed)
    run = subprocess.run(
        [sys.executable, "-c", KILLED_RUN, str(killed), str(checkpoint), GOAL, json.dumps(CONFIG)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 17, run.stderr[-2000:]
    assert (
        checkpoint.is_file() and not (killed / f"{memory_stem(domain.domain_id, GOAL)}.pt").exists()
    )

    resumed, resumed_billed = _train(_draco(killed), domain)
    straight, straight_billed = _train(_draco(tmp_path / "straight"), domain)
    assert resumed["training"]["resumed_at"] == 2 and straight["training"]["resumed_at"] == 0
    assert 0 < resumed["training"]["resumed_env_steps"] < resumed["training"]["env_steps"]
    assert resumed["sha256"] == straight["sha256"]  # the weights, bit for bit
    for key in ("iterations", "env_steps", "success", "mean_return", "curve", "stopped"):
        assert resumed["training"][key] == straight["training"][key], key
    # The steps the killed process took are billed: the cost is an uninterrupted run's.
    assert resumed_billed == straight_billed == straight["training"]["env_steps"]
    assert not checkpoint.exists()  # kept as a memory, nothing left to resume


def test_a_larger_cap_goes_on_with_the_same_run(tmp_path):
    domain = make_domain({"family": "minigrid"})
    trpo = TRPOConfig(batch_episodes=4, num_envs=2, max_episode_steps=40, seed=9)

    def env_fn(log):
        return EpisodeMonitor(domain.make_env(domain.validate_goal(GOAL)), log)

    checkpoint = TrainingCheckpoint(tmp_path / "run.pt", 1, {"run": "same"})
    train_policy(env_fn, trpo, 2, checkpoint=checkpoint)
    longer, summary = train_policy(env_fn, trpo, 4, checkpoint=checkpoint)
    straight, straight_summary = train_policy(env_fn, trpo, 4)
    assert summary.resumed_at == 2 and summary.env_steps == straight_summary.env_steps
    for key, value in straight.policy.state_dict().items():
        assert torch.equal(longer.policy.state_dict()[key], value), key


def test_a_training_the_wall_clock_stopped_says_so(caplog):
    domain = make_domain({"family": "minigrid", "size": 6})
    trpo = TRPOConfig(batch_episodes=2, num_envs=2, max_episode_steps=20, seed=9)

    def env_fn(log):
        return EpisodeMonitor(domain.make_env(domain.validate_goal(GOAL)), log)

    with caplog.at_level(logging.WARNING, logger="gdgr_bench.baselines.deep_common"):
        _, summary = train_policy(env_fn, trpo, 50, max_seconds=0.0, label="draco 4x4")
    assert summary.stopped == "seconds" and summary.iterations == 1
    assert "draco 4x4 stopped by its 0 s wall-clock cap after 1 iterations" in caplog.text
    assert "depends on this machine's speed" in caplog.text


def test_another_runs_checkpoint_is_refused_and_kept(tmp_path):
    domain = make_domain({"family": "minigrid"})
    config = GCAuraConfig(
        iterations=2,
        trpo=TRPOConfig(batch_episodes=4, num_envs=2, max_episode_steps=40),
        memory_dir=str(tmp_path),
        checkpoint_every=1,
    )
    path = checkpoint_path(tmp_path, domain.domain_id, None, goal_seed(0, domain.domain_id, None))
    TrainingCheckpoint(path, 1, {"recognizer": "gc-aura", "goal": "7x7"}).save({}, {})
    with pytest.raises(ValueError, match=r"of another training run \(domain_spec: None -> "):
        GCAuraRecognizer(config, seed=0).adapt_domain(domain, Budget())
    assert path.is_file()

    path.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot be read"):
        GCAuraRecognizer(config, seed=0).adapt_domain(domain, Budget())
    assert path.read_bytes() == b"not a checkpoint"


def test_checkpoint_settings_are_checked():
    with pytest.raises(ValueError, match="needs a memory_dir"):
        DracoConfig(checkpoint_every=5)
    with pytest.raises(ValueError, match="checkpoint_every has an invalid value"):
        DracoConfig(checkpoint_every=-1, memory_dir="x")
    with pytest.raises(ValueError, match="period must be >= 1"):
        TrainingCheckpoint(Path("x"), 0, {})
    domain = make_domain({"family": "minigrid"})
    with pytest.raises(ValueError, match="env steps to bill must be >= 0"):
        domain.bill_env_steps(-1)
    with pytest.raises(ValueError, match="not a fine-tune"):
        train_policy(
            lambda log: EpisodeMonitor(domain.make_env(domain.validate_goal(GOAL)), log),
            TRPOConfig(batch_episodes=2, num_envs=1),
            1,
            init_state={},
            checkpoint=TrainingCheckpoint(Path("x"), 1, {}),
        )


#: A tiny cold Meta-AURA meta-training (MiniGrid corridors), as in test_meta_aura.
META = {
    "meta_overrides": {
        "adapt_bsz": 4,
        "meta_bsz": 2,
        "adapt_steps": 1,
        "max_kl": 0.05,
        "hidden": (16,),
        "num_envs": 4,
    },
    "checkpoint_every": 2,
}
META_PRIOR = tuple(
    make_domain({"family": "minigrid", "size": 9, "lava": [[x, 2] for x in range(1, k)]})
    for k in (7, 8)
)


def _meta_train(folder, iterations: int) -> tuple[MetaAuraRecognizer, int]:
    """A cold InitMemory of ``iterations`` meta-iterations, and the env steps billed for it."""
    rec = MetaAuraRecognizer(
        MetaAuraConfig(**META, meta_iterations=iterations, memory_dir=str(folder))
    )
    before = process_env_steps()
    rec.init_memory(META_PRIOR, Budget())
    return rec, process_env_steps() - before


def test_meta_training_resumes_to_the_uninterrupted_meta_policy(tmp_path):
    _meta_train(tmp_path / "resumed", 2)
    checkpoint = tmp_path / "resumed" / f"minigrid.s0{CHECKPOINT_SUFFIX}"
    assert checkpoint.is_file()
    resumed, resumed_billed = _meta_train(tmp_path / "resumed", 5)
    straight, straight_billed = _meta_train(tmp_path / "straight", 5)
    for key, value in straight.meta_policy_state.items():
        assert torch.equal(resumed.meta_policy_state[key], value), key
    assert resumed_billed == straight_billed == straight.stats["meta_env_steps"]
    assert resumed.grad_updates == straight.grad_updates == 5
    drop_time = [{k: v for k, v in h.items() if k != "seconds"} for h in straight.meta_history]
    assert [{k: v for k, v in h.items() if k != "seconds"} for h in resumed.meta_history] == (
        drop_time
    )
    # A finished meta-training's checkpoint stays: the same cold run picks it up at its end.
    again, again_billed = _meta_train(tmp_path / "straight", 5)
    assert again_billed == straight_billed and len(again.meta_history) == 5
    for key, value in straight.meta_policy_state.items():
        assert torch.equal(again.meta_policy_state[key], value), key
    with pytest.raises(ValueError, match="needs a memory_dir"):
        MetaAuraConfig(checkpoint_every=3)
    # A run asking for fewer meta-iterations is not handed the longer meta-policy.
    with pytest.raises(ValueError, match="holds 5 iterations, more than the 3 this run asks"):
        _meta_train(tmp_path / "straight", 3)


def test_the_cold_runs_of_two_seeds_meta_train_apart_beside_each_other(tmp_path):
    # One memory_dir, as --seeds 0 1 --config memory_dir=D gives every seed.
    for seed in (0, 1):
        rec = MetaAuraRecognizer(
            MetaAuraConfig(**META, meta_iterations=1, memory_dir=str(tmp_path)), seed=seed
        )
        rec.init_memory(META_PRIOR, Budget())
        assert rec.stats["meta_iterations"] == 1
    assert sorted(p.name for p in tmp_path.glob(f"*{CHECKPOINT_SUFFIX}")) == [
        f"minigrid.s0{CHECKPOINT_SUFFIX}",
        f"minigrid.s1{CHECKPOINT_SUFFIX}",
    ]


def test_a_checkpoint_past_the_runs_cap_is_refused_and_kept(tmp_path):
    path = tmp_path / f"stem.s1{CHECKPOINT_SUFFIX}"
    checkpoint = TrainingCheckpoint(path, 1, {"recognizer": "draco"})
    checkpoint.save({"iteration": 5}, {})
    assert checkpoint.load(max_iterations=5)["trainer"] == {"iteration": 5}  # its own end
    assert checkpoint.load(max_iterations=8) is not None  # a larger cap goes on
    with pytest.raises(ValueError, match="holds 5 iterations, more than the 4 this run asks"):
        checkpoint.load(max_iterations=4)
    assert path.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no temporary left
