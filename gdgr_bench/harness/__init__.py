"""The evaluation harness: run recognizers on suites, score them, write results.

>>> from gdgr_bench.harness import evaluate, validate_results
>>> results = evaluate("proximity", "gdgr/minigrid-tiny-v0", seeds=(0, 1), out="out/p.json")
>>> validate_results("out/p.json")
[]
"""

from __future__ import annotations

from gdgr_bench.harness import metrics
from gdgr_bench.harness.aggregates import compute_aggregates
from gdgr_bench.harness.evaluate import (
    CheckoutChangedWarning,
    PresetWarning,
    RecognizerSource,
    RunTerminated,
    evaluate,
    journal_path,
)
from gdgr_bench.harness.results import (
    MAX_RESULTS_BYTES,
    SCHEMA_PATH,
    Results,
    load_results,
    results_schema,
    strip_timings,
    validate_results,
)

__all__ = [
    "MAX_RESULTS_BYTES",
    "CheckoutChangedWarning",
    "PresetWarning",
    "SCHEMA_PATH",
    "RecognizerSource",
    "Results",
    "RunTerminated",
    "compute_aggregates",
    "evaluate",
    "journal_path",
    "load_results",
    "metrics",
    "results_schema",
    "strip_timings",
    "validate_results",
]
