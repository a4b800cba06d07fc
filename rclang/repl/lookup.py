"""What the REPL reads from a session beyond running statements: the value of a name, the flange
pose a goal means, the last motion's result, and the value of an expression typed on its own.

A line that is one expression (`T6.p`, `distance(A, B)`, `r.reason`) is evaluated and its value
shown, as in any REPL; everything else runs as statements, waiting for its motions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.transforms import inv
from ..lang import ast
from ..lang.errors import RclTypeError
from ..lang.host import MotionResult
from ..lang.parser import Parsed, parse_text
from ..lang.values import Pose, type_name
from .describe import value_text
from .protocol import ReplSession

__all__ = ["Ran", "evaluate_name", "goal_t6", "last_result", "name_values", "run_input", "value_of"]


@dataclass(frozen=True, eq=False)
class Ran:
    """What one input did: the motions it ran, in order (the most recent the session keeps, when
    it ran more: `earlier` is how many before them are no longer kept), and the text of its value
    (empty when it was statements, or an expression without a value)."""

    results: tuple[MotionResult, ...]
    shown: str
    earlier: int = 0


def value_of(session: ReplSession, name: str) -> object:
    """The value bound to `name` in the session's scope (None when nothing is bound)."""
    binding = session.interpreter.globals.lookup(name)
    return None if binding is None else binding.value


def name_values(session: ReplSession) -> dict[str, object]:
    """Every name a statement can use, with its value (None for the reserved names)."""
    return {name: value_of(session, name) for name in session.names()}


def evaluate_name(session: ReplSession, name: str) -> object:
    """What `name` means as an expression now (a position equation: its solved T6)."""
    return session.evaluate(name, filename="<repl>")


def goal_t6(session: ReplSession, name: str) -> np.ndarray:
    """The flange pose (4, 4) that `move NAME` aims for now: a position equation solved for T6, or
    a pose reached with the current tool."""
    binding = session.interpreter.globals.lookup(name)
    value = evaluate_name(session, name)
    if not isinstance(value, Pose):
        raise RclTypeError(f"`{name}` is {type_name(value)}, not a goal")
    if name == "T6" or (binding is not None and binding.kind == "pos"):
        return value.m
    return value.m @ inv(session.interpreter.settings.tool)


def last_result(session: ReplSession) -> MotionResult | None:
    results = session.motion_results()
    return results[-1] if len(results) else None


def run_input(session: ReplSession, text: str, filename: str, parsed: Parsed | None = None) -> Ran:
    """Check one input as `rclang run` checks a program, from what the session knows (its names,
    its sticky settings, where the arm is), then run it, waiting for its motions. `parsed` is
    the parse of `text` made already (when its completeness was asked), else it is parsed here.
    Raises the located `RclError`: `CheckFailed` when the check refused it and nothing ran."""
    before = session.motion_count()
    parsed = parse_text(text, filename) if parsed is None else parsed
    if not parsed.ok:
        raise parsed.error
    program = parsed.program
    shown = ""
    if len(program.body) == 1 and isinstance(program.body[0], ast.ExprStmt):
        value = session.evaluate(program, check=True)
        session.wait()
        shown = "" if value is None else value_text(value)
    else:
        session.execute(program, wait=True, check=True)
    ran = session.motion_count() - before
    results = tuple(session.motion_results_since(before))
    return Ran(results, shown, earlier=ran - len(results))
