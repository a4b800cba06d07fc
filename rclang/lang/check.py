"""The static pass: names, units and arity before a program runs, and goals known in advance
handed to the host's motion hook.

Types flow through expressions (`Ty`, in `check_types`); a dimension mismatch among literals,
constants and expressions over them is a `UnitError` here, naming both units. Each `proc` body is
checked at its call sites with the arguments' types (and once with unknown ones if it is never
called). Values that are knowable before running (constants, the host's predeclared names,
builders over them) are evaluated, so that a motion to a known goal can be checked by the host's
`MotionCheck` (in `check_motion`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from ..kinematics import RobotModel
from . import ast
from .check_motion import Context, KnownMotions, settings_key
from .check_types import ExprTypes, Reporter, Sym, call_note, lookup
from .errors import (
    CATCHABLE_KINDS,
    PLAIN_KINDS,
    SEQUENCES,
    LoopPass,
    UnknownName,
    walk_problem,
)
from .host import MotionCheck, Settings
from .interpreter import count_pass, walk_pass
from .library import ANY, BUILTINS, NOTHING, NUMBER, POSE, Builtin, Ty, ty_of
from .motions import LOOP_NAME_HINT, change_problem, update_hint
from .nesting import headroom, loop_exits_outside_loops, too_deep
from .parser import option_statement
from .runtime import UNKNOWN, Closure, ErrorValue, PosValue
from .scope import ASSIGNABLE, RESERVED, Binding
from .source import Diagnostic
from .values import LENGTH, is_whole

__all__ = ["CheckResult", "Earlier", "check"]

ERROR = Ty("error")
#: The passes of one loop the check follows, of all loops of a program, and the goals it hands
#: the motion hook on them: beyond them, the first passes and the last. They bound the check's
#: time: a pass costs about as much as a program of its body (0.2 ms without motions), a goal
#: about 3 ms (a straight line planned at every servo sample).
PASSES_FOLLOWED = 100
PASSES_IN_ALL = 1000
GOALS_FOLLOWED = 100
#: How many calls deep the check follows a procedure that calls itself with known arguments
#: (each call is one of the `PASSES_IN_ALL`); deeper, it checks it for any arguments.
RECURSION_FOLLOWED = 3
_UNCATCHABLE = {"StepLimit", "Cancelled", "SyntaxError"}


@dataclass(frozen=True)
class CheckResult:
    """The checker's findings, in source order. `ok`: no errors (warnings allowed).
    `unused_linear_speed`: the sticky `speed` of mm/s alone that no straight line had used by the
    program's end (None: none), which a program run after it in the same session starts from."""

    diagnostics: tuple[Diagnostic, ...]
    unused_linear_speed: ast.Option | None = field(default=None, compare=False, repr=False)

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.is_error)

    @property
    def warnings(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if not d.is_error)

    @property
    def ok(self) -> bool:
        return not self.errors

    def format(self) -> str:
        return "\n".join(d.format() for d in self.diagnostics)


@dataclass(frozen=True)
class Earlier:
    """What a program continues from when it runs after others in one session (a REPL's earlier
    inputs): the global names they left, as the interpreter binds them, and their sticky `speed`
    of mm/s alone that no straight line has used since (`CheckResult.unused_linear_speed`)."""

    names: Mapping[str, Binding]
    unused_linear_speed: ast.Option | None = None


def check(
    program: ast.Program,
    *,
    predeclared: Mapping[str, object] | None = None,
    motion_check: MotionCheck | None = None,
    settings: Settings | None = None,
    joint_count: int | None = None,
    earlier: Earlier | None = None,
    value_shown: bool = False,
) -> CheckResult:
    """Check a parsed program against the host's predeclared names; `motion_check` is called for
    every motion whose goal is known before running. `joint_count` is the arm's number of joints;
    by default the motion hook's robot model (its `model`) gives it, when it has one. `earlier`:
    the names and the sticky speed of the programs run before this one in the same session, with
    their values as they are now. `value_shown`: the program is one expression whose value is
    shown (a REPL's input), so it is not an unused value."""
    if joint_count is None:
        model = getattr(motion_check, "model", None)
        joint_count = model.n_joints if isinstance(model, RobotModel) else None
    nested = too_deep(program)
    if nested is not None:  # the run refuses it before its first statement, in the same words
        return CheckResult((nested.diagnostic(),))
    checker = _Checker(predeclared or {}, motion_check, settings, joint_count, value_shown)
    if earlier is not None:
        checker.continue_from(earlier)
    # The program's own infinities and NaNs are findings (or the run's errors), not NumPy warnings.
    with np.errstate(all="ignore"), headroom():
        return checker.run(program)


def _located_in(d: Diagnostic, source) -> bool:
    return d.span is None or d.span.source is None or d.span.source is source


def _earlier_sym(binding: Binding) -> Sym:
    """How the checker knows a name an earlier program bound: a procedure or func term by its
    declaration (its body is checked where it is called), a position by its equation, a value by
    its type."""
    value = binding.value
    if isinstance(value, Closure):
        ty = Ty("func") if value.is_func else Ty("proc")
        return Sym(binding.kind, ty, binding.span, value.decl)
    if isinstance(value, PosValue):
        return Sym(binding.kind, POSE, binding.span, value.decl)
    if isinstance(value, ErrorValue):
        return Sym(binding.kind, ERROR, binding.span)
    return Sym(binding.kind, ty_of(value), binding.span)


def _earlier_value(binding: Binding):
    """An earlier name's value as the static pass may use it: a value of the language, or a
    position; unknown for a procedure (the static pass runs none) or a motion's result (reading
    one may wait for the arm)."""
    value = binding.value
    if isinstance(value, PosValue) or ty_of(value) is not ANY:
        return value
    return UNKNOWN


class _Checker:
    """Checks statements, declarations and procedure bodies; expressions are typed by an
    `ExprTypes`, motion statements by a `KnownMotions`."""

    def __init__(self, predeclared, motion_check, settings, joint_count, value_shown) -> None:
        self.reporter = Reporter()
        self.report = self.reporter.report
        self.types = ExprTypes(self.reporter, self.call_proc)
        self.motions = KnownMotions(
            self.types, dict(predeclared), motion_check, settings, joint_count
        )
        self.types.known = self.motions.known
        self.root: dict[str, Sym] = {}
        for name, fn in BUILTINS.items():
            self.root[name] = Sym("builtin", ty_of(fn), None, fn)
        for name, value in predeclared.items():
            self.root[name] = Sym("predeclared", ty_of(value), None, value)
        self.checking: set[str] = set()
        self.called: set[str] = set()
        self.procs: dict[str, ast.Proc] = {}
        self.value_shown = value_shown
        self.budget = PASSES_IN_ALL  # loop passes and procedure calls left to follow
        self.ctx = Context()  # where the statement being checked stands
        self.tracked: dict | None = None  # the scope whose names' values the static pass knows
        self.calls_followed: list[str] = []  # the procedures being followed, outermost first
        self.passes_followed = 0  # the loops whose passes are being followed
        # for each procedure body being checked, the settings at each `return` met in it
        self.returned: list[list[Settings]] = []
        self.blocks_left = False  # a followed pass took an `if` into one block, not the others

    def continue_from(self, earlier: Earlier) -> None:
        """Start from the names and the sticky speed earlier programs of the session left: their
        globals sit beside the host's names, so this program may declare one of them again, as a
        later input of a REPL may."""
        for name, binding in earlier.names.items():
            self.root[name] = _earlier_sym(binding)
            self.motions.bind(name, binding.kind, _earlier_value(binding), binding.span)
        self.motions.unused_linear_speed = earlier.unused_linear_speed

    def run(self, program: ast.Program) -> CheckResult:
        env = [dict(), self.root]
        self.tracked = env[0]
        for stray in loop_exits_outside_loops(program):
            self.report("error", stray.message, stray.span, stray.hint, stray.kind)
        self.block(program.body, env, Context())
        checked: set[str] = set()
        # Checking a body may declare the procedures nested in it: go on until none is left.
        while pending := [
            (name, decl)
            for name, decl in self.procs.items()
            if name not in self.called and name not in checked
        ]:
            for name, decl in pending:
                checked.add(name)
                self.check_proc(decl, [ANY] * len(decl.params), env, None)
        found = self.reporter.in_order()
        # A warning located in another program (inside a procedure an earlier program of the
        # session defined) was that program's to give; an error, found with this call's
        # arguments, stops this one.
        found = tuple(d for d in found if d.is_error or _located_in(d, program.source))
        return CheckResult(found, self.motions.unused_linear_speed)

    # ---- names -----------------------------------------------------------------------------------

    def declare(self, env, name, kind, ty, span, node=None, value=None) -> None:
        """Declare `name` in the innermost scope; `value`: the declaration's expression, for the
        hint when `name` is already there."""
        if self.refuses(env, name, span):
            return
        here = env[0].get(name)
        # A procedure's body is checked once per call site: its declarations meet themselves.
        if here is not None and here.span != span:
            where = f" at line {here.span.shown_line}" if here.span else ""
            hint = "assign with `NAME = value` to change a `var` or `let`"
            if value is not None and here.kind in ASSIGNABLE:
                hint = f"assign with `{name} = {value.span.text()}` instead"
            self.report("error", f"`{name}` is already declared{where}", span, hint, "NameError")
        env[0][name] = Sym(kind, ty, span, node)

    def refuses(self, env, name, span) -> bool:
        """Whether `name` is one no program declares (a reserved name, the cell's or a built-in
        function), reported at `span`: for a declaration and for a `for` loop's name alike."""
        if name in RESERVED:
            self.report("error", f"`{name}` is reserved: it names {RESERVED[name]}", span,
                        "choose another name", "NameError")  # fmt: skip
            return True
        existing = lookup(env, name)
        if existing is not None and existing.kind in ("predeclared", "builtin"):
            hint = (
                f"use the cell's `{name}`, or choose another name such as `MY_{name.upper()}`"
                if existing.kind == "predeclared"
                else "choose another name"
            )
            self.report("error", change_problem(name, existing.kind, "redeclared"), span, hint,
                        "NameError")  # fmt: skip
            return True
        return False

    def assign(self, name, ty, env, s) -> None:
        sym = lookup(env, name)
        if name in RESERVED:
            self.report("error", f"`{name}` is reserved: it names {RESERVED[name]}", s.name_span,
                        code="NameError")  # fmt: skip
        elif sym is None:
            env[0][name] = Sym("let", ty, s.name_span)
            self.motions.bind(name, "let", UNKNOWN, s.name_span)
        elif sym.kind not in ASSIGNABLE:
            hint = {
                "const": "declare it `var` to change it",
                "predeclared": "the cell provides it; declare your own name",
                "builtin": "choose another name",
            }.get(sym.kind)
            self.report("error", change_problem(name, sym.kind, "assigned"), s.name_span, hint)
        else:
            change = _change(sym.ty, ty)
            if change is not None:
                self.report("warning", f"`{name}` was {sym.ty.text()} and now gets {ty.text()}",
                            s.span, code=change)  # fmt: skip
            sym.ty = ty
            self.motions.rebind(name)

    # ---- statements ------------------------------------------------------------------------------

    def block(self, body, env, ctx: Context) -> bool:
        """Check a block's statements; whether its end is reached: False when every way through
        it leaves by a `break`, `continue` or `return` (or a loop that never ends). The statements
        after the one that leaves are checked all the same, as ones that may not run, and what
        they do to the names' types and to the motion settings is undone: no run reaches them."""
        outer = self.reporter.caught, self.types.certain, self.types.values_known, self.ctx
        pass_certain = self.reporter.pass_certain
        left = None
        for stmt in body:
            if left is not None and self.in_a_pass(ctx):
                break  # no pass reaches them: the body's check for any pass checks them
            if left is not None:
                ctx = replace(ctx, certain=False)
            self.reporter.caught, self.ctx = ctx.caught, ctx
            # what the body's check for any pass finds too stays an error as it gives it
            self.reporter.pass_certain = ctx.certain if self.in_a_pass(ctx) else None
            self.types.certain, self.types.values_known = ctx.certain, ctx.values_known
            try:
                ends = self.stmt(stmt, env, ctx)
            except RecursionError:  # the checker recurses over the tree as the run would
                self.report("error", "expressions or calls nested too deeply", stmt.span,
                            "compute it in steps, one `let` for each part", "RuntimeError")  # fmt: skip
                ends = True
            if left is None and not ends:
                motions = self.motions
                left = _types_of(env), motions.settings, motions.calibrate_seen, motions.previous
        self.reporter.caught, self.types.certain, self.types.values_known, self.ctx = outer
        self.reporter.pass_certain = pass_certain
        if left is None:
            return True
        types, self.motions.settings, self.motions.calibrate_seen, self.motions.previous = left
        _restore(types)
        return False

    def stmt(self, s, env, ctx: Context) -> bool:
        """Check one statement; whether a run that starts it can go on after it (False for a
        `break`, `continue` or `return`, and a block all of whose ways leave by one)."""
        types, motions = self.types, self.motions
        match s:
            case ast.Decl(kind=kind, name=name, value=value):
                ty = types.expr(value, env)
                if kind == "tool" and ty.kind not in ("pose", "any"):
                    self.report("error", f"a tool is a pose, got {ty.text()}", value.span,
                                code="TypeError")  # fmt: skip
                self.declare(env, name, kind, ty, s.name_span, value=value)
                if env[0] is self.tracked:
                    motions.bind(name, kind, motions.value(kind, value, ctx.certain), s.name_span)
            case ast.FuncDecl(name=name, params=params, body=body):
                local = {p: Sym("param", ANY, s.span) for p in params}
                with types.sampled("a func term"):
                    types.expr(body, [local, *env])
                self.declare(env, name, "func", Ty("func"), s.name_span, s)
                motions.bind(name, "func", UNKNOWN, s.name_span)
            case ast.PosDecl():
                self.pos_decl(s, env)
            case ast.Update():
                self.update(s, env)
            case ast.Setting(option=option):
                motions.sticky(option, env)
            case ast.Motion() | ast.Measure() | ast.Calibrate():
                self.rvalue(s, env, ctx, bound=False)
            case ast.Stop(duration=d) | ast.WaitTime(duration=d):
                types.slot_arg("time", d, env)
                motions.known_value("stop" if isinstance(s, ast.Stop) else "waitfor", "time", d)
                if isinstance(s, ast.Stop):
                    motions.previous = None
            case ast.WaitMotion(percent=p):
                if not 0 <= p <= 100:
                    self.report("error", "`waitfor motion` takes 0% to 100%", s.span)
            case ast.WaitCompleted():
                pass
            case ast.Let(name=name, value=value):
                ty = self.rvalue(value, env, ctx)
                self.declare(env, name, "let", ty, s.name_span, value=value)
                v = motions.value("let", value, ctx.certain and env[0] is self.tracked)
                motions.bind(name, "let", v, s.name_span)
            case ast.Assign(name=name, value=value):
                ty = self.rvalue(value, env, ctx)
                known = motions.value("let", value, ctx.certain and env[0] is self.tracked)
                self.assign(name, ty, env, s)
                if env[0] is self.tracked:
                    motions.rebind(name, known)
            case ast.If(branches=branches, orelse=orelse) if (
                taken := self.taken_branch(branches, orelse, env, ctx)
            ) is not None:
                return self.block(taken, env, ctx.inner())
            case ast.If(branches=branches, orelse=orelse):
                before, settings = _types_of(env), motions.settings
                outcomes, settled = [], []
                for branch in branches:
                    types.condition(branch.cond, env)
                    if self.block(branch.body, env, ctx.inner()):
                        outcomes.append(_types_of(env))
                        settled.append(motions.settings)
                    _restore(before)
                    motions.settings = settings
                if self.block(orelse, env, ctx.inner()):
                    outcomes.append(_types_of(env))
                    settled.append(motions.settings)
                _merge(before, outcomes or [before])
                motions.settle(settings, settled or [settings], "if", s.span)
                motions.previous = None
                return bool(outcomes)
            case ast.While(cond=cond, body=body):
                types.condition(cond, env)
                self.loop_body(body, env, ctx, "while", s.span)
                # `while true` ends only by a `break` of its own (a `return` leaves its procedure).
                return not isinstance(cond, ast.Bool) or not cond.value or _exits(body)
            case ast.For(var=var, start=items, stop=None, body=body):
                ty = types.expr(items, env)
                if ty.kind not in (*SEQUENCES, "any"):
                    message, hint = walk_problem(var, ty.kind, ty.text(), items)
                    self.report("error", message, items.span, hint, "TypeError")
                self.loop(var, ty.item or ANY, body, env, ctx, s)
            case ast.For(var=var, start=start, stop=stop, body=body):
                for end in (start, stop):
                    ty = types.expr(end, env)
                    if ty.kind not in ("number", "any"):
                        code = "UnitError" if ty.kind == "quantity" else "TypeError"
                        self.report("error", f"`for` counts whole numbers, got {ty.text()}",
                                    end.span, code=code)  # fmt: skip
                    else:
                        motions.known_count(end)
                self.loop(var, NUMBER, body, env, ctx, s)
            case ast.Proc(name=name):
                self.declare(env, name, "proc", Ty("proc"), s.name_span, s)
                self.procs.setdefault(name, s)
                motions.bind(name, "proc", UNKNOWN, s.name_span)
            case ast.Return(value=value):
                if not ctx.in_proc:
                    self.report("error", "`return` outside a procedure", s.span)
                ctx.returns.append(NOTHING if value is None else types.returned(value, env))
                if self.returned:
                    self.returned[-1].append(motions.settings)
                return False
            case ast.Break() | ast.Continue():
                if ctx.exits is not None:  # outside a loop: an error, found before the body
                    ctx.exits.append(_types_of(env))
                return False
            case ast.Print(args=args):
                for a in args:
                    types.expr(a, env)
            case ast.Assert(cond=cond, message=message):
                types.condition(cond, env)
                if message is not None:
                    types.expr(message, env)
            case ast.Raise(message=message):
                types.expr(message, env)
            case ast.Try(body=body, handlers=handlers):
                return self.try_(body, handlers, env, ctx, s.span)
            case ast.ExprStmt(expr=ast.Name(id=name, span=span)) if (
                lookup(env, name) is None
                and name not in RESERVED
                and (option := option_statement(name, span)) is not None
            ):
                self.report("error", option.message, span, option.hint, option.kind)
            case ast.ExprStmt(expr=expr):
                errors_before = self.reporter.errors_seen
                types.expr(expr, env)
                unused = not isinstance(expr, ast.Call) and not self.value_shown
                if unused and self.reporter.errors_seen == errors_before:
                    self.report("warning", "this value is computed and then unused", s.span)
        return True

    def in_a_pass(self, ctx: Context) -> bool:
        """Whether the statement is on a loop's pass being followed, outside a procedure's body:
        what the pass does not reach, the body's check for any pass checks (a body is checked
        for its call alone)."""
        return self.passes_followed > 0 and not self.calls_followed and not ctx.in_proc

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
        elif not self.refuses(env, var, s.name_span):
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
        types, names, motions = _types_of(env), dict(env[0]), self.motions.saved()
        self.motions.bind(s.var, "loop", start, s.span)
        inner = replace(ctx.loop_body(), certain=ctx.certain and not _exits(s.body, _EXITS))
        k, done, steady, skipped = 0, -1, True, False
        self.motions.following += 1
        self.passes_followed += 1
        outer_left, self.blocks_left = self.blocks_left, False
        with self.reporter.apart() as followed:
            while k <= last and self.budget > 0:
                spent = self.motions.goals_followed >= GOALS_FOLLOWED
                if k < last and (k >= PASSES_FOLLOWED - 1 or spent):
                    k, skipped = last, True  # the passes between are left to the run
                if k != done + 1:
                    if not steady:  # the last pass would start from settings not known
                        break
                    self.motions.forget(s.body)
                elif k:  # a motion queued before reads a `var` as it is when the arm gets there
                    self.motions.forget(s.body, "var")
                self.budget -= 1
                before = settings_key(self.motions.settings)
                note, value = nth(k)
                self.motions.bind(s.var, "loop", value, s.span)
                with self.reporter.within(str(LoopPass("for", s.span, note)), followed=True):
                    ends = self.block(s.body, env, inner)
                if not ends:  # every way through it leaves the loop: no pass follows
                    break
                done, steady, k = k, settings_key(self.motions.settings) == before, k + 1
        self.motions.following -= 1
        self.passes_followed -= 1
        left, self.blocks_left = self.blocks_left, outer_left or self.blocks_left
        complete = inner.certain and done == last and not skipped
        after = self.motions.saved() if complete else None
        # a loop that makes no pass is checked as usual
        if complete and count and not followed and not left:
            return followed, after, True
        _restore(types)
        env[0].clear()
        env[0].update(names)
        self.motions.restore(motions)
        return followed, after, False

    def loop_body(self, body, env, ctx: Context, keyword: str, span) -> None:
        """A loop's body, which may run any number of times: after the loop, a name has the type
        it had before, or at the body's end, or at any `break` or `continue`; a setting the body
        changes may or may not be in force."""
        before, settings = _types_of(env), self.motions.settings
        inner = ctx.loop_body()
        ends = self.block(body, env, inner)
        _merge(before, [before, *([_types_of(env)] if ends else []), *inner.exits])
        after = [self.motions.settings] if ends else []
        self.motions.settle(settings, [settings, *after], keyword, span)
        self.motions.previous = None

    def rvalue(self, e, env, ctx: Context, bound: bool = True) -> Ty:
        """The type of a statement's value: `bound` to a name, or (a statement) dropped."""
        match e:
            case ast.Motion():
                return self.motions.motion(e, env, ctx)
            case ast.Measure():
                return Ty("vector", LENGTH)
            case ast.Calibrate():
                return self.motions.calibrate(e, env, ctx, bound)
        return self.types.expr(e, env)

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
        before, settings = _types_of(env), self.motions.settings
        ends = self.block(body, env, ctx.inner(frozenset(caught)))
        outcomes = [_types_of(env)] if ends else []
        settled = [self.motions.settings] if ends else []
        # A handler starts wherever the body failed: before or after any of its assignments
        # and settings.
        _merge(before, [before, _types_of(env)])
        start = _types_of(env)
        self.motions.settle(settings, [settings, self.motions.settings], "try", span)
        begin, where = self.motions.settings, ("try", span)
        for h in handlers:
            _restore(start)
            self.motions.settings = begin
            if h.name is not None:
                env[0][h.name] = Sym("let", _error_ty(h.kinds), h.span)
                self.motions.bind(h.name, "let", UNKNOWN, h.span)
            if self.block(h.body, env, ctx.inner()):
                outcomes.append(_types_of(env))
                settled.append(self.motions.settings)
            if where[0] == "try" and settings_key(self.motions.settings) != settings_key(begin):
                where = ("except", h.span)  # a handler's setting, in force only if it runs
        _merge(before, outcomes or [start])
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

    def pos_decl(self, s: ast.PosDecl, env) -> None:
        t6 = [t for t in s.lhs if isinstance(t, ast.Name) and t.id == "T6"]
        if len(t6) != 1:
            what = "does not contain" if not t6 else "contains more than one"
            self.report("error", f"the left side of `{s.name}` {what} `T6`",
                        s.lhs[0].span.join(s.lhs[-1].span),
                        "write it as `T6 * TOOL`: the flange, then the tool")  # fmt: skip
        with self.types.sampled("a position equation"):
            for t in s.lhs:
                if not (isinstance(t, ast.Name) and t.id == "T6"):
                    self.types.expect_pose(t, env)
            self.types.expect_pose(s.rhs, env)
        self.declare(env, s.name, "pos", POSE, s.name_span, s)
        self.motions.bind(s.name, "pos", PosValue(s) if len(t6) == 1 else UNKNOWN, s.name_span)

    def update(self, s: ast.Update, env) -> None:
        roles = (
            (s.pos, "a position equation (declared with `pos`) after `from`"),
            (s.term, "a `var` or `hold` term of the position's right side before `from`"),
        )
        for name, role in roles:
            if name in RESERVED:
                self.report("error", f"`update TERM from POS` needs {role}; `{name}` is reserved: "
                            f"it names {RESERVED[name]}", s.span,
                            "declare `pos P : T6 * PEG = ... * TERM * ...`, then write "
                            "`update TERM from P`", "NameError")  # fmt: skip
                return
        pos = lookup(env, s.pos)
        term = lookup(env, s.term)
        if pos is None:
            self.types.unknown(s.pos, env, s.span)
            return
        if pos.kind != "pos":
            self.report("error", f"`{s.pos}` is not a position equation", s.span, code="TypeError")
            return
        if term is None:
            self.types.unknown(s.term, env, s.span)
            return
        problem = change_problem(s.term, term.kind)
        if problem is not None:
            self.report("error", problem, s.span, update_hint(s.term, term.kind, pos.node))
            return
        hits = [f for f in ast.factors(pos.node.rhs) if isinstance(f, ast.Name) and f.id == s.term]
        if len(hits) != 1:
            self.report("error", f"`{s.term}` must appear once as a term of `{s.pos}`'s right side",
                        s.span)  # fmt: skip
        self.motions.rebind(s.term)

    # ---- procedures ------------------------------------------------------------------------------

    def call_proc(self, node: ast.Proc, args: list[Ty], values: list | None, env, call_span) -> Ty:
        """A procedure call with the arguments' types, and their `values` when all are known
        before running (else None): then the call is followed, while the budget lasts."""
        self.called.add(node.name)
        if (
            values is not None
            and self.budget > 0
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
        self.budget -= 1
        outer, settings = self.ctx, self.motions.settings
        local = {p: Sym("param", t, node.span) for p, t in zip(node.params, args, strict=True)}
        certain = outer.certain and _returns_at_end_only(node.body)
        ctx = Context(certain, outer.caught, True, [], outer.calibrated, followed=True)
        tracked, scope = self.tracked, self.motions.enter(node.params, values, node.span)
        self.tracked = local
        self.calls_followed.append(node.name)
        self.motions.following += 1
        self.returned.append([])
        try:
            with self.reporter.within(call_note(node.name, call_span), followed=True):
                ends = self.block(node.body, [local, *env[-2:]], ctx)
        finally:
            self.motions.following -= 1
            self.calls_followed.pop()
            self.tracked = tracked
            self.motions.leave(scope)
            returned = self.returned.pop()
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
        local = {p: Sym("param", t, node.span) for p, t in zip(node.params, args, strict=True)}
        ctx = Context(False, frozenset(), True, [])
        saved_settings = self.motions.settings
        tracked, scope = (
            self.tracked,
            self.motions.enter(node.params, [UNKNOWN] * len(args), node.span),
        )
        self.tracked = None
        self.returned.append([])
        try:
            with self.reporter.within(call_note(node.name, call_span)):
                ends = self.block(node.body, [local, *env[-2:]], ctx)
        finally:
            self.checking.discard(key)
            self.tracked = tracked
            self.motions.leave(scope)
            self.motions.previous = None
            left, self.motions.settings = self.motions.settings, saved_settings
            returned = self.returned.pop()
        if call_span is not None:
            self.settings_after_call(saved_settings, [left] if ends else [], returned, node)
        return _returned(ctx.returns)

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


def _is_count(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and is_whole(v)


#: The statements that leave a loop's pass before the body's end.
_EXITS = (ast.Break, ast.Continue)


def _exits(body, kinds=ast.Break) -> bool:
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


def _error_ty(kinds) -> Ty:
    """What `except KINDS as e` binds: an error whose fields are known when every kind it names
    carries no motion details (a bare `except`, `Error` and the motion kinds may)."""
    if kinds and set(kinds) <= PLAIN_KINDS:
        return Ty("error", kinds=tuple(kinds))
    return ERROR


# ---- flow of types -------------------------------------------------------------------------------
# An assignment gives its name the assigned value's type from there on. Where control flow joins
# (after an `if`, a loop, a `try`), a name keeps its type only if every way there agrees on it;
# otherwise its type is unknown, so the checker neither misses nor invents a unit error.


def _types_of(env) -> dict[int, tuple[Sym, Ty]]:
    return {
        id(sym): (sym, sym.ty) for scope in env for sym in scope.values() if sym.kind in ASSIGNABLE
    }


def _restore(types: dict[int, tuple[Sym, Ty]]) -> None:
    for sym, ty in types.values():
        sym.ty = ty


def _change(was: Ty, now: Ty) -> str | None:
    """The error kind a program risks when a name that held `was` gets `now`: a change of
    units (a length, then an angle or a number) or of kind (a pose, then a number); None when
    nothing changes or a type is unknown."""
    numeric = ("number", "quantity")
    if was == now or "any" in (was.kind, now.kind):
        return None
    if was.kind in numeric and now.kind in numeric:
        return "UnitError"
    return "TypeError" if was.kind != now.kind else None


def _merge(before: dict[int, tuple[Sym, Ty]], outcomes: list[dict[int, tuple[Sym, Ty]]]) -> None:
    for key, (sym, _ty) in before.items():
        seen = {outcome[key][1] for outcome in outcomes if key in outcome}
        sym.ty = seen.pop() if len(seen) == 1 else ANY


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
