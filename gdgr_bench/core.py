"""Frozen records shared by every part of gdgr_bench.

The vocabulary follows the AURA paper (``shared/paper``): a *domain* ``D`` is a
goal-augmented MDP, a *goal* is a point of its goal space, a *GR problem*
``T = (D, DG, O)`` bundles the domain, the candidate goals and the observation
sequence, and a *GDGR sequence* is a prior over domains followed by an ordered
list of GR problems.

The true goal of a problem never lives in these records: the harness keeps it
in :class:`ProblemKey`, which no recognizer ever receives.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any

import numpy as np

__all__ = [
    "Goal",
    "ObservationStep",
    "GRProblem",
    "ProblemKey",
    "Budget",
    "ProblemOutcome",
    "goal_name",
    "plain_data",
]


def _format_coord(value: float) -> str:
    """Format one continuous goal coordinate with a stable, short spelling."""
    text = f"{value:.2f}"
    return "0.00" if text == "-0.00" else text


def is_real_number(value: object) -> bool:
    """Whether ``value`` is a real number: an int or float, Python's or NumPy's, not a bool."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def leaf_differences(a: Any, b: Any, path: str = "") -> list[tuple[str, Any, Any]]:
    """``(dotted path, a's value, b's value)`` for each leaf where two values differ.

    Dicts are walked (keys in sorted order, a key one side lacks read as
    ``None``); anything else is a leaf, compared whole. For errors that name
    the one setting two configs part on, not the two whole configs.
    """
    if isinstance(a, dict) and isinstance(b, dict):
        return [
            difference
            for key in sorted(set(a) | set(b), key=str)
            for difference in leaf_differences(
                a.get(key), b.get(key), f"{path}.{key}" if path else str(key)
            )
        ]
    return [] if a == b else [(path, a, b)]


def plain_data(value: Any) -> Any:
    """``value`` with its dataclasses as dicts and its tuples as lists, for JSON.

    What ``json.dumps(dataclasses.asdict(value))`` writes, without asdict's
    deep copy of every leaf: that copy made a 200-problem suite's content hash
    cost 20 ms, and every load of a cached sequence takes the hash.
    """
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain_data(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, list | tuple):
        return [plain_data(v) for v in value]
    if isinstance(value, dict):
        return {k: plain_data(v) for k, v in value.items()}
    return value


#: A cell's name: integers joined by ``x`` (``"7x1"``).
_CELL_NAME = re.compile(r"-?[0-9]+(?:x-?[0-9]+)*")
#: One coordinate of a continuous goal's name: a finite decimal number.
_DECIMAL = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")


def goal_name(coords: Sequence[float], discrete: bool) -> str:
    """Return the stable string name of a goal.

    Discrete goals (grid cells) are named ``"XxY"`` like the paper (``"7x1"``);
    continuous goals are comma-separated coordinates with two decimals
    (``"0.10,-0.05,0.12"``).
    """
    if discrete:
        return "x".join(str(int(c)) for c in coords)
    return ",".join(_format_coord(float(c)) for c in coords)


@dataclass(frozen=True)
class Goal:
    """A point of a domain's goal space.

    Attributes:
        coords: The goal's coordinates: ``(x, y)`` cell for grid domains,
            ``(row, col)`` maze cell for PointMaze, ``(x, y, z)`` metres for Panda.
        discrete: Whether the coordinates are integer cells.
    """

    coords: tuple[float, ...]
    discrete: bool = True

    @property
    def name(self) -> str:
        """Stable string name (``"7x1"`` or ``"0.10,-0.05,0.12"``)."""
        return goal_name(self.coords, self.discrete)

    @classmethod
    def from_name(cls, name: str) -> Goal:
        """Parse a name produced by :attr:`name`.

        Only those two spellings are taken (around optional surrounding
        whitespace): integers joined by ``x``, or finite decimal numbers
        joined by commas. Python's own number syntax is wider (``" 7 x 7"``,
        ``"1_000"``, ``"nan"``), and a goal spelled so would be another
        string than its :attr:`name`, which results files key goals by.

        Raises:
            ValueError: If the text is neither ``"AxB"`` nor comma-separated floats.
        """
        text = name.strip()
        if _CELL_NAME.fullmatch(text):
            return cls(tuple(int(p) for p in text.split("x")), discrete=True)
        parts = text.split(",")
        if len(parts) > 1 and all(_DECIMAL.fullmatch(p.strip()) for p in parts):
            coords = tuple(float(p) for p in parts)
            if all(math.isfinite(c) for c in coords):  # "1e999" overflows to inf
                return cls(coords, discrete=False)
        raise ValueError(
            f"cannot parse goal name {name!r}: expected 'AxB' (cell) or "
            "comma-separated coordinates like '0.10,-0.05,0.12'"
        )

    def as_array(self) -> np.ndarray:
        """Coordinates as a float32 array of shape ``(goal_dim,)``."""
        return np.asarray(self.coords, dtype=np.float32)

    def __repr__(self) -> str:
        return f"Goal({self.name!r})"


@dataclass(frozen=True)
class ObservationStep:
    """What the observer sees of one actor step.

    It never reveals the goal: ``observation`` is the actor's own observation
    with every goal component removed (no ``desired_goal``, no goal tile).

    Attributes:
        t: Index of this step in the actor's full trajectory (0-based).
        observation: The actor's observation without its goal, float32 array of
            the domain's ``observation_shape`` (MiniGrid: flattened egocentric
            image followed by the direction; PointMaze: ``(x, y, vx, vy)``;
            Panda: end-effector position and velocity).
        action: The action the actor took: an ``int`` for discrete domains, a
            float32 array of shape ``(action_dim,)`` otherwise.
        state: The symbolic state where the domain has one (MiniGrid:
            ``(x, y, direction)``), else ``None``.
    """

    t: int
    observation: np.ndarray = field(repr=False)
    action: int | np.ndarray
    state: tuple[int, ...] | None = None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ObservationStep):
            return NotImplemented
        return (
            self.t == other.t
            and self.state == other.state
            and np.array_equal(self.observation, other.observation)
            and np.array_equal(np.asarray(self.action), np.asarray(other.action))
        )

    def __hash__(self) -> int:
        return hash((self.t, self.state, self.observation.tobytes()))


@dataclass(frozen=True)
class Budget:
    """Limits handed to an adaptation phase.

    A recognizer should stay within them; the harness measures what it really
    spent (env steps through the domain's envs, wall and CPU seconds). The
    harness's own runs pass none (``Budget()``). The shipped deep-RL
    recognizers check them between TRPO iterations, so a phase can pass a
    budget by up to one iteration's batch (GRAQL checks its steps exactly).

    Attributes:
        env_steps: Environment steps the phase may take (``None``: its default).
        seconds: Wall-clock seconds the phase may take (``None``: no limit).
    """

    env_steps: int | None = None
    seconds: float | None = None


@dataclass(frozen=True)
class GRProblem:
    """One goal-recognition problem ``T = (D, DG, O)`` as a recognizer sees it.

    Attributes:
        index: Position of the problem in its GDGR sequence.
        domain: The domain handle (see :class:`gdgr_bench.domains.Domain`).
        goals: The candidate goals ``DG``, in a fixed order.
        observations: The observed steps ``O`` in trajectory order.
        observability: Fraction of the trajectory that was kept.
        noise: Probability that an actor step was uniformly random.
        consecutive: Whether the kept steps are a prefix (else a sorted subset).
        trajectory_length: Length of the actor's full trajectory.
    """

    index: int
    domain: Any
    goals: tuple[Goal, ...]
    observations: tuple[ObservationStep, ...] = field(repr=False)
    observability: float
    noise: float
    consecutive: bool
    trajectory_length: int

    @property
    def goal_names(self) -> tuple[str, ...]:
        """Names of the candidate goals, in order."""
        return tuple(g.name for g in self.goals)


@dataclass(frozen=True)
class ProblemKey:
    """The answer to a GR problem; held by the harness, never by a recognizer.

    Attributes:
        true_goal: The goal the actor pursued.
        true_index: Its index in the problem's candidate goals.
        actor_success: Whether the actor reached its goal in the full trajectory.
    """

    true_goal: Goal
    true_index: int
    actor_success: bool


@dataclass(frozen=True)
class ProblemOutcome:
    """What ``update_memory`` receives after a problem (no true goal).

    Attributes:
        problem: The problem just solved.
        posterior: The recognizer's final posterior, shape ``(len(goals),)``.
        guess: The index of the recognized goal ``g*``.
    """

    problem: GRProblem = field(repr=False)
    posterior: np.ndarray
    guess: int


def validate_posterior(posterior: Any, num_goals: int) -> np.ndarray:
    """Check a recognizer's posterior and return it as a float64 array.

    Raises:
        ValueError: If it is not a vector (``None``, a scalar, a ``(1, n)``
            batch), has the wrong length, holds NaN/inf or negative values, or
            does not sum to 1 (within 1e-4).
    """
    if posterior is None:
        raise ValueError("posterior is None, not a vector of probabilities")
    try:
        array = np.asarray(posterior, dtype=np.float64)
    # RuntimeError: a tensor with grad; OverflowError: an integer past float64's range.
    except (TypeError, ValueError, RuntimeError, OverflowError) as exc:
        raise ValueError(f"posterior is not a numeric vector: {exc}") from None
    if array.ndim != 1:
        raise ValueError(
            f"posterior has shape {array.shape}, expected ({num_goals},): one value per goal"
        )
    if array.shape != (num_goals,):
        raise ValueError(f"posterior has length {array.size}, expected {num_goals} (one per goal)")
    # Plain Python over the few values: three numpy reductions on a vector
    # this short cost more than everything else the harness does per step.
    values = array.tolist()
    if not all(map(math.isfinite, values)):
        raise ValueError(f"posterior holds NaN or inf: {values}")
    if any(v < 0 for v in values):
        raise ValueError(f"posterior holds negative values: {values}")
    total = math.fsum(values)
    if not math.isclose(total, 1.0, abs_tol=1e-4):
        raise ValueError(f"posterior sums to {total:.6f}, not 1")
    return array
