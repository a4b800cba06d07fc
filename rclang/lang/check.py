"""The static pass: names, units and arity before a program runs, and goals known in advance
handed to the host's motion hook.

Types flow through expressions (`Ty`, in `check_types`); a dimension mismatch among literals,
constants and expressions over them is a `UnitError` here, naming both units. Each `proc` body is
checked at its call sites with the arguments' types (and once with unknown ones if it is never
called; in `check_calls`), a `for` body pass by pass where its passes are known (in
`check_passes`), a `try` for the failures it may not catch (in `check_try`). Values that are
knowable before running (constants, the host's predeclared names, builders over them) are
evaluated, so that a motion to a known goal can be checked by the host's `MotionCheck` (in
`check_motion`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from ..kinematics import RobotModel
from . import ast
from .check_calls import RECURSION_FOLLOWED as RECURSION_FOLLOWED
from .check_calls import ProcCalls
from .check_motion import Context, KnownMotions
from .check_passes import PASSES_FOLLOWED as PASSES_FOLLOWED
from .check_passes import PASSES_IN_ALL, LoopPasses, has_own_exit
from .check_try import ERROR, TryChecks
from .check_types import ExprTypes, Reporter, Sym, lookup, merge_types, restore_types, types_of
from .errors import (
    SEQUENCES,
    walk_problem,
)
from .host import MotionCheck, Settings
from .library import ANY, BUILTINS, NOTHING, NUMBER, POSE, Ty, ty_of
from .motions import change_problem, update_hint
from .nesting import headroom, loop_exits_outside_loops, too_deep
from .parser import option_statement
from .runtime import UNKNOWN, Closure, ErrorValue, PosValue
from .scope import ASSIGNABLE, RESERVED, Binding
from .source import Diagnostic
from .values import LENGTH

__all__ = ["CheckResult", "Earlier", "check"]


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
    """Checks statements and declarations; expressions are typed by an `ExprTypes`, motion
    statements by a `KnownMotions`, loops' bodies by a `LoopPasses`, procedures' bodies at their
    calls by a `ProcCalls`, `try` statements by a `TryChecks`."""

    def __init__(self, predeclared, motion_check, settings, joint_count, value_shown) -> None:
        self.reporter = Reporter()
        self.report = self.reporter.report
        self.types = ExprTypes(self.reporter, lambda *call: self.calls.call_proc(*call))
        self.motions = KnownMotions(
            self.types, dict(predeclared), motion_check, settings, joint_count
        )
        self.types.known = self.motions.known
        self.calls = ProcCalls(self)
        self.passes = LoopPasses(self)
        self.tries = TryChecks(self)
        self.root: dict[str, Sym] = {}
        for name, fn in BUILTINS.items():
            self.root[name] = Sym("builtin", ty_of(fn), None, fn)
        for name, value in predeclared.items():
            self.root[name] = Sym("predeclared", ty_of(value), None, value)
        self.procs: dict[str, ast.Proc] = {}
        self.value_shown = value_shown
        self.budget = PASSES_IN_ALL  # loop passes and procedure calls left to follow
        self.ctx = Context()  # where the statement being checked stands
        self.tracked: dict | None = None  # the scope whose names' values the static pass knows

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
            if name not in self.calls.called and name not in checked
        ]:
            for name, decl in pending:
                checked.add(name)
                self.calls.check_proc(decl, [ANY] * len(decl.params), env, None)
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
        outer = self.ctx, self.reporter.pass_certain
        left = None
        for stmt in body:
            on_a_pass = self.passes.in_a_pass(ctx)
            if left is not None and on_a_pass:
                break  # no pass reaches them: the body's check for any pass checks them
            if left is not None:
                ctx = replace(ctx, certain=False)
            # what the body's check for any pass finds too stays an error as it gives it
            self.stand(ctx, ctx.certain if on_a_pass else None)
            try:
                ends = self.stmt(stmt, env, ctx)
            except RecursionError:  # the checker recurses over the tree as the run would
                self.report("error", "expressions or calls nested too deeply", stmt.span,
                            "compute it in steps, one `let` for each part", "RuntimeError")  # fmt: skip
                ends = True
            if left is None and not ends:
                motions = self.motions
                left = types_of(env), motions.settings, motions.calibrate_seen, motions.previous
        self.stand(*outer)
        if left is None:
            return True
        types, self.motions.settings, self.motions.calibrate_seen, self.motions.previous = left
        restore_types(types)
        return False

    def stand(self, ctx: Context, pass_certain: bool | None) -> None:
        """Where the statement being checked stands, as the reporter and the expressions' types
        read it; `pass_certain` as `Reporter.pass_certain`."""
        self.ctx = ctx
        self.reporter.caught, self.reporter.pass_certain = ctx.caught, pass_certain
        self.types.certain, self.types.values_known = ctx.certain, ctx.values_known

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
                taken := self.passes.taken_branch(branches, orelse, env, ctx)
            ) is not None:
                return self.block(taken, env, ctx.inner())
            case ast.If(branches=branches, orelse=orelse):
                before, settings = types_of(env), motions.settings
                outcomes, settled = [], []
                for branch in branches:
                    types.condition(branch.cond, env)
                    if self.block(branch.body, env, ctx.inner()):
                        outcomes.append(types_of(env))
                        settled.append(motions.settings)
                    restore_types(before)
                    motions.settings = settings
                if self.block(orelse, env, ctx.inner()):
                    outcomes.append(types_of(env))
                    settled.append(motions.settings)
                merge_types(before, outcomes or [before])
                motions.settle(settings, settled or [settings], "if", s.span)
                motions.previous = None
                return bool(outcomes)
            case ast.While(cond=cond, body=body):
                types.condition(cond, env)
                self.passes.loop_body(body, env, ctx, "while", s.span)
                # `while true` ends only by a `break` of its own (a `return` leaves its procedure).
                return not isinstance(cond, ast.Bool) or not cond.value or has_own_exit(body)
            case ast.For(var=var, start=items, stop=None, body=body):
                ty = types.expr(items, env)
                if ty.kind not in (*SEQUENCES, "any"):
                    message, hint = walk_problem(var, ty.kind, ty.text(), items)
                    self.report("error", message, items.span, hint, "TypeError")
                self.passes.loop(var, ty.item or ANY, body, env, ctx, s)
            case ast.For(var=var, start=start, stop=stop, body=body):
                for end in (start, stop):
                    ty = types.expr(end, env)
                    if ty.kind not in ("number", "any"):
                        code = "UnitError" if ty.kind == "quantity" else "TypeError"
                        self.report("error", f"`for` counts whole numbers, got {ty.text()}",
                                    end.span, code=code)  # fmt: skip
                    else:
                        motions.known_count(end)
                self.passes.loop(var, NUMBER, body, env, ctx, s)
            case ast.Proc(name=name):
                self.declare(env, name, "proc", Ty("proc"), s.name_span, s)
                self.procs.setdefault(name, s)
                motions.bind(name, "proc", UNKNOWN, s.name_span)
            case ast.Return(value=value):
                if not ctx.in_proc:
                    self.report("error", "`return` outside a procedure", s.span)
                ctx.returns.append(NOTHING if value is None else types.returned(value, env))
                if self.calls.returned:
                    self.calls.returned[-1].append(motions.settings)
                return False
            case ast.Break() | ast.Continue():
                if ctx.exits is not None:  # outside a loop: an error, found before the body
                    ctx.exits.append(types_of(env))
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
                return self.tries.try_(body, handlers, env, ctx, s.span)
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
