"""A domain family of one's own, worked through: Gymnasium's FrozenLake.

The package's three families are built in; this one is added the way a
researcher adds theirs, and ships as the template to copy. It is declared in
the package's own ``pyproject.toml`` through the entry-point groups any
package may use (``gdgr_bench.domains`` and ``gdgr_bench.suites``), so it
reaches the CLI as a user's family would::

    gdgr-bench run --recognizer graql --suite examples/frozen-lake-v0

What a family needs (:class:`~gdgr_bench.domains.Domain`):

* a **spec** that rebuilds it (here the lake's rows and whether the ice is
  slippery);
* a **goal space** (every frozen cell but the start, named ``"XxY"`` as
  MiniGrid's cells are: column, then row);
* the **envs** a recognizer practises in, built on the real simulator
  (Gymnasium's ``FrozenLakeEnv`` with the goal tile moved to the goal) and
  counted by the base class;
* an **actor** that makes the observed behaviour, and its model
  (:meth:`FrozenLakeDomain.actor_log_likelihood`, the ``oracle``'s). Here
  it is exact rather than learned: Boltzmann-rational on the lake's own
  transition table, ``pi(a | s) ~ exp(-rationality * d(s, a))`` with
  ``d(s, a) = log Q(s, a) / log gamma`` the expected discounted steps to
  the goal after ``a``, solved by value iteration on ``FrozenLakeEnv.P``;
* optionally a **symbolic view** (``(x, y)``, for GRAQL), a **PDDL model**
  (:meth:`FrozenLakeDomain.to_pddl` and :meth:`FrozenLakeDomain.pddl_action`,
  for R&G; deterministic ice only) and a **map** for the observer env's
  pictures (:meth:`FrozenLakeDomain.draw_map`).

``gdgr_bench.domains.check_domain({"family": "frozen-lake"})`` checks all of
it, and ``tests/test_custom_domains.py`` runs the harness, the observer env
and the CLI on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.toy_text.frozen_lake import MAPS, FrozenLakeEnv

from gdgr_bench.core import Goal, ObservationStep
from gdgr_bench.domains.base import Domain, Trajectory, View, check_noise
from gdgr_bench.domains.minigrid_pddl import cell_name  # "c3x4", the cells' PDDL names
from gdgr_bench.observations import Sampling, length_evidence
from gdgr_bench.suites.base import ProblemSpec, SuiteSpec

__all__ = ["PRIOR_LAKES", "FrozenLakeDomain", "frozen_lake_suite"]

_GAMMA = 0.95
#: PDDL names of FrozenLake's actions, in its order, and their moves ``(dx, dy)``.
_DIRECTIONS = ("left", "down", "right", "up")
_MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))

# STRIPS with typing, for R&G (needs deterministic ice). Holes are cells the
# actor may step into (it is Boltzmann-rational, not optimal) but not leave:
# there the episode ends. ``bump`` is a move against the lake's edge, which
# FrozenLake allows and which changes nothing: it exists so that such an
# observed step can be compiled (as MiniGrid's model does).
_PDDL_DOMAIN = """\
(define (domain frozen-lake)
  (:requirements :strips :typing)
  (:types cell dir)
  (:predicates
    (at ?c - cell)
    (safe ?c - cell)
    (adj ?from ?to - cell ?d - dir)
    (edge ?c - cell ?d - dir))
  (:action move
    :parameters (?from ?to - cell ?d - dir)
    :precondition (and (at ?from) (safe ?from) (adj ?from ?to ?d))
    :effect (and (not (at ?from)) (at ?to)))
  (:action bump
    :parameters (?c - cell ?d - dir)
    :precondition (and (at ?c) (safe ?c) (edge ?c ?d))
    :effect (and)))
"""


def _one_hot(cell: int, cells: int) -> np.ndarray:
    """The observer view of cell index ``cell``: float32 ``(cells,)``, 1 there."""
    view = np.zeros(cells, dtype=np.float32)
    view[cell] = 1.0
    return view


class _OneHotCell(gym.ObservationWrapper):
    """FrozenLake's cell index as the observer view: a one-hot float32 vector."""

    def __init__(self, env: gym.Env, cells: int) -> None:
        super().__init__(env)
        self._cells = cells
        self.observation_space = gym.spaces.Box(0.0, 1.0, (cells,), np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        return _one_hot(int(observation), self._cells)


class _CellXY(gym.ObservationWrapper):
    """FrozenLake's cell index as the symbolic view ``(x, y)`` (column, row)."""

    def __init__(self, env: gym.Env, cols: int, rows: int) -> None:
        super().__init__(env)
        self._cols = cols
        self.observation_space = gym.spaces.MultiDiscrete([cols, rows])

    def observation(self, observation: Any) -> np.ndarray:
        row, col = divmod(int(observation), self._cols)
        return np.asarray([col, row], dtype=np.int64)


class _GoalConditionedLake(gym.Env):
    """The lake with a goal drawn from the goal space at every reset.

    Observation: ``{"observation": the view, "desired_goal": (x, y)}``.
    """

    def __init__(self, domain: FrozenLakeDomain, view: View) -> None:
        self._domain = domain
        self._view = view
        self._goals = domain.all_goals()
        self._envs: dict[Goal, gym.Env] = {}
        self._env: gym.Env | None = None
        self._goal = self._goals[0]
        inner = domain.goal_env(self._goal, view)
        self.action_space = inner.action_space
        self.observation_space = gym.spaces.Dict(
            {
                "observation": inner.observation_space,
                "desired_goal": gym.spaces.Box(
                    0.0, float(max(domain.rows, domain.cols)), (2,), np.float32
                ),
            }
        )
        self._envs[self._goal] = inner

    def _wrap(self, observation: Any) -> dict[str, Any]:
        return {"observation": observation, "desired_goal": self._goal.as_array()}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        self._goal = self._goals[int(self.np_random.integers(len(self._goals)))]
        if self._goal not in self._envs:
            self._envs[self._goal] = self._domain.goal_env(self._goal, self._view)
        self._env = self._envs[self._goal]
        observation, info = self._env.reset(seed=int(self.np_random.integers(2**31)))
        return self._wrap(observation), info

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self._env is None:
            raise RuntimeError("call reset() before step()")
        observation, reward, terminated, truncated, info = self._env.step(action)
        return self._wrap(observation), float(reward), terminated, truncated, info

    def close(self) -> None:
        for env in self._envs.values():
            env.close()


class FrozenLakeDomain(Domain):
    """Gymnasium's FrozenLake as a GDGR domain family (``"frozen-lake"``).

    Actions are FrozenLake's: 0 left, 1 down, 2 right, 3 up. The observer
    view is the cell one-hot; the symbolic state is the cell ``(x, y)``.

    Args:
        desc: The lake's rows: ``S`` the start, ``F`` ice, ``H`` holes; a
            ``G`` is read as ice (the goal is the problem's). Default:
            Gymnasium's 8x8 map.
        map_name: One of Gymnasium's maps (``"4x4"``, ``"8x8"``) when ``desc``
            is not given.
        slippery: FrozenLake's slippery ice (a move goes sideways with
            probability 2/3).
        rationality: The actor's ``beta``: an action that costs one more
            expected step is ``exp(-beta)`` times as likely.

    Raises:
        ValueError: For a lake without exactly one start, with other letters,
            ragged rows, or no frozen cell to reach.
    """

    family = "frozen-lake"
    discrete_actions = True
    num_actions = 4
    goal_dim = 2
    discrete_goals = True
    has_symbolic_state = True
    state_size = 2
    online_sampling_evidence = True  # its likelihood passes sampling on to length_evidence
    actor_version = "1"
    # The lake pays only for arriving, and from its one start DRACO's TRPO
    # policies never got there (training success 0.00 on every goal of suite
    # seed 0, 300 iterations each): potential-based shaping on the domain's
    # distance lets them. The discount and entropy bonus are the package's
    # MiniGrid DRACO recipe, chosen there: they keep the policies softmax
    # ones, which the paper's KL needs (shaping alone: accuracy 0.38 on seed
    # 0). Figures and commands: docs/results.md, "A family's own training aids".
    training_presets = {
        "draco": {"reward_shaping": 1.0, "trpo": {"gamma": 0.9, "entropy_coeff": 0.2}},
    }

    def __init__(
        self,
        desc: Sequence[str] | None = None,
        map_name: str = "8x8",
        slippery: bool = False,
        rationality: float = 2.0,
    ) -> None:
        super().__init__()
        if desc is None:
            if map_name not in MAPS:
                raise ValueError(f"unknown map_name {map_name!r}; Gymnasium's maps: {list(MAPS)}")
            desc = MAPS[map_name]
        if isinstance(desc, str) or not all(isinstance(row, str) for row in desc):
            raise ValueError(f"desc is a list of rows, each a string, got {desc!r}")
        if not isinstance(slippery, bool | np.bool_):  # bool("false") is True
            raise ValueError(f"slippery must be true or false, got {slippery!r}")
        if isinstance(rationality, bool) or not isinstance(rationality, int | float):
            raise ValueError(f"rationality must be a number, got {rationality!r}")
        rows = [row.replace("G", "F") for row in desc]
        if not rows or len({len(row) for row in rows}) != 1:
            raise ValueError(f"a lake is rows of equal length, got {list(desc)!r}")
        if set("".join(rows)) - set("SFH"):
            raise ValueError(f"a lake's cells are S, F, H (G reads as F), got {list(desc)!r}")
        if "".join(rows).count("S") != 1:
            raise ValueError(f"a lake has exactly one start S, got {list(desc)!r}")
        if not 0 < rationality < float("inf"):  # NaN too; inf makes the policy NaN
            raise ValueError(f"rationality must be a positive number, got {rationality!r}")
        self.desc = tuple(rows)
        self.slippery = bool(slippery)
        self.rationality = float(rationality)
        self.rows, self.cols = len(rows), len(rows[0])
        row, col = divmod("".join(rows).index("S"), self.cols)
        self._start = (col, row)
        self._reachable = self._walk_from_start()  # the lake is fixed: once, not per goal
        self.supports_pddl = not self.slippery  # STRIPS says deterministic moves only
        self._models: dict[Goal, tuple[np.ndarray, np.ndarray]] = {}  # goal -> (pi, moves)
        if not self.all_goals():
            raise ValueError(f"the lake {list(desc)!r} has no frozen cell to reach")

    # ---------------------------------------------------------------- identity
    @property
    def spec(self) -> dict[str, Any]:
        """``{"family": "frozen-lake", "desc": [...], "slippery": ..., "rationality": ...}``."""
        return {
            "family": self.family,
            "desc": list(self.desc),
            "slippery": self.slippery,
            "rationality": self.rationality,
        }

    # --------------------------------------------------------------- goal space
    def _cell(self, x: int, y: int) -> str:
        return self.desc[y][x]

    def all_goals(self) -> tuple[Goal, ...]:
        """Every frozen cell the actor can reach but the start, row by row.

        A cell walled in by holes is no goal: no actor reaches it, and its
        policy would be uniform (as MiniGrid leaves out cells walled in by lava).
        """
        return tuple(
            Goal((x, y))
            for y in range(len(self.desc))
            for x in range(len(self.desc[0]))
            if self.desc[y][x] == "F" and (x, y) in self._reachable
        )

    def _walk_from_start(self) -> frozenset[tuple[int, int]]:
        """The cells a walk from the start over ice (no hole) reaches."""
        seen, frontier = {self._start}, [self._start]
        while frontier:
            x, y = frontier.pop()
            for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                inside = 0 <= nx < self.cols and 0 <= ny < self.rows
                if inside and (nx, ny) not in seen and self._cell(nx, ny) != "H":
                    seen.add((nx, ny))
                    frontier.append((nx, ny))
        return frozenset(seen)

    def validate_goal(self, goal: Goal | str | Sequence[float]) -> Goal:
        """``goal`` as a cell ``(x, y)`` of frozen ice (not a hole, not the start).

        Raises:
            ValueError: Naming the goal and why it is not one.
        """
        if isinstance(goal, str):
            goal = Goal.from_name(goal)
        elif not isinstance(goal, Goal):
            try:
                coords = [float(c) for c in goal]
            except (TypeError, ValueError):
                raise ValueError(f"goal {goal!r} is not a cell (x, y) of the lake") from None
            if len(coords) != 2 or not all(c.is_integer() for c in coords):
                raise ValueError(f"goal {goal!r} is not a cell (x, y) of the lake (integers)")
            goal = Goal(tuple(int(c) for c in coords))
        if not goal.discrete or len(goal.coords) != 2:
            raise ValueError(f"goal {goal.name!r} is not a cell 'XxY' of the lake")
        x, y = (int(c) for c in goal.coords)
        if not (0 <= x < self.cols and 0 <= y < self.rows):
            raise ValueError(f"goal {goal.name!r} is off the {self.cols}x{self.rows} lake")
        kind = {"H": "a hole", "S": "the start"}.get(self._cell(x, y))
        if kind is not None:
            raise ValueError(f"goal {goal.name!r} is {kind}, not a goal")
        if (x, y) not in self._reachable:
            raise ValueError(f"goal {goal.name!r} is walled in by holes: no actor reaches it")
        return Goal((x, y))

    def sample_goal(self, rng: np.random.Generator) -> Goal:
        """A frozen cell, uniformly."""
        goals = self.all_goals()
        return goals[int(rng.integers(len(goals)))]

    # ------------------------------------------------------------- observation
    @property
    def observation_shape(self) -> tuple[int, ...]:
        """One-hot cell: ``(rows * cols,)``."""
        return (self.rows * self.cols,)

    def state_position(self, step: ObservationStep) -> np.ndarray:
        """The cell ``(x, y)`` of a step."""
        if step.state is None:
            raise ValueError("a frozen-lake step carries its cell as step.state")
        return np.asarray(step.state, dtype=np.float32)

    def env_state(self, env: gym.Env) -> tuple[int, ...] | None:
        """The cell ``(x, y)`` an env of this domain is in (the PettingZoo env reads it)."""
        lake = env.unwrapped
        if not isinstance(lake, FrozenLakeEnv):  # the goal-conditioned env: not one lake
            return None
        row, col = divmod(int(lake.s), self.cols)
        return (col, row)

    # ------------------------------------------------------------------- envs
    def _lake(self, goal: Goal) -> FrozenLakeEnv:
        x, y = (int(c) for c in goal.coords)
        rows = [list(row) for row in self.desc]
        rows[y][x] = "G"
        return FrozenLakeEnv(desc=["".join(row) for row in rows], is_slippery=self.slippery)

    def goal_env(self, goal: Goal, view: View) -> gym.Env:
        """The raw goal-directed env (not counted: :meth:`make_env` counts it)."""
        limit = gym.wrappers.TimeLimit(self._lake(goal), max_episode_steps=self.max_steps)
        if view == "symbolic":
            return _CellXY(limit, self.cols, self.rows)
        return _OneHotCell(limit, self.rows * self.cols)

    def _build_env(self, goal: Goal | None, view: View) -> gym.Env:
        if goal is None:
            return _GoalConditionedLake(self, view)
        return self.goal_env(goal, view)

    @property
    def max_steps(self) -> int:
        """The episode's step limit: twice the cells."""
        return 2 * self.rows * self.cols

    # ------------------------------------------------------------------- actor
    def policy(self, goal: Goal) -> np.ndarray:
        """The actor's ``pi(a | cell)`` toward ``goal``, ``(rows * cols, 4)``."""
        return self._model(goal)[0]

    def _model(self, goal: Goal) -> tuple[np.ndarray, np.ndarray]:
        """``(pi, moves)`` toward ``goal``, solved when first asked for."""
        goal = self.validate_goal(goal)
        if goal not in self._models:
            arrive, moves = self._moves(goal)
            self._models[goal] = (self._solve(arrive, moves), moves)
        return self._models[goal]

    def _solve(self, arrive: np.ndarray, moves: np.ndarray) -> np.ndarray:
        """Value iteration (reward 1 on arriving), then the Boltzmann policy."""
        q = np.zeros((self.rows * self.cols, self.num_actions))
        for _ in range(10_000):
            new = arrive + _GAMMA * moves @ q.max(axis=1)
            done = np.abs(new - q).max() < 1e-12
            q = new
            if done:
                break
        # d(s, a): expected discounted steps to the goal; where it cannot be
        # reached (a hole's edge, a walled-in cell) d is large, not infinite.
        steps = np.log(np.maximum(q, 1e-300)) / np.log(_GAMMA)
        logits = -self.rationality * (steps - steps.min(axis=1, keepdims=True))
        probs = np.exp(logits)
        return probs / probs.sum(axis=1, keepdims=True)

    def _cell_index(self, step: ObservationStep) -> int:
        x, y = self.state_position(step).astype(int)  # raises for a step without its cell
        return int(y) * self.cols + int(x)

    def actor_log_likelihood(
        self, steps: Sequence[ObservationStep], goal: Goal, noise: float
    ) -> np.ndarray:
        """``log((1 - noise) pi(a | s) + noise / 4)`` of each observed action."""
        noise = check_noise(noise)
        pi = self.policy(goal)
        return np.log(
            np.asarray(
                [(1.0 - noise) * pi[self._cell_index(s), int(s.action)] for s in steps]
            ).reshape(len(steps))
            + noise / self.num_actions
        )

    def _moves(self, goal: Goal) -> tuple[np.ndarray, np.ndarray]:
        """``P(arrive at the goal | s, a)`` and ``P(s' | s, a)`` of the episodes that go on.

        Shapes ``(cells, 4)`` and ``(cells, 4, cells)``, from the lake's own
        transition table: arriving at the goal or in a hole ends the episode,
        so those columns of the second are zero.
        """
        transitions = self._lake(goal).P
        cells = self.rows * self.cols
        moves = np.zeros((cells, self.num_actions, cells))
        for s in range(cells):
            for a in range(self.num_actions):
                for p, nxt, _, _ in transitions[s][a]:
                    moves[s, a, nxt] += p
        x, y = (int(c) for c in goal.coords)
        arrive = moves[:, :, y * self.cols + x].copy()
        holes = [i for i, c in enumerate("".join(self.desc)) if c == "H"]
        moves[:, :, holes + [y * self.cols + x]] = 0.0
        return arrive, moves

    def observation_log_likelihood(
        self,
        steps: Sequence[ObservationStep],
        goal: Goal,
        noise: float,
        sampling: Sampling | None = None,
    ) -> float:
        """``log P(O | goal)``: the observed cells at their times and the actions there.

        The forward algorithm over the actor's Markov chain on the lake, from
        the start (the ``oracle``'s model, as MiniGrid's is). With
        ``sampling=(observability, consecutive)`` which steps were kept is
        evidence too, and with ``(observability, consecutive, count)`` which
        steps were kept first of ``count``
        (:func:`~gdgr_bench.observations.length_evidence`).
        """
        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        pi, moves = self._model(goal)
        act = (1.0 - noise) * pi + noise / self.num_actions
        chain = np.einsum("sa,sat->st", act, moves)
        alpha = np.zeros(self.rows * self.cols)
        alpha[self._start[1] * self.cols + self._start[0]] = 1.0
        now, total = 0, 0.0
        for step in sorted(steps, key=lambda s: s.t):
            for _ in range(step.t - now):
                alpha = alpha @ chain
            cell, action = self._cell_index(step), int(step.action)
            mass = alpha[cell] * act[cell, action]
            if mass <= 0.0:
                return -np.inf
            total += float(np.log(mass))
            alpha, now = moves[cell, action], step.t + 1  # where that action leads
        if sampling is None:
            return total
        times = sorted(s.t for s in steps)
        return total + length_evidence(
            alpha, now, lambda mass: mass @ chain, self.max_steps, times, *sampling
        )

    def generate_trajectory(self, goal: Goal, noise: float, seed: int) -> Trajectory:
        """Roll the actor out on the real lake from the start (uncounted steps)."""
        goal = self.validate_goal(goal)
        noise = check_noise(noise)
        pi = self.policy(goal)
        rng = np.random.default_rng(seed)
        env = self.goal_env(goal, "symbolic")
        cells = self.rows * self.cols
        xy, _ = env.reset(seed=int(seed) % 2**31)
        steps: list[ObservationStep] = []
        success = False
        for t in range(self.max_steps):
            state = (int(xy[0]), int(xy[1]))
            cell = state[1] * self.cols + state[0]
            # Every draw every step, whatever the branch: the stream does not
            # depend on the goal.
            coin, uniform = rng.random(), int(rng.integers(self.num_actions))
            chosen = int(rng.choice(self.num_actions, p=pi[cell]))
            action = uniform if coin < noise else chosen
            steps.append(ObservationStep(t, _one_hot(cell, cells), action, state))
            xy, reward, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                success = float(reward) > 0
                break
        env.close()
        return Trajectory(goal=goal, steps=tuple(steps), success=success)

    # -------------------------------------------------------------------- PDDL
    def to_pddl(self, goal: Goal) -> tuple[str, str]:
        """PDDL ``(domain_text, problem_text)`` for reaching ``goal`` (not on slippery ice).

        Raises:
            NotImplementedError: On slippery ice, whose moves STRIPS cannot say.
        """
        if self.slippery:
            raise NotImplementedError("slippery ice has no deterministic PDDL model")
        goal = self.validate_goal(goal)
        cells = [(x, y) for y in range(self.rows) for x in range(self.cols)]
        facts = [f"(at {cell_name(self._start)})"]
        facts += [f"(safe {cell_name((x, y))})" for x, y in cells if self._cell(x, y) != "H"]
        for x, y in cells:
            for name, (dx, dy) in zip(_DIRECTIONS, _MOVES, strict=True):
                to = (x + dx, y + dy)
                if 0 <= to[0] < self.cols and 0 <= to[1] < self.rows:
                    facts.append(f"(adj {cell_name((x, y))} {cell_name(to)} {name})")
                else:
                    facts.append(f"(edge {cell_name((x, y))} {name})")
        objects = " ".join(cell_name((x, y)) for x, y in cells)
        problem = (
            f"(define (problem reach-{goal.name}) (:domain frozen-lake)\n"
            f"  (:objects {objects} - cell {' '.join(_DIRECTIONS)} - dir)\n"
            f"  (:init {' '.join(facts)})\n"
            f"  (:goal (at {cell_name([int(c) for c in goal.coords])})))\n"
        )
        return _PDDL_DOMAIN, problem

    def pddl_action(self, step: ObservationStep) -> str | None:
        """The grounded PDDL action of an observed step (R&G grounds observations with it)."""
        x, y = self.state_position(step).astype(int)
        name, (dx, dy) = _DIRECTIONS[int(step.action)], _MOVES[int(step.action)]
        to = (x + dx, y + dy)
        if 0 <= to[0] < self.cols and 0 <= to[1] < self.rows:
            return f"(move {cell_name((x, y))} {cell_name(to)} {name})"
        return f"(bump {cell_name((x, y))} {name})"

    # ---------------------------------------------------------------- picture
    def draw_map(self, ax: Any) -> tuple[int, int, bool]:
        """Holes orange on the ice, the start lettered: x across, y down."""
        from gdgr_bench.envs.picture import draw_cell_map

        cells = np.asarray([list(row) for row in self.desc])
        draw_cell_map(ax, np.zeros(cells.shape, dtype=bool), cells == "H")
        ax.annotate("S", self._start, ha="center", va="center", fontsize=9, color="#555555")
        return 0, 1, True


#: Two 8x8 lakes of other holes than Gymnasium's: the prior ``p_D`` of the
#: example suite (a family's prior shares its state and action spaces, so
#: Meta-AURA can meta-train on it).
PRIOR_LAKES = (
    (
        "SFFFFFFF",
        "FFFFFFFF",
        "FFHFFFFF",
        "FFFFFHFF",
        "FFFFFFFF",
        "FHFFFFHF",
        "FFFHFFFF",
        "FFFFFFFF",
    ),
    (
        "SFFFFFFF",
        "FFFFFHFF",
        "FFFFFFFF",
        "FFHFFFFF",
        "FFFFHFFF",
        "FFFFFFFF",
        "FHFFFFFF",
        "FFFFFFHF",
    ),
)


def frozen_lake_suite() -> SuiteSpec:
    """``examples/frozen-lake-v0``: goal recognition on Gymnasium's 8x8 lake.

    Eight problems: four goal sets of two and three goals (among them the
    lake's own corner ``7x7``) at 10% and 30% observability, noise 0; a
    prior of two other 8x8 lakes (:data:`PRIOR_LAKES`) for recognizers that
    practise first.
    """
    lake = {"family": "frozen-lake", "desc": list(MAPS["8x8"])}
    sets = (
        (("7x7", "7x0"), "7x7"),
        (("7x0", "0x7"), "0x7"),
        (("7x7", "0x7", "4x4"), "4x4"),
        (("2x6", "7x7", "6x1"), "6x1"),
    )
    problems = tuple(
        ProblemSpec(
            domain=lake,
            goals=goals,
            true_goal=true,
            observability=observability,
            tags={"goal_count": str(len(goals))},
        )
        for observability in (0.1, 0.3)
        for goals, true in sets
    )
    return SuiteSpec(
        suite_id="examples/frozen-lake-v0",
        description=(
            "Gymnasium's FrozenLake 8x8, a domain family added as a user's is "
            "(gdgr_bench.examples.frozen_lake): the template for your own."
        ),
        family="frozen-lake",
        prior_domains=tuple({"family": "frozen-lake", "desc": list(d)} for d in PRIOR_LAKES),
        splits={"test": problems},
    )
