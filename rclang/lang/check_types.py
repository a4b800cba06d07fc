"""The static pass's types: what each expression is (`Ty`), with units, and the diagnostics found on
the way.

Names resolve through `env`, a list of scopes (dicts of `Sym`) innermost first. A dimension
mismatch among literals, constants and expressions over them is a `UnitError`, naming both units.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass

from . import ast
from .errors import (
    ERROR_FIELDS,
    SEQUENCES,
    Frame,
    RclError,
    RclRuntimeError,
    RclTypeError,
    UnknownName,
    error_has_no_field,
    join_hint,
    joints_hint,
    method_hint,
    reading_in_samples,
    slash_units,
)
from .library import (
    ANY,
    BOOL,
    JOINTS,
    NUMBER,
    POSE,
    STRING,
    Builtin,
    Slot,
    Ty,
    item_span,
    quantity_ty,
    sequence_ty,
    slot,
)
from .runtime import RESULT_FIELDS, UNKNOWN
from .scope import ASSIGNABLE, RESERVED
from .source import Diagnostic, Span
from .values import (
    ANGLE,
    ANGULAR_SPEED,
    DIMENSIONLESS,
    FIELDS,
    FORCE,
    LENGTH,
    SPEED,
    TIME,
    TORQUE,
    UNITS,
    Dim,
    Quantity,
    combine_dims,
    dim_text,
    equality_hint,
    index,
    mismatch_hint,
    plural,
    show,
    whole_index,
)

__all__ = [
    "RESULT",
    "ExprTypes",
    "Reporter",
    "Sym",
    "call_note",
    "field_types",
    "lookup",
    "merge_types",
    "restore_types",
    "types_of",
]

RESULT = Ty("result")
_POSE_FIELD_TYPES = {
    "p": Ty("vector", LENGTH),
    "x": Ty("quantity", LENGTH),
    "y": Ty("quantity", LENGTH),
    "z": Ty("quantity", LENGTH),
    "rpy": Ty("tuple", item=Ty("quantity", ANGLE)),
    "roll": Ty("quantity", ANGLE),
    "pitch": Ty("quantity", ANGLE),
    "yaw": Ty("quantity", ANGLE),
    "eul": Ty("tuple", item=Ty("quantity", ANGLE)),
    "xaxis": Ty("vector", DIMENSIONLESS),
    "yaxis": Ty("vector", DIMENSIONLESS),
    "zaxis": Ty("vector", DIMENSIONLESS),
}
# In the order the language lists the fields (the completer offers them so).
assert tuple(_POSE_FIELD_TYPES) == FIELDS["pose"]
_RESULT_FIELD_TYPES = {
    "ok": BOOL,
    "reason": STRING,
    "t6": POSE,
    "q": JOINTS,
    "config": STRING,
    "changed": BOOL,
    "duration": Ty("quantity", TIME),
    "t6_nominal": POSE,
    "triggered": STRING,
    "force": Ty("vector", FORCE),
    "torque": Ty("vector", TORQUE),
    "verb": STRING,
    "precise": BOOL,
    "residual": Ty("quantity", LENGTH),
    "residual_angle": Ty("quantity", ANGLE),
    "iterations": NUMBER,
    "calibration_version": ANY,
    "dq_nominal": JOINTS,
}
assert tuple(_RESULT_FIELD_TYPES) == RESULT_FIELDS
_ERROR_FIELD_TYPES = {"kind": STRING, "message": STRING, "line": NUMBER, "hint": STRING}
assert tuple(_ERROR_FIELD_TYPES) == ERROR_FIELDS


def field_types(ty: Ty) -> dict[str, Ty] | None:
    """The fields a value of type `ty` has, each with its type (ANY where it is not known); None
    for a type whose fields are not known (a record the host did not declare, any value) or that
    has none."""
    if ty.kind == "record" and ty.shape is not None:
        return {k: ANY if v is None else Ty("record", shape=v) for k, v in ty.shape.items()}
    if ty.kind == "error" and ty.kinds:
        return _ERROR_FIELD_TYPES
    if ty.kind == "vector":
        item = quantity_ty(ty.dim) if ty.dim is not None else ANY
        return dict.fromkeys(FIELDS["vector"], item)
    return {"pose": _POSE_FIELD_TYPES, "result": _RESULT_FIELD_TYPES, "joints": {"n": NUMBER}}.get(
        ty.kind
    )


@dataclass
class Sym:
    """A name as the checker knows it: its kind, type, declaration and (for builtins, funcs,
    procs and positions) the node or value behind it."""

    kind: str
    ty: Ty
    span: Span | None
    node: object = None


def _dim(ty: Ty) -> Dim:
    return ty.dim if ty.kind == "quantity" else DIMENSIONLESS


def call_note(name: str, span: Span | None) -> str | None:
    """The note naming a call of procedure or func `name` at `span`, as the run notes it."""
    return None if span is None else str(Frame(name, span))


def lookup(env, name) -> Sym | None:
    for scope in env:
        if name in scope:
            return scope[name]
    return None


# ---- flow of types -------------------------------------------------------------------------------
# An assignment gives its name the assigned value's type from there on. Where control flow joins
# (after an `if`, a loop, a `try`), a name keeps its type only if every way there agrees on it;
# otherwise its type is unknown, so the checker neither misses nor invents a unit error.


def types_of(env) -> dict[int, tuple[Sym, Ty]]:
    return {
        id(sym): (sym, sym.ty) for scope in env for sym in scope.values() if sym.kind in ASSIGNABLE
    }


def restore_types(types: dict[int, tuple[Sym, Ty]]) -> None:
    for sym, ty in types.values():
        sym.ty = ty


def merge_types(
    before: dict[int, tuple[Sym, Ty]], outcomes: list[dict[int, tuple[Sym, Ty]]]
) -> None:
    for key, (sym, _ty) in before.items():
        seen = {outcome[key][1] for outcome in outcomes if key in outcome}
        sym.ty = seen.pop() if len(seen) == 1 else ANY


#: Said of an error the check finds where a `try` around it catches its kind.
_BEFORE_THE_RUN = (
    "a `try` catches only what happens at run time; this is found before the program runs"
)


class Reporter:
    """Collects diagnostics once each; `frames` the notes of the procedure calls and the loop
    passes being checked, outermost first, which a finding there names as the run does,
    innermost first; `followed` how many of them are followed with their values known (a call
    with known arguments, a loop's pass), where each finding of a kind at one place is reported
    once: for the first that has it; `caught` the kinds the `try`s around the statement being
    checked catch."""

    def __init__(self) -> None:
        self.diags: dict[tuple, Diagnostic] = {}
        self.frames: list[str] = []
        self.followed = 0
        self.caught: frozenset[str] = frozenset()
        # On a loop's pass followed, whether the statement being checked surely runs (None:
        # not on one): an error only that pass has is the run's only if it runs there and no
        # `try` catches it, as a motion's failure is.
        self.pass_certain: bool | None = None
        self.errors_seen = 0  # errors reported, repeats included
        self.kinds_seen: dict[str, int] = {}  # findings reported of each kind, repeats included
        self._in_passes: set[tuple] = set()  # (severity, kind, span) found where followed

    def report(self, severity, message, span, hint=None, code="", notes=(), figure=None) -> None:
        self.errors_seen += severity == "error"
        self.kinds_seen[code] = self.kinds_seen.get(code, 0) + 1
        on_a_pass = severity == "error" and self.pass_certain is not None
        if on_a_pass and (not self.pass_certain or code in self.caught):
            severity = "warning"
        key = (severity, message, span)
        if key in self.diags or not self._first_on_a_pass(severity, code, span):
            return
        notes = (*notes, *reversed(self.frames))
        if severity == "error" and code in self.caught:
            # An error in the program itself: no run reaches the handler that seems to take it.
            notes = (*notes, _BEFORE_THE_RUN)
        self.diags[key] = Diagnostic(severity, message, span, hint, code, notes, figure)

    def _first_on_a_pass(self, severity, code, span) -> bool:
        """Whether a finding is the first of its kind at its place on the calls and loop passes
        followed (True outside them): the run stops at the first."""
        if not self.followed:
            return True
        once = (severity, code, span)
        if once in self._in_passes:
            return False
        self._in_passes.add(once)
        return True

    @contextmanager
    def within(self, note: str | None, *, followed: bool = False):
        """Check inside a procedure call or a loop's pass that a finding there names by `note`
        (None: nothing to name); `followed`: with its values known."""
        if note is not None:
            self.frames.append(note)
        self.followed += followed
        try:
            yield
        finally:
            self.followed -= followed
            if note is not None:
                self.frames.pop()

    @contextmanager
    def apart(self):
        """Report into a table of its own, yielded, for `merge` once the block it is about has
        been checked as usual."""
        outer = self.diags, self._in_passes
        self.diags, self._in_passes = {}, set()
        try:
            yield self.diags
        finally:
            self.diags, self._in_passes = outer

    def merge(self, followed: dict[tuple, Diagnostic]) -> None:
        """Add what following a loop's passes found (a table from `apart`) to what checking its
        body once, for any pass, found: a finding both found stays as that check gave it,
        without a pass's note, unless the pass makes an error of its warning."""
        for (severity, message, span), d in followed.items():
            if (severity, message, span) in self.diags or ("error", message, span) in self.diags:
                continue
            if self._first_on_a_pass(severity, d.code, span):
                self.diags.pop(("warning", message, span), None)
                self.diags[severity, message, span] = d

    def in_order(self) -> tuple[Diagnostic, ...]:
        """The diagnostics in source order."""
        return tuple(
            sorted(
                self.diags.values(),
                key=lambda d: (d.span.line, d.span.col) if d.span else (0, 0),
            )
        )


class ExprTypes:
    """Types expressions. `call_proc(node, args, values, env, span)` checks a procedure's body
    for a call with the arguments' types (and their values, when all are known before running:
    else None) and returns the type it returns."""

    def __init__(self, reporter: Reporter, call_proc: Callable[..., Ty]) -> None:
        self.reporter = reporter
        self.report = reporter.report
        self._call_proc = call_proc
        self._expanding: set[int] = set()  # the funcs whose bodies are being typed, by id
        # What is being typed that a motion evaluates at its samples, innermost last.
        self._sampled: list[str] = []
        #: The value of an expression if it is known before running (else UNKNOWN), and where
        #: the statement being typed stands: sure to run once reached; where the static pass
        #: knows its names' values (not in a procedure checked for any arguments).
        self.known: Callable[[ast.Expr], object] = lambda e: UNKNOWN
        self.certain = True
        self.values_known = True

    @contextmanager
    def sampled(self, where: str):
        """Type expressions that a motion evaluates at its samples (`a func term`, `a position
        equation`), where a reading of the arm such as `now()` is refused."""
        self._sampled.append(where)
        try:
            yield
        finally:
            self._sampled.pop()

    def unknown(self, name, env, span, what="name", *, returned=False) -> None:
        visible = set(RESERVED)
        for scope in env:
            visible.update(scope)
        e = UnknownName(name, visible, span, what, returned=returned)
        self.report("error", e.message, span, e.hint, "NameError")

    def returned(self, e, env) -> Ty:
        """The type of `return E`'s value, where an undeclared `nothing` is told how a procedure
        gives it."""
        if isinstance(e, ast.Name) and e.id == "nothing" and lookup(env, e.id) is None:
            self.unknown(e.id, env, e.span, returned=True)
            return ANY
        return self.expr(e, env)

    def slot_arg(self, name: str, e, env) -> Ty:
        ty = self.expr(e, env)
        problem = slot(name).check(ty)
        if problem:
            code = "UnitError" if ty.kind in ("quantity", "number") else "TypeError"
            self.report("error", problem, e.span, code=code)
        return ty

    def known_here(self, e):
        """`e`'s value known before running, or UNKNOWN: a procedure checked for any arguments
        does not know its parameters, nor a func term the time."""
        if not self.values_known or self._sampled:
            return UNKNOWN
        return self.known(e)

    def refused(self, message: str, span, kind: str, hint: str | None = None, notes=()) -> None:
        """A value known before running that the run refuses with an error of `kind`: an error
        where the statement being checked runs once reached and no `try` around it catches the
        kind, else a warning."""
        maybe = not self.certain or kind in self.reporter.caught
        self.report("warning" if maybe else "error", message, span, hint, kind, notes)

    def expect_pose(self, e, env) -> None:
        ty = self.expr(e, env)
        if ty.kind not in ("pose", "any"):
            hint = joints_hint(e.span.text()) if ty.kind == "joints" else None
            self.report("error", f"expected a pose, got {ty.text()}", e.span, hint, "TypeError")

    def condition(self, e, env) -> None:
        ty = self.expr(e, env)
        if ty.kind not in ("bool", "any"):
            self.report("error", f"a condition must be true or false, got {ty.text()}", e.span,
                        code="TypeError")  # fmt: skip

    def expr(self, e, env) -> Ty:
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
                sym = lookup(env, name)
                if sym is None:
                    self.unknown(name, env, e.span)
                    return ANY
                if sym.kind == "func" and isinstance(sym.node, ast.FuncDecl):
                    return self._func_term(sym.node, env, e.span)
                return POSE if sym.kind == "pos" else sym.ty
            case ast.Binary(op=op, left=left, right=right):
                if op == "/" and self._unit_after_slash(left, right, env):
                    return ANY
                if op == "*":
                    self._position_in_product(left, right, env)
                    self._position_in_product(right, None, env)
                return self._binary(op, self.expr(left, env), self.expr(right, env), e)
            case ast.Unary(operand=operand):
                ty = self.expr(operand, env)
                if ty.kind not in ("number", "quantity", "vector", "any"):
                    self.report("error", f"cannot negate {ty.text()}", e.span, code="TypeError")
                return ty
            case ast.Compare(op=op, left=left, right=right):
                a, b = self.expr(left, env), self.expr(right, env)
                numeric = ("number", "quantity")
                geometric = [t for t in (a, b) if t.kind in ("pose", "vector", "joints")]
                if a.kind in numeric and b.kind in numeric and a != b:
                    self.report("error", f"cannot compare {a.text()} with {b.text()}", e.span,
                                code="UnitError")  # fmt: skip
                elif geometric and op in ("==", "!="):
                    self.report("error", f"cannot compare {geometric[0].text()} with `{op}`",
                                e.span, equality_hint(geometric[0].kind == "joints"),
                                code="TypeError")  # fmt: skip
                elif (
                    op not in ("==", "!=")
                    and "any" not in (a.kind, b.kind)
                    and (a.kind not in numeric or b.kind not in numeric)
                ):
                    self.report("error", f"cannot order {a.text()} and {b.text()} with `{op}`",
                                e.span, code="TypeError")  # fmt: skip
                return BOOL
            case ast.Logic(left=left, right=right):
                self.condition(left, env)
                self.condition(right, env)
                return BOOL
            case ast.Not(operand=operand):
                self.condition(operand, env)
                return BOOL
            case ast.Call():
                return self._call(e, env)
            case ast.Field(obj=obj, name=name):
                return self._field(self.expr(obj, env), name, e)
            case ast.Index(obj=obj, index=i):
                ty = self.expr(obj, env)
                self.slot_arg("int", i, env)
                self._known_index(obj, i, e.span)
                if ty.kind == "vector":
                    return quantity_ty(ty.dim) if ty.dim is not None else ANY
                if ty.kind == "joints":
                    return Ty("quantity", ANGLE)
                if ty.kind not in ("tuple", "list", "any"):
                    self.report("error", f"cannot index {ty.text()}", e.span, code="TypeError")
                return ty.item or ANY
            case ast.TupleExpr(items=items) | ast.ListExpr(items=items):
                kind = "tuple" if isinstance(e, ast.TupleExpr) else "list"
                return sequence_ty(kind, [self.expr(x, env) for x in items])
        return ANY

    def _known_index(self, obj, i, span) -> None:
        """An index known before running is a whole number, and, where what it indexes is known
        too, within its items (`GOALS[i]` on the pass where `i` is `len(GOALS)`): refused as
        the run refuses it."""
        value = self.known_here(i)
        if value is UNKNOWN:
            return
        try:
            whole_index(value)
        except RclError as err:
            self.refused(err.message, span, err.kind)
            return
        items = self.known_here(obj)
        if items is UNKNOWN:
            return
        try:
            index(items, value)
        except RclRuntimeError as err:
            self.refused(err.message, span, err.kind)
        except RclTypeError:
            pass  # what cannot be indexed is a type error the check reports already

    def known_slot_value(self, s: Slot, e, name: str | None = None):
        """`e`'s value known before running as slot `s` takes it, else UNKNOWN. One the slot
        refuses is reported as the run says it: by builtin `name` (`` `mark`: expected a whole
        number ``), or, for a statement's own slot, plainly."""
        value = self.known_here(e)
        if value is UNKNOWN:
            return UNKNOWN
        try:
            return s.coerce(value)
        except RclError as err:
            message = err.message if name is None else f"`{name}`: {err.message}"
            self.refused(message, item_span(e, err), err.kind)
            return UNKNOWN

    def _position_in_product(self, e, offset, env) -> None:
        """Warn where a position is a factor: read as a value it is the flange pose its equation
        solves for, so composed with an offset and used as a target, the tool is applied on top
        of it once more. The hint writes the offset (`offset`, the factor after it) into a copy
        of the position's own equation."""
        if not isinstance(e, ast.Name):
            return
        sym = lookup(env, e.id)
        if sym is None or sym.kind != "pos" or not isinstance(sym.node, ast.PosDecl):
            return
        decl = sym.node
        lhs = decl.lhs[0].span.join(decl.lhs[-1].span).text() or "T6 * PEG"
        rhs = decl.rhs.span.text() or "..."
        extra = (offset.span.text() if offset is not None else "") or "trsl(0, 0, -30 mm)"
        near = f"NEAR_{e.id}"
        self.report("warning", f"`{e.id}` is a position: in a product it stands for its solved "
                    "flange pose `T6`, not for where the tool is", e.span,
                    f"put the offset inside an equation, `pos {near} : {lhs} = {rhs} * {extra}`, "
                    f"then `move {near}`; or stop short of it with `move {e.id} approach 30 mm`")  # fmt: skip

    def _known_call_values(self, node: Builtin, slots, e: ast.Call) -> None:
        """A call whose arguments are all known before running, refused by the builtin's
        `value_problem` as the run refuses it (`mark(7, 0)`)."""
        values = [self.known_here(a) for a in e.args]
        if any(v is UNKNOWN for v in values):
            return
        try:
            coerced = [s.coerce(v) for s, v in zip(slots, values, strict=True)]
        except RclError:
            return  # the argument's slot refuses it, as reported with the argument
        problem = node.value_problem(*coerced)
        if problem:
            self.refused(problem, e.span, "RuntimeError")

    def _unit_after_slash(self, left, right, env) -> bool:
        """`5 cm/s`: a unit word after `/` that names nothing, following a quantity, is a unit
        the language does not have (`cm/s` lexes as `5 cm`, `/`, `s`). Reported as such, with the
        quantity in a unit it has; True when reported."""
        quantity = left
        while isinstance(quantity, ast.Binary) and quantity.op in ("*", "/"):
            quantity = quantity.right
        if not (
            isinstance(quantity, ast.QuantityLit)
            and isinstance(right, ast.Name)
            and right.id in UNITS
            and right.id not in RESERVED
            and lookup(env, right.id) is None
        ):
            return False
        scale, dim = UNITS[quantity.unit]
        over, over_dim = UNITS[right.id]
        unit = f"{quantity.unit}/{right.id}"
        written = f"{quantity.span.text()} / 1 {right.id}"
        quotient = combine_dims("/", dim, over_dim)
        if quotient in (SPEED, ANGULAR_SPEED):
            value = show(Quantity(quantity.value * scale / over, quotient))
            hint = f"speeds are in {slash_units('or')}: `{value}`, or `{written}`"
        else:
            hint = f"divide two quantities: `{written}`"
        self.report("error", f"unknown unit `{unit}`", quantity.span.join(right.span), hint,
                    "NameError")  # fmt: skip
        return True

    def _binary(self, op, a: Ty, b: Ty, e) -> Ty:
        if "any" in (a.kind, b.kind):
            return ANY
        numeric = ("number", "quantity")
        if a.kind in numeric and b.kind in numeric:
            da, db = _dim(a), _dim(b)
            if op in "+-":
                if da != db:
                    verb = "add" if op == "+" else "subtract"
                    self.report("error", f"cannot {verb} {dim_text(da)} and {dim_text(db)}",
                                e.span, mismatch_hint(da, db), "UnitError")  # fmt: skip
                    return ANY
                return a
            return quantity_ty(combine_dims(op, da, db))
        if op == "*" and a.kind == "pose" and b.kind in ("pose", "vector"):
            return b if b.kind == "vector" else POSE
        if op in "*/" and a.kind == "vector" and b.kind in numeric:
            return Ty("vector", None if a.dim is None else combine_dims(op, a.dim, _dim(b)))
        if op == "*" and b.kind == "vector" and a.kind in numeric:
            return Ty("vector", None if b.dim is None else combine_dims(op, _dim(a), b.dim))
        if op in "+-" and a.kind == "vector" and b.kind == "vector":
            if a.dim is not None and b.dim is not None and a.dim != b.dim:
                self.report("error", "cannot combine vectors of different dimensions", e.span,
                            code="UnitError")  # fmt: skip
            return a
        if op == "+" and a.kind == b.kind == "string":
            return STRING
        if op == "+" and a.kind == b.kind and a.kind in SEQUENCES:
            # Its items' type where both sides' agree, as a literal of all the items is typed.
            return Ty(a.kind, item=a.item if a.item == b.item else None)
        hint = join_hint(e, a.kind, b.kind)
        if hint is None and "pose" in (a.kind, b.kind):
            hint = "poses compose with `*`"
        self.report("error", f"cannot apply `{op}` to {a.text()} and {b.text()}", e.span, hint,
                    "TypeError")  # fmt: skip
        return ANY

    def _field(self, ty: Ty, name: str, e) -> Ty:
        table = field_types(ty)
        if table is None:
            if ty.kind not in ("any", "record", "error"):
                self.report("error", f"{ty.text()} has no fields", e.span, code="TypeError")
            return ANY
        if name not in table:
            if ty.kind == "record":
                err = UnknownName(name, table, e.span, owner="the report")
            elif ty.kind == "error":
                err = error_has_no_field(name, ty.kinds, ERROR_FIELDS, e.span)
            else:
                err = UnknownName(name, table, e.span, owner=ty.text())
            self.report("error", err.message, e.span, err.hint, "NameError")
            return ANY
        return table[name]

    def _func_term(self, node: ast.FuncDecl, env, span) -> Ty:
        """A func used as a bare term: a motion evaluates it with the samples' times."""
        if len(node.params) != 1:
            self.report("error", f"`{node.name}` is used as a term, which gives it the time, but "
                        f"it takes {plural(len(node.params), 'argument')}", span,
                        f"a func term takes the time: `func {node.name}(t) = ...`, or call it: "
                        f"`{node.name}(...)`", "TypeError")  # fmt: skip
            return POSE
        self._func_body(node, [Ty("quantity", TIME)], env, span)
        return POSE

    def _func_body(self, node: ast.FuncDecl, args: list[Ty], env, span) -> Ty:
        """The type of a func's body for arguments of types `args`, its findings noted as in
        the func, called at `span`."""
        if id(node) in self._expanding:  # a func that calls itself: the run says so
            return ANY
        local = {p: Sym("param", t, node.span) for p, t in zip(node.params, args, strict=True)}
        self._expanding.add(id(node))
        try:
            with self.sampled("a func term"), self.reporter.within(call_note(node.name, span)):
                return self.expr(node.body, [local, *env[-2:]])
        finally:
            self._expanding.discard(id(node))

    def _call(self, e: ast.Call, env) -> Ty:
        args = [self.expr(a, env) for a in e.args]
        if not isinstance(e.func, ast.Name):
            hint = None
            if isinstance(e.func, ast.Field):
                hint = method_hint(e, self.expr(e.func.obj, env).kind)
            self.report("error", "only named functions and procedures can be called", e.span,
                        hint, "TypeError")  # fmt: skip
            return ANY
        name = e.func.id
        sym = lookup(env, name)
        if sym is None:
            self.unknown(name, env, e.func.span, "function")
            return ANY
        node = sym.node
        if isinstance(node, Builtin):
            if node.reading and self._sampled:
                message, hint = reading_in_samples(name, self._sampled[-1])
                self.report("error", message, e.span, hint, "RuntimeError")
            slots = node.signature_for(len(args))
            if slots is None:
                self.report("error", f"`{name}` takes {node.arity_text()}, got "
                            f"{len(args)}", e.span, code="TypeError")  # fmt: skip
                return ANY
            dims = [t.dim if t.kind == "quantity" else None for t in args]
            hint = node.unit_hint(list(zip(e.args, dims, strict=True)))
            for s, t, a in zip(slots, args, e.args, strict=True):
                problem = s.check(t)
                if problem:
                    code = "UnitError" if t.kind in ("quantity", "number") else "TypeError"
                    self.report("error", f"`{name}`: {problem}", a.span,
                                hint if code == "UnitError" else None, code)  # fmt: skip
                elif s.refuses_values:
                    self.known_slot_value(s, a, name)
            if node.value_problem is not None:
                self._known_call_values(node, slots, e)
            scalars = all(t.kind in ("number", "quantity") for t in args)
            if (
                node.unit_problem is not None
                and scalars
                and (problem := node.unit_problem([_dim(t) for t in args]))
            ):
                self.report("error", problem, e.span, code="UnitError")
            return node.return_type(args)
        if isinstance(node, (ast.Proc, ast.FuncDecl)):
            if len(args) != len(node.params):
                self.report("error", f"`{name}` takes {plural(len(node.params), 'argument')}, got "
                            f"{len(args)}", e.span, code="TypeError")  # fmt: skip
                return ANY
            if isinstance(node, ast.FuncDecl):
                return self._func_body(node, args, env, e.span)
            values = [self.known_here(a) for a in e.args]
            known = None if any(v is UNKNOWN for v in values) else values
            return self._call_proc(node, args, known, env, e.span)
        # A name holding a builtin (`let f = floor`) is called as the builtin; the run checks it.
        if sym.ty.kind not in ("any", "builtin"):
            self.report("error", f"`{name}` is {sym.ty.text()}, not a function", e.func.span,
                        code="TypeError")  # fmt: skip
        return ANY
