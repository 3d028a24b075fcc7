r"""The Ramirez & Geffner observation compilation on a translated SAS+ task.

:func:`gdgr_bench.domains.minigrid_pddl.compile_observations` compiles the
observations into the PDDL text, so every compiled task goes through Fast
Downward's translator again: grounding a 9x9 MiniGrid task takes 0.1-0.3 s of
Python per call, where the search itself takes about 0.03 s. The compilation
adds nothing the translator needs to see, though: one fluent ``obs_i`` per
observed action and, on that one grounded action, the conditional effect
``obs_{i-1} -> obs_i``. :func:`compile_observations_sas` therefore adds those
to the SAS+ task the translator made *once* for the goal
(:func:`gdgr_bench.baselines.planner.translate`):

* one binary variable per observation (value 0 = ``NegatedAtom obs-i()``, the
  initial value; 1 = ``Atom obs-i()``);
* on the operator named by observation ``i``, the effect ``obs_i := 1`` under
  the effect condition ``obs_{i-1} = 1`` (none for ``i = 1``);
* the goal ``obs_n = 1`` (``c(G, O)``) or ``obs_n = 0`` (``c(G, \bar O)``)
  beside the task's own.

The task is the same as the PDDL compilation's, so Fast Downward returns the
same optimal costs (a test checks both routes on many observation sequences).
When an observed action is no operator of the translated task -- a ``bump``,
whose empty effect the translator drops, or an action it found unreachable --
there is nothing to attach the effect to and the function returns ``None``:
the caller then compiles the PDDL text instead.

The SAS+ file format is Fast Downward's (version 3):
https://www.fast-downward.org/TranslatorOutputFormat
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["SASTask", "compile_observations_sas", "operator_name"]


def operator_name(grounded_action: str) -> str:
    """The SAS+ operator name of a grounded PDDL action: ``(a x y)`` -> ``a x y``.

    Lower case, with single spaces; the parentheses are optional, as in a
    SAS+ file's operator names.

    Raises:
        ValueError: If it is not one action, ``(name arg ...)``: an empty
            one, unbalanced parentheses or nested ones.
    """
    text = grounded_action.strip()
    inner = text[1:-1] if text.startswith("(") and text.endswith(")") else text
    words = inner.lower().split()
    if not words or "(" in inner or ")" in inner:
        raise ValueError(
            f"{grounded_action!r} is not a grounded PDDL action, '(name arg ...)' with "
            "one pair of parentheses"
        )
    return " ".join(words)


@dataclass
class _Operator:
    name: str
    prevail: list[str]
    effects: list[str]
    cost: str


@dataclass
class SASTask:
    """A SAS+ task split into the parts the compilation changes.

    Attributes:
        head: The version and metric sections, verbatim.
        variables: Each variable's ``begin_variable`` .. ``end_variable`` lines.
        mutexes: Each mutex group's lines.
        init: The initial value of each variable.
        goal: ``(variable, value)`` pairs.
        operators: The operators in file order.
        tail: The axiom section, verbatim.
    """

    head: list[str]
    variables: list[list[str]]
    mutexes: list[list[str]]
    init: list[str]
    goal: list[tuple[int, int]]
    operators: list[_Operator]
    tail: list[str]

    @classmethod
    def parse(cls, text: str) -> SASTask:
        """Read Fast Downward's translator output.

        Raises:
            ValueError: If the text is not a SAS+ task of format version 3.
        """
        lines = text.splitlines()
        pos = 0

        def take(expected: str | None = None) -> str:
            nonlocal pos
            if pos >= len(lines):
                raise ValueError(f"SAS+ task ends early (expected {expected or 'a line'})")
            line = lines[pos]
            pos += 1
            if expected is not None and line != expected:
                raise ValueError(f"SAS+ task line {pos}: expected {expected!r}, got {line!r}")
            return line

        def block(begin: str, end: str) -> list[str]:
            out = [take(begin)]
            while out[-1] != end:
                if pos >= len(lines):
                    raise ValueError(f"SAS+ task ends inside {begin} (no {end})")
                out.append(take())
            return out

        head = block("begin_version", "end_version")
        if head[1] != "3":
            raise ValueError(f"SAS+ format version {head[1]!r} is not 3")
        head += block("begin_metric", "end_metric")
        variables = [block("begin_variable", "end_variable") for _ in range(int(take()))]
        mutexes = [block("begin_mutex_group", "end_mutex_group") for _ in range(int(take()))]
        state = block("begin_state", "end_state")[1:-1]
        goal_lines = block("begin_goal", "end_goal")[2:-1]
        goal = [(int(v), int(x)) for v, x in (line.split() for line in goal_lines)]
        operators = []
        for _ in range(int(take())):
            take("begin_operator")
            name = take()
            prevail = [take() for _ in range(int(take()))]
            effects = [take() for _ in range(int(take()))]
            cost = take()
            take("end_operator")
            operators.append(_Operator(name, prevail, effects, cost))
        return cls(head, variables, mutexes, state, goal, operators, lines[pos:])

    def format(self) -> str:
        """The task as Fast Downward's search reads it."""
        out = list(self.head)
        out.append(str(len(self.variables)))
        for variable in self.variables:
            out += variable
        out.append(str(len(self.mutexes)))
        for mutex in self.mutexes:
            out += mutex
        out += ["begin_state", *self.init, "end_state"]
        out += ["begin_goal", str(len(self.goal)), *(f"{v} {x}" for v, x in self.goal), "end_goal"]
        out.append(str(len(self.operators)))
        for op in self.operators:
            out += ["begin_operator", op.name, str(len(op.prevail)), *op.prevail]
            out += [str(len(op.effects)), *op.effects, op.cost, "end_operator"]
        out += self.tail
        return "\n".join(out) + "\n"


def compile_observations_sas(
    sas_text: str, observed_actions: Sequence[str], negate: bool = False
) -> str | None:
    """Compile observed grounded actions into a translated SAS+ task (R&G 2010).

    Args:
        sas_text: The goal's task as Fast Downward's translator wrote it.
        observed_actions: Grounded PDDL actions in order, at least one.
        negate: Ask ``not obs_n`` (a plan that does not embed the observations).

    Returns:
        The compiled task's text, or ``None`` when an observed action is no
        operator of the task (compile the PDDL instead; see the module docstring).

    Raises:
        ValueError: If there is no observation, or ``sas_text`` is not a task.
    """
    if not observed_actions:
        raise ValueError("compile_observations_sas needs at least one observed action")
    task = SASTask.parse(sas_text)
    by_name: dict[str, list[_Operator]] = {}
    for op in task.operators:
        by_name.setdefault(op.name, []).append(op)
    names = [operator_name(a) for a in observed_actions]
    if any(name not in by_name for name in names):
        return None
    first = len(task.variables)
    for i in range(1, len(names) + 1):
        task.variables.append(
            [
                "begin_variable",
                f"var{first + i - 1}",
                "-1",
                "2",
                f"NegatedAtom obs-{i}()",
                f"Atom obs-{i}()",
                "end_variable",
            ]
        )
        task.init.append("0")
    for i, name in enumerate(names):
        var = first + i
        # "<conditions> <var> <pre> <post>": pre -1 is any value; obs_1 has no condition.
        condition = "0" if i == 0 else f"1 {var - 1} 1"
        for op in by_name[name]:
            op.effects.append(f"{condition} {var} -1 1")
    task.goal.append((first + len(names) - 1, 0 if negate else 1))
    return task.format()
