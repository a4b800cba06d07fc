"""The interpreter: runs a checked program against a `MotionHost`.

Dispatch is a `match` over the AST. Every statement (and every loop iteration) costs a step; a step
limit and a cancel hook end runaway programs with a located error. Output goes through a callback;
a program has no files, network, clock or randomness of its own: time is the host's virtual clock.

Motion statements evaluate their goal, settings and guard and submit a `MotionRequest`; a motion
queues and returns. A result bound with `=` (or `last`) is read lazily: reading a field waits for
the motion.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, is_dataclass

import numpy as np

from ..controller import GuardCondition, MotionError
from ..kinematics import transforms as tf
from . import ast
from .errors import (
    AssertFailed,
    Cancelled,
    Frame,
    MotionFailed,
    RclError,
    RclRuntimeError,
    RclTypeError,
    StepLimit,
    UnitError,
    UnknownName,
    UserError,
)
from .host import (
    DEFAULT_CONFIG,
    CalibrateRequest,
    Goal,
    MotionHandle,
    MotionHost,
    MotionRequest,
    MotionResult,
    Settings,
    Wait,
)
from .library import BUILTINS, Builtin, slot
from .scope import ASSIGNABLE, RESERVED, Scope
from .source import Span
from .values import (
    ANGULAR_SPEED,
    FORCE,
    LENGTH,
    SPEED,
    TIME,
    TORQUE,
    UNITS,
    Joints,
    Pose,
    Quantity,
    Record,
    Vec,
    arith,
    compare,
    get_field,
    in_unit,
    index,
    negate,
    show,
    truthy,
    type_name,
)

__all__ = [
    "DEFAULT_STEP_LIMIT",
    "MAX_CALL_DEPTH",
    "UNKNOWN",
    "ErrorValue",
    "FuncValue",
    "Interpreter",
    "ProcValue",
    "ResultRef",
]

DEFAULT_STEP_LIMIT = 1_000_000
MAX_CALL_DEPTH = 100

_CONFIG_AXES = (("righty", "lefty"), ("above", "below"), ("noflip", "flip"))
_GUARD_QUANTITY = {
    ("force", "x"): ("force_x", "force"),
    ("force", "y"): ("force_y", "force"),
    ("force", "z"): ("force_z", "force"),
    ("force", None): ("force_norm", "force"),
    ("torque", None): ("torque_norm", "torque"),
    ("travel", None): ("travel_mm", "length"),
    ("time", None): ("time_s", "time"),
}
_GUARD_UNIT = {"force": "N", "torque": "Nm", "length": "mm", "time": "s"}


class _Unknown:
    """A value the checker cannot know before running (its evaluation stops)."""

    def __repr__(self) -> str:
        return "UNKNOWN"


UNKNOWN = _Unknown()


class Unknowable(Exception):
    """Raised when a static evaluation meets an UNKNOWN value."""


class _Return(Exception):
    def __init__(self, value) -> None:
        self.value = value


@dataclass(frozen=True, slots=True, eq=False)
class FuncValue:
    """A `func` term: an expression of its parameters, evaluated (vectorised) when read."""

    decl: ast.FuncDecl
    closure: Scope
    type_name = "a func term"

    def show(self) -> str:
        return f"<func {self.decl.name}({', '.join(self.decl.params)})>"


@dataclass(frozen=True, slots=True, eq=False)
class ProcValue:
    decl: ast.Proc
    closure: Scope
    type_name = "a procedure"

    def show(self) -> str:
        return f"<proc {self.decl.name}>"


@dataclass(frozen=True, slots=True, eq=False)
class PosValue:
    """A position equation: `lhs` terms around T6 and the right side, both unevaluated."""

    decl: ast.PosDecl
    type_name = "a position"


@dataclass(frozen=True, slots=True, eq=False)
class ErrorValue:
    """A caught error, as `except KIND as e` binds it: kind, message, line and the motion's details."""

    error: RclError
    type_name = "an error"

    def get_field(self, name: str):
        e = self.error
        plain = {
            "kind": e.kind,
            "message": e.message,
            "line": e.span.line if e.span else 0,
            "hint": e.hint or "",
        }
        if name in plain:
            return plain[name]
        details = e.motion.details if isinstance(e, MotionFailed) else {}
        if name in details:
            return to_value(details[name])
        raise UnknownName(name, [*plain, *details], owner="an error")

    def show(self) -> str:
        return f"{self.error.kind}: {self.error.message}"


#: Fields of a motion result as a program reads them.
RESULT_FIELDS = (
    "ok",
    "reason",
    "t6",
    "q",
    "config",
    "changed",
    "duration",
    "t6_nominal",
    "triggered",
    "force",
    "torque",
    "verb",
    "residual",
    "residual_angle",
    "iterations",
    "calibration_version",
    "dq_nominal",
)


def _result_field(r: MotionResult, name: str):
    precise = r.precise
    if name in ("residual", "residual_angle", "iterations", "calibration_version", "dq_nominal"):
        if precise is None:
            raise RclTypeError(f"`{name}` is reported by `pmove` only; this was a `{r.verb}`")
        return {
            "residual": lambda: Quantity(precise.residual_mm, LENGTH),
            "residual_angle": lambda: Quantity(precise.residual_rad, (0, 1, 0, 0)),
            "iterations": lambda: precise.iterations,
            "calibration_version": lambda: precise.calibration_version,
            "dq_nominal": lambda: Joints(np.asarray(precise.dq_from_nominal, dtype=float)),
        }[name]()
    wrench = r.wrench
    getters = {
        "ok": lambda: r.ok,
        "reason": lambda: r.reason,
        "t6": lambda: Pose(np.asarray(r.t6, dtype=float)),
        "q": lambda: Joints(np.asarray(r.q, dtype=float)),
        "config": lambda: r.config,
        "changed": lambda: r.config_changed,
        "duration": lambda: Quantity(r.duration_s, TIME),
        "t6_nominal": lambda: Pose(np.asarray(r.t6 if r.t6_nominal is None else r.t6_nominal)),
        "triggered": lambda: r.triggered or "",
        "force": lambda: Vec(np.zeros(3) if wrench is None else np.asarray(wrench[:3]), FORCE),
        "torque": lambda: Vec(
            np.zeros(3) if wrench is None else np.asarray(wrench[3:]) * 1000.0, TORQUE
        ),
        "verb": lambda: r.verb,
    }
    if name not in getters:
        raise UnknownName(name, RESULT_FIELDS, owner="a motion result")
    return getters[name]()


class ResultRef:
    """A motion's result as a program holds it: reading a field waits for the motion."""

    __slots__ = ("_interp", "handle", "span")
    type_name = "a motion result"

    def __init__(self, interp: Interpreter, handle: MotionHandle, span: Span | None) -> None:
        self._interp = interp
        self.handle = handle
        self.span = span

    def resolve(self) -> MotionResult:
        return self._interp._host_call(lambda h: h.result(self.handle), self.span)

    def get_field(self, name: str):
        return _result_field(self.resolve(), name)

    def show(self) -> str:
        r = self.resolve()
        return f"{r.verb}: {'ok' if r.ok else 'failed'}, reason {r.reason}, config {r.config}"


def to_value(obj):
    """A host's plain data (dataclasses, mappings, numbers, arrays) as language values."""
    if obj is None or isinstance(obj, (bool, int, float, str, Pose, Vec, Joints, Quantity, Record)):
        return obj
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj
    if isinstance(obj, Mapping):
        return Record("record", {str(k): to_value(v) for k, v in obj.items()})
    if is_dataclass(obj) and not isinstance(obj, type):
        return Record(
            type(obj).__name__, {f.name: to_value(getattr(obj, f.name)) for f in fields(obj)}
        )
    if isinstance(obj, (list, tuple)):
        return [to_value(x) for x in obj]
    return str(obj)


def _noop(_: str) -> None:
    return None


class Interpreter:
    """Runs programs; the global scope persists across `execute` calls (for a REPL).

    host: the arm (None: motion statements are errors). predeclared: the host's names (PLATE,
    mark, PEG, HOME, BASE, ...), as language values or `Builtin`s. output: receives each printed
    line. step_limit: statements (and loop iterations) before `StepLimit`. cancel: a callable
    returning True, or an object with `is_set()`, checked at every step.
    """

    def __init__(
        self,
        host: MotionHost | None = None,
        *,
        predeclared: Mapping[str, object] | None = None,
        output: Callable[[str], None] = _noop,
        step_limit: int = DEFAULT_STEP_LIMIT,
        cancel=None,
        settings: Settings | None = None,
    ) -> None:
        self.host = host
        self.output = output
        self.step_limit = step_limit
        self.steps = 0
        self._cancelled = (
            cancel.is_set if hasattr(cancel, "is_set") else cancel if cancel else (lambda: False)
        )
        self.predeclared = dict(predeclared or {})
        root = Scope()
        for name, fn in BUILTINS.items():
            root.declare(name, "builtin", fn, None)
        for name, value in self.predeclared.items():
            root.declare(name, "predeclared", value, None)
        self.globals = Scope(root)
        peg = self.predeclared.get("PEG")
        tool = peg.m if isinstance(peg, Pose) else np.eye(4)
        self.settings = settings or Settings(tool=tool)
        self.last: ResultRef | None = None
        self.depth = 0
        self._current: Span | None = None
        self._calibrated = False

    # ---- entry points ----------------------------------------------------------------------------

    def execute(self, program: ast.Program) -> None:
        """Run a program's statements in the global scope. Raises RclError (located)."""
        try:
            self._block(program.body, self.globals)
        except _Return:
            raise RclRuntimeError("`return` outside a procedure", self._current) from None
        except RecursionError:
            raise RclRuntimeError("expressions or calls nested too deeply", self._current) from None
        except RclError:
            raise
        except Exception as e:  # a user's program must never show a Python traceback
            raise RclRuntimeError(f"internal error: {type(e).__name__}: {e}", self._current) from e

    def evaluate(self, expr: ast.Expr, scope: Scope | None = None):
        """The value of one expression in the global scope (or `scope`)."""
        return self._eval(expr, scope or self.globals)

    # ---- statements ------------------------------------------------------------------------------

    def _step(self, span: Span) -> None:
        self._current = span
        self.steps += 1
        if self.steps > self.step_limit:
            raise StepLimit(
                f"the program ran {self.step_limit} steps without finishing",
                span,
                hint="a loop that never ends? the host sets the limit",
            )
        if self._cancelled():
            raise Cancelled("the program was cancelled", span)

    def _block(self, body, scope: Scope) -> None:
        for stmt in body:
            self._stmt(stmt, scope)

    def _stmt(self, stmt: ast.Stmt, scope: Scope) -> None:
        self._step(stmt.span)
        match stmt:
            case ast.Assign(name=name, value=value):
                self._assign(name, self._rvalue(value, scope), scope, stmt)
            case ast.ExprStmt(expr=expr):
                self._eval(expr, scope)
            case ast.Print(args=args):
                self.output(" ".join(show(self._eval(a, scope)) for a in args))
            case ast.If(branches=branches, orelse=orelse):
                for branch in branches:
                    if self._cond(branch.cond, scope, "`if`'s condition"):
                        self._block(branch.body, scope)
                        break
                else:
                    self._block(orelse, scope)
            case ast.While(cond=cond, body=body):
                while self._cond(cond, scope, "`while`'s condition"):
                    self._block(body, scope)
                    self._step(stmt.span)
            case ast.For():
                self._for(stmt, scope)
            case ast.Let(name=name, value=value):
                self._declare(scope, name, "let", self._rvalue(value, scope), stmt.name_span)
            case ast.Decl(kind=kind, name=name, value=value):
                v = self._eval(value, scope)
                if kind == "tool" and not isinstance(v, Pose):
                    raise RclTypeError(f"a tool is a pose, got {type_name(v)}", value.span)
                self._declare(scope, name, kind, v, stmt.name_span)
            case ast.FuncDecl(name=name):
                self._declare(scope, name, "func", FuncValue(stmt, scope), stmt.name_span)
            case ast.PosDecl(name=name):
                self._declare(scope, name, "pos", PosValue(stmt), stmt.name_span)
            case ast.Proc(name=name):
                self._declare(scope, name, "proc", ProcValue(stmt, scope), stmt.name_span)
            case ast.Return(value=value):
                raise _Return(None if value is None else self._eval(value, scope))
            case ast.Assert(cond=cond, message=message):
                if not self._cond(cond, scope, "an assertion"):
                    text = "assertion failed"
                    if message is not None:
                        text += ": " + show(self._eval(message, scope))
                    raise AssertFailed(text, stmt.span)
            case ast.Raise(message=message):
                raise UserError(show(self._eval(message, scope)), stmt.span)
            case ast.Try():
                self._try(stmt, scope)
            case ast.Setting(option=option):
                self.settings = self._apply_option(self.settings, option, scope)
            case ast.Motion() | ast.Measure() | ast.Calibrate():
                self._rvalue(stmt, scope)
            case ast.Stop(duration=duration):
                dwell = self._slot("time", duration, scope)
                self._submit(MotionRequest("stop", self.settings, dwell_s=dwell, span=stmt.span,
                                           text=self._text(stmt.span)), stmt.span)  # fmt: skip
            case ast.WaitCompleted():
                self._host_call(lambda h: h.wait(Wait("completed")), stmt.span)
            case ast.WaitTime(duration=duration):
                seconds = self._slot("time", duration, scope)
                self._host_call(lambda h: h.wait(Wait("time", duration_s=seconds)), stmt.span)
            case ast.WaitMotion(percent=percent):
                if not 0 <= percent <= 100:
                    raise RclRuntimeError("`waitfor motion` takes 0% to 100%", stmt.span)
                fraction = percent / 100.0
                self._host_call(lambda h: h.wait(Wait("motion", fraction=fraction)), stmt.span)
            case ast.Update():
                self._update(stmt, scope)
            case _:
                raise RclRuntimeError(f"cannot run {type(stmt).__name__}", stmt.span)

    def _cond(self, expr: ast.Expr, scope: Scope, what: str) -> bool:
        try:
            return truthy(self._eval(expr, scope), what)
        except RclError as err:
            raise err.located(expr.span) from None

    def _for(self, stmt: ast.For, scope: Scope) -> None:
        first = self._eval(stmt.start, scope)
        last = self._eval(stmt.stop, scope)
        for end, v in ((stmt.start, first), (stmt.stop, last)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or float(v) != int(v):
                raise RclTypeError(f"`for` counts whole numbers, got {show(v)}", end.span)
        binding = self._declare(scope, stmt.var, "loop", int(first), stmt.span)
        i = int(first)
        while i <= int(last):
            binding.value = i
            self._block(stmt.body, scope)
            i += 1
            if i <= int(last):
                self._step(stmt.span)

    def _try(self, stmt: ast.Try, scope: Scope) -> None:
        try:
            self._block(stmt.body, scope)
        except RclError as e:
            if not e.catchable:
                raise
            kinds = set(e.kinds)
            for handler in stmt.handlers:
                if not handler.kinds or kinds & set(handler.kinds):
                    self._step(handler.span)
                    if handler.name is not None:
                        scope.declare(handler.name, "let", ErrorValue(e), handler.span)
                    self._block(handler.body, scope)
                    return
            raise

    # ---- names -----------------------------------------------------------------------------------

    def _declare(self, scope: Scope, name: str, kind: str, value, span: Span):
        existing = scope.lookup(name)
        if name in RESERVED:
            raise RclRuntimeError(f"`{name}` is reserved: {RESERVED[name]}", span)
        if existing is not None and existing.kind in ("predeclared", "builtin"):
            raise RclRuntimeError(
                f"`{name}` is provided by the host and cannot be redeclared", span
            )
        return scope.declare(name, kind, value, span)

    def _assign(self, name: str, value, scope: Scope, stmt) -> None:
        binding = scope.lookup(name)
        if binding is None:
            self._declare(scope, name, "let", value, stmt.name_span)
            return
        if binding.kind not in ASSIGNABLE:
            raise RclRuntimeError(f"cannot assign to `{name}`, a {binding.kind}", stmt.name_span)
        binding.value = value
        if binding.kind == "var" and self.host is not None:
            self._host_call(lambda h: h.var_changed(name), stmt.span)

    def _lookup(self, name: str, scope: Scope, span: Span, at=None):
        if name in RESERVED:
            return self._reserved(name, span)
        binding = scope.lookup(name)
        if binding is None:
            raise UnknownName(name, scope.visible() | set(RESERVED), span)
        value = binding.value
        if value is UNKNOWN:
            raise Unknowable(name)
        if binding.kind == "func":
            return self._call_func(value, [self._time(at, span)], span)
        if binding.kind == "pos":
            return Pose(self._solve(value.decl, scope, at, span))
        return value

    def _reserved(self, name: str, span: Span):
        if name in ("WORLD", "I"):
            return Pose(np.eye(4))
        if name == "BASE":
            if "BASE" in self.predeclared:
                return self.predeclared["BASE"]
            raise RclRuntimeError("this host does not report the robot's base", span)
        if name == "T6":
            return Pose(np.asarray(self._host_call(lambda h: h.t6(), span), dtype=float))
        if self.last is None:
            raise RclRuntimeError("no motion has run yet, so `last` has no value", span)
        return self.last

    def _time(self, at, span: Span) -> Quantity:
        if at is not None:
            return Quantity(at, TIME)
        if self.host is None:
            return Quantity(0.0, TIME)
        return Quantity(float(self._host_call(lambda h: h.now(), span)), TIME)

    # ---- expressions -----------------------------------------------------------------------------

    def _eval(self, e: ast.Expr, scope: Scope, at=None):
        """`at`: sample times (M,) while a goal is evaluated, so `func` terms see them."""
        try:
            match e:
                case ast.Name(id=name):
                    return self._lookup(name, scope, e.span, at)
                case ast.Number(value=v):
                    return v
                case ast.QuantityLit(value=v, unit=unit):
                    scale, dim = UNITS[unit]
                    return Quantity(v * scale, dim)
                case ast.Binary(op=op, left=left, right=right):
                    return arith(op, self._eval(left, scope, at), self._eval(right, scope, at))
                case ast.Call():
                    return self._call(e, scope, at)
                case ast.Compare(op=op, left=left, right=right):
                    return compare(op, self._eval(left, scope, at), self._eval(right, scope, at))
                case ast.Field(obj=obj, name=name):
                    return get_field(self._eval(obj, scope, at), name)
                case ast.String(value=v) | ast.Bool(value=v):
                    return v
                case ast.Unary(op=op, operand=operand):
                    v = self._eval(operand, scope, at)
                    return negate(v) if op == "-" else arith("+", _zero(v), v)
                case ast.Logic(op=op, left=left, right=right):
                    lv = truthy(self._eval(left, scope, at), f"`{op}`'s left side")
                    if (op == "and" and not lv) or (op == "or" and lv):
                        return lv
                    return truthy(self._eval(right, scope, at), f"`{op}`'s right side")
                case ast.Not(operand=operand):
                    return not truthy(self._eval(operand, scope, at), "`not`'s operand")
                case ast.Index(obj=obj, index=i):
                    return index(self._eval(obj, scope, at), self._eval(i, scope, at))
                case ast.TupleExpr(items=items):
                    return tuple(self._eval(x, scope, at) for x in items)
                case ast.ListExpr(items=items):
                    return [self._eval(x, scope, at) for x in items]
                case ast.Motion() | ast.Measure() | ast.Calibrate():
                    raise RclRuntimeError("a motion is a statement, not part of an expression")
        except RclError as err:
            raise err.located(e.span) from None
        raise RclRuntimeError(f"cannot evaluate {type(e).__name__}", e.span)

    def _call(self, e: ast.Call, scope: Scope, at):
        if not isinstance(e.func, ast.Name):
            raise RclTypeError("only named functions and procedures can be called", e.func.span)
        name = e.func.id
        binding = scope.lookup(name)
        if binding is None:
            raise UnknownName(name, scope.visible(), e.func.span, what="function")
        args = [self._eval(a, scope, at) for a in e.args]
        fn = binding.value
        if fn is UNKNOWN:
            raise Unknowable(name)
        if isinstance(fn, Builtin):
            try:
                return fn.call(args)
            except RclError as err:
                raise err.located(e.span) from None
        if isinstance(fn, FuncValue):
            return self._call_func(fn, args, e.span)
        if isinstance(fn, ProcValue):
            return self._call_proc(fn, args, e.span)
        raise RclTypeError(f"`{name}` is {type_name(fn)}, not a function", e.func.span)

    def _call_func(self, fn: FuncValue, args: list, span: Span):
        decl = fn.decl
        if len(args) != len(decl.params):
            raise RclTypeError(
                f"`{decl.name}` takes {len(decl.params)} arguments, got {len(args)}", span
            )
        local = Scope(fn.closure)
        for p, a in zip(decl.params, args, strict=True):
            local.declare(p, "param", a, decl.span)
        return self._eval(decl.body, local)

    def _call_proc(self, proc: ProcValue, args: list, span: Span):
        decl = proc.decl
        if len(args) != len(decl.params):
            raise RclTypeError(
                f"`{decl.name}` takes {len(decl.params)} arguments, got {len(args)}", span
            )
        if self.depth >= MAX_CALL_DEPTH:
            raise RclRuntimeError(f"procedure calls nested deeper than {MAX_CALL_DEPTH}", span)
        local = Scope(proc.closure)
        for p, a in zip(decl.params, args, strict=True):
            local.declare(p, "param", a, decl.span)
        self.depth += 1
        try:
            self._block(decl.body, local)
        except _Return as r:
            return r.value
        except RclError as err:
            err.frames.append(Frame(decl.name, span))
            raise
        finally:
            self.depth -= 1
            self._current = span
        return None

    def _slot(self, name: str, expr: ast.Expr, scope: Scope):
        try:
            return slot(name).coerce(self._eval(expr, scope))
        except RclError as err:
            raise err.located(expr.span) from None

    # ---- goals -----------------------------------------------------------------------------------

    def _solve(self, decl: ast.PosDecl, scope: Scope, at, span: Span, approach_mm: float = 0.0):
        """T6 = inv(L) · RHS · trsl(0, 0, -approach) · inv(TOOL) for `L * T6 * TOOL = RHS`."""
        k = next(i for i, t in enumerate(decl.lhs) if isinstance(t, ast.Name) and t.id == "T6")
        rhs = self._pose(decl.rhs, scope, at)
        pre = [self._pose(t, scope, at) for t in decl.lhs[:k]]
        post = [self._pose(t, scope, at) for t in decl.lhs[k + 1 :]]
        m = rhs
        if approach_mm:
            m = m @ tf.trans(0.0, 0.0, -approach_mm)
        for p in reversed(pre):
            m = tf.inv(p) @ m
        tool = _product(post)
        return m @ tf.inv(tool)

    def _pose(self, expr: ast.Expr, scope: Scope, at) -> np.ndarray:
        v = self._eval(expr, scope, at)
        if not isinstance(v, Pose):
            raise RclTypeError(f"expected a pose, got {type_name(v)}", expr.span)
        return v.m

    def _goal(self, target: ast.Expr, scope: Scope, settings: Settings, approach_mm: float,
              span: Span) -> Goal:  # fmt: skip
        """The goal of `move TARGET`: a position equation, or a pose for the current tool."""
        decl = None
        if isinstance(target, ast.Name):
            binding = scope.lookup(target.id)
            if binding is not None and binding.kind == "pos" and binding.value is not UNKNOWN:
                decl = binding.value.decl
        if decl is None:
            tool_ast = ast.Name("__tool__", target.span)
            decl = ast.PosDecl(
                "", (ast.Name("T6", target.span), tool_ast), target, target.span, target.span
            )
            tool = settings.tool
            tool_name = settings.tool_name
        else:
            k = next(i for i, t in enumerate(decl.lhs) if isinstance(t, ast.Name) and t.id == "T6")
            tool = _product([self._pose(t, scope, None) for t in decl.lhs[k + 1 :]])
            tool_name = " * ".join(_term_text(t) for t in decl.lhs[k + 1 :]) or "flange"
        terms = _names_in(decl, scope)
        latched = Scope(scope)
        latched.declare("__tool__", "const", Pose(tool), span)
        reads = set()
        moving = False
        for name in terms:
            b = scope.lookup(name)
            if b is None:
                continue
            if b.kind == "hold":
                latched.declare(name, "hold", b.value, b.span)
            elif b.kind == "var":
                reads.add(name)
            elif b.kind == "func":
                moving = True
        start_t = self._time(None, span).value

        def at(t_s: np.ndarray) -> np.ndarray:
            t = np.asarray(t_s, dtype=float)
            m = self._solve(decl, latched, t if moving else None, span, approach_mm)
            return np.broadcast_to(m, (*t.shape, 4, 4)) if m.ndim == 2 else m

        # Evaluate once now, so a bad goal fails at the statement, not later inside the planner.
        at(np.array([start_t]))
        return Goal(at, tool, tool_name, moving, frozenset(reads), self._text(target.span), span)

    def _update(self, stmt: ast.Update, scope: Scope) -> None:
        """`update TERM from POS`: TERM = inv(A) · (L · T6 · TOOL) · inv(B) for RHS = A·TERM·B."""
        binding = scope.lookup(stmt.pos)
        if binding is None or binding.kind != "pos":
            raise RclTypeError(f"`{stmt.pos}` is not a position equation", stmt.span)
        decl = binding.value.decl
        factors = _factors(decl.rhs)
        hits = [i for i, f in enumerate(factors) if isinstance(f, ast.Name) and f.id == stmt.term]
        if len(hits) != 1:
            raise RclRuntimeError(
                f"`{stmt.term}` must appear once as a term of `{stmt.pos}`'s right side", stmt.span
            )
        term = scope.lookup(stmt.term)
        if term is None or term.kind not in ASSIGNABLE:
            raise RclRuntimeError(f"`{stmt.term}` cannot be updated: declare it `var`", stmt.span)
        k = next(i for i, t in enumerate(decl.lhs) if isinstance(t, ast.Name) and t.id == "T6")
        t6 = np.asarray(self._host_call(lambda h: h.t6(), stmt.span), dtype=float)
        lhs = _product(
            [self._pose(t, scope, None) for t in decl.lhs[:k]]
            + [t6]
            + [self._pose(t, scope, None) for t in decl.lhs[k + 1 :]]
        )
        i = hits[0]
        a = _product([self._pose(f, scope, None) for f in factors[:i]])
        b = _product([self._pose(f, scope, None) for f in factors[i + 1 :]])
        term.value = Pose(tf.inv(a) @ lhs @ tf.inv(b))
        if term.kind == "var":
            self._host_call(lambda h: h.var_changed(stmt.term), stmt.span)

    # ---- motions and the cell's commands ---------------------------------------------------------

    def _rvalue(self, e: ast.Expr, scope: Scope):
        match e:
            case ast.Motion():
                return self._motion(e, scope)
            case ast.Measure():
                tip = self._host_call(lambda h: h.measure_tip(), e.span)
                return Vec(np.asarray(tip, dtype=float), LENGTH)
            case ast.Calibrate():
                return self._calibrate(e, scope)
        return self._eval(e, scope)

    def _motion(self, m: ast.Motion, scope: Scope) -> ResultRef:
        settings = self.settings
        approach_mm = 0.0
        tol_mm = None
        for option in m.options:
            if option.name == "approach":
                approach_mm = self._slot("length", option.args[0], scope)
            elif option.name == "tol":
                tol_mm = self._slot("length", option.args[0], scope)
            else:
                settings = self._apply_option(settings, option, scope)
        guard = tuple(self._guard(c, scope) for c in m.guard)
        text = self._text(m.span)
        if m.verb in ("move", "pmove"):
            goal = self._goal(m.target, scope, settings, approach_mm, m.span)
            request = MotionRequest(m.verb, settings, goal=goal, guard=guard, tol_mm=tol_mm,
                                    span=m.span, text=text)  # fmt: skip
        elif m.verb == "movej":
            q = self._eval(m.target, scope)
            try:
                joints = slot("joints").coerce(q)
            except RclError as err:
                raise err.located(m.target.span) from None
            request = MotionRequest("movej", settings, joints_rad=joints, guard=guard,
                                    span=m.span, text=text)  # fmt: skip
        else:
            distance = self._slot("length", m.target, scope)
            request = MotionRequest("depart", settings, distance_mm=distance, guard=guard,
                                    span=m.span, text=text)  # fmt: skip
        handle = self._submit(request, m.span)
        self.last = ResultRef(self, handle, m.span)
        return self.last

    def _submit(self, request: MotionRequest, span: Span) -> MotionHandle:
        return self._host_call(lambda h: h.submit(request), span)

    def _guard(self, c: ast.GuardCond, scope: Scope) -> GuardCondition:
        quantity, slot_name = _GUARD_QUANTITY[(c.quantity, c.axis)]
        internal = self._slot(slot_name, c.value, scope)
        unit = _GUARD_UNIT[slot_name]
        dims = {"force": FORCE, "torque": TORQUE, "length": LENGTH, "time": TIME}[slot_name]
        threshold = float(in_unit(Quantity(internal, dims), unit))
        return GuardCondition(quantity, c.op, threshold)

    def _calibrate(self, c: ast.Calibrate, scope: Scope):
        tool = self._lookup(c.tool, scope, c.span)
        plate = self._lookup(c.plate, scope, c.span)
        if not isinstance(tool, Pose) or not isinstance(plate, Pose):
            raise RclTypeError("`calibrate` needs a tool and a plate, both poses", c.span)
        points = 50 if c.points is None else self._slot("int", c.points, scope)
        request = CalibrateRequest(c.tool, tool.m, c.plate, plate.m, points, c.dry, c.span)
        report = self._host_call(lambda h: h.calibrate(request), c.span)
        self._calibrated = self._calibrated or not c.dry
        return to_value(report)

    def _apply_option(self, s: Settings, option: ast.Option, scope: Scope) -> Settings:
        name = option.name
        if name == "mode":
            return _replace(s, mode=option.words[0])
        if name == "config":
            return _replace(s, config=_merge_config(s.config, option.words, option.span))
        if name == "tool":
            tool_name = option.words[0]
            v = self._lookup(tool_name, scope, option.span)
            if not isinstance(v, Pose):
                raise RclTypeError(f"`{tool_name}` is {type_name(v)}, not a tool", option.span)
            return _replace(s, tool_name=tool_name, tool=v.m)
        if name == "transition":
            return _replace(s, transition_s=self._slot("time", option.args[0], scope))
        if name == "speed":
            changes = {}
            for i, arg in enumerate(option.args):
                v = self._eval(arg, scope)
                dim = v.dim if isinstance(v, Quantity) else (SPEED if i == 0 else ANGULAR_SPEED)
                if dim == SPEED:
                    changes["speed_mm_s"] = self._slot("speed", arg, scope)
                elif dim == ANGULAR_SPEED:
                    changes["speed_rad_s"] = self._slot("angular_speed", arg, scope)
                else:
                    raise UnitError(f"a speed is mm/s or deg/s, got {type_name(v)}", arg.span)
            return _replace(s, **changes)
        raise RclRuntimeError(f"`{name}` applies to one motion only", option.span)

    # ---- the host --------------------------------------------------------------------------------

    def _host_call(self, fn, span: Span | None):
        """Call the host, turning its motion errors into located ones."""
        if self.host is None:
            raise RclRuntimeError("this session has no arm to move", span)
        try:
            return fn(self.host)
        except MotionError as e:
            notes = []
            request = e.details.get("request")
            if isinstance(request, MotionRequest) and request.span not in (None, span):
                notes.append(f"the motion was queued at {request.span}: {request.text}")
            raise MotionFailed(e, span, notes=notes, hint=e.details.get("hint")) from None

    def _text(self, span: Span | None) -> str:
        if span is None or span.source is None:
            return ""
        line = span.source.line(span.line)
        end = span.end_col if span.end_line == span.line else len(line) + 1
        return line[span.col - 1 : end - 1]


def _zero(v):
    if isinstance(v, Quantity):
        return Quantity(0.0, v.dim)
    if isinstance(v, Vec):
        return Vec(np.zeros(3), v.dim)
    return 0


def _product(mats: list[np.ndarray]) -> np.ndarray:
    m = np.eye(4)
    for x in mats:
        m = m @ x
    return m


def _replace(s: Settings, **changes) -> Settings:
    values = {f.name: getattr(s, f.name) for f in fields(s)}
    values.update(changes)
    return Settings(**values)


def _merge_config(current: tuple[str, ...], words: tuple[str, ...], span: Span) -> tuple[str, ...]:
    if "auto" in words:
        if len(words) > 1:
            raise RclRuntimeError("`auto` stands alone: the configuration nearest the arm", span)
        return ("auto",)
    merged = list(DEFAULT_CONFIG if current == ("auto",) else current)
    for axis, pair in enumerate(_CONFIG_AXES):
        chosen = [w for w in words if w in pair]
        if len(chosen) > 1:
            raise RclRuntimeError(f"choose one of {' and '.join(pair)}, not both", span)
        if chosen:
            merged[axis] = chosen[0]
    return tuple(merged)


def _factors(e: ast.Expr) -> list[ast.Expr]:
    """The terms of a product `A * B * C`, in order."""
    if isinstance(e, ast.Binary) and e.op == "*":
        return _factors(e.left) + _factors(e.right)
    return [e]


def _term_text(e: ast.Expr) -> str:
    return e.id if isinstance(e, ast.Name) else "term"


def _names_in(node, scope: Scope, seen=None) -> list[str]:
    """Names a goal reads, through the position equations it refers to."""
    seen = set() if seen is None else seen
    out = []
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, ast.Name):
            if n.id in seen:
                continue
            seen.add(n.id)
            out.append(n.id)
            b = scope.lookup(n.id)
            if b is not None and b.kind == "pos":
                stack.append(b.value.decl)
        elif isinstance(n, ast.Call):
            stack.extend(n.args)
            stack.append(n.func)
        elif isinstance(n, (ast.Binary, ast.Compare, ast.Logic)):
            stack.extend((n.left, n.right))
        elif isinstance(n, (ast.Unary, ast.Not)):
            stack.append(n.operand)
        elif isinstance(n, ast.Field):
            stack.append(n.obj)
        elif isinstance(n, ast.Index):
            stack.extend((n.obj, n.index))
        elif isinstance(n, (ast.TupleExpr, ast.ListExpr)):
            stack.extend(n.items)
        elif isinstance(n, ast.PosDecl):
            stack.extend(n.lhs)
            stack.append(n.rhs)
    return out
