"""Expressions: names, literals, operators and calls, and position equations solved for T6.

Evaluation is a `match` over the expression's node. `at` carries sample times (M,) while a goal is
evaluated over a motion, so that `func` terms (and the positions built on them) are sampled there.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager

import numpy as np

from ..kinematics import transforms as tf
from . import ast
from .errors import (
    RclError,
    RclRuntimeError,
    RclTypeError,
    UnitError,
    UnknownName,
    join_hint,
    joints_hint,
    method_hint,
    reading_in_samples,
)
from .host import MotionHost
from .library import Builtin, item_span, slot
from .runtime import UNKNOWN, Closure, ResultRef, Unknowable, host_call
from .scope import RESERVED, Scope
from .source import Span
from .values import (
    TIME,
    UNITS,
    Joints,
    Pose,
    Quantity,
    Vec,
    arith,
    compare,
    get_field,
    index,
    negate,
    sequence_kind,
    truthy,
    type_name,
)

__all__ = ["Evaluator", "product"]


class Evaluator:
    """Evaluates expressions in a scope.

    host: the arm (T6 and the clock are read from it). predeclared: the host's names (for BASE).
    run_proc: runs a procedure's body for a call, returning its value. last: the last motion's
    result, or None. settle: lets the queued motions finish before a reading (`now()`).
    """

    def __init__(
        self,
        host: MotionHost | None,
        predeclared: Mapping[str, object],
        *,
        run_proc: Callable[[Closure, list, Span], object],
        last: Callable[[], ResultRef | None],
        settle: Callable[[Span], None],
    ) -> None:
        self.host = host
        self.predeclared = predeclared
        self._run_proc = run_proc
        self._last = last
        self._settle = settle
        # What is being evaluated over a motion's samples ("a func term", "a position
        # equation"), innermost last: a reading of the arm has no place there.
        self._sampled: list[str] = []

    def eval(self, e: ast.Expr, scope: Scope, at=None):
        """The value of `e`; `at`: sample times (M,) while a goal is evaluated."""
        try:
            match e:
                case ast.Name(id=name):
                    return self.lookup(name, scope, e.span, at)
                case ast.Number(value=v):
                    return v
                case ast.QuantityLit(value=v, unit=unit):
                    scale, dim = UNITS[unit]
                    return Quantity(v * scale, dim)
                case ast.Binary(op=op, left=left, right=right):
                    return _arith(op, self.eval(left, scope, at), self.eval(right, scope, at), e)
                case ast.Call():
                    return self._call(e, scope, at)
                case ast.Compare(op=op, left=left, right=right):
                    return compare(op, self.eval(left, scope, at), self.eval(right, scope, at))
                case ast.Field(obj=obj, name=name):
                    return get_field(self.eval(obj, scope, at), name)
                case ast.String(value=v) | ast.Bool(value=v):
                    return v
                case ast.Unary(op=op, operand=operand):
                    v = self.eval(operand, scope, at)
                    return negate(v) if op == "-" else arith("+", _zero(v), v)
                case ast.Logic(op=op, left=left, right=right):
                    lv = truthy(self.eval(left, scope, at), f"`{op}`'s left side")
                    if (op == "and" and not lv) or (op == "or" and lv):
                        return lv
                    return truthy(self.eval(right, scope, at), f"`{op}`'s right side")
                case ast.Not(operand=operand):
                    return not truthy(self.eval(operand, scope, at), "`not`'s operand")
                case ast.Index(obj=obj, index=i):
                    return index(self.eval(obj, scope, at), self.eval(i, scope, at))
                case ast.TupleExpr(items=items):
                    # From a list: a generator would add a C call to the stack at each level.
                    return tuple([self.eval(x, scope, at) for x in items])
                case ast.ListExpr(items=items):
                    return [self.eval(x, scope, at) for x in items]
                case ast.Motion() | ast.Measure() | ast.Calibrate():
                    raise RclRuntimeError("a motion is a statement, not part of an expression")
        except RclError as err:
            raise err.located(e.span) from None
        raise RclRuntimeError(f"cannot evaluate {type(e).__name__}", e.span)

    def condition(self, expr: ast.Expr, scope: Scope, what: str) -> bool:
        try:
            return truthy(self.eval(expr, scope), what)
        except RclError as err:
            raise err.located(expr.span) from None

    def slot(self, name: str, expr: ast.Expr, scope: Scope):
        """The value of `expr` as the library's slot `name` takes it (internal units)."""
        try:
            return slot(name).coerce(self.eval(expr, scope))
        except RclError as err:
            raise err.located(item_span(expr, err)) from None

    def pose(self, expr: ast.Expr, scope: Scope, at) -> np.ndarray:
        v = self.eval(expr, scope, at)
        if not isinstance(v, Pose):
            hint = joints_hint(expr.span.text()) if isinstance(v, Joints) else None
            raise RclTypeError(f"expected a pose, got {type_name(v)}", expr.span, hint=hint)
        return v.m

    def solve(self, decl: ast.PosDecl, scope: Scope, at, approach_mm: float = 0.0) -> np.ndarray:
        """T6 = inv(L) · RHS · trsl(0, 0, -approach) · inv(TOOL) for `L * T6 * TOOL = RHS`."""
        k = decl.t6_index
        with self._sampling("a position equation"):
            m = self.pose(decl.rhs, scope, at)
            pre = [self.pose(t, scope, at) for t in decl.lhs[:k]]
            post = [self.pose(t, scope, at) for t in decl.lhs[k + 1 :]]
        if approach_mm:
            m = m @ tf.trans(0.0, 0.0, -approach_mm)
        for p in reversed(pre):
            m = tf.inv(p) @ m
        return m @ tf.inv(product(post))

    def lookup(self, name: str, scope: Scope, span: Span, at=None):
        if name in RESERVED:
            return self._reserved(name, span)
        binding = scope.lookup(name)
        if binding is None:
            raise UnknownName(name, scope.visible() | set(RESERVED), span)
        value = binding.value
        if value is UNKNOWN:
            raise Unknowable(name)
        if binding.kind == "func":
            return self._call_func(value, [self.time(at, span)], span)
        if binding.kind == "pos":
            return Pose(self.solve(value.decl, scope, at))
        return value

    def returned(self, e: ast.Expr, scope: Scope):
        """The value of `return E`, where an undeclared `nothing` is told how a procedure gives
        it."""
        if isinstance(e, ast.Name) and e.id == "nothing" and scope.lookup(e.id) is None:
            raise UnknownName(e.id, scope.visible() | set(RESERVED), e.span, returned=True)
        return self.eval(e, scope)

    def time(self, at, span: Span) -> Quantity:
        """The sample times `at`, or the host's clock now (0 s without a host)."""
        if at is not None:
            return Quantity(at, TIME)
        if self.host is None:
            return Quantity(0.0, TIME)
        return Quantity(float(host_call(self.host, lambda h: h.now(), span)), TIME)

    def _reserved(self, name: str, span: Span):
        if name in ("WORLD", "I"):
            return Pose(np.eye(4))
        if name == "BASE":
            if "BASE" in self.predeclared:
                return self.predeclared["BASE"]
            raise RclRuntimeError("this host does not report the robot's base", span)
        if name == "T6":
            return Pose(np.asarray(host_call(self.host, lambda h: h.t6(), span), dtype=float))
        last = self._last()
        if last is None:
            raise RclRuntimeError("no motion has run yet, so `last` has no value", span)
        return last

    def _call(self, e: ast.Call, scope: Scope, at):
        if not isinstance(e.func, ast.Name):
            hint = None
            if isinstance(e.func, ast.Field):
                hint = method_hint(e, sequence_kind(self.eval(e.func.obj, scope, at)))
            raise RclTypeError(
                "only named functions and procedures can be called", e.span, hint=hint
            )
        name = e.func.id
        binding = scope.lookup(name)
        if binding is None:
            raise UnknownName(name, scope.visible(), e.func.span, what="function")
        fn = binding.value
        if fn is UNKNOWN:  # before the arguments: a call nested in its own arguments stays linear
            raise Unknowable(name)
        args = [self.eval(a, scope, at) for a in e.args]
        if isinstance(fn, Builtin):
            try:
                if fn.reading:
                    return self._read(fn, args, e.span)
                return fn.call(args, sources=e.args)
            except UnitError as err:
                if err.hint is None:
                    dims = [a.dim if isinstance(a, Quantity) else None for a in args]
                    err.hint = fn.unit_hint(list(zip(e.args, dims, strict=True)))
                raise err.located(e.span) from None
            except RclError as err:
                raise err.located(e.span) from None
        if isinstance(fn, Closure):
            if fn.is_func:
                return self._call_func(fn, args, e.span)
            return self._run_proc(fn, args, e.span)
        raise RclTypeError(f"`{name}` is {type_name(fn)}, not a function", e.func.span)

    def _call_func(self, fn: Closure, args: list, span: Span):
        with self._sampling("a func term"):
            return self.eval(fn.decl.body, fn.frame(args, span))

    @contextmanager
    def _sampling(self, where: str) -> Iterator[None]:
        """Evaluate what a motion evaluates at its samples (`where`), where a reading of the arm
        is refused: each sample has a time of its own."""
        self._sampled.append(where)
        try:
            yield
        finally:
            self._sampled.pop()

    def _read(self, fn: Builtin, args: list, span: Span):
        if self._sampled:
            message, hint = reading_in_samples(fn.name, self._sampled[-1])
            raise RclRuntimeError(message, span, hint=hint)
        if self.host is None:
            what = f" ({fn.doc})" if fn.doc else ""
            raise RclRuntimeError(
                f"`{fn.name}()` reads the arm's controller{what}, and this interpreter has none",
                span,
                hint="run it in an `rclang.Session`, or give the Interpreter a MotionHost",
            )
        self._settle(span)
        return host_call(self.host, lambda h: fn.call(args, host=h), span)


def product(mats: list[np.ndarray]) -> np.ndarray:
    """The product of 4x4 transforms, in order (the identity for none)."""
    m = np.eye(4)
    for x in mats:
        m = m @ x
    return m


def _arith(op: str, a, b, e: ast.Binary):
    """`a op b`, with the hint that writes a join right when `+` is given a list or a tuple and
    another kind (`L + [x]`), which only the expression's text can write."""
    try:
        return arith(op, a, b)
    except RclTypeError as err:
        kinds = sequence_kind(a), sequence_kind(b)
        err.hint = join_hint(e, *kinds) or err.hint
        raise


def _zero(v):
    if isinstance(v, Quantity):
        return Quantity(0.0, v.dim)
    if isinstance(v, Vec):
        return Vec(np.zeros(3), v.dim)
    return 0
