"""The static pass over procedure calls: a body followed for one call whose arguments are known
before running, or checked for any arguments of their types, and the settings it leaves."""

from __future__ import annotations

from . import ast
from .check_motion import Context, settings_key
from .check_passes import GOALS_FOLLOWED
from .check_types import Sym, call_note
from .host import Settings
from .library import ANY, NOTHING, Ty
from .runtime import UNKNOWN

__all__ = ["RECURSION_FOLLOWED", "ProcCalls"]

#: How many calls deep the check follows a procedure that calls itself with known arguments
#: (each call is one of the `PASSES_IN_ALL`); deeper, it checks it for any arguments.
RECURSION_FOLLOWED = 3


class ProcCalls:
    """Checks procedures' bodies at their calls for the checker (its `block` checks their
    statements), holding the procedures called, those being checked or followed, and the
    settings at each `return` met."""

    def __init__(self, checker) -> None:
        self.checker = checker
        self.reporter = checker.reporter
        self.motions = checker.motions
        self.checking: set[str] = set()
        self.called: set[str] = set()
        self.calls_followed: list[str] = []  # the procedures being followed, outermost first
        # for each procedure body being checked, the settings at each `return` met in it
        self.returned: list[list[Settings]] = []

    def call_proc(self, node: ast.Proc, args: list[Ty], values: list | None, env, call_span) -> Ty:
        """A procedure call with the arguments' types, and their `values` when all are known
        before running (else None): then the call is followed, while the budget lasts."""
        self.called.add(node.name)
        if (
            values is not None
            and self.checker.budget > 0
            and self.motions.goals_followed < GOALS_FOLLOWED
            and self.calls_followed.count(node.name) < RECURSION_FOLLOWED
        ):
            return self.follow_call(node, args, values, env, call_span)
        return self.check_proc(node, args, env, call_span)

    def follow_call(self, node: ast.Proc, args: list[Ty], values: list, env, call_span) -> Ty:
        """Check a procedure's body for one call, its parameters bound to the arguments' known
        `values`, at the call's place in the run's order: from the arm's place and the settings
        the statements before it left, and certain to run where the call is, unless a `return`
        before its end may leave it. After the call, the arm, the settings and the names are as
        a body followed to its end leaves them; else the names it assigns and the arm's place
        are not known, and the settings it makes may or may not be in force."""
        self.checker.budget -= 1
        outer, settings = self.checker.ctx, self.motions.settings
        certain = outer.certain and _returns_at_end_only(node.body)
        ctx = Context(certain, outer.caught, True, [], outer.calibrated, followed=True)
        self.calls_followed.append(node.name)
        try:
            ends, returned = self.body(node, args, values, env, ctx, call_span)
        finally:
            self.calls_followed.pop()
        if _returns_at_end_only(node.body) and (ends or _ends_by_return(node.body)):
            outer.calibrated = outer.calibrated or (certain and ctx.calibrated)
        else:
            self.motions.forget(node.body)
        self.settings_after_call(settings, [self.motions.settings] if ends else [], returned, node)
        return _returned(ctx.returns)

    def check_proc(self, node: ast.Proc, args: list[Ty], env, call_span) -> Ty:
        """Check a procedure's body for any arguments of the types `args`: its statements may
        or may not run, and none of its names' values is known."""
        key = node.name
        if key in self.checking:
            return ANY
        self.checking.add(key)
        ctx = Context(False, frozenset(), True, [])
        saved_settings = self.motions.settings
        try:
            ends, returned = self.body(node, args, None, env, ctx, call_span)
        finally:
            self.checking.discard(key)
            self.motions.previous = None
            left, self.motions.settings = self.motions.settings, saved_settings
        if call_span is not None:
            self.settings_after_call(saved_settings, [left] if ends else [], returned, node)
        return _returned(ctx.returns)

    def body(self, node: ast.Proc, args: list[Ty], values, env, ctx: Context, call_span):
        """Check a procedure's body in a scope of its own, its parameters of the types `args`,
        bound to the arguments' known `values` for a call followed (None: not known); whether
        its end is reached, and the settings at each `return` met."""
        followed = values is not None
        local = {p: Sym("param", t, node.span) for p, t in zip(node.params, args, strict=True)}
        bound = values if followed else [UNKNOWN] * len(args)
        tracked, scope = self.checker.tracked, self.motions.enter(node.params, bound, node.span)
        self.checker.tracked = local if followed else None
        self.returned.append([])
        try:
            with self.reporter.within(call_note(node.name, call_span), followed=followed):
                ends = self.checker.block(node.body, [local, *env[-2:]], ctx)
        finally:
            self.checker.tracked = tracked
            self.motions.leave(scope)
            returned = self.returned.pop()
        return ends, returned

    def settings_after_call(self, before: Settings, end: list, returned: list, node) -> None:
        """The sticky settings are the program's: what a procedure's body sets stays in force
        after the call, as the ways out of it leave it (its `end` when reached, each `return`);
        a setting they disagree on may or may not be in force."""
        ways = [*end, *returned] or [before]
        if all(settings_key(w) == settings_key(ways[0]) for w in ways[1:]):
            self.motions.settings = ways[0]
        else:
            self.motions.settle(before, ways, "proc", node.span)


def _returned(returns: list[Ty]) -> Ty:
    """The type a procedure's call gives, from those of its `return`s: `nothing` for one that
    returns no value, as the run names it."""
    if all(t == NOTHING for t in returns):
        return NOTHING
    kinds = {t for t in returns if t.kind != "any"}
    return kinds.pop() if len(kinds) == 1 else ANY


def _own_returns(body) -> list[ast.Return]:
    """The `return`s of a procedure's body: not those of procedures declared in it."""
    found, stack = [], list(body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Return):
            found.append(node)
        elif not isinstance(node, ast.Proc):
            stack.extend(ast.children(node))
    return found


def _ends_by_return(body) -> bool:
    return bool(body) and isinstance(body[-1], ast.Return)


def _returns_at_end_only(body) -> bool:
    """Whether a procedure's body runs to its end, or to a `return` that is its last statement,
    whenever it starts: no other `return` may leave it before."""
    returns = _own_returns(body)
    return not returns or (len(returns) == 1 and returns[0] is body[-1])
