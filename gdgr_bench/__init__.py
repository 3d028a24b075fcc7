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
    "get_suite",
    "list_suites",
    "make_domain",
]

register_envs()


def __getattr__(name: str) -> object:
    # Lazy re-exports keep `import gdgr_bench` light.
    if name in ("get_suite", "list_suites"):
        from gdgr_bench import suites

        return getattr(suites, name)
    if name == "make_domain":
        from gdgr_bench.domains import make_domain

        return make_domain
    if name in ("evaluate", "check_recognizer"):
        if name == "evaluate":
            from gdgr_bench.harness import evaluate

            return evaluate
        from gdgr_bench.recognizers import check_recognizer

        return check_recognizer
    raise AttributeError(f"module 'gdgr_bench' has no attribute {name!r}")
