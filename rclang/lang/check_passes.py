"""The static pass over a `for` loop whose passes are known before running: each pass checked
as the run takes it, and the body's check for any pass that may run any number of times."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from . import ast
from .check_motion import Context, settings_key
from .check_types import Sym, merge_types, restore_types, types_of
from .errors import LoopPass
from .interpreter import count_pass, walk_pass
from .library import Ty
from .motions import LOOP_NAME_HINT, change_problem
from .runtime import UNKNOWN
from .scope import ASSIGNABLE
from .values import is_whole

__all__ = ["GOALS_FOLLOWED", "PASSES_FOLLOWED", "PASSES_IN_ALL", "LoopPasses", "has_own_exit"]

#: The passes of one loop the check follows, of all loops of a program, and the goals it hands
#: the motion hook on them: beyond them, the first passes and the last. They bound the check's
#: time: a pass costs about as much as a program of its body (0.2 ms without motions), a goal
#: about 3 ms (a straight line planned at every servo sample).
PASSES_FOLLOWED = 100
PASSES_IN_ALL = 1000
GOALS_FOLLOWED = 100


class LoopPasses:
    """Checks loops' bodies for the checker (its `block` checks each pass's statements), pass by
    pass where the passes are known, holding which loops' passes are being followed."""

    def __init__(self, checker) -> None:
        self.checker = checker
        self.reporter = checker.reporter
        self.report = checker.reporter.report
        self.types = checker.types
        self.motions = checker.motions
        self.passes_followed = 0  # the loops whose passes are being followed
        self.blocks_left = False  # a followed pass took an `if` into one block, not the others

    def in_a_pass(self, ctx: Context) -> bool:
        """Whether the statement is on a loop's pass being followed, outside a procedure's body:
        what the pass does not reach, the body's check for any pass checks (a body is checked
        for its call alone, one followed too: every block of a body is checked in a
        procedure's context)."""
        return self.passes_followed > 0 and not ctx.in_proc

    def taken_branch(self, branches, orelse, env, ctx: Context) -> list | None:
        """On a loop's pass being followed, the block of an `if` that pass runs when its
        conditions, up to the one that holds, are known there (None when one is not): the pass
        then meets the settings and names that block leaves, not another's."""
        if not self.in_a_pass(ctx):
            return None
        for branch in branches:
            self.types.condition(branch.cond, env)
            holds = self.types.known_here(branch.cond)
            if not isinstance(holds, bool):
                return None
            if holds:
                taken = branch.body
                break
        else:
            taken = orelse
        blocks = [*(b.body for b in branches), orelse]
        self.blocks_left = self.blocks_left or any(b and b is not taken for b in blocks)
        return taken

    def loop(self, var: str, ty: Ty, body, env, ctx: Context, s: ast.For) -> None:
        """A `for` loop's body, its name of type `ty` from the first pass, which may run any
        number of times."""
        here = env[0].get(var)
        if here is not None and here.kind not in ASSIGNABLE:
            problem = change_problem(var, here.kind, "a `for` loop's name")
            self.report("error", problem, s.name_span, LOOP_NAME_HINT, "RuntimeError")
        elif not self.checker.refuses(env, var, s.name_span):
            env[0][var] = Sym("loop", ty, s.span)
        passes = self.known_passes(s)
        followed, after = {}, None
        if passes is not None:
            followed, after, enough = self.follow(s, passes, env, ctx)
            if enough:
                return  # every pass was checked as the run takes them, and found nothing
        self.motions.bind(var, "loop", UNKNOWN, s.span)
        self.loop_body(body, env, ctx, "for", s.span)
        self.reporter.merge(followed)
        if after is not None:  # what the run knows after the loop, as its passes leave it
            self.motions.restore(after)

    def known_passes(self, s: ast.For) -> tuple[int, Callable[[int], tuple], object] | None:
        """How many passes a `for` makes and, for the `k`th (from 0), the note naming it and the
        value its name takes, when both are known before running (None when not); with the value
        the run gives the name before the first pass, which it keeps when there is none: the
        first number of a count, the first item of a walk (`nothing` for no item)."""
        known = self.types.known_here
        if s.stop is None:
            items = known(s.start)
            if not isinstance(items, (list, tuple)):
                return None
            items = tuple(items)
            start = items[0] if items else None
            return len(items), lambda k: (walk_pass(s.var, k, items), items[k]), start
        first, last = known(s.start), known(s.stop)
        if not all(_is_count(v) for v in (first, last)):
            return None
        first, last = int(first), int(last)
        count = max(0, last - first + 1)
        return count, lambda k: (count_pass(s.var, first + k), first + k), first

    def follow(self, s: ast.For, passes, env, ctx: Context) -> tuple[dict, tuple | None, bool]:
        """Check a `for` loop's body once for each pass it makes, its name bound to that pass's
        value, in the order the run takes them, while the run surely goes on with the next one;
        a body that may leave by a `break` or `continue` of its own makes what the passes find
        warnings. Beyond `PASSES_FOLLOWED` passes (or `GOALS_FOLLOWED` goals), the first ones
        and the last one, from what the body assigns not known; none beyond `PASSES_IN_ALL`.
        What it finds is reported apart, and all it changes undone, for the body's usual check
        after it; returned with the motions' state the passes leave when each was followed to
        its end (else None). When each was, none found anything and none took an `if` into one
        of its blocks alone (leaving the others to it), the usual check would find nothing
        either, and is not needed: the names stay as the last pass left them, as the run leaves
        them (checking the body twice at each level of nested loops would double the work at
        each)."""
        count, nth, start = passes
        last = count - 1
        types, names, motions = types_of(env), dict(env[0]), self.motions.saved()
        self.motions.bind(s.var, "loop", start, s.span)
        inner = replace(ctx.loop_body(), certain=ctx.certain and not has_own_exit(s.body, _EXITS))
        k, done, steady, skipped = 0, -1, True, False
        self.passes_followed += 1
        outer_left, self.blocks_left = self.blocks_left, False
        with self.reporter.apart() as followed:
            while k <= last and self.checker.budget > 0:
                spent = self.motions.goals_followed >= GOALS_FOLLOWED
                if k < last and (k >= PASSES_FOLLOWED - 1 or spent):
                    k, skipped = last, True  # the passes between are left to the run
                if k != done + 1:
                    if not steady:  # the last pass would start from settings not known
                        break
                    self.motions.forget(s.body)
                elif k:  # a motion queued before reads a `var` as it is when the arm gets there
                    self.motions.forget(s.body, "var")
                self.checker.budget -= 1
                before = settings_key(self.motions.settings)
                note, value = nth(k)
                self.motions.bind(s.var, "loop", value, s.span)
                with self.reporter.within(str(LoopPass("for", s.span, note)), followed=True):
                    ends = self.checker.block(s.body, env, inner)
                if not ends:  # every way through it leaves the loop: no pass follows
                    break
                done, steady, k = k, settings_key(self.motions.settings) == before, k + 1
        self.passes_followed -= 1
        left, self.blocks_left = self.blocks_left, outer_left or self.blocks_left
        complete = inner.certain and done == last and not skipped
        after = self.motions.saved() if complete else None
        # a loop that makes no pass is checked as usual
        if complete and count and not followed and not left:
            return followed, after, True
        restore_types(types)
        env[0].clear()
        env[0].update(names)
        self.motions.restore(motions)
        return followed, after, False

    def loop_body(self, body, env, ctx: Context, keyword: str, span) -> None:
        """A loop's body, which may run any number of times: after the loop, a name has the type
        it had before, or at the body's end, or at any `break` or `continue`; a setting the body
        changes may or may not be in force."""
        before, settings = types_of(env), self.motions.settings
        inner = ctx.loop_body()
        ends = self.checker.block(body, env, inner)
        merge_types(before, [before, *([types_of(env)] if ends else []), *inner.exits])
        after = [self.motions.settings] if ends else []
        self.motions.settle(settings, [settings, *after], keyword, span)
        self.motions.previous = None


def _is_count(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and is_whole(v)


#: The statements that leave a loop's pass before the body's end.
_EXITS = (ast.Break, ast.Continue)


def has_own_exit(body, kinds=ast.Break) -> bool:
    """Whether a loop whose body is `body` has a `break` (or another of `kinds`) of its own: one
    that no loop or procedure inside the body encloses."""
    stack = list(body)
    while stack:
        node = stack.pop()
        if isinstance(node, kinds):
            return True
        if not isinstance(node, (ast.While, ast.For, ast.Proc)):
            stack.extend(ast.children(node))
    return False
