"""Versioned GR problem suites and their seeded instantiation.

>>> from gdgr_bench.suites import get_suite
>>> suite = get_suite("gdgr/minigrid-aura-v0")
>>> sequence = suite.sequence(seed=0)          # GDGRSequence, cached on disk
>>> problem, key, spec = next(iter(sequence))   # key holds the true goal

Trajectories are rolled out by the shipped actors; problems that share
``(domain, true goal, noise, episode)`` share one trajectory, so the same
behaviour is seen at every observability level (a paired design).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gdgr_bench.core import GRProblem, ObservationStep, ProblemKey
from gdgr_bench.domains import Domain, Trajectory, make_domain
from gdgr_bench.observations import observed_indices
from gdgr_bench.registry import Registry
from gdgr_bench.suites.base import SUITE_FORMAT_VERSION, GDGRSequence, ProblemSpec, SuiteSpec
from gdgr_bench.suites.cache import cache_path, load_arrays, save_arrays

__all__ = [
    "SUITES",
    "GDGRSequence",
    "ProblemSpec",
    "Suite",
    "SuiteSpec",
    "get_suite",
    "list_suites",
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
            values = [float(v) for v in np.atleast_1d(value)]  # a scalar or a sequence
            changes: list[dict[str, Any]] = [{name: v} for v in values]
            specs = [replace(s, **change) for s in specs for change in changes]
        if consecutive is not None:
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
        split = split or self.spec.default_split
        specs = self.problem_specs(split, observability, noise, consecutive)
        domains = _DomainPool()
        prior = self._prior(domains)  # the problems' pool: equal domains, one handle
        variant = _stable_int([json.dumps(s.__dict__, sort_keys=True) for s in specs])
        content_hash = self.content_hash  # once: it hashes the whole spec
        stamp = f"v{SUITE_FORMAT_VERSION}-{content_hash}-{variant:x}-{_weights_fingerprint()}"
        path = cache_path(self.suite_id, content_hash, f"{split}-{variant:x}", seed)
        arrays = load_arrays(path, stamp) if use_cache else None
        if arrays is None:
            arrays = _generate(specs, seed, domains, progress)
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


def _register_standard() -> None:
    from gdgr_bench.suites import standard

    for suite_id, builder in standard.BUILDERS.items():
        SUITES.add(suite_id, builder)


_register_standard()


def get_suite(suite_id: str) -> Suite:
    """The registered suite ``suite_id``.

    Raises:
        KeyError: For an unknown id, with did-you-mean and every valid id.
    """
    if suite_id not in _LOADED:
        _LOADED[suite_id] = Suite(SUITES.get(suite_id)())
    return _LOADED[suite_id]


def list_suites() -> list[str]:
    """Ids of every registered suite, sorted."""
    return SUITES.names()
