"""GDGR domains: MiniGrid, PointMaze and PandaReach, built on the real simulators.

Domain classes are registered lazily so that importing :mod:`gdgr_bench` does
not import MuJoCo or PyBullet.
"""

from __future__ import annotations

from typing import Any

from gdgr_bench.domains.base import (
    Domain,
    StepCountingWrapper,
    Trajectory,
    View,
    process_env_steps,
)
from gdgr_bench.registry import Registry

__all__ = [
    "DOMAINS",
    "Domain",
    "StepCountingWrapper",
    "Trajectory",
    "View",
    "make_domain",
    "process_env_steps",
]

DOMAINS: Registry[type[Domain]] = Registry("domain")
DOMAINS.add("minigrid", "gdgr_bench.domains.minigrid:MiniGridDomain")
DOMAINS.add("pointmaze", "gdgr_bench.domains.pointmaze:PointMazeDomain")
DOMAINS.add("panda-reach", "gdgr_bench.domains.panda:PandaReachDomain")


def make_domain(spec: dict[str, Any] | str) -> Domain:
    """Build a domain from its spec dict (``{"family": "minigrid", ...}``) or family name.

    Raises:
        KeyError: For an unknown family, listing the valid ones.
    """
    if isinstance(spec, str):
        spec = {"family": spec}
    if "family" not in spec:
        raise ValueError(f"domain spec {spec!r} has no 'family' key")
    cls = DOMAINS.get(spec["family"])
    return cls.from_spec(spec)
