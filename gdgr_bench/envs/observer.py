"""The Gymnasium observer environment: a GDGR sequence streamed step by step.

Registered as ``GDGR-MiniGrid-v0``, ``GDGR-PointMaze-v0``,
``GDGR-PandaReach-v0`` and ``GDGR-PointMaze-GREnvs-v0`` (the paper's authors'
Four-Rooms; see :mod:`gdgr_bench.envs`). The same semantics as the
harness: one episode is one GR problem, successive resets walk the sequence.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from gdgr_bench.core import Goal, GRProblem, validate_posterior
from gdgr_bench.domains import Domain, make_domain
from gdgr_bench.suites import GDGRSequence, get_suite

__all__ = ["GoalGuessSpace", "GoalPosteriorSpace", "ObserverEnv", "goal_index", "goal_slots"]

ActionMode = Literal["index", "probabilities"]
# A vector env batches the action space without the current goal count, so
# its sample() can pick a padded slot.
_VECTOR_HINT = "; in a vector env, draw guesses from obs['action_mask']"
# A tuple, not int | np.integer: isinstance takes a tuple 3x faster.
_INDEX_TYPES = (int, np.integer)


class GoalGuessSpace(gym.spaces.Discrete):
    """``Discrete(max_goals)`` whose ``sample()`` draws among the current goals only.

    The env sets :attr:`valid` to the current problem's goal count at every
    reset, so ``env.action_space.sample()`` is always a legal guess (padded
    slots are masked like PettingZoo's action masks; ``obs["action_mask"]`` says
    the same).
    """

    def __init__(self, n: int, seed: int | np.random.Generator | None = None) -> None:
        super().__init__(n, seed=seed)
        self.valid = n

    def sample(self, mask: np.ndarray | None = None, probability: Any = None) -> np.int64:
        """A uniformly random legal guess (or as ``mask`` / ``probability`` say)."""
        if mask is None and probability is None and self.valid < self.n:
            mask = np.zeros(self.n, dtype=np.int8)
            mask[: self.valid] = 1
        return super().sample(mask=mask, probability=probability)


class GoalPosteriorSpace(gym.spaces.Box):
    """``Box(0, 1, (max_goals,))`` whose ``sample()`` is a posterior over the current goals.

    As :class:`GoalGuessSpace`, the env sets :attr:`valid` at every reset: a
    sample sums to 1 over the first ``valid`` entries and is 0 past them, so
    ``env.action_space.sample()`` is always a legal action.
    """

    def __init__(self, n: int, seed: int | np.random.Generator | None = None) -> None:
        super().__init__(0.0, 1.0, (n,), np.float32, seed=seed)
        self.valid = n

    def sample(self, mask: None = None, probability: None = None) -> np.ndarray:
        """A random posterior: uniform weights over the current goals, normalised."""
        weights = super().sample(mask=mask, probability=probability).astype(np.float64)
        weights[self.valid :] = 0.0
        weights[: self.valid] += 1e-3  # never all zero
        return (weights / weights.sum()).astype(np.float32)


def goal_slots(goals: Sequence[Goal], max_goals: int) -> tuple[np.ndarray, np.ndarray]:
    """An observation's ``candidate_goals`` and ``action_mask`` for a problem's goals.

    ``candidate_goals`` is ``(max_goals, goal_dim)`` float32, the goals'
    coordinates in order and zeros past them; ``action_mask`` is
    ``(max_goals,)`` int8, 1 for each goal's slot.
    """
    coords = np.stack([g.as_array() for g in goals])
    candidate_goals = np.zeros((max_goals, coords.shape[1]), dtype=np.float32)
    candidate_goals[: len(goals)] = coords
    action_mask = np.zeros(max_goals, dtype=np.int8)
    action_mask[: len(goals)] = 1
    return candidate_goals, action_mask


def goal_index(action: Any, goal_names: tuple[str, ...], hint: str = "") -> int:
    """``action`` as the index of one of ``goal_names``; ``hint`` ends the error message.

    An integer is a scalar of integer type, as ``Discrete.contains`` has it:
    a Python or NumPy int or a 0-d integer array. ``True`` and ``1.0`` are
    not (a bool or a float guess is a caller's slip that ``int()`` would
    hide).

    Raises:
        ValueError: If it is not an integer (``1.5``, ``1.0``, ``True``,
            ``None``, a vector) or not an index into ``goal_names``.
    """
    count = len(goal_names)
    if isinstance(action, _INDEX_TYPES) and not isinstance(action, bool) and 0 <= action < count:
        return int(action)  # the fast path: a plain legal index
    array = np.asarray(action)
    if array.ndim != 0 or array.dtype.kind not in "iu":
        raise ValueError(f"action must be a goal index, got {action!r}")
    guess = int(array)
    if not 0 <= guess < count:
        raise ValueError(
            f"guess {action!r} is not a goal index: this problem has {count} "
            f"goals {goal_names} (indices 0..{count - 1}){hint}"
        )
    return guess


class ObserverEnv(gym.Env):
    """Watch a goal-directed actor and guess its goal, one observed step at a time.

    ## Description
    Each episode is one GR problem ``T = (D, DG, O)`` of a gdgr_bench suite. The
    actor (the shipped TorchRL policy of the domain) pursued a hidden goal from
    ``DG``; the observer sees only a subset of its steps (observability ``p``,
    action noise ``eps``) and, after each observed step, guesses the goal.
    Successive ``reset()`` calls walk the suite's GDGR sequence; ``info`` at reset
    hands over the domain handle and candidate goals and says whether either
    changed, so an observer can adapt (train in ``info["domain"].make_env(goal)``)
    before its first guess. After the last problem the sequence starts again
    (``info["sequence_restarted"]``).

    ## Action Space
    ``action_mode="index"`` (default): :class:`GoalGuessSpace` ``Discrete(max_goals)``,
    the index of the guessed goal in ``info["goal_names"]``; an index past the
    current goal count raises ``ValueError``. ``action_mode="probabilities"``:
    ``Box(0, 1, (max_goals,))``, a posterior over the goals (padded entries must be
    0; the guess is its argmax).

    ## Observation Space
    ``Dict`` with ``observation`` (the actor's own observation with its goal
    removed: MiniGrid flattened 7x7x3 image + direction (148,), PointMaze
    ``(x, y, vx, vy)``, Panda end-effector position + velocity (6,)), ``actor_action``
    (the actor's action: ``Discrete(3)`` or ``Box(-1, 1, (d,))``), ``t`` (step
    index in the full trajectory), ``state`` (MiniGrid only: ``(x, y, dir)``),
    ``candidate_goals`` ``(max_goals, goal_dim)`` zero-padded and ``action_mask``.
    Each observation is the caller's own to keep or modify: its arrays share
    memory with nothing the env holds or shows later.

    ## Observer View
    Behaviour only. No ``desired_goal`` in any observation and no goal tile in
    MiniGrid images: the same state under two goals gives identical steps.

    ## Goal Space
    MiniGrid: free cells ``"XxY"``; PointMaze: open cells ``"RxC"``; Panda: 3-D
    points of the reach workspace ``"x,y,z"`` (metres, 2 decimals).

    ## Actor
    The domain's shipped goal-conditioned TorchRL policy; with probability
    ``noise`` each action was uniformly random.

    ## Rewards
    1 for a correct guess, else 0, at every step (``feedback=True``, the
    default); always 0 with ``feedback=False``.

    ## Episode End
    Terminates after the guess that follows the last observed step; that step's
    ``info`` holds ``guesses`` and the lengths held back until then because
    they hint at the goal's distance: ``num_observations`` (the steps shown)
    and ``trajectory_length``; with ``feedback=True`` also ``true_goal``,
    ``true_index``, ``correct`` and ``actor_success``.

    ## Feedback
    The reward and the revealed true goal are a training signal. The suites
    pair their problems (an observability level's problem and the next share
    goals, true goal and often the trajectory), so an observer that remembers
    one episode's answer scores the next: its returns are not the harness's
    scores, where a recognizer is never told a true goal. ``feedback=False``
    withholds both (no reward, no true goal in ``info`` or in the picture),
    for an observer evaluated in the env by its own loop.

    ## Arguments
    ``suite`` (id), ``split``, ``observability`` / ``noise`` / ``consecutive``
    (override the suite's conditions), ``action_mode``, ``render_mode``
    (``None``, ``"ansi"``: a line of text, or ``"rgb_array"``: a top-down
    picture of the map, the candidate goals, the observed positions so far and
    the current guess, with the true goal starred once the episode has ended;
    :mod:`gdgr_bench.envs.picture`). ``family`` is set by each registered id
    (``GDGR-PointMaze-v0``: ``"pointmaze"``), which then refuses a suite of
    another domain family. ``reset(seed=s)`` starts
    instance ``s`` of the suite's sequence (generated once, then cached on disk).

    ## Version History
    * v0: initial release.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        suite: str = "gdgr/minigrid-aura-v0",
        split: str | None = None,
        observability: float | None = None,
        noise: float | None = None,
        consecutive: bool | None = None,
        action_mode: ActionMode = "index",
        render_mode: str | None = None,
        family: str | None = None,
        feedback: bool = True,
    ) -> None:
        if not isinstance(feedback, bool | np.bool_):
            raise ValueError(f"feedback must be True or False, got {feedback!r}")
        self.feedback = bool(feedback)
        if action_mode not in ("index", "probabilities"):
            raise ValueError(f"action_mode must be 'index' or 'probabilities', got {action_mode!r}")
        if render_mode not in (None, "ansi", "rgb_array"):
            raise ValueError(
                f"render_mode must be None, 'ansi' or 'rgb_array', got {render_mode!r}"
            )
        self.suite = get_suite(suite)
        if family is not None and self.suite.spec.family != family:
            from gdgr_bench.envs import OBSERVER_ENV_IDS

            family_of = self.suite.spec.family
            ids = [i for i, kw in OBSERVER_ENV_IDS.items() if kw["family"] == family_of]
            instead = (
                f"; make {ids[0]} instead"
                if ids
                else "; register an id of its own: gymnasium.register(ID, "
                "entry_point='gdgr_bench.envs.observer:ObserverEnv', "
                f"kwargs={{'suite': {suite!r}, 'family': {family_of!r}}})"
            )
            raise ValueError(
                f"{suite} is a {self.suite.spec.family} suite and this env observes "
                f"{family} suites{instead}"
            )
        self.split = split or self.suite.spec.default_split
        self._overrides: dict[str, Any] = {
            "observability": observability,
            "noise": noise,
            "consecutive": consecutive,
        }
        # The split's name and the conditions are checked at make, not at the first reset.
        self.suite.problem_specs(self.split, **self._overrides)
        self.action_mode = action_mode
        self.render_mode = render_mode
        probe: Domain = make_domain(self.suite.spec.splits[self.split][0].domain)
        self.max_goals = self.suite.max_goals
        self._probe = probe
        spaces: dict[str, gym.Space] = {
            "observation": gym.spaces.Box(-np.inf, np.inf, probe.observation_shape, np.float32),
            # Not "action": TorchRL's GymEnv puts Dict keys at the root, where
            # "action" is the observer's own guess.
            "actor_action": probe.action_space,
            "t": gym.spaces.Box(0, np.iinfo(np.int64).max, (1,), np.int64),
            "candidate_goals": gym.spaces.Box(
                -np.inf, np.inf, (self.max_goals, probe.goal_dim), np.float32
            ),
            "action_mask": gym.spaces.MultiBinary(self.max_goals),
        }
        if probe.has_symbolic_state:
            spaces["state"] = gym.spaces.Box(0, 1024, (probe.state_size,), np.int64)
        self.observation_space = gym.spaces.Dict(spaces)
        self._dtypes = {key: space.dtype for key, space in spaces.items()}
        self._guess_space = (
            GoalGuessSpace(self.max_goals)
            if action_mode == "index"
            else GoalPosteriorSpace(self.max_goals)
        )
        self.action_space = self._guess_space
        self._sequence: GDGRSequence | None = None
        self._position = -1
        self._cursor = 0
        self._guesses: list[int] = []
        self._last: tuple[str, tuple[str, ...]] | None = None
        self._problems: list[dict[str, Any]] = []  # one card per problem
        self._rows: dict[str, np.ndarray] = {}  # every observation, one row each
        self._first_row: list[int] = []  # each problem's reset row in _rows
        self._shown: list[dict[str, Any]] = []  # this pass's observations, one per row
        self._card: dict[str, Any] = {}  # the current problem's card
        self._row = 0  # the current problem's first row

    # ------------------------------------------------------------------ state
    def _load(self, seed: int) -> None:
        self._sequence = self.suite.sequence(seed=seed, split=self.split, **self._overrides)
        self._problems = [self._problem_card(problem) for problem in self._sequence.problems]
        self._rows, self._first_row = self._pack_rows(self._sequence.problems)
        self._position = -1
        self._last = None

    def _problem_card(self, problem: GRProblem) -> dict[str, Any]:
        """What reset() and step() need of one problem, built once per load."""
        key = self._sequence.keys[problem.index]  # type: ignore[union-attr]
        return {
            "count": len(problem.observations),
            "goal_names": problem.goal_names,
            "domain_id": problem.domain.domain_id,
            "key": key,
            # Goal.name formats the coordinates: once here, not at every episode's end.
            "true_name": key.true_goal.name,
            # Everything in reset()'s info that never changes.
            "info": {
                "problem_index": problem.index,
                "domain": problem.domain,
                "goals": problem.goals,
                "goal_names": problem.goal_names,
                "observability": problem.observability,
                "noise": problem.noise,
                "consecutive": problem.consecutive,
                "sequence_seed": self._sequence.seed,  # type: ignore[union-attr]
            },
            "trajectory_length": problem.trajectory_length,
        }

    def _pack_rows(self, problems: Sequence[GRProblem]) -> tuple[dict[str, np.ndarray], list[int]]:
        """Every observation the sequence can show, one row each, and each problem's first row.

        A problem of ``n`` observed steps gets ``n + 1`` rows: reset shows row 0,
        step ``k`` row ``k``, and the last step shows the last observation again
        from a row of its own. The per-problem constants (candidate goals, action
        mask) are repeated on every row, so no two observations handed out ever
        share memory (see :meth:`_start_pass`).
        """
        fields: dict[str, list[np.ndarray]] = {key: [] for key in self._dtypes}
        first_row: list[int] = []
        rows = 0
        for problem in problems:
            steps = list(problem.observations)
            steps.append(steps[-1])
            first_row.append(rows)
            rows += len(steps)
            goals, mask = goal_slots(problem.goals, self.max_goals)
            fields["observation"].append(np.stack([s.observation for s in steps]))
            fields["t"].append(np.asarray([[s.t] for s in steps]))
            fields["candidate_goals"].append(np.broadcast_to(goals, (len(steps), *goals.shape)))
            fields["action_mask"].append(np.broadcast_to(mask, (len(steps), *mask.shape)))
            fields["actor_action"].append(np.stack([np.asarray(s.action) for s in steps]))
            if "state" in fields:
                fields["state"].append(np.asarray([s.state for s in steps]))
        packed = {
            key: np.concatenate(parts).astype(self._dtypes[key]) for key, parts in fields.items()
        }
        return packed, first_row

    def _start_pass(self) -> None:
        # Every observation of a pass over the sequence is built here at once:
        # views into one fresh copy of the rows, where a copy per array per step
        # cost most of step()'s time. Each row is shown at most once in a pass,
        # so what a user keeps (and modifies), the dict included, is theirs
        # alone: never the env's rows, never another observation. list() of an
        # array is its row views, made in C; a dict display beats dict(zip()) 3x.
        column = {key: list(rows.copy()) for key, rows in self._rows.items()}
        self._shown = [
            {"observation": o, "t": t, "candidate_goals": g, "action_mask": m, "actor_action": a}
            for o, t, g, m, a in zip(
                column["observation"],
                column["t"],
                column["candidate_goals"],
                column["action_mask"],
                column["actor_action"],
                strict=True,
            )
        ]
        for key in [k for k in column if k not in self._shown[0]]:  # "state", if any
            for observation, value in zip(self._shown, column[key], strict=True):
                observation[key] = value

    @property
    def problem(self) -> GRProblem:
        """The current GR problem, whole: every observation still to come and its length.

        For analysis and pictures: an observer that reads it sees at once what
        the stream shows one step at a time (it holds no true goal).
        """
        if self._sequence is None or self._position < 0:
            raise RuntimeError("call reset() first")
        return self._sequence.problems[self._position]

    @property
    def num_problems(self) -> int:
        """How many GR problems the sequence of the last seeded reset holds."""
        if self._sequence is None:
            raise RuntimeError("call reset() first")
        return len(self._sequence)

    # -------------------------------------------------------------------- API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start the next GR problem; ``seed`` starts instance ``seed`` of the sequence."""
        if seed is not None or self._sequence is None:
            super().reset(seed=seed)  # with no seed it would do nothing
            self._load(0 if seed is None else int(seed))
        assert self._sequence is not None
        restarted = self._position + 1 >= len(self._problems)
        self._position = 0 if restarted else self._position + 1
        if self._position == 0:
            self._start_pass()
        self._cursor = 0
        self._guesses = []
        card = self._card = self._problems[self._position]
        self._row = self._first_row[self._position]
        identity = (card["domain_id"], card["goal_names"])
        previous = self._last
        self._last = identity
        self._guess_space.valid = len(identity[1])
        info: dict[str, Any] = dict(card["info"])
        info["domain_changed"] = previous is None or previous[0] != identity[0]
        info["goals_changed"] = previous is None or previous[1] != identity[1]
        info["sequence_restarted"] = restarted and previous is not None
        if self._position == 0:
            info["prior_domains"] = self._sequence.prior_domains
        return self._shown[self._row], info

    def _posterior_guess(self, action: Any) -> int:
        """The guess of ``action_mode="probabilities"``: the posterior's argmax."""
        count = len(self._card["goal_names"])
        try:
            probs = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError, RuntimeError):  # RuntimeError: a tensor with grad
            probs = np.empty(0)
        if probs.shape != (self.max_goals,):
            raise ValueError(
                f"action must be a vector of {self.max_goals} probabilities, got {action!r}"
            )
        if np.any(probs[count:] != 0):
            raise ValueError(
                f"probabilities past the {count} current goals must be 0, got {probs.tolist()}"
            )
        try:
            posterior = validate_posterior(probs[:count], count)
        except ValueError as exc:
            raise ValueError(f"action is not a posterior over the {count} goals: {exc}") from None
        return int(np.argmax(posterior))

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Guess the goal after the current observation; reveal the next one."""
        card = self._card
        if not card:
            raise RuntimeError("call reset() before step()")
        count = card["count"]
        if self._cursor >= count:
            raise RuntimeError("the episode has ended: call reset()")
        if self.action_mode == "index":
            guess = goal_index(action, card["goal_names"], _VECTOR_HINT)
        else:
            guess = self._posterior_guess(action)
        self._guesses.append(guess)
        key = card["key"]
        reward = float(guess == key.true_index) if self.feedback else 0.0
        self._cursor += 1
        terminated = self._cursor >= count
        # After the last step the last observation stays on show, from the
        # problem's extra row (_pack_rows).
        observation = self._shown[self._row + self._cursor]
        if terminated:
            info: dict[str, Any] = {
                "guess": guess,
                "guesses": tuple(self._guesses),
                # Both lengths hint at the goal's distance (the count is about
                # p times the full length): shown only at the end, as the
                # harness's recognizers learn the count only by being shown.
                "num_observations": count,
                "trajectory_length": card["trajectory_length"],
            }
            if self.feedback:
                info["true_goal"] = card["true_name"]
                info["true_index"] = key.true_index
                info["correct"] = bool(guess == key.true_index)
                info["actor_success"] = key.actor_success
        else:
            info = {"guess": guess}
        return observation, reward, terminated, False, info

    def render(self) -> str | np.ndarray | None:
        """``ansi``: one line on the current problem and observation; ``rgb_array``: a picture.

        The picture (``uint8``, 400 x 400 x 3) shows what the observer has been
        shown of the current problem, and the true goal only after its last step.
        """
        if self.render_mode is None or self._sequence is None or self._position < 0:
            return None
        problem = self.problem
        shown = min(self._cursor, len(problem.observations) - 1)
        step = problem.observations[shown]
        if self.render_mode == "rgb_array":
            return self._picture(problem, shown)
        return (
            f"problem {problem.index} goals={list(problem.goal_names)} "
            f"obs {self._observed_so_far(problem, shown, '/')} t={step.t} "
            f"state={step.state} action={step.action}"
        )

    def _observed_so_far(self, problem: GRProblem, shown: int, of: str) -> str:
        """``"3"`` while the problem runs, ``"3<of>12"`` after its last step.

        The count is held back as ``info["num_observations"]`` is: how many
        steps are left hints at how far the goal is.
        """
        if self._cursor >= len(problem.observations):
            return f"{shown + 1}{of}{len(problem.observations)}"
        return f"{shown + 1}"

    def _picture(self, problem: GRProblem, shown: int) -> np.ndarray:
        from gdgr_bench.envs.picture import problem_picture

        domain = problem.domain
        seen = problem.observations[: shown + 1]
        guess = self._guesses[-1] if self._guesses else None
        ended = self._cursor >= len(problem.observations)
        guessed = "" if guess is None else f", guess {problem.goal_names[guess]}"
        return problem_picture(
            domain,
            problem.goals,
            np.stack([domain.state_position(o) for o in seen]),
            guess=guess,
            true_index=self._card["key"].true_index if ended and self.feedback else None,
            title=(
                f"{self.suite.suite_id} problem {problem.index}: "
                f"observed {self._observed_so_far(problem, shown, ' of ')}{guessed}"
            ),
        )
