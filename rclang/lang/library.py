"""Built-in functions, the types the checker reasons with, and the argument "slots" that give bare
numbers their default unit.

A host adds functions of its own (the cell's `mark(i, j)`, a `reachable(P)` test) as `Builtin`s
with the same signatures, so the checker sees their arity and types and the interpreter calls them
with arguments already in internal units.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..kinematics import transforms as tf
from . import ast
from .errors import RclError, RclRuntimeError, RclTypeError, UnitError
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
    Dim,
    Joints,
    Pose,
    Quantity,
    Vec,
    dim_text,
    is_whole,
    show_fixed,
    type_name,
    unit_example,
)

__all__ = [
    "BUILTINS",
    "Builtin",
    "Slot",
    "Ty",
    "slot",
    "ty_of",
]


# ---- static types --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Ty:
    """A static type: `kind` (number, quantity, pose, vector, joints, bool, string, tuple, list,
    func, proc, builtin, result, error, record, nothing, any) and, for quantities and vectors, the
    dimension."""

    kind: str
    dim: Dim | None = None
    #: For a record whose fields the host declared: {name: nested shape, or None}.
    shape: dict | None = field(default=None, compare=False)
    #: For an error an `except` binds when every kind it names carries no motion details: them.
    kinds: tuple[str, ...] | None = field(default=None, compare=False)
    #: For a tuple or a list whose items are all of one known type: that type.
    item: Ty | None = None

    def text(self) -> str:
        if self.kind == "quantity":
            return dim_text(self.dim)
        if self.kind == "vector":
            return f"a vector of {dim_text(self.dim)}" if self.dim else "a vector"
        # The runtime's names for the same values (`values.type_name`).
        named = {
            "any": "a value",
            "nothing": "nothing",
            "result": "a motion result",
            "joints": "a joint vector",
            "bool": "a boolean",
            "builtin": "a function",
            "func": "a func term",
            "proc": "a procedure",
        }
        return named.get(
            self.kind, f"an {self.kind}" if self.kind[0] in "aeiou" else f"a {self.kind}"
        )


ANY = Ty("any")
NUMBER = Ty("number")
BOOL = Ty("bool")
STRING = Ty("string")
POSE = Ty("pose")
JOINTS = Ty("joints")
NOTHING = Ty("nothing")


def quantity_ty(dim: Dim) -> Ty:
    return NUMBER if dim == DIMENSIONLESS else Ty("quantity", dim)


def sequence_ty(kind: str, items: Iterable[Ty]) -> Ty:
    """A tuple or a list (`kind`) of these items: its `item` is their type where all agree and
    it is known, so an index into it is typed as the run will find it. (Records and errors are
    told apart by what their types do not compare: their items stay unknown.)"""
    seen = set(items)
    item = seen.pop() if len(seen) == 1 else None
    unknown = item is None or item.kind in ("any", "record", "error")
    return Ty(kind, item=None if unknown or _item_levels(item) >= _ITEM_LEVELS else item)


#: How many sequences deep the type of a sequence's items is kept. Comparing or hashing a type
#: recurses through its items, and Python 3.12 counts each level against its C recursion limit,
#: which a list nested as deeply as the nesting rule allows would pass; deeper items are left to
#: the run.
_ITEM_LEVELS = 8


def _item_levels(ty: Ty) -> int:
    """How many sequences deep `ty`'s known item types go, counted up to `_ITEM_LEVELS`."""
    levels = 0
    while ty.item is not None and levels < _ITEM_LEVELS:
        ty, levels = ty.item, levels + 1
    return levels


def ty_of(value) -> Ty:
    """The static type of a known value (constants, the host's predeclared names)."""
    if isinstance(value, bool):
        return BOOL
    if isinstance(value, (int, float)):
        return NUMBER
    if isinstance(value, Quantity):
        return quantity_ty(value.dim)
    if isinstance(value, Pose):
        return POSE
    if isinstance(value, Vec):
        return Ty("vector", value.dim)
    if isinstance(value, Joints):
        return JOINTS
    if isinstance(value, str):
        return STRING
    if isinstance(value, (tuple, list)):
        kind = "tuple" if isinstance(value, tuple) else "list"
        return sequence_ty(kind, [ty_of(x) for x in value])  # a list: `map` adds a C call
    if isinstance(value, Builtin):
        return Ty("builtin")
    return ANY


# ---- slots ---------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Slot:
    """What an argument position takes. For a dimension slot, a bare number means `default_unit`;
    the coerced value is a float or array in internal units."""

    name: str
    dim: Dim | None = None
    default_unit: str | None = None

    def check(self, t: Ty) -> str | None:
        """Why a value of static type `t` cannot fill this slot (None if it can or may)."""
        if t.kind == "any":
            return None
        if self.dim is not None:
            if t.kind == "number" or (t.kind == "quantity" and t.dim == self.dim):
                return None
            return f"expected {dim_text(self.dim)}, got {t.text()}"
        ok = {
            "number": ("number",),
            "scalar": ("number", "quantity"),
            "int": ("number",),
            "pose": ("pose",),
            "point": ("pose", "vector"),
            "axis": ("vector", "tuple", "list"),
            "vector": ("vector",),
            "seq": ("tuple", "list"),
            "joints": ("joints", "tuple", "list"),
            "any": None,
        }[self.name]
        if ok is None or t.kind in ok:
            return None
        return f"expected {_SLOT_TEXT[self.name]}, got {t.text()}"

    @property
    def refuses_values(self) -> bool:
        """Whether a value of a type this slot takes may still be refused (a number that is not
        whole, a tuple of other than three numbers), so a value known before running is worth
        coercing to find out."""
        return self.name in ("int", "axis", "joints")

    def coerce(self, v):
        """The argument in internal units; raises UnitError or RclTypeError (unlocated)."""
        if self.dim is not None:
            if isinstance(v, Quantity):
                if v.dim != self.dim:
                    raise UnitError(f"expected {dim_text(self.dim)}, got {dim_text(v.dim)}")
                return v.value
            if _is_number(v):
                return v * UNITS[self.default_unit][0]
            raise RclTypeError(f"expected {dim_text(self.dim)}, got {type_name(v)}")
        return _COERCE[self.name](v)


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.ndarray)) and not isinstance(v, bool)


def _as_number(v):
    if _is_number(v):
        return v
    if isinstance(v, Quantity):
        raise UnitError(f"expected a number, got {dim_text(v.dim)}")
    raise RclTypeError(f"expected a number, got {type_name(v)}")


def _as_scalar(v):
    if _is_number(v) or isinstance(v, Quantity):
        return v
    raise RclTypeError(f"expected a number or a quantity, got {type_name(v)}")


def _as_int(v) -> int:
    v = _as_number(v)
    if not is_whole(v):
        raise RclTypeError(f"expected a whole number, got {v!r}")
    return int(v)


def _whole(r):
    # infinity and NaN have no whole number: they stay what they are, as arithmetic keeps them
    return int(r) if np.ndim(r) == 0 and math.isfinite(r) else r


def _round(x):
    return _whole(np.round(x))


def _mod(a, b):
    """The remainder of a / b, floored as `floor` is, so it takes the sign of b and
    `a == floor(a / b) * b + mod(a, b)`."""
    if np.any(np.asarray(b) == 0):
        raise RclRuntimeError("`mod` by zero has no remainder")
    with np.errstate(invalid="ignore"):  # mod(inf, b) is NaN, as inf - inf is
        r = np.mod(a, b)
    if np.ndim(r):
        return r
    return int(r) if is_whole(a) and is_whole(b) else float(r)


def _expect(cls, what):
    def coerce(v):
        if not isinstance(v, cls):
            raise RclTypeError(f"expected {what}, got {type_name(v)}")
        return v

    return coerce


def _as_point(v) -> np.ndarray:
    if isinstance(v, Pose):
        return v.m[..., :3, 3]
    if isinstance(v, Vec) and v.dim == LENGTH:
        return v.v
    raise RclTypeError(f"expected a pose or a position, got {type_name(v)}")


def _items(coerce: Callable, items) -> np.ndarray:
    """Each item coerced; an item refused names its index in the error (`item`)."""
    out = []
    for k, x in enumerate(items):
        try:
            out.append(coerce(x))
        except RclError as err:
            err.item = k
            raise
    return np.array(out, dtype=float)


def item_span(expr: ast.Expr, err: RclError):
    """Where an argument a slot refused is wrong: the item the error names, where the argument
    is written out as a tuple or a list of items, else the whole argument."""
    if err.item is not None and isinstance(expr, (ast.TupleExpr, ast.ListExpr)):
        return expr.items[err.item].span
    return expr.span


def _as_axis(v) -> np.ndarray:
    if isinstance(v, Vec):
        return v.v
    if isinstance(v, (tuple, list)) and len(v) == 3:
        return _items(lambda x: float(_as_number(x)), v)
    raise RclTypeError(f"expected an axis (a vector or three numbers), got {type_name(v)}")


def _as_joints(v) -> np.ndarray:
    if isinstance(v, Joints):
        return v.q
    if isinstance(v, (tuple, list)):
        return _items(SLOTS["angle"].coerce, v)
    raise RclTypeError(f"expected joint values, got {type_name(v)}")


_COERCE: dict[str, Callable] = {
    "number": _as_number,
    "scalar": _as_scalar,
    "int": _as_int,
    "pose": lambda v: _expect(Pose, "a pose")(v).m,
    "point": _as_point,
    "axis": _as_axis,
    "vector": _expect(Vec, "a vector"),
    "seq": _expect((tuple, list), "a tuple or a list"),
    "joints": _as_joints,
    "any": lambda v: v,
}
_SLOT_TEXT = {
    "number": "a number",
    "scalar": "a number or a quantity",
    "int": "a whole number",
    "pose": "a pose",
    "point": "a pose or a position",
    "axis": "an axis",
    "vector": "a vector",
    "seq": "a tuple or a list",
    "joints": "joint values",
}

SLOTS = {
    "length": Slot("length", LENGTH, "mm"),
    "angle": Slot("angle", ANGLE, "deg"),
    "time": Slot("time", TIME, "s"),
    "speed": Slot("speed", SPEED, "mm/s"),
    "angular_speed": Slot("angular_speed", ANGULAR_SPEED, "deg/s"),
    "force": Slot("force", FORCE, "N"),
    "torque": Slot("torque", TORQUE, "Nm"),
    **{name: Slot(name) for name in _COERCE},
}


def slot(name: str) -> Slot:
    """The slot called `name` (length, angle, time, speed, ..., pose, point, int, any)."""
    return SLOTS[name]


# ---- builtins ------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class Builtin:
    """A function a program can call: its signatures (tuples of slot names, one per arity), its
    static return type (a Ty, or a function of the argument types) and its implementation, which
    receives the coerced arguments."""

    name: str
    signatures: tuple[tuple[str, ...], ...]
    returns: Ty | Callable[[list[Ty]], Ty]
    fn: Callable
    doc: str = ""
    #: A reading of the arm's controller: `fn` takes the host first. The interpreter lets the
    #: queued motions finish before it, as before `measure tip`, and refuses it where a motion's
    #: samples are evaluated (a func term, a position equation), which have a time of their own.
    reading: bool = False
    #: Why arguments of these dimensions cannot go to it (`min` and `max` of two dimensions, the
    #: square root of a length), or None: what its `fn` raises as a UnitError, which the checker
    #: then reports before the run wherever it knows the arguments' dimensions.
    unit_problem: Callable[[Sequence[Dim]], str | None] | None = None
    #: Why these arguments (as the slots coerce them) name nothing it can give (`mark(7, 0)` of a
    #: 7 x 7 grid), or None: the call's RuntimeError, which the checker then reports before the
    #: run wherever it knows every argument's value.
    value_problem: Callable[..., str | None] | None = None

    def signature_for(self, n: int) -> tuple[Slot, ...] | None:
        for sig in self.signatures:
            if sig and sig[-1] == "...":
                if n >= len(sig) - 1:
                    return tuple(SLOTS[s] for s in sig[:-1]) + (SLOTS[sig[-2]],) * (
                        n - len(sig) + 1
                    )
            elif len(sig) == n:
                return tuple(SLOTS[s] for s in sig)
        return None

    def arity_text(self) -> str:
        """How many arguments it takes, with the noun: `1 argument`, `2 or 3 arguments`."""
        if self.signatures == ((),):
            return "no arguments"
        # Ascending, whatever order the signatures are tried in: `1 or 3`, never `3 or 1`.
        counts = []
        for sig in sorted(self.signatures, key=lambda sig: len(sig) - (sig[-1:] == ("...",))):
            counts.append(f"{len(sig) - 1} or more" if sig and sig[-1] == "..." else str(len(sig)))
        return " or ".join(counts) + (" argument" if counts == ["1"] else " arguments")

    def return_type(self, args: list[Ty]) -> Ty:
        return self.returns(args) if callable(self.returns) else self.returns

    def call(self, args: list, host=None, sources: Sequence[ast.Expr] | None = None):
        """The function of `args`; a reading also takes the host (the arm) to read. An argument
        of the wrong kind is named as the check names it (`floor`: expected a number, ...) and
        located at its entry of `sources`, the arguments' expressions."""
        slots = self.signature_for(len(args))
        if slots is None:
            raise RclTypeError(f"`{self.name}` takes {self.arity_text()}, got {len(args)}")
        coerced = []
        for k, (s, a) in enumerate(zip(slots, args, strict=True)):
            try:
                coerced.append(s.coerce(a))
            except RclError as err:
                err.message = f"`{self.name}`: {err.message}"
                err.args = (err.message,)
                raise err.located(item_span(sources[k], err) if sources else None) from None
        if self.value_problem is not None and (problem := self.value_problem(*coerced)):
            raise RclRuntimeError(problem)
        return self.fn(host, *coerced) if self.reading else self.fn(*coerced)

    def unit_hint(self, args: list[tuple[ast.Expr, Dim | None]]) -> str | None:
        """For a call that gives a quantity where a number is expected (`floor(x)` of a length):
        the call written with each such argument divided by its own unit, `floor(x / 1 mm)`.
        `args`: each argument's expression and its dimension (None: not a quantity)."""
        slots = self.signature_for(len(args))
        if slots is None:
            return None
        written, divided = [], False
        for s, (e, dim) in zip(slots, args, strict=True):
            text = e.span.text() or "x"
            if s.name == "number" and dim is not None and dim != DIMENSIONLESS:
                unit = unit_example(dim, "1")
                unit = f"({unit})" if " " in unit.removeprefix("1 ") else unit
                loose = isinstance(e, ast.Binary) and e.op in "+-"  # binds more loosely than `/`
                text = f"({text})" if loose else text
                text, divided = f"{text} / {unit}", True
            written.append(text)
        if not divided:
            return None
        return f"divide by a unit first: {self.name}({', '.join(written)})"

    def show(self) -> str:
        return f"<function {self.name}>"

    type_name = "a function"


def _trsl(*args):
    if len(args) == 1:
        v = args[0]
        if not (isinstance(v, Vec) and v.dim == LENGTH):
            raise RclTypeError(f"`trsl` takes a position or three lengths, got {type_name(v)}")
        return Pose(tf.trans(v.v[..., 0], v.v[..., 1], v.v[..., 2]))
    return Pose(tf.trans(*(SLOTS["length"].coerce(a) for a in args)))


def _rot(axis, angle):
    if np.linalg.norm(axis) == 0:
        raise RclRuntimeError("a rotation axis must not be zero")
    return Pose(tf.rot_axis_angle(axis, angle))


def _distance(a, b):
    return Quantity(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1), LENGTH)


def _norm(v):
    n = np.linalg.norm(v.v, axis=-1)
    return n if v.dim == DIMENSIONLESS else Quantity(n, v.dim)


def _same_kind(name):
    def returns(args: list[Ty]) -> Ty:
        return args[0] if args else ANY

    return returns


def _abs(v):
    if isinstance(v, Quantity):
        return Quantity(np.abs(v.value), v.dim)
    return abs(_as_number(v))


def _compared_problem(dims: Sequence[Dim]) -> str | None:
    """`min` and `max` compare values of one dimension."""
    if len(set(dims)) <= 1:
        return None
    return "cannot compare " + " with ".join(sorted(dim_text(d) for d in set(dims)))


def _atan2_problem(dims: Sequence[Dim]) -> str | None:
    if dims[0] == dims[1]:
        return None
    return f"atan2 needs one dimension, got {dim_text(dims[0])} and {dim_text(dims[1])}"


def _sqrt_problem(dims: Sequence[Dim]) -> str | None:
    """A root has a unit when every power of its argument's halves."""
    if not any(k % 2 for k in dims[0]):
        return None
    return f"the square root of {dim_text(dims[0])} has no unit"


def _dim_of(v) -> Dim:
    return v.dim if isinstance(v, Quantity) else DIMENSIONLESS


def _extreme(pick):
    def fn(*vs):
        dims = [_dim_of(v) for v in vs]
        if problem := _compared_problem(dims):
            raise UnitError(problem)
        raw = [v.value if isinstance(v, Quantity) else _as_number(v) for v in vs]
        best = pick(raw)
        return Quantity(best, dims[0]) if isinstance(vs[0], Quantity) else best

    return fn


def _sqrt(x):
    if isinstance(x, Quantity):
        if problem := _sqrt_problem([x.dim]):
            raise UnitError(problem)
        return Quantity(_sqrt(x.value), tuple(k // 2 for k in x.dim))
    x = _as_number(x)
    if np.any(np.asarray(x) < 0):
        raise RclRuntimeError("square root of a negative number")
    return np.sqrt(x) if np.ndim(x) else math.sqrt(x)


def _sqrt_ty(args: list[Ty]) -> Ty:
    """A number's root is a number, an area's a length (a quantity whose powers all halve)."""
    t = args[0] if args else ANY
    if t.kind == "quantity" and not any(k % 2 for k in t.dim):
        return quantity_ty(tuple(k // 2 for k in t.dim))
    return NUMBER if t.kind == "number" else ANY


def _atan2(y, x):
    if problem := _atan2_problem([_dim_of(y), _dim_of(x)]):
        raise UnitError(problem)
    value = lambda v: v.value if isinstance(v, Quantity) else _as_number(v)  # noqa: E731
    return Quantity(np.arctan2(value(y), value(x)), ANGLE)


def _fmt_problem(v, digits: int, width: int = 0) -> str | None:
    """Why `fmt` refuses its decimals or width (None: it takes them), for the run and the check."""
    if not 0 <= digits <= 15:
        return f"`fmt` takes 0 to 15 decimals, got {digits}"
    if not 0 <= width <= 200:
        return f"`fmt` pads to a width of 0 to 200 characters, got {width}"
    return None


def _fmt(v, digits: int, width: int = 0) -> str:
    return show_fixed(v, digits).rjust(width)


def _near(a, b, tol_mm):
    if np.any(np.asarray(tol_mm) < 0):
        raise RclRuntimeError(f"`near` needs a tolerance of 0 or more, got {tol_mm:g} mm")
    return bool(np.all(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1) <= tol_mm))


def _scalar(x):
    return float(x) if np.ndim(x) == 0 else x


ANGLE_TY = Ty("quantity", ANGLE)
LENGTH_TY = Ty("quantity", LENGTH)


def _norm_ty(args: list[Ty]) -> Ty:
    if args and args[0].kind == "vector" and args[0].dim is not None:
        return quantity_ty(args[0].dim)
    return ANY


_BUILTIN_LIST = [
    Builtin("trsl", (("length", "length", "length"), ("vector",)), POSE, _trsl,
            "translation: trsl(x, y, z) or trsl(position)"),
    Builtin("rotx", (("angle",),), POSE, lambda a: Pose(tf.rotx(a)), "rotation about x"),
    Builtin("roty", (("angle",),), POSE, lambda a: Pose(tf.roty(a)), "rotation about y"),
    Builtin("rotz", (("angle",),), POSE, lambda a: Pose(tf.rotz(a)), "rotation about z"),
    Builtin("rot", (("axis", "angle"),), POSE, _rot, "rotation about an axis: rot(axis, angle)"),
    Builtin("rpy", (("angle", "angle", "angle"),), POSE,
            lambda r, p, y: Pose(tf.rotation_from_rpy(r, p, y)),
            "roll, pitch, yaw about fixed x, y, z: Rz(yaw) Ry(pitch) Rx(roll)"),
    Builtin("eul", (("angle", "angle", "angle"),), POSE,
            lambda a, b, c: Pose(tf.rotation_from_zyz(a, b, c)), "Euler z-y-z angles"),
    Builtin("inv", (("pose",),), POSE, lambda m: Pose(tf.inv(m)), "the inverse transform"),
    Builtin("vec", (("length", "length", "length"),), Ty("vector", LENGTH),
            lambda x, y, z: Vec(np.stack(np.broadcast_arrays(x, y, z), axis=-1), LENGTH),
            "a position from three lengths"),
    Builtin("distance", (("point", "point"),), LENGTH_TY, _distance,
            "distance between two positions or the origins of two poses"),
    Builtin("norm", (("vector",),), _norm_ty, _norm, "the length of a vector"),
    Builtin("angle", (("pose", "pose"),), ANGLE_TY,
            lambda a, b: Quantity(_scalar(tf.angle_between_rad(a, b)), ANGLE),
            "the rotation angle between two orientations"),
    Builtin("near", (("point", "point", "length"),), BOOL, _near,
            "true when two positions are within a distance"),
    Builtin("abs", (("scalar",),), _same_kind("abs"), _abs, "absolute value"),
    Builtin("min", (("scalar", "scalar", "..."),), _same_kind("min"), _extreme(min),
            "the smallest", unit_problem=_compared_problem),
    Builtin("max", (("scalar", "scalar", "..."),), _same_kind("max"), _extreme(max),
            "the largest", unit_problem=_compared_problem),
    Builtin("sqrt", (("scalar",),), _sqrt_ty, _sqrt,
            "square root of a number, or of a quantity such as an area (mm² gives mm)",
            unit_problem=_sqrt_problem),
    Builtin("sin", (("angle",),), NUMBER, lambda a: _scalar(np.sin(a)), "sine"),
    Builtin("cos", (("angle",),), NUMBER, lambda a: _scalar(np.cos(a)), "cosine"),
    Builtin("tan", (("angle",),), NUMBER, lambda a: _scalar(np.tan(a)), "tangent"),
    Builtin("atan2", (("scalar", "scalar"),), ANGLE_TY, _atan2,
            "the angle of (x, y): atan2(y, x)", unit_problem=_atan2_problem),
    Builtin("round", (("number",),), NUMBER, _round, "nearest whole number"),
    Builtin("floor", (("number",),), NUMBER, lambda x: _whole(np.floor(x)),
            "the whole number at or below: floor(-2.5) is -3"),
    Builtin("ceil", (("number",),), NUMBER, lambda x: _whole(np.ceil(x)),
            "the whole number at or above: ceil(2.1) is 3"),
    Builtin("mod", (("number", "number"),), NUMBER, _mod,
            "mod(a, b): the remainder of a / b, with the sign of b: mod(-1, 3) is 2"),
    Builtin("len", (("seq",),), NUMBER, len, "number of items"),
    Builtin("now", ((),), Ty("quantity", TIME), lambda host: Quantity(float(host.now()), TIME),
            "the virtual time, once the queued motions have ended", reading=True),
    Builtin("fmt", (("any", "int"), ("any", "int", "int")), STRING, _fmt,
            "text of a number or quantity with fixed decimals: fmt(x, digits[, width])",
            value_problem=_fmt_problem),
    Builtin("joints", (("angle", "angle", "..."),), JOINTS,
            lambda *q: Joints(np.array(q, dtype=float)), "a joint vector from angles"),
]  # fmt: skip

#: The functions every program sees.
BUILTINS: dict[str, Builtin] = {b.name: b for b in _BUILTIN_LIST}
