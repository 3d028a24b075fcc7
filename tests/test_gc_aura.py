from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from gdgr_bench.baselines.deep_common import PACKAGE_MEMORIES, memory_stem, training_preset
from gdgr_bench.baselines.distances import kl_divergence
from gdgr_bench.baselines.gc_aura import GCAuraConfig, GCAuraRecognizer
from gdgr_bench.baselines.trpo import TRPOConfig

from gdgr_bench.core import Budget
from gdgr_bench.domains import make_domain

torch.set_num_threads(1)

GOALS = ("7x1", "1x7", "7x7", "4x4")


def tiny(iterations: int = 4, **kw) -> GCAuraConfig:
    trpo = TRPOConfig(batch_episodes=8, num_envs=4, max_episode_steps=60)
    return GCAuraConfig(iterations=iterations, trpo=trpo, **kw)


@pytest.fixture(scope="module")
def minigrid():
    return make_domain({"family": "minigrid"})


@pytest.fixture(scope="module")
def trained(minigrid, tmp_path_factory):
    folder = tmp_path_factory.mktemp("gc-memory")
    rec = GCAuraRecognizer(tiny(memory_dir=str(folder)), seed=2)
    before = minigrid.env_steps
    rec.adapt_domain(minigrid, Budget())
    return rec, minigrid.env_steps - before, folder


def _play(rec, steps):
    rec.reset_problem()
    for step in steps:
        rec.observe(step)
    return rec.posterior()


def test_domain_adaptation_trains_and_goals_are_zero_shot(trained, minigrid):
    rec, spent, _ = trained
    assert spent > 0 and rec.grad_updates == 4
    before, grads = minigrid.env_steps, rec.grad_updates
    rec.adapt_goals([minigrid.validate_goal(g) for g in GOALS], Budget())
    rec.adapt_goals([minigrid.validate_goal(g) for g in ("5x2", "2x5")], Budget())
    assert minigrid.env_steps == before and rec.grad_updates == grads


def test_action_distribution_is_the_policy_recognition_scores(trained, minigrid):
    rec, _, _ = trained
    goals = [minigrid.validate_goal(g) for g in GOALS]
    rec.adapt_goals(goals, Budget())
    steps = minigrid.generate_trajectory(goals[0], 0.0, seed=1).steps
    views = np.stack([s.observation for s in steps])
    probs = [rec.action_distribution(views, goal).probs.numpy() for goal in goals]
    assert probs[0].shape == (len(steps), 3) and np.allclose(probs[0].sum(axis=1), 1.0)
    assert not np.allclose(probs[0], probs[1])  # the goal is part of the input
    # The first step's KL from those probabilities is the distance scored.
    rec.reset_problem()
    rec.observe(steps[0])
    action = [int(steps[0].action)]
    kl = [kl_divergence(p[:1], action, rec.config.kl_smoothing) for p in probs]
    assert np.allclose(rec.distances(), kl, atol=1e-5)


def test_candidate_goals_are_fed_into_the_policy(trained, minigrid):
    rec, _, _ = trained
    rec.adapt_goals([minigrid.validate_goal(g) for g in GOALS], Budget())
    steps = minigrid.generate_trajectory(minigrid.validate_goal("7x1"), 0.0, seed=1).steps
    posterior = _play(rec, steps)
    distances = rec.distances()
    assert posterior.shape == (4,) and np.isclose(posterior.sum(), 1.0)
    # Same observations, same network, different goal input -> different scores.
    assert len(set(np.round(distances, 9).tolist())) == 4, distances
    # Reordering the goals reorders the scores (the score belongs to the goal).
    rec.adapt_goals([minigrid.validate_goal(g) for g in reversed(GOALS)], Budget())
    _play(rec, steps)
    np.testing.assert_allclose(rec.distances(), distances[::-1])


def test_domain_recall_costs_no_env_step(trained, minigrid):
    rec, _, _ = trained
    other = make_domain({"family": "minigrid", "size": 6})
    small = GCAuraRecognizer(tiny(iterations=1), seed=0)
    small.adapt_domain(other, Budget())
    before = other.env_steps
    small.adapt_domain(make_domain({"family": "minigrid", "size": 6}), Budget())
    small.adapt_domain(other, Budget())
    assert other.env_steps == before and small.grad_updates == 1


def test_memory_files_round_trip(trained, minigrid):
    rec, _, folder = trained
    stem = memory_stem(minigrid.domain_id, None)
    state = torch.load(folder / f"{stem}.pt", weights_only=True)
    assert state["obs_dim"] == 148 + 2  # observer view + desired goal
    meta = json.loads((folder / f"{stem}.json").read_text())
    assert meta["kind"] == "goal-conditioned" and meta["domain_spec"] == minigrid.spec
    assert "7x1" in meta["goal_space"]["goals"] and meta["seed"] == 2
    again = GCAuraRecognizer(tiny(memory_dir=str(folder)), seed=2)
    before = minigrid.env_steps
    again.adapt_domain(minigrid, Budget())
    assert minigrid.env_steps == before and again.grad_updates == 0
    goals = [minigrid.validate_goal(g) for g in GOALS]
    rec.adapt_goals(goals, Budget())
    again.adapt_goals(goals, Budget())
    steps = minigrid.generate_trajectory(goals[2], 0.0, seed=4).steps
    np.testing.assert_array_equal(_play(again, steps), _play(rec, steps))


def test_few_shot_fine_tuning_and_goal_recall(minigrid):
    rec = GCAuraRecognizer(tiny(iterations=1, fine_tune_iterations=2), seed=0)
    rec.adapt_domain(minigrid, Budget())
    goals = [minigrid.validate_goal(g) for g in ("7x1", "1x7")]
    before = minigrid.env_steps
    rec.adapt_goals(goals, Budget())
    assert minigrid.env_steps > before and rec.grad_updates == 1 + 2 * 2
    before = minigrid.env_steps
    rec.adapt_goals(goals[::-1], Budget())  # both recalled
    assert minigrid.env_steps == before and rec.grad_updates == 5
    steps = minigrid.generate_trajectory(goals[0], 0.0, seed=1).steps
    assert np.isclose(_play(rec, steps).sum(), 1.0)


@pytest.mark.parametrize(
    ("spec", "goal_names"),
    [
        ({"family": "panda-reach"}, ("0.10,0.10,0.10", "-0.10,-0.10,0.20")),
        ({"family": "minigrid"}, ("7x1", "1x7")),
    ],
)
def test_shipped_memory_loads_without_env_steps(spec, goal_names):
    domain = make_domain(spec)
    if not (PACKAGE_MEMORIES / "gc-aura" / f"{memory_stem(domain.domain_id, None)}.pt").exists():
        pytest.skip(f"no shipped {domain.family} memory")
    preset = training_preset("gc-aura", domain.family)
    rec = GCAuraRecognizer(GCAuraConfig(**preset, memory="shipped"))
    rec.adapt_domain(domain, Budget())
    goals = [domain.validate_goal(g) for g in goal_names]
    rec.adapt_goals(goals, Budget())
    assert domain.env_steps == 0 and rec.grad_updates == 0
    assert np.isclose(rec.posterior().sum(), 1.0)
    if domain.family == "minigrid":
        # Fed a whole observed run to 7x1 or to 1x7, the shipped policy names its goal.
        for index, goal in enumerate(goals):
            steps = domain.generate_trajectory(goal, 0.0, seed=3).steps
            assert int(np.argmax(_play(rec, steps))) == index, goal.name


def test_shipped_memories_were_trained_with_the_family_presets():
    # A cold DRACO or GC-AURA run with the preset must retrain what is shipped:
    # each sidecar's recorded config agrees with the preset on every preset
    # field, and no shipped training was stopped by the wall clock (a cap
    # stops at a machine-dependent iteration). The recorded config is read
    # back through the config class, so a field added since (a TRPOConfig
    # field, say) takes its default, which keeps the old behaviour.
    from dataclasses import asdict

    from gdgr_bench.baselines.deep_common import training_preset
    from gdgr_bench.baselines.draco import DracoConfig

    folders = [PACKAGE_MEMORIES / "draco", PACKAGE_MEMORIES / "gc-aura"]
    sidecars = [path for folder in folders for path in sorted(folder.glob("*.json"))]
    assert sidecars
    for path in sidecars:
        meta = json.loads(path.read_text())
        name, family = meta["recognizer"], meta["domain_spec"]["family"]
        cls = DracoConfig if name == "draco" else GCAuraConfig
        preset = training_preset(name, family)
        want = json.loads(json.dumps(asdict(cls(**preset))))
        recorded = {field: meta["recognizer_config"][field] for field in preset}
        got = json.loads(json.dumps(asdict(cls(**recorded))))
        for field in preset:
            assert got[field] == want[field], (path.name, field)
        assert meta["training"]["stopped"] != "seconds", path.name


def test_passes_check_recognizer():
    from gdgr_bench.recognizers import check_recognizer

    config = GCAuraConfig(
        iterations=1, trpo=TRPOConfig(batch_episodes=2, num_envs=2, max_episode_steps=20)
    )
    check_recognizer(lambda: GCAuraRecognizer(config, seed=0), "gdgr/minigrid-tiny-v0")


def test_bad_config_is_a_value_error():
    with pytest.raises(ValueError, match="fine_tune_iterations"):
        GCAuraConfig(fine_tune_iterations=-1)
    with pytest.raises(ValueError, match="memory"):
        GCAuraConfig(memory="hot")


def test_relative_goal_input_adds_the_goal_offset(tmp_path):
    from gdgr_bench.baselines.deep_common import goal_inputs

    maze = [[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 0, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]]
    domain = make_domain({"family": "pointmaze", "maze_map": maze, "max_episode_steps": 30})
    goals = [domain.validate_goal(g) for g in ("1x3", "3x1", "3x3")]
    observation = np.array([*domain.planner.cell_to_xy(np.array([1.0, 1.0])), 0.0, 0.0])
    inputs = goal_inputs(domain, observation, np.stack([g.as_array() for g in goals]), True)
    np.testing.assert_allclose(inputs[:, 2:], [[0, 2], [2, 0], [2, 2]], atol=1e-6)

    config = tiny(iterations=2, relative_goal=True, memory_dir=str(tmp_path))
    rec = GCAuraRecognizer(config, seed=0)
    rec.adapt_domain(domain, Budget())
    state = torch.load(tmp_path / f"{memory_stem(domain.domain_id, None)}.pt", weights_only=True)
    assert state["obs_dim"] == 4 + 2 * 2  # observer view + goal + offset
    rec.adapt_goals(goals, Budget())
    steps = domain.generate_trajectory(goals[2], 0.0, seed=0).steps
    _play(rec, steps)
    assert len(set(np.round(rec.distances(), 9).tolist())) == 3

    # Few-shot fine-tuning feeds the goal copies the same input layout.
    tuned = GCAuraRecognizer(
        tiny(relative_goal=True, fine_tune_iterations=1, memory_dir=str(tmp_path)), seed=0
    )
    tuned.adapt_domain(domain, Budget())
    before = domain.env_steps
    tuned.adapt_goals(goals[:2], Budget())
    assert domain.env_steps > before and tuned.grad_updates == 2
    assert np.isclose(_play(tuned, steps[:5]).sum(), 1.0)

    # A stored policy read with the other goal input is refused, by name.
    absolute = GCAuraRecognizer(tiny(memory_dir=str(tmp_path)), seed=0)
    with pytest.raises(ValueError, match="relative_goal=True"):
        absolute.adapt_domain(domain, Budget())


def test_relative_goal_needs_positions_in_the_observation(minigrid):
    rec = GCAuraRecognizer(tiny(relative_goal=True))
    with pytest.raises(ValueError, match="relative_goal=True needs the actor's position"):
        rec.adapt_domain(minigrid, Budget())


def test_a_failed_domain_adaptation_leaves_the_last_domain_whole(trained, minigrid, tmp_path):
    import shutil

    _, _, folder = trained
    lava = make_domain({"family": "minigrid", "lava": [[3, 3]]})
    for suffix in (".pt", ".json"):  # the room's policy under the lava room's name...
        src = folder / (memory_stem(minigrid.domain_id, None) + suffix)
        shutil.copy(src, tmp_path / (memory_stem(lava.domain_id, None) + suffix))
        shutil.copy(src, tmp_path / src.name)
    with open(tmp_path / (memory_stem(lava.domain_id, None) + ".pt"), "ab") as fh:
        fh.write(b"x")  # ...damaged: its SHA-256 no longer matches
    rec = GCAuraRecognizer(tiny(memory_dir=str(tmp_path)), seed=2)
    goals = [minigrid.validate_goal(g) for g in GOALS]
    rec.adapt_domain(minigrid, Budget())
    rec.adapt_goals(goals, Budget())
    steps = minigrid.generate_trajectory(goals[0], 0.0, seed=1).steps[:3]
    before = _play(rec, steps)
    with pytest.raises(ValueError, match="SHA-256"):
        rec.adapt_domain(lava, Budget())
    # Still the room's recognizer, goals and all, as if the call had not been made.
    np.testing.assert_array_equal(_play(rec, steps), before)
    rec.adapt_goals(goals, Budget())
    np.testing.assert_array_equal(_play(rec, steps), before)
