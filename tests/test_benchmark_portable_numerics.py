"""benchmarks/portable_numerics.py: trained weights under each floating-point setting."""

from __future__ import annotations

import sys

from _loader import load_module


def test_each_setting_runs_in_its_own_process_and_repeats_bit_for_bit(monkeypatch, capsys):
    script = load_module("benchmarks/portable_numerics.py")
    argv = ["portable_numerics.py", "--families", "minigrid", "--configs", "portable"]
    monkeypatch.setattr(sys, "argv", [*argv, "--iterations", "1", "--repeats", "2"])
    script.main()
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("CPU vendor ")
    assert lines[1].split()[:2] == ["domain", "configuration"]
    rows = {line.split()[1]: line.split() for line in lines[2:]}
    assert list(rows) == ["default", "portable"]  # the default is always measured beside
    for row in rows.values():
        weights, repeats_equal, seconds = row[3], row[5], row[6]
        assert len(weights) == 16 and repeats_equal == "True" and float(seconds) > 0
    assert rows["default"][4] == "True" and float(rows["default"][7]) == 1.0
    assert rows["portable"][2] == "AVX2"  # the child started with ATEN_CPU_CAPABILITY=avx2
