"""benchmarks/candidate_order.py: the true goal's position in each suite's fixed candidate order."""

from __future__ import annotations

import pytest
from _loader import load_module


def test_the_order_alone_would_beat_uniform_on_the_minigrid_stream():
    script = load_module("benchmarks/candidate_order.py")
    settings, fixed, uniform, problems = script.order_table("gdgr/minigrid-dynamic-v0", "test")
    # 7 of 9 two-goal settings put the true goal first, 6 of 8 three-goal ones last.
    assert settings[2][0] == 7 and sum(settings[2].values()) == 9
    assert settings[3][2] == 6 and sum(settings[3].values()) == 8
    assert problems == 34
    assert fixed == pytest.approx(26 / 34) and uniform == pytest.approx(0.422, abs=1e-3)


def test_a_suite_whose_goals_are_all_distinct_labels_is_read_as_well():
    script = load_module("benchmarks/candidate_order.py")
    settings, fixed, uniform, problems = script.order_table("gdgr/panda-reach-aura-v0", "test")
    assert set(settings) == {4} and sum(settings[4].values()) == 20
    assert problems == 200 and uniform == 0.25 and 0.25 <= fixed <= 1.0
