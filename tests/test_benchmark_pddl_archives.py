"""benchmarks/pddl_archives.py: R&G from the exported archives alone equals the rg run."""

from __future__ import annotations

import sys

from _loader import load_module

from gdgr_bench.harness import evaluate

TINY = "gdgr/minigrid-tiny-v0"


def test_rg_from_the_archives_equals_rg_on_the_domain(tmp_path, monkeypatch, capsys):
    reference = tmp_path / "rg.json"
    evaluate("rg", TINY, seeds=(0, 1), out=reference, progress=False)
    script = load_module("benchmarks/pddl_archives.py")
    argv = ["pddl_archives.py", "--suite", TINY, "--seeds", "0", "1", "--reference", str(reference)]
    monkeypatch.setattr(sys, "argv", argv)
    script.main()  # exits 1 on any other guess or posterior
    out = capsys.readouterr().out
    assert "same final guess as the rg row (rg.json): 8 of 8" in out
    assert "the archives hold what R&G uses: PASS" in out
