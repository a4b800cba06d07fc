"""The static pass over a `try`: the error kinds its handlers name, the names and settings after
it, and the motions it queues that may fail after it is left, where it does not catch them."""

from __future__ import annotations

from collections.abc import Callable

from . import ast
from .check_motion import Context, settings_key
from .check_types import Sym, lookup, merge_types, restore_types, types_of
from .errors import CATCHABLE_KINDS, PLAIN_KINDS, UnknownName
from .library import Builtin, Ty
from .runtime import UNKNOWN

__all__ = ["ERROR", "TryChecks"]

ERROR = Ty("error")
_UNCATCHABLE = {"StepLimit", "Cancelled", "SyntaxError"}
#: The failures a motion meets when it is planned, which the host's hook foresees for a goal and
#: a start the check knows (not those that come as the arm runs, nor `pmove`'s, which depend on
#: a calibration the program may make).
FORESEEN_KINDS = frozenset({"Unreachable", "JointLimit", "Singular", "ConfigUnavailable"})


class TryChecks:
    """Checks `try` statements for the checker (its `block` checks their bodies and handlers)."""

    def __init__(self, checker) -> None:
        self.checker = checker
        self.report = checker.reporter.report
        self.kinds_seen = checker.reporter.kinds_seen
        self.motions = checker.motions

    def try_(self, body, handlers, env, ctx: Context, span) -> bool:
        caught = set(ctx.caught)
        for h in handlers:
            for kind in h.kinds:
                if kind in _UNCATCHABLE:
                    self.report("error", f"`{kind}` cannot be caught", h.span)
                elif kind not in CATCHABLE_KINDS:
                    e = UnknownName(kind, CATCHABLE_KINDS, h.span, what="error kind")
                    hint = e.hint or "kinds: " + ", ".join(sorted(CATCHABLE_KINDS))
                    self.report("error", e.message, h.span, hint, "NameError")
            caught.update(h.kinds or CATCHABLE_KINDS)
        if "MotionError" in caught or "Error" in caught:
            caught.update(CATCHABLE_KINDS)
        self._unwaited(body, handlers, env)
        before, settings = types_of(env), self.motions.settings
        unforeseen, seen = self.motions.unforeseen, dict(self.kinds_seen)
        ends = self.checker.block(body, env, ctx.inner(frozenset(caught)))
        # The body's motions all checked, none found failing as a handler's kinds: no handler
        # runs here, so what its motions would meet is none of the run's (their names and types
        # are still checked).
        unreached = (
            caught <= FORESEEN_KINDS
            and self.motions.unforeseen == unforeseen
            and all(self.kinds_seen.get(k, 0) == seen.get(k, 0) for k in caught)
        )
        outcomes = [types_of(env)] if ends else []
        settled = [self.motions.settings] if ends else []
        # A handler starts wherever the body failed: before or after any of its assignments
        # and settings.
        merge_types(before, [before, types_of(env)])
        start = types_of(env)
        self.motions.settle(settings, [settings, self.motions.settings], "try", span)
        begin, where = self.motions.settings, ("try", span)
        for h in handlers:
            restore_types(start)
            self.motions.settings = begin
            if h.name is not None:
                env[0][h.name] = Sym("let", _error_ty(h.kinds), h.span)
                self.motions.bind(h.name, "let", UNKNOWN, h.span)
            self.motions.unreached += unreached
            try:
                if self.checker.block(h.body, env, ctx.inner()):
                    outcomes.append(types_of(env))
                    settled.append(self.motions.settings)
            finally:
                self.motions.unreached -= unreached
            if where[0] == "try" and settings_key(self.motions.settings) != settings_key(begin):
                where = ("except", h.span)  # a handler's setting, in force only if it runs
        merge_types(before, outcomes or [start])
        self.motions.settle(settings, settled or [begin], *where)
        self.motions.previous = None
        return bool(outcomes)

    def _unwaited(self, body, handlers, env) -> None:
        """A `try` that names a failure of a running motion (`Collision`, `GuardNotTriggered`)
        but ends before its last motion runs: the motion queued and returned, so its failure
        comes at the program's next wait, after the `try`, which does not catch it."""
        named = {k for h in handlers for k in h.kinds} & set(_RUNNING_FAILURES)
        if not named:
            return
        kinds = " or ".join(f"`{k}`" for k in sorted(named))
        for motion, leaving in _unwaited_motions(body, lambda call: _may_wait(call, env)):
            if named == {"GuardNotTriggered"} and not motion.guard:
                continue
            partial = _partial_wait_after(body, motion, leaving)
            if leaving is None:
                after, where = "after this `try`", "inside the `try`"
                wait = "`waitfor completed` before `except`"
            else:
                word = _EXIT_WORDS[type(leaving)]
                after = f"after the `{word}` at line {leaving.span.shown_line} leaves this `try`"
                where, wait = f"before the `{word}`", "`waitfor completed`"
            if partial is None:
                self.report("warning", f"`{motion.verb}` queues and returns at once: a failure "
                            f"as it runs comes at the next wait, {after}, so its `except` {kinds} "
                            "does not catch it", motion.span, f"wait for it {where}: {wait}")  # fmt: skip
                continue
            self.report("warning", f"`{motion.verb}` queues and returns at once, and "
                        f"`{partial.span.text()}` may end before it does: a failure as it runs "
                        f"after that comes at the next wait, {after}, so its `except` {kinds} "
                        "does not catch it", motion.span,
                        f"wait for it to end {where}: {wait} (a wait for part of a motion or for "
                        "a time does not)")  # fmt: skip


def _error_ty(kinds) -> Ty:
    """What `except KINDS as e` binds: an error whose fields are known when every kind it names
    carries no motion details (a bare `except`, `Error` and the motion kinds may)."""
    if kinds and set(kinds) <= PLAIN_KINDS:
        return Ty("error", kinds=tuple(kinds))
    return ERROR


#: The failures of a motion that come while the arm runs it, not when it is queued.
_RUNNING_FAILURES = ("Collision", "GuardNotTriggered")
#: Statements that let the arm run the queued motions to their end before the program goes on.
_WAITS = (ast.WaitCompleted, ast.Measure, ast.Update, ast.Calibrate)
#: Waits that may end while a motion still runs: for part of it, for a time.
_PARTIAL_WAITS = (ast.WaitMotion, ast.WaitTime)
#: The statements that leave a block before its end.
_EXIT_WORDS = {ast.Break: "break", ast.Continue: "continue", ast.Return: "return"}


def _unwaited_motions(body, may_wait: Callable[[ast.Call], bool]) -> list[tuple]:
    """The motions in `body` that nothing waits for before the `try` is left, each as (motion,
    the `break`, `continue` or `return` that leaves the `try` with it still queued, or None for
    the body's end): for each way out, the last motion before it (in source order) after which
    comes no wait statement, no call that `may_wait` and no reading of a motion's result (`last`
    or a name bound to one there). A `while` whose condition waits waits after each pass of its
    body, for the motions in it and before it, unless a `break` leaves it; a `break` or
    `continue` of a loop inside the body skips the waits in the rest of the loop's body."""
    results = {"last"} | {
        node.name
        for node in ast.walk(body)
        if isinstance(node, (ast.Let, ast.Assign)) and isinstance(node.value, ast.Motion)
    }

    def waits(node) -> bool:
        if isinstance(node, ast.Call):
            return may_wait(node)
        return isinstance(node, _WAITS) or (isinstance(node, ast.Name) and node.id in results)

    def cond_waits(loop) -> bool:
        return isinstance(loop, ast.While) and any(waits(n) for n in ast.walk(loop.cond))

    pending = None
    left = []
    # The loops and procedures around the node walked, innermost last, each with the motion a
    # `break` or `continue` of that loop leaves unwaited for (None: none).
    around: list[list] = []
    stack = [(node, False) for node in reversed(body)]
    while stack:
        node, leaving = stack.pop()
        if leaving:
            loop, skipped = around.pop()
            if cond_waits(loop):
                pending = skipped
            elif not isinstance(loop, ast.Proc):
                pending = pending or skipped
            continue
        inner = around[-1][0] if around else None
        if isinstance(node, ast.Motion):
            pending = node
        elif waits(node):
            pending = None
        elif isinstance(node, (ast.Break, ast.Continue)) and inner is not None:
            # to the loop's end, or (a `continue`) to a condition that waits
            waited = isinstance(node, ast.Continue) and cond_waits(inner)
            if not isinstance(inner, ast.Proc) and not waited and pending is not None:
                around[-1][1] = pending
        elif isinstance(node, tuple(_EXIT_WORDS)):
            in_proc = any(isinstance(a[0], ast.Proc) for a in around)
            if pending is not None and not in_proc:
                left.append((pending, node))
        if isinstance(node, (ast.While, ast.For, ast.Proc)):
            around.append([node, None])
            stack.append((node, True))
        stack.extend((child, False) for child in reversed(tuple(ast.children(node))))
    return left + ([(pending, None)] if pending is not None else [])


def _partial_wait_after(body, motion: ast.Motion, until: ast.Stmt | None) -> ast.Stmt | None:
    """The first wait in `body` after `motion` (and before `until`, when given) that may end
    before the motion does."""
    after = False
    for node in ast.walk(body):
        if node is motion:
            after = True
        elif node is until:
            return None
        elif after and isinstance(node, _PARTIAL_WAITS):
            return node
    return None


def _may_wait(call: ast.Call, env) -> bool:
    """Whether `call` may wait for the arm: a reading (`now()`), or a procedure or func term,
    whose body may wait; not a builtin that reads nothing of the arm."""
    sym = lookup(env, call.func.id) if isinstance(call.func, ast.Name) else None
    fn = None if sym is None else sym.node
    return not isinstance(fn, Builtin) or fn.reading
