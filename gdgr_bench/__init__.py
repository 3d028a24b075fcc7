"""gdgr_bench: the benchmark for General Dynamic Goal Recognition (GDGR).

``import gdgr_bench`` registers the observer environments with Gymnasium::

    import gymnasium, gdgr_bench
    env = gymnasium.make("GDGR-PointMaze-v0")

Heavy modules (torch, MuJoCo, PyBullet) load only when used.
"""

from __future__ import annotations

from gdgr_bench.core import Budget, Goal, GRProblem, ObservationStep, ProblemKey, ProblemOutcome
from gdgr_bench.envs import OBSERVER_ENV_IDS, register_envs

__version__ = "0.1.0"

__all__ = [
    "OBSERVER_ENV_IDS",
    "Budget",
    "GRProblem",
    "Goal",
    "ObservationStep",
    "ProblemKey",
    "ProblemOutcome",
    "__version__",
    "check_domain",
    "get_suite",
    "list_suites",
    "make_domain",
    "register_domain",
    "register_suite",
]

register_envs()


_LAZY = {
    "get_suite": "gdgr_bench.suites",
    "list_suites": "gdgr_bench.suites",
    "make_domain": "gdgr_bench.domains",
    "register_domain": "gdgr_bench.domains",
    "check_domain": "gdgr_bench.domains",
    "register_suite": "gdgr_bench.suites",
    "evaluate": "gdgr_bench.harness",
    "check_recognizer": "gdgr_bench.recognizers",
}


def __getattr__(name: str) -> object:
    # Lazy re-exports keep `import gdgr_bench` light (no torch, MuJoCo or PyBullet).
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'gdgr_bench' has no attribute {name!r}")
