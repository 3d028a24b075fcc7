"""PDDL model of MiniGrid navigation and the Ramirez & Geffner observation compilation.

The model is STRIPS with typing: objects are the free cells (``c3x4`` is cell
``x=3, y=4``) and the four headings (MiniGrid's convention: ``east`` 0,
``south`` 1, ``west`` 2, ``north`` 3; ``y`` grows southwards). Actions mirror
the MiniGrid actions the actor uses:

* ``turn-left ?c ?d ?l`` / ``turn-right ?c ?d ?r`` (MiniGrid actions 0 / 1),
* ``move-forward ?from ?to ?d`` (action 2) into a free cell,
* ``bump ?c ?d``: ``move-forward`` against a wall, which MiniGrid allows and
  which leaves the state unchanged. It has no effect, so an optimal plan never
  uses it; it exists so that such an *observed* step can be compiled.

Lava and wall cells are not objects at all, so neither can be entered (in
MiniGrid entering lava ends the episode: we forbid it). The cell of each turn
and bump is a parameter so that one grounded action names one observed
(state, action) pair. The goal is ``(at <goal cell>)`` with any heading.

:func:`compile_observations` implements the Ramirez & Geffner (2010)
compilation: each observed grounded action ``a_i`` gets the conditional effect
``obs_{i-1} -> obs_i`` (``obs_0`` is true), so a plan achieves ``obs_n`` iff it
embeds ``a_1 .. a_n`` in this order (not necessarily consecutively). The goal
``G & obs_n`` gives ``c(G, O)`` and ``G & not obs_n`` gives ``c(G, not O)``.
For the 2009 formulation the same ``G & obs_n`` task gives ``c(G, O)``; its
reference cost ``c(G)`` is the uncompiled problem. The compilation works on
PDDL text with a small s-expression reader, so any domain whose actions are
written as schemas can be compiled.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

__all__ = [
    "DIRECTIONS",
    "DIRECTION_VECTORS",
    "cell_name",
    "minigrid_pddl",
    "ground_observation",
    "compile_observations",
    "parse_sexpr",
    "format_sexpr",
]

#: Heading object names, indexed by MiniGrid's direction integer.
DIRECTIONS: tuple[str, ...] = ("east", "south", "west", "north")
#: ``(dx, dy)`` of moving forward with each heading (MiniGrid ``DIR_TO_VEC``).
DIRECTION_VECTORS: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (-1, 0), (0, -1))

Cell = tuple[int, int]

DOMAIN_NAME = "minigrid-nav"

_DOMAIN_TEXT = """\
(define (domain minigrid-nav)
  (:requirements :strips :typing)
  (:types cell dir)
  (:predicates
    (at ?c - cell)
    (facing ?d - dir)
    (adj ?from ?to - cell ?d - dir)
    (blocked ?c - cell ?d - dir)
    (left-of ?d ?l - dir)
    (right-of ?d ?r - dir))
  (:action turn-left
    :parameters (?c - cell ?d ?l - dir)
    :precondition (and (at ?c) (facing ?d) (left-of ?d ?l))
    :effect (and (not (facing ?d)) (facing ?l)))
  (:action turn-right
    :parameters (?c - cell ?d ?r - dir)
    :precondition (and (at ?c) (facing ?d) (right-of ?d ?r))
    :effect (and (not (facing ?d)) (facing ?r)))
  (:action move-forward
    :parameters (?from ?to - cell ?d - dir)
    :precondition (and (at ?from) (facing ?d) (adj ?from ?to ?d))
    :effect (and (not (at ?from)) (at ?to)))
  (:action bump
    :parameters (?c - cell ?d - dir)
    :precondition (and (at ?c) (facing ?d) (blocked ?c ?d))
    :effect (and)))
"""


def cell_name(cell: Sequence[int]) -> str:
    """PDDL object name of cell ``(x, y)``: ``"c3x4"``."""
    return f"c{int(cell[0])}x{int(cell[1])}"


def _as_cells(cells: Iterable[Sequence[int]] | None, what: str) -> frozenset[Cell]:
    out: set[Cell] = set()
    for c in cells or ():
        if len(c) != 2:
            raise ValueError(f"{what} cell {c!r} is not an (x, y) pair")
        out.add((int(c[0]), int(c[1])))
    return frozenset(out)


def _free_cells(size: int, walls: frozenset[Cell], lava: frozenset[Cell]) -> list[Cell]:
    """Inner cells that are neither wall nor lava, row-major (y then x)."""
    return [
        (x, y)
        for y in range(1, size - 1)
        for x in range(1, size - 1)
        if (x, y) not in walls and (x, y) not in lava
    ]


def minigrid_pddl(
    size: int,
    walls: Iterable[Sequence[int]] | None,
    lava: Iterable[Sequence[int]] | None,
    start: Sequence[int],
    start_dir: int,
    goal: Sequence[int],
) -> tuple[str, str]:
    """PDDL ``(domain_text, problem_text)`` for reaching ``goal`` in a MiniGrid layout.

    Args:
        size: Grid side including the outer wall (9 for Empty 9x9; inner cells
            are ``1 .. size-2`` on both axes).
        walls: Inner wall cells ``(x, y)`` (the outer wall is implicit).
        lava: Lava cells ``(x, y)``; never entered.
        start: The agent's start cell ``(x, y)``.
        start_dir: The agent's start heading (0 east, 1 south, 2 west, 3 north).
        goal: The goal cell ``(x, y)``; reached with any heading.

    Returns:
        The domain text (the same for every layout) and the problem text.

    Raises:
        ValueError: If the size is below 3, the heading is not 0..3, or the start
            or goal cell is outside the grid, a wall or lava.
    """
    if int(size) < 3:
        raise ValueError(f"grid size {size} is too small: need at least 3 (one inner cell)")
    size = int(size)
    wall_set = _as_cells(walls, "wall")
    lava_set = _as_cells(lava, "lava")
    if int(start_dir) not in range(4):
        raise ValueError(f"start_dir {start_dir} is not a MiniGrid direction (0..3)")
    free = _free_cells(size, wall_set, lava_set)
    free_set = set(free)
    for what, cell in (("start", start), ("goal", goal)):
        if len(cell) != 2 or (int(cell[0]), int(cell[1])) not in free_set:
            raise ValueError(
                f"{what} cell {tuple(cell)!r} is not a free inner cell of the {size}x{size} "
                "grid (outside, wall or lava)"
            )

    facts: list[str] = []
    for d, name in enumerate(DIRECTIONS):
        facts.append(f"(left-of {name} {DIRECTIONS[(d - 1) % 4]})")
        facts.append(f"(right-of {name} {DIRECTIONS[(d + 1) % 4]})")
    for x, y in free:
        for d, (dx, dy) in enumerate(DIRECTION_VECTORS):
            front = (x + dx, y + dy)
            if front in free_set:
                facts.append(f"(adj {cell_name((x, y))} {cell_name(front)} {DIRECTIONS[d]})")
            elif front not in lava_set:
                # Outer wall or inner wall: forward is a no-op in MiniGrid.
                facts.append(f"(blocked {cell_name((x, y))} {DIRECTIONS[d]})")
    facts.append(f"(at {cell_name(start)})")
    facts.append(f"(facing {DIRECTIONS[int(start_dir)]})")

    objects = " ".join(cell_name(c) for c in free)
    init = "\n    ".join(facts)
    problem = (
        f"(define (problem minigrid-goal-{int(goal[0])}x{int(goal[1])})\n"
        f"  (:domain {DOMAIN_NAME})\n"
        f"  (:objects {objects} - cell\n"
        f"    {' '.join(DIRECTIONS)} - dir)\n"
        f"  (:init\n    {init})\n"
        f"  (:goal (at {cell_name(goal)})))\n"
    )
    return _DOMAIN_TEXT, problem


def ground_observation(
    size: int,
    walls: Iterable[Sequence[int]] | None,
    lava: Iterable[Sequence[int]] | None,
    state: Sequence[int],
    action: int,
) -> str | None:
    """The grounded PDDL action for one observed MiniGrid step.

    Args:
        size: Grid side including the outer wall.
        walls: Inner wall cells.
        lava: Lava cells.
        state: The observed symbolic state ``(x, y, dir)`` *before* the action.
        action: The observed MiniGrid action (0 left, 1 right, 2 forward).

    Returns:
        The action as PDDL text, e.g. ``"(move-forward c1x1 c2x1 east)"``, or
        ``None`` for a forward step into lava (the model forbids it: that step
        ends the actor's episode and cannot be part of a plan).

    Raises:
        ValueError: If the state is not a free cell with a heading 0..3, or the
            action is not 0, 1 or 2.
    """
    if len(state) != 3:
        raise ValueError(f"state {tuple(state)!r} is not (x, y, dir)")
    x, y, d = (int(v) for v in state)
    wall_set = _as_cells(walls, "wall")
    lava_set = _as_cells(lava, "lava")
    free_set = set(_free_cells(int(size), wall_set, lava_set))
    if (x, y) not in free_set or d not in range(4):
        raise ValueError(f"observed state {(x, y, d)} is not a free cell with a heading 0..3")
    here = cell_name((x, y))
    if action == 0:
        return f"(turn-left {here} {DIRECTIONS[d]} {DIRECTIONS[(d - 1) % 4]})"
    if action == 1:
        return f"(turn-right {here} {DIRECTIONS[d]} {DIRECTIONS[(d + 1) % 4]})"
    if action == 2:
        dx, dy = DIRECTION_VECTORS[d]
        front = (x + dx, y + dy)
        if front in free_set:
            return f"(move-forward {here} {cell_name(front)} {DIRECTIONS[d]})"
        if front in lava_set:
            return None
        return f"(bump {here} {DIRECTIONS[d]})"
    raise ValueError(f"action {action!r} is not a navigation action (0 left, 1 right, 2 forward)")


# ----------------------------------------------------------------- s-expressions
SExpr = str | list["SExpr"]


def parse_sexpr(text: str) -> list[SExpr]:
    """Read PDDL text into nested lists of lower-case tokens (``;`` comments dropped).

    Returns:
        The top-level expressions.

    Raises:
        ValueError: On unbalanced parentheses.
    """
    lines = [line.split(";", 1)[0] for line in text.lower().splitlines()]
    tokens = " ".join(lines).replace("(", " ( ").replace(")", " ) ").split()
    stack: list[list[SExpr]] = [[]]
    for tok in tokens:
        if tok == "(":
            stack.append([])
        elif tok == ")":
            if len(stack) == 1:
                raise ValueError("PDDL text has an unmatched ')'")
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(tok)
    if len(stack) != 1:
        raise ValueError("PDDL text has an unclosed '('")
    return stack[0]


def format_sexpr(expr: SExpr) -> str:
    """Write an expression back as PDDL text (one line)."""
    if isinstance(expr, str):
        return expr
    return "(" + " ".join(format_sexpr(e) for e in expr) + ")"


def _param_names(params: list[SExpr]) -> list[str]:
    """Variable names of a typed parameter list (``?a ?b - t ?c`` -> ``[?a, ?b, ?c]``)."""
    names: list[str] = []
    skip = False
    for tok in params:
        if skip:
            skip = False
            continue
        if tok == "-":
            skip = True
        elif isinstance(tok, str) and tok.startswith("?"):
            names.append(tok)
    return names


def _field(node: list[SExpr], key: str) -> int | None:
    for i, tok in enumerate(node):
        if tok == key:
            return i + 1
    return None


def obs_fluent(i: int) -> str:
    """Name of the compiled fluent meaning "observations 1..i are embedded"."""
    return f"obs-{i}"


def obs_match(i: int) -> str:
    """Name of the static predicate holding the grounding of observation ``i``."""
    return f"obs-match-{i}"


def compile_observations(
    domain_text: str,
    problem_text: str,
    observed_actions: Sequence[str],
    negate: bool = False,
) -> tuple[str, str]:
    """Compile an observed action sequence into a planning task (R&G 2010).

    Each observed grounded action ``a_i`` (``1 <= i <= n``) adds to its schema
    the conditional effect ``(when (and obs_{i-1} (obs-match-i ?p ...)) obs_i)``,
    where the static fact ``(obs-match-i v ...)`` holds the observed arguments
    (``obs_0`` is dropped: always true). A plan thus reaches ``obs_n`` iff it
    executes ``a_1, ..., a_n`` in order, other actions allowed in between.

    Args:
        domain_text: The PDDL domain.
        problem_text: The PDDL problem.
        observed_actions: Grounded actions in order, e.g.
            ``["(move-forward c1x1 c2x1 east)", "(turn-right c4x1 east south)"]``.
        negate: Build the complement task: the goal asks ``not obs_n`` (a plan
            that does NOT embed the observations), for ``c(G, not O)``.

    Returns:
        The compiled ``(domain_text, problem_text)``. With no observations the
        inputs come back unchanged (``negate`` then has no satisfiable meaning
        and raises).

    Raises:
        ValueError: If an observed action names no schema of the domain, has the
            wrong number of arguments, or ``negate`` is asked with no observation.
    """
    if not observed_actions:
        if negate:
            raise ValueError("cannot negate an empty observation sequence")
        return domain_text, problem_text
    domain_exprs = parse_sexpr(domain_text)
    problem_exprs = parse_sexpr(problem_text)
    if len(domain_exprs) != 1 or not isinstance(domain_exprs[0], list):
        raise ValueError("domain text must hold exactly one (define ...) expression")
    if len(problem_exprs) != 1 or not isinstance(problem_exprs[0], list):
        raise ValueError("problem text must hold exactly one (define ...) expression")
    domain = domain_exprs[0]
    problem = problem_exprs[0]

    actions: dict[str, list[SExpr]] = {}
    for node in domain:
        if isinstance(node, list) and node and node[0] == ":action":
            actions[str(node[1])] = node
    n = len(observed_actions)
    match_decls: list[SExpr] = []
    match_facts: list[SExpr] = []
    for i, text in enumerate(observed_actions, start=1):
        grounded = parse_sexpr(text)
        if len(grounded) != 1 or not isinstance(grounded[0], list) or not grounded[0]:
            raise ValueError(f"observed action {text!r} is not one '(name arg ...)' expression")
        name, *args = grounded[0]
        if name not in actions:
            raise ValueError(
                f"observed action {text!r} names no action of the domain "
                f"(known: {', '.join(sorted(actions))})"
            )
        schema = actions[str(name)]
        pidx = _field(schema, ":parameters")
        params = _param_names(schema[pidx]) if pidx is not None else []  # type: ignore[arg-type]
        if len(params) != len(args):
            raise ValueError(
                f"observed action {text!r} has {len(args)} arguments, schema {name} "
                f"takes {len(params)}"
            )
        # A static fact names the observed grounding; matching it against the
        # schema's own variables avoids equality with objects, which PDDL only
        # allows for domain constants.
        match = obs_match(i)
        match_decls.append([match, *(schema[pidx] if pidx is not None else [])])
        match_facts.append([match, *args])
        cond: list[SExpr] = ["and"]
        if i > 1:
            cond.append([obs_fluent(i - 1)])
        cond.append([match, *params])
        when: list[SExpr] = ["when", cond, [obs_fluent(i)]]
        eidx = _field(schema, ":effect")
        if eidx is None:
            schema.extend([":effect", ["and", when]])
        else:
            effect = schema[eidx]
            if isinstance(effect, list) and effect and effect[0] == "and":
                effect.append(when)
            else:
                schema[eidx] = ["and", effect, when]

    for node in domain:
        if isinstance(node, list) and node and node[0] == ":requirements":
            for req in (":conditional-effects", ":negative-preconditions"):
                if req not in node:
                    node.append(req)
        if isinstance(node, list) and node and node[0] == ":predicates":
            node.extend([obs_fluent(i)] for i in range(1, n + 1))
            node.extend(match_decls)

    for node in problem:
        if isinstance(node, list) and node and node[0] == ":init":
            node.extend(match_facts)
            break
    else:
        raise ValueError("problem text has no (:init ...)")
    for k, node in enumerate(problem):
        if isinstance(node, list) and node and node[0] == ":goal":
            target: SExpr = ["not", [obs_fluent(n)]] if negate else [obs_fluent(n)]
            goal = node[1]
            if isinstance(goal, list) and goal and goal[0] == "and":
                problem[k] = [":goal", [*goal, target]]
            else:
                problem[k] = [":goal", ["and", goal, target]]
            break
    else:
        raise ValueError("problem text has no (:goal ...)")
    return format_sexpr(domain) + "\n", format_sexpr(problem) + "\n"
