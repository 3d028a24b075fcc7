"""Stored files a result rests on: their SHA-256 checked on load, named in each record.

A recognizer that reads trained memories (DRACO, GC-AURA, Meta-AURA, or a
user's with an ``artifacts`` attribute) gets them listed in every results
record as ``{"name", "sha256"}``; ``leaderboard verify`` names the file when a
rerun reads other weights, and marks the mismatch when it then disagrees.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
import torch
from gdgr_bench.baselines.deep_common import load_memory, save_memory
from gdgr_bench.baselines.meta_aura import MEMORY_DIR, MetaAuraConfig, MetaAuraRecognizer
from gdgr_bench.baselines.meta_aura import load_memory as load_meta_memory

from gdgr_bench.core import Budget
from gdgr_bench.harness import evaluate, validate_results
from gdgr_bench.harness.report import render_report
from gdgr_bench.leaderboard.verify import verify_submission
from gdgr_bench.recognizers import training_preset
from gdgr_bench.recognizers.floors import UniformRecognizer
from gdgr_bench.suites import get_suite

TINY = "gdgr/minigrid-tiny-v0"
torch.set_num_threads(1)


def _tiny_draco(folder: Path) -> dict:
    trpo = {"batch_episodes": 4, "num_envs": 2, "max_episode_steps": 40}
    return {"memory_dir": str(folder), "iterations": 2, "trpo": trpo}


@pytest.fixture(scope="module")
def draco_runs(tmp_path_factory):
    """A cold DRACO run that writes its memories, then one that reads them."""
    folder = tmp_path_factory.mktemp("draco-artifacts")
    overrides = _tiny_draco(folder / "memory")
    run = {"seeds": (0,), "config_overrides": overrides, "preset": True, "progress": False}
    cold = evaluate("draco", TINY, **run)
    out = folder / "warm.json"
    warm = evaluate("draco", TINY, out=out, **run)
    return cold, warm, out, folder / "memory"


def test_records_name_every_memory_read_with_its_digest(draco_runs):
    cold, warm, out, memory = draco_runs
    assert all(r["artifacts"] == [] for r in cold.records)  # trained, nothing read
    read = [a for r in warm.records for a in r["artifacts"]]
    assert read, "the second run reads the first run's memories"
    for entry in read:
        stem = Path(entry["name"]).name
        sidecar = json.loads((memory / f"{stem}.json").read_text())
        weights = (memory / f"{stem}.pt").read_bytes()
        assert entry["sha256"] == sidecar["sha256"] == hashlib.sha256(weights).hexdigest()
    # One entry per goal, when the goal is first met: recalled goals read nothing.
    assert len(read) == len({a["name"] for a in read})
    assert validate_results(out) == []
    assert [r["posteriors"] for r in warm.records] == [r["posteriors"] for r in cold.records]
    # The report says so beside the cost, which no longer holds their training.
    assert re.search(rf"│ +memories │[ │]+{len(read)} read +│", render_report([warm]))
    assert "memories" not in render_report([cold])


def test_verify_names_the_memory_whose_weights_changed(draco_runs, tmp_path):
    _, warm, out, memory = draco_runs
    # The rerun reads the run's own memory folder, which this test rewrites:
    # it is put back after, for the module's other tests.
    backup = tmp_path / "memory"
    shutil.copytree(memory, backup)
    try:
        _verify_names_the_changed_memory(out, memory)
    finally:
        shutil.rmtree(memory)
        shutil.copytree(backup, memory)


def _verify_names_the_changed_memory(out: Path, memory: Path) -> None:
    doc = json.loads(out.read_text())
    report = verify_submission(doc, sample=4)
    assert report["verified"] and report["stored_file_differences"] == []

    def zero_weights(network: str) -> None:
        """Every stored memory's ``network`` zeroed, with a matching sidecar."""
        for sidecar_path in sorted(memory.glob("*.json")):
            stem = sidecar_path.stem
            state, meta = load_memory(memory, stem)
            state[network] = {k: torch.zeros_like(v) for k, v in state[network].items()}
            meta = {k: v for k, v in meta.items() if k not in ("format", "weights", "sha256")}
            save_memory(memory, stem, state, meta)

    # Other critics: recognition reads only the policies, so the rerun agrees,
    # and the report still says that it read other files.
    zero_weights("critic")
    report = verify_submission(doc, sample=4)
    assert report["verified"] and report["mismatches"] == []
    assert report["stored_file_differences"]
    assert all("has SHA-256" in line for line in report["stored_file_differences"])
    zero_weights("policy")
    report = verify_submission(doc, sample=4)
    assert not report["verified"]
    assert any("stored files differ" in m and "has SHA-256" in m for m in report["mismatches"])


def test_a_bad_artifacts_entry_fails_the_problem_and_keeps_the_rest(tmp_path):
    class Reader(UniformRecognizer):
        name = "reader"

        def __init__(self, config=None, seed=0):
            super().__init__(config, seed)
            self.artifacts: list = []

        def adapt_goals(self, goals, budget):
            super().adapt_goals(goals, budget)
            digest = hashlib.sha256(goals[0].name.encode()).hexdigest()
            bad = len(self.artifacts) == 2
            self.artifacts.append({"name": goals[0].name, "sha256": "xyz" if bad else digest})

    out = tmp_path / "reader.json"
    results = evaluate(Reader, TINY, seeds=(0,), progress=False, out=out)
    statuses = [r["status"] for r in results.records]
    failure = results.records[2]["failure"]
    assert statuses == ["ok", "ok", "failed", "ok"], statuses
    assert failure["phase"] == "artifacts"
    assert "artifacts[2]['sha256'] is not 64 lowercase hex digits" in failure["message"]
    assert [len(r["artifacts"]) for r in results.records] == [1, 1, 0, 1]
    assert validate_results(out) == []


def test_an_artifacts_property_that_raises_fails_each_problem_not_the_run():
    class Broken(UniformRecognizer):
        name = "broken"

        @property
        def artifacts(self):
            raise RuntimeError("no files today")

    results = evaluate(Broken, TINY, seeds=(0,), progress=False)
    assert [r["status"] for r in results.records] == ["failed"] * 4
    assert all("no files today" in r["failure"]["message"] for r in results.records)


def test_a_recognizer_without_artifacts_writes_records_as_before():
    results = evaluate("uniform", TINY, seeds=(0,), progress=False)
    assert all("artifacts" not in r for r in results.records)


def test_a_memory_without_a_digest_or_with_other_weights_is_refused(tmp_path):
    save_memory(tmp_path, "m", {"w": torch.ones(2)}, {"note": "test"})
    sidecar = tmp_path / "m.json"
    meta = json.loads(sidecar.read_text())
    (tmp_path / "m.pt").write_bytes(b"not the weights")
    with pytest.raises(ValueError, match="does not match the SHA-256"):
        load_memory(tmp_path, "m")
    del meta["sha256"]
    sidecar.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="records no 'sha256'.*sha256sum"):
        load_memory(tmp_path, "m")


def test_a_memory_is_written_whole_with_the_bytes_a_direct_save_writes(tmp_path):
    state = {"w": torch.arange(6.0).reshape(2, 3)}
    weights = save_memory(tmp_path / "m", "stem", state, {"note": "test"})
    torch.save(state, tmp_path / "stem.pt")  # torch names the records after the file
    assert weights.read_bytes() == (tmp_path / "stem.pt").read_bytes()
    sidecar = json.loads((tmp_path / "m" / "stem.json").read_text())
    assert sidecar["sha256"] == hashlib.sha256(weights.read_bytes()).hexdigest()
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == ["stem.json", "stem.pt"]
    (tmp_path / "m" / "stem.json").write_text('{"format": ')  # torn by a kill
    with pytest.raises(ValueError, match=r"stem\.json is not a memory sidecar"):
        load_memory(tmp_path / "m", "stem")


def test_a_memory_of_another_recognizer_or_goal_is_named_not_loaded(tmp_path):
    import logging

    from gdgr_bench.baselines.deep_common import MemoryFiles, memory_stem

    domain_id = "minigrid/dc495df68d"
    stem = memory_stem(domain_id, "4x4")  # GC-AURA's fine-tune and DRACO's policy alike
    meta = {"recognizer": "gc-aura", "domain_id": domain_id, "goal": "4x4"}
    save_memory(tmp_path, stem, {"w": torch.ones(2)}, meta)
    log = logging.getLogger("test")
    assert MemoryFiles("gc-aura", "cold", str(tmp_path), log).find(domain_id, "4x4") is not None
    with pytest.raises(ValueError, match="is gc-aura's memory, not draco's"):
        MemoryFiles("draco", "cold", str(tmp_path), log).find(domain_id, "4x4")
    save_memory(
        tmp_path, memory_stem(domain_id, "a_b"), {"w": torch.ones(2)}, {**meta, "goal": "a,b"}
    )  # two goal names, one file name
    with pytest.raises(ValueError, match="holds the memory of goal 'a,b', not 'a_b'"):
        MemoryFiles("gc-aura", "cold", str(tmp_path), log).find(domain_id, "a_b")


def test_the_shipped_meta_policy_is_checked_and_named(tmp_path):
    _, meta = load_meta_memory(MEMORY_DIR, "minigrid")
    weights = (MEMORY_DIR / "minigrid.pt").read_bytes()
    assert meta["sha256"] == hashlib.sha256(weights).hexdigest()
    config = MetaAuraConfig(memory="shipped", **training_preset("meta-aura", "minigrid"))
    rec = MetaAuraRecognizer(config)
    rec.init_memory(get_suite("gdgr/minigrid-dynamic-v0").prior(), Budget())
    assert rec.artifacts == [{"name": "shipped:meta-aura/minigrid", "sha256": meta["sha256"]}]
    # A copy elsewhere is named by its path; tampered weights are refused.
    for name in ("minigrid.pt", "minigrid.json"):
        (tmp_path / name).write_bytes((MEMORY_DIR / name).read_bytes())
    copy = MetaAuraRecognizer(replace(config, memory_dir=str(tmp_path)))
    copy.init_memory(get_suite("gdgr/minigrid-dynamic-v0").prior(), Budget())
    assert copy.artifacts == [{"name": str(tmp_path / "minigrid"), "sha256": meta["sha256"]}]
    (tmp_path / "minigrid.pt").write_bytes(weights[:-1] + bytes([weights[-1] ^ 1]))
    with pytest.raises(ValueError, match="does not match the SHA-256"):
        load_meta_memory(tmp_path, "minigrid")
