"""Where each suite's true goal sits in its candidate order, and what the order alone would score.

Usage::

    python benchmarks/candidate_order.py [--split test] [--suites ID ...]

The harness hands a recognizer the candidate goals in the suite's fixed order.
Each problem's true goal is drawn uniformly from its goal set when the suite is
built (``gdgr_bench/suites/standard.py``), but a suite holds few problems and
they do not change with the seed, so the true goal's position can still be
uneven. For each suite this prints, per goal count, how many problem settings
(distinct trajectories, tag ``episode``) have the true goal at each position,
and over the split's problems (every observability and noise level, as a run
scores them) the accuracy of guessing by position alone, with the best index
per goal count read off the answers: an upper bound on what the order tells,
beside ``uniform``'s expected accuracy. It reads the suite specs only; nothing
is generated.
"""

from __future__ import annotations

import argparse
from collections import Counter, defaultdict

from gdgr_bench.suites import get_suite, is_package_suite, list_suites


def order_table(suite_id: str, split: str) -> tuple[dict[int, Counter[int]], float, float, int]:
    """Per goal count, the settings by true-goal position; best fixed-position and uniform accuracy.

    Returns:
        ``(settings, fixed_position_accuracy, uniform_accuracy, problems)``.
    """
    specs = get_suite(suite_id).problem_specs(split)
    settings: dict[int, Counter[int]] = defaultdict(Counter)
    seen: set[tuple[str, tuple[str, ...]]] = set()
    records: dict[int, Counter[int]] = defaultdict(Counter)
    for spec in specs:
        count, position = len(spec.goals), spec.goals.index(spec.true_goal)
        records[count][position] += 1
        setting = (spec.tags.get("episode", repr(spec)), spec.goals)
        if setting not in seen:
            seen.add(setting)
            settings[count][position] += 1
    total = sum(sum(c.values()) for c in records.values())
    fixed = sum(max(c.values()) for c in records.values()) / total
    uniform = sum(sum(c.values()) / k for k, c in records.items()) / total
    return dict(settings), fixed, uniform, total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="test")
    parser.add_argument("--suites", nargs="+", default=None)
    args = parser.parse_args()
    suites = args.suites or [
        s for s in list_suites() if is_package_suite(s) and not s.endswith("tiny-v0")
    ]
    print(f"true goal's position in the candidate order, split {args.split!r}")
    print(
        f"{'suite':28s} {'goals':>5s}  {'settings by position':28s} {'fixed':>6s} {'uniform':>7s}"
    )
    for suite_id in suites:
        settings, fixed, uniform, total = order_table(suite_id, args.split)
        for i, (count, by_position) in enumerate(sorted(settings.items())):
            cells = " ".join(f"{by_position.get(k, 0):3d}" for k in range(count))
            tail = f"{fixed:6.3f} {uniform:7.3f}  ({total} problems)" if i == 0 else ""
            name = suite_id if i == 0 else ""
            print(f"{name:28s} {count:5d}  {cells:28s} {tail}")
    print("fixed: the best index per goal count, read off the answers; uniform: its expectation")


if __name__ == "__main__":
    main()
