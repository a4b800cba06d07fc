"""How deeply a program may nest, one rule for the check and the run, and the Python stack both
need to walk a program within it; and the loop a `break` or `continue` needs around it, another.

The check and the run recurse over the tree, so each level of nesting (a block inside a block, an
operand inside an operator, an argument inside a call) costs Python frames. Rather than let each
stop wherever Python's recursion limit happens to fall, which depends on the stack they start
from, the tree's depth is measured once after parsing, without recursion, and a program nested
deeper than `MAX_NESTING` is refused before anything of it is checked or run; `headroom()` then
gives the walks the frames a program within the rule needs, whatever stack they are called from.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from . import ast
from .errors import RclRuntimeError

__all__ = ["MAX_NESTING", "headroom", "loop_exits_outside_loops", "too_deep"]

#: Statements and expressions inside one another, counted one level each: `1 + 2 + 3` is two
#: levels of `+` over its numbers, `if` inside `if` two levels, `f(g(x))` two calls over a name.
#: Parentheses, branches, handlers and options add none.
MAX_NESTING = 1000

#: The most Python frames the check or the run spends on one level of nesting (a `try` in a
#: block: the statement, the `try`, its block), and on one procedure call in the run, whose
#: calls nest up to the interpreter's own limit (`MAX_CALL_DEPTH`, 100).
_FRAMES_PER_LEVEL = 4
_FRAMES_PER_CALL = 12
_CALLS = 100
#: The frames around the walks: the command line or the embedding program, a motion's planning.
_FRAMES_AROUND = 500
_NEEDED = MAX_NESTING * _FRAMES_PER_LEVEL + _CALLS * _FRAMES_PER_CALL + _FRAMES_AROUND


def too_deep(tree: ast.Program | ast.Node) -> RclRuntimeError | None:
    """The error for the first statement or expression (in source order) nested deeper than
    `MAX_NESTING` in `tree`, located there; None when the whole tree is within the rule."""
    stack = [(node, 0) for node in reversed(_top(tree))]
    while stack:
        node, outer = stack.pop()
        depth = outer + isinstance(node, (ast.Stmt, ast.Expr))
        if depth > MAX_NESTING:
            return RclRuntimeError(
                f"statements and expressions nested more than {MAX_NESTING} levels deep",
                node.span,
                hint="compute it in steps: a `let` for a part of an expression, a `proc` for an "
                "inner block",
            )
        stack.extend((child, depth) for child in reversed(tuple(ast.children(node))))
    return None


def loop_exits_outside_loops(tree: ast.Program | ast.Node) -> list[RclRuntimeError]:
    """The errors for the `break`s and `continue`s of `tree` (in source order) that no `while` or
    `for` encloses within their own procedure, or within the program outside procedures: a loop
    exit never crosses a procedure's call, so the rule is the text's, and the run refuses such a
    program before any of it runs, as the check does."""
    found = []
    stack = [(node, False, False) for node in reversed(_top(tree))]
    while stack:
        node, in_loop, in_proc = stack.pop()
        if isinstance(node, (ast.Break, ast.Continue)) and not in_loop:
            found.append(_outside_loop(node, in_proc))
        if isinstance(node, ast.Proc):
            in_loop, in_proc = False, True
        elif isinstance(node, (ast.While, ast.For)):
            in_loop = True
        stack.extend((child, in_loop, in_proc) for child in reversed(tuple(ast.children(node))))
    return found


def _outside_loop(node: ast.Break | ast.Continue, in_proc: bool) -> RclRuntimeError:
    word = "break" if isinstance(node, ast.Break) else "continue"
    what = "leaves" if word == "break" else "goes on with"
    if in_proc:
        hint = (
            f"a procedure's `{word}` {what} a loop of its own body, never one around its call; "
            "`return` leaves the procedure"
        )
    else:
        hint = f"`{word}` {what} the innermost `while` or `for` loop; `return` leaves a procedure"
    return RclRuntimeError(f"`{word}` outside a loop", node.span, hint=hint)


def _top(tree) -> tuple:
    return tree.body if isinstance(tree, ast.Program) else (tree,)


_lock = threading.Lock()
_holders = 0
_limit_before = 0
_limit_raised_to: int | None = None


@contextmanager
def headroom() -> Iterator[None]:
    """Python's recursion limit raised, while inside, to leave the frames a program within the
    rule needs above the caller's stack (an embedding program may call from deep inside its own
    code); the limit the program had is restored when the last of the threads inside leaves,
    unless the host set a limit of its own meanwhile (from a callback), which then stands."""
    global _holders, _limit_before, _limit_raised_to
    needed = _stack_depth() + _NEEDED
    with _lock:
        if _holders == 0:
            _limit_before = sys.getrecursionlimit()
        _holders += 1
        if sys.getrecursionlimit() < needed:
            sys.setrecursionlimit(needed)
            _limit_raised_to = needed
    try:
        yield
    finally:
        with _lock:
            _holders -= 1
            if _holders == 0:
                if sys.getrecursionlimit() == _limit_raised_to:
                    sys.setrecursionlimit(_limit_before)
                _limit_raised_to = None


def _stack_depth() -> int:
    frame, depth = sys._getframe(), 0
    while frame is not None:
        frame, depth = frame.f_back, depth + 1
    return depth
