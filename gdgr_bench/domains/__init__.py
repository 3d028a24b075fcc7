"""GDGR domains: MiniGrid, PointMaze and PandaReach, built on the real simulators.

Domain classes are registered lazily so that importing :mod:`gdgr_bench` does
not import MuJoCo or PyBullet.

Your own domains
    A domain family is a :class:`Domain` subclass: its simulator, goal space,
    observer view and actor. :func:`register_domain` adds one under its
    ``family`` name; suites of that family (:func:`gdgr_bench.suites.register_suite`),
    the harness, the CLI and the observer envs then take it like the package's
    own. :func:`check_domain` checks the contract first. A package can ship a
    family through the ``gdgr_bench.domains`` entry-point group (name: the
    family; value: ``"module:Class"``), read the first time a family is
    unknown or the families are listed, so any process finds it.
"""

from __future__ import annotations

import functools
import inspect
import re
from typing import Any

from gdgr_bench.domains.base import (
    Domain,
    StepCountingWrapper,
    Trajectory,
    View,
    process_env_steps,
)
from gdgr_bench.domains.checker import DomainCheckError, check_domain
from gdgr_bench.registry import Registry, add_entry_points

__all__ = [
    "BUILTIN_FAMILIES",
    "DOMAINS",
    "DOMAIN_ENTRY_POINT_GROUP",
    "Domain",
    "DomainCheckError",
    "StepCountingWrapper",
    "Trajectory",
    "View",
    "check_domain",
    "domain_class",
    "domain_families",
    "make_domain",
    "process_env_steps",
    "register_domain",
    "user_domain_classes",
]

DOMAINS: Registry[type[Domain]] = Registry("domain")
DOMAINS.add("minigrid", "gdgr_bench.domains.minigrid:MiniGridDomain")
DOMAINS.add("pointmaze", "gdgr_bench.domains.pointmaze:PointMazeDomain")
DOMAINS.add("panda-reach", "gdgr_bench.domains.panda:PandaReachDomain")

#: The package's own families: no user's class may take their names.
BUILTIN_FAMILIES = ("minigrid", "pointmaze", "panda-reach")
#: The entry-point group through which installed packages add domain families.
DOMAIN_ENTRY_POINT_GROUP = "gdgr_bench.domains"
# A family names domain ids ("<family>/<hash>") and memory files: no "/".
_FAMILY_NAME = re.compile(r"[a-z][a-z0-9_-]*")
#: Families registered in this process by :func:`register_domain`, for workers.
_REGISTERED: dict[str, type[Domain]] = {}


def _family_error(cls: object) -> str | None:
    """Why ``cls`` cannot be a domain family, or ``None``."""
    if not (isinstance(cls, type) and issubclass(cls, Domain)):
        return f"a domain family is a subclass of gdgr_bench.domains.Domain, got {cls!r}"
    family = cls.family
    if not isinstance(family, str) or not _FAMILY_NAME.fullmatch(family):
        return (
            f"{cls.__name__}.family must be a lower-case name (letters, digits, '_', '-'; "
            f"e.g. 'frozen-lake'), got {family!r}"
        )
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(getattr(cls, "__abstractmethods__", ())))
        return f"{cls.__name__} does not implement the abstract members: {missing}"
    return None


def _same_definition(a: type, b: type) -> bool:
    """Whether ``b`` is ``a`` defined again: the same module and qualified name."""
    return (a.__module__, a.__qualname__) == (b.__module__, b.__qualname__)


def register_domain(cls: type[Domain]) -> type[Domain]:
    """Add a domain family of your own under ``cls.family``; usable as a class decorator.

    Registering the same class again is a no-op, and a class of the same
    module and name defined again (a notebook cell rerun) takes the family
    over from the one this function registered before. Run
    :func:`check_domain` on one of its domains before you build suites on it.
    For the CLI and other processes, declare it as an entry point instead
    (module docstring); ``evaluate(..., workers=N)`` hands a suite's family,
    where it was registered here, to its workers, which import the class by
    its module.

    Raises:
        ValueError: If ``cls`` is not a concrete :class:`Domain` subclass with a
            valid ``family``, the family is one of the package's, or another
            class holds it.
    """
    why = _family_error(cls)
    if why is not None:
        raise ValueError(why)
    family = cls.family
    if family in BUILTIN_FAMILIES:
        raise ValueError(
            f"domain family {family!r} is one of the package's own "
            f"({', '.join(BUILTIN_FAMILIES)}); name yours otherwise"
        )
    _register_entry_points()  # an installed package's family of that name counts as registered
    if family in DOMAINS:
        held = domain_class(family)
        if held is cls:
            return cls
        if _REGISTERED.get(family) is held and _same_definition(held, cls):
            # The class defined again (a notebook cell rerun): the new one holds it.
            DOMAINS.replace(family, cls)
            _REGISTERED[family] = cls
            return cls
        raise ValueError(
            f"domain family {family!r} is already registered by another class "
            f"({domain_class(family).__qualname__})"
        )
    DOMAINS.add(family, cls)
    _REGISTERED[family] = cls
    return cls


@functools.cache
def _register_entry_points() -> None:
    """Add the families installed packages declare, once (each imported when first used)."""

    def refuse(name: str) -> str | None:
        return None if _FAMILY_NAME.fullmatch(name) else "is not a lower-case family name"

    add_entry_points(DOMAIN_ENTRY_POINT_GROUP, DOMAINS, refuse)


def domain_families() -> list[str]:
    """Every registered family, installed packages' included, sorted."""
    _register_entry_points()
    return DOMAINS.names()


def domain_class(family: str) -> type[Domain]:
    """The :class:`Domain` subclass of ``family``.

    Raises:
        KeyError: For an unknown family, with did-you-mean and every valid one.
        ValueError: For an entry point that does not name a concrete
            :class:`Domain` subclass of that family.
    """
    if family not in DOMAINS:
        _register_entry_points()
    builtin = family in BUILTIN_FAMILIES
    cls = DOMAINS.get(family)
    if not builtin:  # an entry point's target is checked when first used
        why = _family_error(cls)
        if why is None and cls.family != family:
            why = f"{cls.__qualname__}.family is {cls.family!r}, not {family!r}"
        if why is not None:
            raise ValueError(f"domain family {family!r}: {why}")
    return cls


def user_domain_classes() -> dict[str, type[Domain]]:
    """The families :func:`register_domain` added in this process (for worker processes)."""
    return dict(_REGISTERED)


def make_domain(spec: dict[str, Any] | str) -> Domain:
    """Build a domain from its spec dict (``{"family": "minigrid", ...}``) or family name.

    Raises:
        KeyError: For an unknown family, listing the valid ones.
    """
    if isinstance(spec, str):
        spec = {"family": spec}
    if "family" not in spec:
        raise ValueError(f"domain spec {spec!r} has no 'family' key")
    return domain_class(spec["family"]).from_spec(spec)
