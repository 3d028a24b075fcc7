"""PDDL model of MiniGrid and the R&G observation compilation, solved by Fast Downward."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from collections import deque
from pathlib import Path

import _procs
import pytest

from gdgr_bench.domains.minigrid_pddl import (
    DIRECTION_VECTORS,
    compile_observations,
    ground_observation,
    minigrid_pddl,
    parse_sexpr,
)

try:
    from gdgr_bench.baselines import planner
except ImportError:  # source checkout, package not installed
    from baselines import planner  # type: ignore[no-redef]

SIZE = 9
LAVA = [(3, 3), (5, 5), (2, 4)]


def bfs_cost(size, lava, start, start_dir, goal):
    """Shortest number of MiniGrid actions from (start, dir) to the goal cell."""
    lava = set(lava)
    first = (*start, start_dir)
    dist = {first: 0}
    queue = deque([first])
    while queue:
        x, y, d = state = queue.popleft()
        if (x, y) == tuple(goal):
            return dist[state]
        dx, dy = DIRECTION_VECTORS[d]
        nxt = [(x, y, (d - 1) % 4), (x, y, (d + 1) % 4)]
        fx, fy = x + dx, y + dy
        if 1 <= fx <= size - 2 and 1 <= fy <= size - 2 and (fx, fy) not in lava:
            nxt.append((fx, fy, d))
        for s in nxt:
            if s not in dist:
                dist[s] = dist[state] + 1
                queue.append(s)
    return math.inf


@pytest.mark.parametrize("goal", [(7, 1), (1, 7), (7, 7), (4, 6)])
def test_fast_downward_cost_equals_bfs(goal):
    domain, problem = minigrid_pddl(SIZE, [], LAVA, (1, 1), 0, goal)
    result = planner.plan(domain, problem, backend="fd")
    assert result.cost == bfs_cost(SIZE, LAVA, (1, 1), 0, goal)
    assert len(result.plan) == result.cost
    assert result.plan[-1].startswith("(move-forward")


def test_driver_backend_agrees_with_fast_path():
    domain, problem = minigrid_pddl(SIZE, [], LAVA, (1, 1), 0, (6, 6))
    fast = planner.plan(domain, problem, backend="fd")
    driver = planner.plan(domain, problem, backend="fd-driver")
    assert fast.cost == driver.cost == bfs_cost(SIZE, LAVA, (1, 1), 0, (6, 6))


def test_lava_is_never_entered_and_walled_in_goal_is_unsolvable():
    domain, problem = minigrid_pddl(SIZE, [], LAVA, (1, 1), 0, (7, 7))
    result = planner.plan(domain, problem)
    assert not any(f"c{x}x{y}" in step for step in result.plan for x, y in LAVA)
    domain, problem = minigrid_pddl(SIZE, [], [(6, 7), (7, 6)], (1, 1), 0, (7, 7))
    result = planner.plan(domain, problem)
    assert not result.solvable and result.cost == math.inf and result.plan == ()


def test_observation_compilation_costs():
    domain, problem = minigrid_pddl(SIZE, [], [], (1, 1), 0, (7, 1))
    on_path = [ground_observation(SIZE, [], [], (3, 1, 0), 2)]
    assert on_path == ["(move-forward c3x1 c4x1 east)"]
    detour = [*on_path, ground_observation(SIZE, [], [], (4, 1, 0), 1)]
    # The only optimal plan goes straight: it embeds the first observation.
    assert planner.plan(*compile_observations(domain, problem, on_path)).cost == 6
    # Not moving c3x1 -> c4x1 costs a detour around it.
    assert planner.plan(*compile_observations(domain, problem, on_path, negate=True)).cost > 6
    # A right turn at c4x1 must be undone: two extra actions.
    assert planner.plan(*compile_observations(domain, problem, detour)).cost == 8
    assert planner.plan(*compile_observations(domain, problem, detour, negate=True)).cost == 6
    # Order matters: the same two actions reversed cannot both be embedded cheaply.
    reverse = [detour[1], detour[0]]
    assert planner.plan(*compile_observations(domain, problem, reverse)).cost > 8


def test_bump_into_wall_observation_is_compiled():
    domain, problem = minigrid_pddl(SIZE, [], [], (1, 1), 0, (7, 1))
    bump = ground_observation(SIZE, [], [], (1, 1, 3), 2)  # facing north at the top wall
    assert bump == "(bump c1x1 north)"
    result = planner.plan(*compile_observations(domain, problem, [bump]))
    assert result.cost == 6 + 3  # turn left, bump, turn right
    assert bump in result.plan


def test_grounding_rejects_bad_input_and_skips_lava():
    assert ground_observation(SIZE, [], [(2, 1)], (1, 1, 0), 2) is None
    with pytest.raises(ValueError, match="action"):
        ground_observation(SIZE, [], [], (1, 1, 0), 5)
    with pytest.raises(ValueError, match="free cell"):
        ground_observation(SIZE, [], [(1, 1)], (1, 1, 0), 0)
    with pytest.raises(ValueError, match="goal cell"):
        minigrid_pddl(SIZE, [], [(7, 1)], (1, 1), 0, (7, 1))
    domain, problem = minigrid_pddl(SIZE, [], [], (1, 1), 0, (7, 1))
    with pytest.raises(ValueError, match="names no action"):
        compile_observations(domain, problem, ["(fly c1x1)"])
    with pytest.raises(ValueError, match="arguments"):
        compile_observations(domain, problem, ["(bump c1x1)"])


def test_compiled_text_is_valid_pddl():
    domain, problem = minigrid_pddl(SIZE, [], [], (1, 1), 0, (7, 1))
    obs = ["(move-forward c1x1 c2x1 east)"]
    d2, p2 = compile_observations(domain, problem, obs, negate=True)
    (dom,) = parse_sexpr(d2)
    assert ":conditional-effects" in next(
        n for n in dom if isinstance(n, list) and n[0] == ":requirements"
    )
    assert "(not (obs-1))" in p2 and "(obs-match-1 c1x1 c2x1 east)" in p2


def test_planner_errors_and_time_limit():
    domain, problem = minigrid_pddl(SIZE, [], [], (1, 1), 0, (7, 1))
    with pytest.raises(planner.PlannerError, match="translator"):
        planner.plan(domain.replace("(:action bump", "(:action bump (oops"), problem)
    # lmcut does not support the conditional effects of a compiled task.
    obs = ["(move-forward c1x1 c2x1 east)", "(move-forward c2x1 c3x1 east)"]
    compiled = compile_observations(domain, problem, obs)
    with pytest.raises(planner.PlannerError, match="exit code"):
        planner.plan(*compiled, search="astar(lmcut())")
    # A time limit far below the search binary's start-up time is a time-out.
    with pytest.raises(planner.PlannerError, match="time limit"):
        planner.plan(domain, problem + " ", time_limit=1e-4)
    with pytest.raises(ValueError, match="time_limit"):
        planner.plan(domain, problem, time_limit=0)


#: Run in a fresh interpreter: the timer is armed in a main thread only, and a
#: test runner may run its tests in another.
_INTERRUPT_SCRIPT = """
import math, signal, sys, time
from gdgr_bench.baselines import planner
from gdgr_bench.domains.minigrid_pddl import minigrid_pddl
big = minigrid_pddl(40, [], [], (1, 1), 0, (30, 30))
start = time.perf_counter()
try:
    planner.translate(*big, time_limit=0.3)
except planner.PlannerError as exc:
    print("error:", exc)
print("seconds:", round(time.perf_counter() - start, 2))
print("handler restored:", signal.getsignal(signal.SIGALRM) == signal.SIG_DFL)
small = minigrid_pddl(9, [], [(3, 3), (5, 5), (2, 4)], (1, 1), 0, (4, 6))
print("cost after:", planner.plan(*small).cost)
with planner._interrupt_after(math.inf) as armed:
    print("armed for inf:", armed)
print("handler after inf:", signal.getsignal(signal.SIGALRM) == signal.SIG_DFL)
"""


def test_a_long_translation_is_interrupted_at_its_limit_and_the_next_call_is_sound():
    # A 40x40 grid takes the translator about 3 s here; a 0.3 s limit stopped
    # it only once it had finished, before the translator was interrupted.
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    run = subprocess.run(
        [sys.executable, "-c", _INTERRUPT_SCRIPT],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert run.returncode == 0, run.stderr
    said = dict(line.split(": ", 1) for line in run.stdout.splitlines())
    assert "error" in said, f"the translation was not stopped: {run.stdout}"
    assert said["error"].endswith("(interrupted)") and "0.3 s" in said["error"]
    assert float(said["seconds"]) < 2.0
    assert said["handler restored"] == "True" and said["handler after inf"] == "True"
    assert said["cost after"] == str(float(bfs_cost(SIZE, LAVA, (1, 1), 0, (4, 6))))
    assert said["armed for inf"] == "False"


def test_the_driver_takes_a_limit_of_a_second_and_is_killed_past_it():
    # The driver's own --overall-time-limit took whole CPU seconds and left the
    # translator none of a 1 s limit (exit code 232); the call's wall clock is
    # kept outside it now, the driver's processes killed with it.
    domain, problem = minigrid_pddl(SIZE, [], LAVA, (1, 1), 0, (6, 6))
    fast = planner.plan(domain, problem + "   ", time_limit=1, backend="fd-driver")
    assert fast.cost == bfs_cost(SIZE, LAVA, (1, 1), 0, (6, 6))
    big_domain, big_problem = minigrid_pddl(40, [], [], (1, 1), 0, (30, 30))
    start = time.perf_counter()
    with pytest.raises(planner.PlannerError, match="driver exceeded the time limit of 0.5 s"):
        planner.plan(big_domain, big_problem, time_limit=0.5, backend="fd-driver")
    assert time.perf_counter() - start < 2.0


def test_an_interrupted_driver_call_takes_the_drivers_processes_with_it():
    # The driver runs in a session of its own (so that a time-out kills what it
    # started): a Ctrl-C or a terminated run must end that session too.
    def running() -> set[int]:
        return _procs.matching("fast-downward.py")

    def orphaned(pids: set[int]) -> set[int]:
        """Those left to init or to this test: a driver of a test beside it has another parent."""
        return {pid for pid in pids if _procs.parent(pid) in (1, os.getpid())}

    before = running()
    big_domain, big_problem = minigrid_pddl(40, [], [], (1, 1), 0, (30, 30))

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, 0.5)
    start = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            planner.plan(big_domain, big_problem + " ", time_limit=30, backend="fd-driver")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    # at once: the subprocess context waited for the driver to finish on its own
    assert time.perf_counter() - start < 2.0
    time.sleep(0.3)
    assert orphaned(running() - before) == set()


def test_cache_returns_same_result_without_a_call():
    domain, problem = minigrid_pddl(SIZE, [], [], (1, 1), 1, (5, 5))
    first = planner.plan(domain, problem)
    misses = planner.cache_info()["misses"]
    again = planner.plan(domain, problem)
    assert again == first
    assert planner.cache_info()["misses"] == misses
