"""Versioned GR problem suites and their seeded instantiation.

>>> from gdgr_bench.suites import get_suite
>>> suite = get_suite("gdgr/minigrid-aura-v0")
>>> sequence = suite.sequence(seed=0)          # GDGRSequence, cached on disk
>>> problem, key, spec = next(iter(sequence))   # key holds the true goal

Trajectories are rolled out by the shipped actors; problems that share
``(domain, true goal, noise, episode)`` share one trajectory, so the same
behaviour is seen at every observability level (a paired design).

Your own suites
    :func:`register_suite` adds a :class:`SuiteSpec` (or a function that
    builds one) under an id of your namespace, ``"you/name-v0"``: the harness,
    the CLI and the observer envs then take it like the package's own. A
    package can ship suites through the ``gdgr_bench.suites`` entry-point group
    (name: the suite id; value: ``"module:builder"``), read the first time an
    id is unknown or the suites are listed, so ``gdgr-bench run --suite
    you/name-v0`` finds them in any process. Every
    spec is checked (:func:`check_suite_spec`) before a rollout. The ``gdgr/``
    namespace is the package's: the leaderboard ranks those suites only.
"""

from __future__ import annotations

import functools
import hashlib
import json
import operator
import re
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gdgr_bench.core import GRProblem, ObservationStep, ProblemKey
from gdgr_bench.domains import BUILTIN_FAMILIES, Domain, Trajectory, domain_class, make_domain
from gdgr_bench.observations import SAMPLING_VERSION, observed_indices
from gdgr_bench.registry import Registry, add_entry_points
from gdgr_bench.suites.base import SUITE_FORMAT_VERSION, GDGRSequence, ProblemSpec, SuiteSpec
from gdgr_bench.suites.cache import cache_path, load_arrays, save_arrays

__all__ = [
    "ENTRY_POINT_GROUP",
    "RESERVED_NAMESPACE",
    "SUITES",
    "GDGRSequence",
    "ProblemSpec",
    "Suite",
    "SuiteSpec",
    "check_suite_spec",
    "get_suite",
    "is_package_suite",
    "list_suites",
    "register_suite",
]

_WEIGHTS_DIR = Path(__file__).resolve().parent.parent / "actors" / "weights"


def _stable_int(*parts: object) -> int:
    """A 64-bit integer from the canonical JSON of ``parts`` (stable across runs)."""
    text = json.dumps(parts, sort_keys=True, default=str)
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")


def _weights_fingerprint() -> str:
    """Hash of the shipped actor weights: new weights make old caches stale."""
    digest = hashlib.sha256()
    for path in sorted(_WEIGHTS_DIR.glob("*.pt")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _actor_fingerprint(family: str) -> str:
    """What the cached trajectories of a ``family`` suite were rolled out by.

    The package's families: their shipped weights. A user's family: its class
    and :attr:`~gdgr_bench.domains.Domain.actor_version`, which its author
    changes with the actor.
    """
    if family in BUILTIN_FAMILIES:
        return _weights_fingerprint()
    cls = domain_class(family)
    return f"{cls.__module__}.{cls.__qualname__}-{cls.actor_version}"


class Suite:
    """A suite: its frozen spec plus seeded, cached instantiation.

    Args:
        spec: The suite's content.
    """

    def __init__(self, spec: SuiteSpec) -> None:
        self.spec = spec

    @property
    def suite_id(self) -> str:
        """Versioned id, e.g. ``"gdgr/minigrid-aura-v0"``."""
        return self.spec.suite_id

    @property
    def content_hash(self) -> str:
        """Hash of the spec; goes into every results file."""
        return self.spec.content_hash

    @property
    def split_names(self) -> tuple[str, ...]:
        """Names of the splits, default first."""
        names = [self.spec.default_split]
        names += [name for name in self.spec.splits if name != self.spec.default_split]
        return tuple(names)

    @property
    def actor_fingerprint(self) -> str:
        """What the suite's trajectories are rolled out by.

        The shipped actor weights' hash for the package's families, a user
        family's class and ``actor_version``. The cache is keyed by it; a
        dataset written from the suite records it.
        """
        return _actor_fingerprint(self.spec.family)

    @property
    def max_goals(self) -> int:
        """Largest candidate-goal count over every split."""
        return max(len(p.goals) for ps in self.spec.splits.values() for p in ps)

    def __repr__(self) -> str:
        return f"Suite({self.suite_id!r}, hash={self.content_hash})"

    def prior(self) -> tuple[Domain, ...]:
        """The domains of the prior ``p_D`` (``sequence(...).prior_domains``), no sequence built."""
        return self._prior(_DomainPool())

    def _prior(self, domains: _DomainPool) -> tuple[Domain, ...]:
        return tuple(domains.get(d) for d in self.spec.prior_domains)

    def problem_specs(
        self,
        split: str | None = None,
        observability: float | Sequence[float] | None = None,
        noise: float | Sequence[float] | None = None,
        consecutive: bool | None = None,
    ) -> tuple[ProblemSpec, ...]:
        """The split's problem recipes, optionally with overridden conditions.

        An override given as a sequence expands every problem into one problem
        per value (same trajectory, different observation sample or noise).

        Raises:
            KeyError: For an unknown split, listing the valid ones.
            ValueError: For a condition that is not a number, or out of its range.
        """
        split = split or self.spec.default_split
        if split not in self.spec.splits:
            raise KeyError(
                f"suite {self.suite_id!r} has no split {split!r}; "
                f"valid splits: {', '.join(self.split_names)}"
            )
        specs: list[ProblemSpec] = list(self.spec.splits[split])
        for name, value in (("observability", observability), ("noise", noise)):
            if value is None:
                continue
            try:
                values = [float(v) for v in np.atleast_1d(value)]  # a scalar or a sequence
            except (TypeError, ValueError):
                values = []
            if not values:
                raise ValueError(
                    f"{name} must be a number or a non-empty sequence of numbers, got {value!r}"
                )
            changes: list[dict[str, Any]] = [{name: v} for v in values]
            specs = [replace(s, **change) for s in specs for change in changes]
        if consecutive is not None:
            if not isinstance(consecutive, bool | np.bool_):  # bool("false") is True
                raise ValueError(f"consecutive must be True, False or None, got {consecutive!r}")
            specs = [replace(s, consecutive=bool(consecutive)) for s in specs]
        return tuple(specs)

    def sequence(
        self,
        seed: int = 0,
        split: str | None = None,
        observability: float | Sequence[float] | None = None,
        noise: float | Sequence[float] | None = None,
        consecutive: bool | None = None,
        use_cache: bool = True,
        progress: bool = True,
    ) -> GDGRSequence:
        """Instantiate the GDGR sequence of a split for ``seed``.

        Deterministic in ``seed`` (and the shipped actor weights). Loaded from
        the on-disk cache when a valid file exists, generated and cached
        otherwise. The generation shows a progress bar where stderr is a
        terminal; ``progress=False`` hides it there too.
        """
        # One seed, one sequence: an np.int64(0) would hash as "0", not as 0, and
        # roll out other trajectories into the cache file seed=0 reads.
        try:
            if isinstance(seed, bool | np.bool_):
                raise TypeError
            seed = operator.index(seed)
        except TypeError:
            raise TypeError(f"seed must be an integer, got {seed!r}") from None
        if seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        split = split or self.spec.default_split
        specs = self.problem_specs(split, observability, noise, consecutive)
        domains = _DomainPool()
        prior = self._prior(domains)  # the problems' pool: equal domains, one handle
        variant = _stable_int([json.dumps(s.__dict__, sort_keys=True) for s in specs])
        content_hash = self.content_hash  # once: it hashes the whole spec
        actor = self.actor_fingerprint
        stamp = f"v{SUITE_FORMAT_VERSION}-{content_hash}-{variant:x}-{actor}-s{SAMPLING_VERSION}"
        path = cache_path(self.suite_id, content_hash, f"{split}-{variant:x}", seed)
        arrays = load_arrays(path, stamp) if use_cache else None
        if arrays is None:
            # Domains of their own: a domain that rolled out the true goals keeps
            # their policies cached, and the ones handed out must not know them.
            arrays = _generate(specs, seed, _DomainPool(), progress)
            if use_cache:
                save_arrays(path, arrays, stamp)
        problems, keys = _decode(specs, arrays, domains)
        return GDGRSequence(
            suite_id=self.suite_id,
            suite_hash=content_hash,
            split=split,
            seed=seed,
            prior_domains=prior,
            problems=problems,
            keys=keys,
            specs=specs,
            actor=actor,
        )


class _DomainPool:
    """One domain object per distinct spec, so equal domains are the same handle."""

    def __init__(self) -> None:
        self._domains: dict[str, Domain] = {}

    def get(self, spec: dict[str, Any]) -> Domain:
        key = json.dumps(spec, sort_keys=True)
        if key not in self._domains:
            self._domains[key] = make_domain(spec)
        return self._domains[key]


def _trajectory_key(spec: ProblemSpec) -> str:
    episode = spec.tags.get("episode", "0")
    return json.dumps([spec.domain, spec.true_goal, spec.noise, episode], sort_keys=True)


def _generate(
    specs: Sequence[ProblemSpec], seed: int, domains: _DomainPool, progress: bool = True
) -> dict[str, np.ndarray]:
    """Roll out trajectories and sample observations; flat arrays for the cache."""
    from tqdm.auto import tqdm

    trajectories: dict[str, Trajectory] = {}
    observation_rows: list[np.ndarray] = []
    action_rows: list[np.ndarray] = []
    state_rows: list[np.ndarray] = []
    times: list[np.ndarray] = []
    counts, lengths, successes = [], [], []
    for index, spec in enumerate(
        # disable=None: no bar where stderr is not a terminal (a log would get its
        # carriage returns); LineProgress speaks there.
        tqdm(specs, desc="generating problems", leave=False, disable=None if progress else True)
    ):
        domain = domains.get(spec.domain)
        key = _trajectory_key(spec)
        if key not in trajectories:
            goal = domain.validate_goal(spec.true_goal)
            trajectories[key] = domain.generate_trajectory(
                goal, spec.noise, seed=_stable_int(seed, key) % (2**63)
            )
        trajectory = trajectories[key]
        rng = np.random.default_rng([seed, index, _stable_int(key) % (2**32)])
        kept = observed_indices(len(trajectory), spec.observability, spec.consecutive, rng)
        steps = [trajectory.steps[int(i)] for i in kept]
        observation_rows.append(np.stack([s.observation for s in steps]).astype(np.float32))
        action_rows.append(np.asarray([s.action for s in steps], dtype=np.float32))
        states = [s.state if s.state is not None else () for s in steps]
        state_rows.append(np.asarray(states, dtype=np.int64).reshape(len(steps), -1))
        times.append(kept)
        counts.append(len(steps))
        lengths.append(len(trajectory))
        successes.append(trajectory.success)
    return {
        "observations": np.concatenate(observation_rows),
        "actions": np.concatenate(action_rows),
        "states": np.concatenate(state_rows),
        "t": np.concatenate(times),
        "counts": np.asarray(counts, dtype=np.int64),
        "lengths": np.asarray(lengths, dtype=np.int64),
        "successes": np.asarray(successes, dtype=bool),
    }


def _decode(
    specs: Sequence[ProblemSpec], arrays: dict[str, np.ndarray], domains: _DomainPool
) -> tuple[tuple[GRProblem, ...], tuple[ProblemKey, ...]]:
    """Rebuild problems and keys from the flat cache arrays."""
    offsets = np.concatenate([[0], np.cumsum(arrays["counts"])])
    problems, keys = [], []
    for index, spec in enumerate(specs):
        domain = domains.get(spec.domain)
        goals = tuple(domain.validate_goal(name) for name in spec.goals)
        begin, end = int(offsets[index]), int(offsets[index + 1])
        steps = []
        for row in range(begin, end):
            action: int | np.ndarray
            if domain.discrete_actions:
                action = int(arrays["actions"][row])
            else:
                action = arrays["actions"][row].copy()
            state_row = arrays["states"][row]
            steps.append(
                ObservationStep(
                    t=int(arrays["t"][row]),
                    observation=arrays["observations"][row].copy(),
                    action=action,
                    state=tuple(int(v) for v in state_row) if state_row.size else None,
                )
            )
        true_goal = domain.validate_goal(spec.true_goal)
        problems.append(
            GRProblem(
                index=index,
                domain=domain,
                goals=goals,
                observations=tuple(steps),
                observability=spec.observability,
                noise=spec.noise,
                consecutive=spec.consecutive,
                trajectory_length=int(arrays["lengths"][index]),
            )
        )
        keys.append(
            ProblemKey(
                true_goal=true_goal,
                true_index=goals.index(true_goal),
                actor_success=bool(arrays["successes"][index]),
            )
        )
    return tuple(problems), tuple(keys)


SUITES: Registry[Callable[[], SuiteSpec]] = Registry("suite")
_LOADED: dict[str, Suite] = {}


#: The namespace of the package's own suites (``gdgr/minigrid-aura-v0``).
RESERVED_NAMESPACE = "gdgr"
#: The entry-point group through which installed packages add suites.
ENTRY_POINT_GROUP = "gdgr_bench.suites"
# namespace/name-vN, lower case: the id names cache folders and results files.
_SUITE_ID = re.compile(r"[a-z0-9][a-z0-9_.-]*/[a-z0-9][a-z0-9_.-]*-v[0-9]+")
_SPLIT_NAME = re.compile(r"[A-Za-z0-9_]+")


def is_package_suite(suite_id: str) -> bool:
    """Whether ``suite_id`` is in the package's own namespace (``gdgr/``): a released suite."""
    return suite_id.split("/", 1)[0] == RESERVED_NAMESPACE


def _register_standard() -> None:
    from gdgr_bench.suites import standard

    for suite_id, builder in standard.BUILDERS.items():
        SUITES.add(suite_id, builder)


# functools.cache, not cache: the package's submodule cache shadows that name here.
@functools.cache
def _register_entry_points() -> None:
    """Add the suites installed packages declare, once (each imported when first used).

    Read when a suite id is not among those registered, or all are listed,
    not at import: the scan of the installed packages costs ~50 ms.
    """

    def refuse(name: str) -> str | None:
        if is_package_suite(name):  # as register_suite refuses it: get_suite does not
            # check the package's suites, and the leaderboard ranks them
            return f"is in the package's own {RESERVED_NAMESPACE}/ namespace"
        return None

    add_entry_points(ENTRY_POINT_GROUP, SUITES, refuse)


_register_standard()


def check_suite_spec(spec: SuiteSpec) -> None:
    """Check a suite's content before anything is rolled out.

    The id is ``namespace/name-vN`` (lower case; ``-vN`` versions its content);
    the family is a registered domain family; every split holds problems and
    the default split is one of them; every problem's domain builds and is of
    the suite's family, its goals (at least two, distinct) are goals of that
    domain; so are the prior's domains. All the domains share their
    observation shape, action space, goal dimension and symbolic state size.

    Raises:
        ValueError: Naming the first fault (the problem's split and index).
    """
    from gdgr_bench.domains import domain_families

    if not isinstance(spec, SuiteSpec):
        raise ValueError(f"a suite is a SuiteSpec, got {type(spec).__name__}")
    if not _SUITE_ID.fullmatch(spec.suite_id):
        raise ValueError(
            f"suite id {spec.suite_id!r} is not of the form 'namespace/name-vN' "
            "(lower-case letters, digits, '.', '_', '-'; e.g. 'you/minigrid-11x11-v0')"
        )
    families = domain_families()
    if spec.family not in families:
        raise ValueError(
            f"suite {spec.suite_id}: family {spec.family!r} is not a domain family "
            f"({', '.join(families)})"
        )
    if not spec.splits:
        raise ValueError(f"suite {spec.suite_id}: it has no splits")
    if spec.default_split not in spec.splits:
        raise ValueError(
            f"suite {spec.suite_id}: default split {spec.default_split!r} is not one of "
            f"its splits ({', '.join(spec.splits)})"
        )
    prefix = f"suite {spec.suite_id}: "
    pool = _DomainPool()  # each distinct domain built once
    first: list[tuple[str, Domain]] = []  # the first domain built, which the others match

    def domain_of(domain_spec: Any, where: str) -> Domain:
        try:
            domain = pool.get(domain_spec)
        except (KeyError, ValueError, TypeError) as exc:  # TypeError: a spec JSON cannot hold
            reason = exc.args[0] if exc.args else exc
            raise ValueError(f"{prefix}{where}: {reason}") from None
        if domain.family != spec.family:
            raise ValueError(
                f"suite {spec.suite_id}: {where}: a {domain.family} domain in a {spec.family} suite"
            )
        if not first:
            first.append((where, domain))
        else:
            _check_same_shapes(first[0], (where, domain), prefix)
        return domain

    for i, domain_spec in enumerate(spec.prior_domains):
        domain_of(domain_spec, f"prior_domains[{i}]")
    for split, problems in spec.splits.items():
        if not _SPLIT_NAME.fullmatch(split):
            raise ValueError(
                f"suite {spec.suite_id}: split name {split!r} is not letters, digits and '_'"
            )
        if not problems:
            raise ValueError(f"suite {spec.suite_id}: split {split!r} has no problems")
        for i, problem in enumerate(problems):
            where = f"split {split!r}, problem {i}"
            if not isinstance(problem, ProblemSpec):
                raise ValueError(f"suite {spec.suite_id}: {where} is not a ProblemSpec")
            _check_goals(problem.goals, domain_of(problem.domain, where), f"{prefix}{where}")


def _check_same_shapes(first: tuple[str, Domain], other: tuple[str, Domain], prefix: str) -> None:
    """``other``'s domain observes, acts and names goals in ``first``'s shapes.

    The observer envs' spaces, the trajectory cache's arrays and a
    recognizer's networks are built once for a suite, so its domains may
    change their layout, not their shapes (a FrozenLake 4x4 and 8x8 observe
    16 and 64 cells).
    """
    (first_where, a), (where, b) = first, other
    for what, shape_a, shape_b in (
        ("observation shape", a.observation_shape, b.observation_shape),
        ("action space", a.action_space, b.action_space),
        ("goal dimension", a.goal_dim, b.goal_dim),
        ("symbolic state size", a.state_size, b.state_size),
    ):
        if shape_a != shape_b:
            raise ValueError(
                f"{prefix}{where}: its domain has {what} {shape_b}, {first_where}'s "
                f"{shape_a}: a suite's domains must share their observation, action and goal "
                "shapes"
            )


def _check_goals(goals: Sequence[str], domain: Domain, where: str) -> None:
    """At least two distinct goals, each one of ``domain``'s, spelled as it names them."""
    if len(goals) < 2 or len(set(goals)) != len(goals):
        raise ValueError(f"{where}: needs at least two distinct goals, got {list(goals)}")
    for name in goals:
        try:
            valid = domain.validate_goal(name).name
        except (KeyError, ValueError) as exc:
            raise ValueError(f"{where}: {exc.args[0] if exc.args else exc}") from None
        if valid != name:  # the name a result records must be the goal's own
            raise ValueError(f"{where}: goal {name!r} is spelled {valid!r} by its domain")


def register_suite(suite: SuiteSpec | Callable[[], SuiteSpec]) -> Suite:
    """Add a suite of your own; ``get_suite``, ``evaluate``, the envs then take its id.

    Registering the same content again (a notebook cell rerun) is a no-op.
    For the CLI and other processes, declare it as an entry point instead
    (module docstring).

    Args:
        suite: The spec, or a function of no arguments that builds it.

    Raises:
        ValueError: For a faulty spec (:func:`check_suite_spec`), an id in the
            package's ``gdgr/`` namespace, or other content under an id
            already registered (a changed suite takes a new ``-vN``).
    """
    spec = suite() if callable(suite) else suite
    check_suite_spec(spec)
    _register_entry_points()  # an installed package's suite of that id counts as registered
    suite_id = spec.suite_id
    if is_package_suite(suite_id):
        raise ValueError(
            f"suite id {suite_id!r}: the {RESERVED_NAMESPACE}/ namespace holds the package's "
            "own suites; name yours under another"
        )
    if suite_id in SUITES:
        registered = get_suite(suite_id)
        if registered.content_hash != spec.content_hash:
            raise ValueError(
                f"suite {suite_id!r} is already registered with other content "
                f"(hash {registered.content_hash}, this one {spec.content_hash}); "
                "a changed suite takes a new -vN"
            )
        return registered
    SUITES.add(suite_id, lambda: spec)
    _LOADED[suite_id] = Suite(spec)  # checked above: get_suite need not check it again
    return _LOADED[suite_id]


def get_suite(suite_id: str) -> Suite:
    """The registered suite ``suite_id``.

    A suite from an entry point is imported and checked here, when first used.

    Raises:
        KeyError: For an unknown id, with did-you-mean and every valid id.
        ValueError: For a suite whose entry point does not build a valid spec.
    """
    if suite_id not in _LOADED:
        if suite_id not in SUITES:
            _register_entry_points()
        builder = SUITES.get(suite_id)
        spec = builder()
        if not is_package_suite(suite_id):  # an entry point's
            check_suite_spec(spec)
            if spec.suite_id != suite_id:
                raise ValueError(
                    f"suite {suite_id!r} is registered, but its builder makes {spec.suite_id!r}"
                )
        _LOADED[suite_id] = Suite(spec)
    return _LOADED[suite_id]


def list_suites() -> list[str]:
    """Ids of every registered suite, installed packages' included, sorted."""
    _register_entry_points()
    return SUITES.names()
