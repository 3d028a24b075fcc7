"""benchmarks/route_choice.py: which way round Four-Rooms the actor and a policy go."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from _loader import load_module

from gdgr_bench.domains import make_domain


def test_rooms_and_routes_of_cells():
    script = load_module("benchmarks/route_choice.py")
    assert script.room(np.array([1.2, 0.9])) == "TL"
    assert script.room(np.array([8.0, 9.0])) == "BR"
    assert script.room(np.array([5.1, 2.0])) is None  # a doorway of the inner walls
    cells = [np.array(c, float) for c in [(1, 1), (3, 2), (5, 2), (7, 2), (8, 4), (8, 5), (8, 8)]]
    assert script.route(cells) == "TL>BL>BR"


@pytest.mark.parametrize("maze", ["four-rooms-11x11", "four-rooms-11x11-grenvs"])
def test_the_far_corner_is_as_near_through_either_room(maze):
    script = load_module("benchmarks/route_choice.py")
    domain = make_domain({"family": "pointmaze", "maze": maze})
    lengths = script.route_lengths(domain, domain.validate_goal("9x9"))
    assert list(lengths) == ["BL", "TR"] and lengths["BL"] == pytest.approx(lengths["TR"])
    near = script.route_lengths(domain, domain.validate_goal("1x9"))
    assert near["TR"] < near["BL"]  # in the top-right room: the direct path


def test_prints_the_routes_of_actor_and_policy(monkeypatch, capsys):
    script = load_module("benchmarks/route_choice.py")
    monkeypatch.setattr(sys, "argv", ["route_choice.py", "--goals", "1x6"])
    script.main()
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[1].startswith("1x6: shortest via BL")
    assert lines[2].split() == ["actor", "TL>TR", "10"]
    assert lines[3].split()[0] == "policy" and "reaches the goal" in lines[3]


@pytest.mark.parametrize("goal", ["5x5", "2x2", "5x2"])  # a wall, the start's room, a doorway
def test_a_goal_without_two_routes_is_refused(monkeypatch, capsys, goal):
    script = load_module("benchmarks/route_choice.py")
    monkeypatch.setattr(sys, "argv", ["route_choice.py", "--goals", goal])
    with pytest.raises(SystemExit):
        script.main()
    assert goal in capsys.readouterr().err
