"""Suite generation and cache-load times for every standard suite.

Target: generating every standard suite (seed 0, every split) from scratch
<= 120 s on the 2-core machine; loading a cached suite <= 2 s.

    python benchmarks/suites.py
"""

from __future__ import annotations

import os
import tempfile
import time

import torch

torch.set_num_threads(1)
os.environ["GDGR_BENCH_CACHE"] = tempfile.mkdtemp(prefix="gdgr-bench-suites-")

from gdgr_bench.suites import get_suite, is_package_suite, list_suites  # noqa: E402

# The package's released suites: not the worked example's, nor installed plugins'.
STANDARD = [s for s in list_suites() if is_package_suite(s) and "tiny" not in s]


def main() -> None:
    rows = []
    total_generate = 0.0
    for suite_id in STANDARD:
        suite = get_suite(suite_id)
        for split in suite.split_names:
            start = time.perf_counter()
            seq = suite.sequence(seed=0, split=split)
            generate = time.perf_counter() - start
            start = time.perf_counter()
            suite.sequence(seed=0, split=split)
            load = time.perf_counter() - start
            success = sum(k.actor_success for k in seq.keys) / len(seq.keys)
            rows.append((suite_id, split, len(seq), generate, load, success))
            total_generate += generate
    print(
        f"{'suite':28s} {'split':6s} {'problems':>8s} {'generate s':>10s} {'load s':>7s} {'actor ok':>8s}"
    )
    for suite_id, split, n, generate, load, success in rows:
        print(f"{suite_id:28s} {split:6s} {n:8d} {generate:10.2f} {load:7.3f} {success:8.1%}")
    worst_load = max(r[4] for r in rows)
    print(
        f"\ntotal generation from scratch: {total_generate:.1f} s (target <= 120 s) "
        f"-> {'PASS' if total_generate <= 120 else 'FAIL'}"
    )
    print(
        f"slowest cached load: {worst_load:.3f} s (target <= 2 s) "
        f"-> {'PASS' if worst_load <= 2 else 'FAIL'}"
    )


if __name__ == "__main__":
    import argparse

    # No options; --help says what the script measures instead of running it.
    argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    ).parse_args()
    main()
