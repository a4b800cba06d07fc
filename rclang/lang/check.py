"""The static pass: names, units and arity before a program runs, and goals known in advance
handed to the host's motion hook.

Types flow through expressions (`Ty`); a dimension mismatch among literals, constants and
expressions over them is a `UnitError` here, naming both units. Each `proc` body is checked at its
call sites with the arguments' types (and once with unknown ones if it is never called). Values
that are knowable before running (constants, the host's predeclared names, builders over them)
are evaluated, so that a motion to a known goal can be checked by the host's `MotionCheck`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from . import ast
from .errors import CATCHABLE_KINDS, RclError, UnknownName, nearest_names
from .host import Finding, GoalCheck, MotionCheck, Settings
from .interpreter import RESULT_FIELDS, UNKNOWN, Interpreter, Unknowable
from .library import ANY, BOOL, JOINTS, NUMBER, POSE, STRING, Builtin, Ty, quantity_ty, slot, ty_of
from .scope import ASSIGNABLE, RESERVED
from .source import Diagnostic, Span
from .values import (
    ANGLE,
    ANGULAR_SPEED,
    DIMENSIONLESS,
    FORCE,
    LENGTH,
    SPEED,
    TIME,
    TORQUE,
    UNITS,
    dim_text,
)

__all__ = ["CheckResult", "check"]

RESULT = Ty("result")
ERROR = Ty("error")
_POSE_FIELD_TYPES = {
    "p": Ty("vector", LENGTH),
    "x": Ty("quantity", LENGTH),
    "y": Ty("quantity", LENGTH),
    "z": Ty("quantity", LENGTH),
    "rpy": Ty("tuple"),
    "eul": Ty("tuple"),
    "roll": Ty("quantity", ANGLE),
    "pitch": Ty("quantity", ANGLE),
    "yaw": Ty("quantity", ANGLE),
    "xaxis": Ty("vector", DIMENSIONLESS),
    "yaxis": Ty("vector", DIMENSIONLESS),
    "zaxis": Ty("vector", DIMENSIONLESS),
}
_RESULT_FIELD_TYPES = {
    "ok": BOOL,
    "reason": STRING,
    "t6": POSE,
    "t6_nominal": POSE,
    "q": JOINTS,
    "config": STRING,
    "changed": BOOL,
    "duration": Ty("quantity", TIME),
    "triggered": STRING,
    "force": Ty("vector", FORCE),
    "torque": Ty("vector", TORQUE),
    "verb": STRING,
    "residual": Ty("quantity", LENGTH),
    "residual_angle": Ty("quantity", ANGLE),
    "iterations": NUMBER,
    "calibration_version": ANY,
    "dq_nominal": JOINTS,
}
assert set(_RESULT_FIELD_TYPES) == set(RESULT_FIELDS)
_GUARD_SLOT = {"force": "force", "torque": "torque", "travel": "length", "time": "time"}
_UNCATCHABLE = {"StepLimit", "Cancelled", "SyntaxError"}


@dataclass(frozen=True)
class CheckResult:
    """The checker's findings, in source order. `ok`: no errors (warnings allowed)."""

    diagnostics: tuple[Diagnostic, ...]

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


@dataclass
class _Sym:
    kind: str
    ty: Ty
    span: Span | None
    node: object = None


@dataclass
class _Context:
    certain: bool = True
    caught: frozenset[str] = frozenset()
    in_proc: bool = False
    returns: list = field(default_factory=list)


def check(
    program: ast.Program,
    *,
    predeclared: Mapping[str, object] | None = None,
    motion_check: MotionCheck | None = None,
    settings: Settings | None = None,
) -> CheckResult:
    """Check a parsed program against the host's predeclared names; `motion_check` is called for
    every motion whose goal is known before running."""
    return _Checker(predeclared or {}, motion_check, settings).run(program)


class _Checker:
    def __init__(self, predeclared, motion_check, settings) -> None:
        self.predeclared = dict(predeclared)
        self.motion_check = motion_check
        self.diags: dict[tuple, Diagnostic] = {}
        self.root: dict[str, _Sym] = {}
        for name, fn in Interpreter().globals.parent.names.items():
            self.root[name] = _Sym("builtin", ty_of(fn.value), None, fn.value)
        for name, value in self.predeclared.items():
            self.root[name] = _Sym("predeclared", ty_of(value), None, value)
        # Static evaluation reuses the interpreter over the values known before running.
        self.static = Interpreter(predeclared=self.predeclared, settings=settings)
        self.settings = self.static.settings
        self.previous: GoalCheck | None = None
        self.calibrate_seen = False
        self.checking: set[str] = set()
        self.called: set[str] = set()
        self.procs: dict[str, ast.Proc] = {}
        self.calls: list[tuple[str, Span | None]] = []

    # ---- reporting -------------------------------------------------------------------------------

    def report(self, severity, message, span, hint=None, code="") -> None:
        key = (severity, message, span)
        if key not in self.diags:
            notes = tuple(f"in {name}, called at {at}" for name, at in reversed(self.calls) if at)
            self.diags[key] = Diagnostic(severity, message, span, hint, code, notes)

    def error_from(self, e: RclError, span) -> None:
        self.report("error", e.message, e.span or span, e.hint, e.kind)

    def run(self, program: ast.Program) -> CheckResult:
        env = [dict(), self.root]
        self.block(program.body, env, _Context())
        for name, decl in self.procs.items():
            if name not in self.called:
                self.check_proc(decl, [ANY] * len(decl.params), env, None)
        ordered = sorted(
            self.diags.values(),
            key=lambda d: (d.span.line, d.span.col) if d.span else (0, 0),
        )
        return CheckResult(tuple(ordered))

    # ---- names -----------------------------------------------------------------------------------

    def lookup(self, env, name) -> _Sym | None:
        for scope in env:
            if name in scope:
                return scope[name]
        return None

    def visible(self, env) -> set[str]:
        names = set(RESERVED)
        for scope in env:
            names.update(scope)
        return names

    def declare(self, env, name, kind, ty, span, node=None) -> None:
        if name in RESERVED:
            self.report("error", f"`{name}` is reserved: it names {RESERVED[name]}", span,
                        "choose another name", "NameError")  # fmt: skip
            return
        existing = self.lookup(env, name)
        if existing is not None and existing.kind == "predeclared":
            self.report("error", f"`{name}` is provided by the cell and cannot be redeclared",
                        span, f"use the cell's `{name}`, or choose another name such as "
                        f"`MY_{name.upper()}`", "NameError")  # fmt: skip
            return
        if existing is not None and existing.kind == "builtin":
            self.report("error", f"`{name}` is a built-in function and cannot be redeclared", span,
                        "choose another name", "NameError")  # fmt: skip
            return
        here = env[0].get(name)
        relet = kind == "let" and here is not None and here.kind in ASSIGNABLE
        if here is not None and here.span != span and not relet:
            where = f" at line {here.span.line}" if here.span else ""
            hint = "assign with `NAME = value` to change a `var` or `let`"
            self.report("error", f"`{name}` is already declared{where}", span, hint, "NameError")
        env[0][name] = _Sym(kind, ty, span, node)

    def static_value(self, kind: str, expr, value_ty: Ty, certain: bool):
        """The value of a declaration's expression if it can be known before running."""
        if kind not in ("const", "tool", "var", "hold", "let") or not certain:
            return UNKNOWN
        try:
            return self.static.evaluate(expr)
        except (RclError, Unknowable, ArithmeticError, ValueError):
            return UNKNOWN

    def bind_static(self, name, kind, value, span) -> None:
        self.static.globals.declare(name, kind, value, span)

    # ---- statements ------------------------------------------------------------------------------

    def block(self, body, env, ctx: _Context) -> None:
        for stmt in body:
            self.stmt(stmt, env, ctx)

    def stmt(self, s, env, ctx: _Context) -> None:
        match s:
            case ast.Decl(kind=kind, name=name, value=value):
                ty = self.expr(value, env, ctx)
                if kind == "tool" and ty.kind not in ("pose", "any"):
                    self.report("error", f"a tool is a pose, got {ty.text()}", value.span,
                                code="TypeError")  # fmt: skip
                self.declare(env, name, kind, ty, s.name_span)
                if len(env) == 2:
                    v = self.static_value(kind, value, ty, ctx.certain)
                    self.bind_static(name, kind, v, s.name_span)
            case ast.FuncDecl(name=name, params=params, body=body):
                local = {p: _Sym("param", ANY, s.span) for p in params}
                self.expr(body, [local, *env], ctx)
                self.declare(env, name, "func", Ty("func"), s.name_span, s)
                self.bind_static(name, "func", UNKNOWN, s.name_span)
            case ast.PosDecl():
                self.pos_decl(s, env, ctx)
            case ast.Update():
                self.update(s, env)
            case ast.Setting(option=option):
                self.settings = self.option(option, env, ctx, self.settings)
            case ast.Motion() | ast.Measure() | ast.Calibrate():
                self.rvalue(s, env, ctx)
            case ast.Stop(duration=d) | ast.WaitTime(duration=d):
                self.slot_arg("time", d, env, ctx)
                if isinstance(s, ast.Stop):
                    self.previous = None
            case ast.WaitMotion(percent=p):
                if not 0 <= p <= 100:
                    self.report("error", "`waitfor motion` takes 0% to 100%", s.span)
            case ast.WaitCompleted():
                pass
            case ast.Let(name=name, value=value):
                ty = self.rvalue(value, env, ctx)
                self.declare(env, name, "let", ty, s.name_span)
                v = self.static_value("let", value, ty, ctx.certain and len(env) == 2)
                self.bind_static(name, "let", v, s.name_span)
            case ast.Assign(name=name, value=value):
                ty = self.rvalue(value, env, ctx)
                self.assign(name, ty, env, s)
                binding = self.static.globals.names.get(name)
                if binding is not None and len(env) == 2:
                    binding.value = self.static_value("let", value, ty, ctx.certain)
            case ast.If(branches=branches, orelse=orelse):
                inner = _Context(False, ctx.caught, ctx.in_proc, ctx.returns)
                for branch in branches:
                    self.condition(branch.cond, env, ctx)
                    self.block(branch.body, env, inner)
                self.block(orelse, env, inner)
                self.previous = None
            case ast.While(cond=cond, body=body):
                self.condition(cond, env, ctx)
                self.block(body, env, _Context(False, ctx.caught, ctx.in_proc, ctx.returns))
                self.previous = None
            case ast.For(var=var, start=start, stop=stop, body=body):
                for end in (start, stop):
                    ty = self.expr(end, env, ctx)
                    if ty.kind not in ("number", "any"):
                        code = "UnitError" if ty.kind == "quantity" else "TypeError"
                        self.report("error", f"`for` counts whole numbers, got {ty.text()}",
                                    end.span, code=code)  # fmt: skip
                env[0][var] = _Sym("loop", NUMBER, s.span)
                self.bind_static(var, "loop", UNKNOWN, s.span)
                self.block(body, env, _Context(False, ctx.caught, ctx.in_proc, ctx.returns))
                self.previous = None
            case ast.Proc(name=name):
                self.declare(env, name, "proc", Ty("proc"), s.name_span, s)
                self.procs.setdefault(name, s)
                self.bind_static(name, "proc", UNKNOWN, s.name_span)
            case ast.Return(value=value):
                if not ctx.in_proc:
                    self.report("error", "`return` outside a procedure", s.span)
                ctx.returns.append(ANY if value is None else self.expr(value, env, ctx))
            case ast.Print(args=args):
                for a in args:
                    self.expr(a, env, ctx)
            case ast.Assert(cond=cond, message=message):
                self.condition(cond, env, ctx)
                if message is not None:
                    self.expr(message, env, ctx)
            case ast.Raise(message=message):
                self.expr(message, env, ctx)
            case ast.Try(body=body, handlers=handlers):
                self.try_(s, body, handlers, env, ctx)
            case ast.ExprStmt(expr=expr):
                self.expr(expr, env, ctx)
                if not isinstance(expr, ast.Call):
                    self.report("warning", "this value is computed and then unused", s.span)

    def try_(self, s, body, handlers, env, ctx) -> None:
        caught = set(ctx.caught)
        for h in handlers:
            for kind in h.kinds:
                if kind in _UNCATCHABLE:
                    self.report("error", f"`{kind}` cannot be caught", h.span)
                elif kind not in CATCHABLE_KINDS:
                    near = nearest_names(kind, CATCHABLE_KINDS)
                    hint = (
                        f"did you mean {' or '.join(f'`{n}`' for n in near)}?"
                        if near
                        else ("kinds: " + ", ".join(sorted(CATCHABLE_KINDS)))
                    )
                    self.report("error", f"unknown error kind `{kind}`", h.span, hint, "NameError")
            caught.update(h.kinds or CATCHABLE_KINDS)
        if "MotionError" in caught or "Error" in caught:
            caught.update(CATCHABLE_KINDS)
        self.block(body, env, _Context(False, frozenset(caught), ctx.in_proc, ctx.returns))
        for h in handlers:
            if h.name is not None:
                env[0][h.name] = _Sym("let", ERROR, h.span)
                self.bind_static(h.name, "let", UNKNOWN, h.span)
            self.block(h.body, env, _Context(False, ctx.caught, ctx.in_proc, ctx.returns))
        self.previous = None

    def assign(self, name, ty, env, s) -> None:
        sym = self.lookup(env, name)
        if name in RESERVED:
            self.report("error", f"`{name}` is reserved: it names {RESERVED[name]}", s.name_span,
                        code="NameError")  # fmt: skip
        elif sym is None:
            env[0][name] = _Sym("let", ty, s.name_span)
            self.bind_static(name, "let", UNKNOWN, s.name_span)
        elif sym.kind not in ASSIGNABLE:
            hint = {
                "const": "declare it `var` to change it",
                "predeclared": "the cell provides it; declare your own name",
                "builtin": "choose another name",
            }.get(sym.kind)
            self.report("error", f"cannot assign to `{name}`, a {sym.kind}", s.name_span, hint)
        else:
            if sym.ty != ty and sym.ty.kind == "quantity" and ty.kind == "quantity":
                self.report("warning", f"`{name}` was {sym.ty.text()} and now gets {ty.text()}",
                            s.span, code="UnitError")  # fmt: skip
            sym.ty = ty if sym.ty.kind == "any" or sym.ty == ty else sym.ty
            binding = self.static.globals.names.get(name)
            if binding is not None:
                binding.value = UNKNOWN

    def condition(self, e, env, ctx) -> None:
        ty = self.expr(e, env, ctx)
        if ty.kind not in ("bool", "any"):
            self.report("error", f"a condition must be true or false, got {ty.text()}", e.span,
                        code="TypeError")  # fmt: skip

    def pos_decl(self, s: ast.PosDecl, env, ctx) -> None:
        t6 = [t for t in s.lhs if isinstance(t, ast.Name) and t.id == "T6"]
        if len(t6) != 1:
            what = "does not contain" if not t6 else "contains more than one"
            self.report("error", f"the left side of `{s.name}` {what} `T6`",
                        s.lhs[0].span.join(s.lhs[-1].span),
                        "write it as `T6 * TOOL`: the flange, then the tool")  # fmt: skip
        for t in s.lhs:
            if not (isinstance(t, ast.Name) and t.id == "T6"):
                self.expect_pose(t, env, ctx)
        self.expect_pose(s.rhs, env, ctx)
        self.declare(env, s.name, "pos", POSE, s.name_span, s)
        if len(t6) == 1:
            self.bind_static(s.name, "pos", _PosHolder(s), s.name_span)
        else:
            self.bind_static(s.name, "pos", UNKNOWN, s.name_span)

    def update(self, s: ast.Update, env) -> None:
        pos = self.lookup(env, s.pos)
        term = self.lookup(env, s.term)
        if pos is None:
            self.unknown(s.pos, env, s.span)
            return
        if pos.kind != "pos":
            self.report("error", f"`{s.pos}` is not a position equation", s.span, code="TypeError")
            return
        if term is None:
            self.unknown(s.term, env, s.span)
            return
        factors = _factors(pos.node.rhs)
        hits = [f for f in factors if isinstance(f, ast.Name) and f.id == s.term]
        if len(hits) != 1:
            self.report("error", f"`{s.term}` must appear once as a term of `{s.pos}`'s right side",
                        s.span)  # fmt: skip
        if term.kind not in ASSIGNABLE:
            self.report("error", f"`{s.term}` is a {term.kind} and cannot be updated", s.span,
                        "declare it `var` (or `hold`)")  # fmt: skip
        binding = self.static.globals.names.get(s.term)
        if binding is not None:
            binding.value = UNKNOWN

    # ---- motions ---------------------------------------------------------------------------------

    def option(self, option: ast.Option, env, ctx, settings: Settings) -> Settings:
        try:
            return self.static._apply_option(settings, option, self.static.globals)
        except (Unknowable, RclError, ArithmeticError, ValueError):
            pass
        name = option.name
        if name == "tool":
            sym = self.lookup(env, option.words[0])
            if sym is None:
                self.unknown(option.words[0], env, option.span)
            elif sym.ty.kind not in ("pose", "any"):
                self.report("error", f"`{option.words[0]}` is {sym.ty.text()}, not a tool",
                            option.span, code="TypeError")  # fmt: skip
        elif name == "transition":
            self.slot_arg("time", option.args[0], env, ctx)
        elif name == "speed":
            for arg in option.args:
                ty = self.expr(arg, env, ctx)
                if ty.kind == "quantity" and ty.dim not in (SPEED, ANGULAR_SPEED):
                    self.report("error", f"a speed is mm/s or deg/s, got {ty.text()}", arg.span,
                                code="UnitError")  # fmt: skip
        elif name == "config":
            words = option.words
            if "auto" in words and len(words) > 1:
                self.report("error", "`auto` stands alone: the configuration nearest the arm",
                            option.span)  # fmt: skip
            for pair in (("righty", "lefty"), ("above", "below"), ("noflip", "flip")):
                if all(w in words for w in pair):
                    self.report("error", f"choose one of {' and '.join(pair)}, not both",
                                option.span)  # fmt: skip
        return settings

    def rvalue(self, e, env, ctx) -> Ty:
        match e:
            case ast.Motion():
                return self.motion(e, env, ctx)
            case ast.Measure():
                return Ty("vector", LENGTH)
            case ast.Calibrate(tool=tool, plate=plate, points=points):
                for name in (tool, plate):
                    sym = self.lookup(env, name)
                    if sym is None:
                        self.unknown(name, env, e.span)
                    elif sym.ty.kind not in ("pose", "any"):
                        self.report("error", f"`{name}` is {sym.ty.text()}, not a pose", e.span,
                                    code="TypeError")  # fmt: skip
                if points is not None:
                    self.slot_arg("int", points, env, ctx)
                self.calibrate_seen = self.calibrate_seen or not e.dry
                self.previous = None
                return Ty("record")
        return self.expr(e, env, ctx)

    def motion(self, m: ast.Motion, env, ctx) -> Ty:
        settings = self.settings
        approach = None
        for option in m.options:
            if option.name in ("approach", "tol"):
                self.slot_arg("length", option.args[0], env, ctx)
                if option.name == "tol" and m.verb != "pmove":
                    self.report("warning", "`tol` applies to `pmove` only", option.span)
                if option.name == "approach":
                    approach = option.args[0]
            else:
                settings = self.option(option, env, ctx, settings)
        for c in m.guard:
            self.slot_arg(_GUARD_SLOT[c.quantity], c.value, env, ctx)
        if m.verb in ("move", "pmove"):
            self.expect_pose(m.target, env, ctx)
        elif m.verb == "movej":
            ty = self.expr(m.target, env, ctx)
            if ty.kind not in ("joints", "tuple", "list", "any"):
                self.report("error", f"`movej` takes joint values, got {ty.text()}",
                            m.target.span, code="TypeError")  # fmt: skip
        else:
            self.slot_arg("length", m.target, env, ctx)
        if m.verb == "pmove" and settings.tool_name not in ("PEG",) and "PEG" in self.predeclared:
            self.report("warning", f"`pmove` with tool `{settings.tool_name}`: the calibration "
                        "covers the arm and the probe tool, not this tool's own errors",
                        m.span, code="NotCalibrated")  # fmt: skip
        self.goal_check(m, settings, approach, ctx)
        return RESULT

    def goal_check(self, m: ast.Motion, settings: Settings, approach, ctx) -> None:
        goal = None
        try:
            if m.verb in ("move", "pmove") and len(ctx.returns) == 0 and not ctx.in_proc:
                approach_mm = 0.0
                if approach is not None:
                    approach_mm = slot("length").coerce(self.static.evaluate(approach))
                goal = self.static._goal(m.target, self.static.globals, settings, approach_mm,
                                         m.span)  # fmt: skip
            elif m.verb == "movej" and not ctx.in_proc:
                joints = slot("joints").coerce(self.static.evaluate(m.target))
                goal = ("joints", joints)
        except (Unknowable, RclError, ArithmeticError, ValueError):
            goal = None
        if goal is None or (not isinstance(goal, tuple) and goal.moving):
            self.previous = None
            return
        if isinstance(goal, tuple):
            t6, joints = None, goal[1]
        else:
            t6, joints = goal.t6(0.0), None
        known = GoalCheck(m.verb, settings, t6, joints, self.previous, ctx.certain, ctx.caught,
                          self.calibrate_seen, m.span, bool(m.guard))  # fmt: skip
        self.previous = known
        if self.motion_check is None:
            return
        for f in self.motion_check(known):
            self.finding(f, known)

    def finding(self, f: Finding, g: GoalCheck) -> None:
        severity = f.severity
        if severity == "error":
            maybe = not g.certain or f.kind in g.caught
            if f.kind == "NotCalibrated" and g.calibrated_before:
                maybe = True
            if maybe:
                severity = "warning"
        self.report(severity, f.message, g.span, f.hint, f.kind)

    # ---- expressions -----------------------------------------------------------------------------

    def unknown(self, name, env, span, what="name") -> None:
        e = UnknownName(name, self.visible(env), span, what)
        self.report("error", e.message, span, e.hint, "NameError")

    def slot_arg(self, name: str, e, env, ctx) -> Ty:
        ty = self.expr(e, env, ctx)
        problem = slot(name).check(ty)
        if problem:
            code = "UnitError" if ty.kind in ("quantity", "number") else "TypeError"
            self.report("error", problem, e.span, code=code)
        return ty

    def expect_pose(self, e, env, ctx) -> None:
        ty = self.expr(e, env, ctx)
        if ty.kind not in ("pose", "any"):
            self.report("error", f"expected a pose, got {ty.text()}", e.span, code="TypeError")

    def expr(self, e, env, ctx) -> Ty:
        match e:
            case ast.Number():
                return NUMBER
            case ast.QuantityLit(unit=unit):
                return quantity_ty(UNITS[unit][1])
            case ast.String():
                return STRING
            case ast.Bool():
                return BOOL
            case ast.Name(id=name):
                if name in RESERVED:
                    return RESULT if name == "last" else POSE
                sym = self.lookup(env, name)
                if sym is None:
                    self.unknown(name, env, e.span)
                    return ANY
                return POSE if sym.kind in ("func", "pos") else sym.ty
            case ast.Binary(op=op, left=left, right=right):
                return self.binary(op, self.expr(left, env, ctx), self.expr(right, env, ctx), e)
            case ast.Unary(operand=operand):
                ty = self.expr(operand, env, ctx)
                if ty.kind not in ("number", "quantity", "vector", "any"):
                    self.report("error", f"cannot negate {ty.text()}", e.span, code="TypeError")
                return ty
            case ast.Compare(op=op, left=left, right=right):
                a, b = self.expr(left, env, ctx), self.expr(right, env, ctx)
                numeric = ("number", "quantity")
                if a.kind in numeric and b.kind in numeric and a != b:
                    self.report("error", f"cannot compare {a.text()} with {b.text()}", e.span,
                                code="UnitError")  # fmt: skip
                elif (
                    op not in ("==", "!=")
                    and "any" not in (a.kind, b.kind)
                    and (a.kind not in numeric or b.kind not in numeric)
                ):
                    self.report("error", f"cannot order {a.text()} and {b.text()} with `{op}`",
                                e.span, code="TypeError")  # fmt: skip
                return BOOL
            case ast.Logic(left=left, right=right):
                self.condition(left, env, ctx)
                self.condition(right, env, ctx)
                return BOOL
            case ast.Not(operand=operand):
                self.condition(operand, env, ctx)
                return BOOL
            case ast.Call():
                return self.call(e, env, ctx)
            case ast.Field(obj=obj, name=name):
                return self.field(self.expr(obj, env, ctx), name, e)
            case ast.Index(obj=obj, index=i):
                ty = self.expr(obj, env, ctx)
                self.slot_arg("int", i, env, ctx)
                if ty.kind == "vector":
                    return quantity_ty(ty.dim)
                if ty.kind == "joints":
                    return Ty("quantity", ANGLE)
                if ty.kind not in ("tuple", "list", "any"):
                    self.report("error", f"cannot index {ty.text()}", e.span, code="TypeError")
                return ANY
            case ast.TupleExpr(items=items) | ast.ListExpr(items=items):
                for x in items:
                    self.expr(x, env, ctx)
                return Ty("tuple" if isinstance(e, ast.TupleExpr) else "list")
        return ANY

    def binary(self, op, a: Ty, b: Ty, e) -> Ty:
        if "any" in (a.kind, b.kind):
            return ANY
        numeric = ("number", "quantity")
        if a.kind in numeric and b.kind in numeric:
            da = a.dim if a.kind == "quantity" else DIMENSIONLESS
            db = b.dim if b.kind == "quantity" else DIMENSIONLESS
            if op in "+-":
                if da != db:
                    verb = "add" if op == "+" else "subtract"
                    hint = None
                    if DIMENSIONLESS in (da, db):
                        hint = "give the number a unit"
                    self.report("error", f"cannot {verb} {dim_text(da)} and {dim_text(db)}",
                                e.span, hint, "UnitError")  # fmt: skip
                    return ANY
                return a
            sign = 1 if op == "*" else -1
            return quantity_ty(tuple(x + sign * y for x, y in zip(da, db, strict=True)))
        if op == "*" and a.kind == "pose" and b.kind in ("pose", "vector"):
            return b if b.kind == "vector" else POSE
        if op in "*/" and a.kind == "vector" and b.kind in numeric:
            return Ty("vector", None)
        if op == "*" and b.kind == "vector" and a.kind in numeric:
            return Ty("vector", None)
        if op in "+-" and a.kind == "vector" and b.kind == "vector":
            if a.dim is not None and b.dim is not None and a.dim != b.dim:
                self.report("error", "cannot combine vectors of different dimensions", e.span,
                            code="UnitError")  # fmt: skip
            return a
        if op == "+" and a.kind == b.kind == "string":
            return STRING
        hint = "poses compose with `*`" if "pose" in (a.kind, b.kind) else None
        self.report("error", f"cannot apply `{op}` to {a.text()} and {b.text()}", e.span, hint,
                    "TypeError")  # fmt: skip
        return ANY

    def field(self, ty: Ty, name: str, e) -> Ty:
        table = {
            "pose": _POSE_FIELD_TYPES,
            "vector": {"x": None, "y": None, "z": None},
            "result": _RESULT_FIELD_TYPES,
            "joints": {"n": NUMBER},
        }.get(ty.kind)
        if table is None:
            if ty.kind not in ("any", "record", "error"):
                self.report("error", f"{ty.text()} has no fields", e.span, code="TypeError")
            return ANY
        if name not in table:
            err = UnknownName(name, table, e.span, owner=ty.text())
            self.report("error", err.message, e.span, err.hint, "NameError")
            return ANY
        if ty.kind == "vector":
            return quantity_ty(ty.dim) if ty.dim is not None else ANY
        return table[name]

    def call(self, e: ast.Call, env, ctx) -> Ty:
        args = [self.expr(a, env, ctx) for a in e.args]
        if not isinstance(e.func, ast.Name):
            self.report("error", "only named functions and procedures can be called", e.span)
            return ANY
        name = e.func.id
        sym = self.lookup(env, name)
        if sym is None:
            self.unknown(name, env, e.func.span, "function")
            return ANY
        node = sym.node
        if isinstance(node, Builtin):
            slots = node.signature_for(len(args))
            if slots is None:
                self.report("error", f"`{name}` takes {node.arity_text()} arguments, got "
                            f"{len(args)}", e.span, code="TypeError")  # fmt: skip
                return ANY
            for s, t, a in zip(slots, args, e.args, strict=True):
                problem = s.check(t)
                if problem:
                    code = "UnitError" if t.kind in ("quantity", "number") else "TypeError"
                    self.report("error", f"`{name}`: {problem}", a.span, code=code)
            return node.return_type(args)
        if isinstance(node, (ast.Proc, ast.FuncDecl)):
            if len(args) != len(node.params):
                self.report("error", f"`{name}` takes {len(node.params)} arguments, got "
                            f"{len(args)}", e.span, code="TypeError")  # fmt: skip
                return ANY
            if isinstance(node, ast.FuncDecl):
                local = {
                    p: _Sym("param", t, node.span) for p, t in zip(node.params, args, strict=True)
                }
                return self.expr(node.body, [local, *env[-2:]], _Context(ctx.certain))
            self.called.add(name)
            return self.check_proc(node, args, env, e.span)
        if sym.ty.kind != "any":
            self.report("error", f"`{name}` is {sym.ty.text()}, not a function", e.func.span,
                        code="TypeError")  # fmt: skip
        return ANY

    def check_proc(self, node: ast.Proc, args: list[Ty], env, call_span) -> Ty:
        key = node.name
        if key in self.checking:
            return ANY
        self.checking.add(key)
        local = {p: _Sym("param", t, node.span) for p, t in zip(node.params, args, strict=True)}
        ctx = _Context(False, frozenset(), True, [])
        saved = self.previous, self.settings
        self.calls.append((node.name, call_span))
        try:
            self.block(node.body, [local, *env[-2:]], ctx)
        finally:
            self.calls.pop()
            self.checking.discard(key)
            self.previous = None
            self.settings = saved[1]
        kinds = {t for t in ctx.returns if t.kind != "any"}
        return kinds.pop() if len(kinds) == 1 else ANY


@dataclass(frozen=True, slots=True, eq=False)
class _PosHolder:
    """A position equation known to the static evaluator (its terms may still be unknown)."""

    decl: ast.PosDecl


def _factors(e) -> list:
    if isinstance(e, ast.Binary) and e.op == "*":
        return _factors(e.left) + _factors(e.right)
    return [e]
