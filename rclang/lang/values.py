"""The language's values: quantities with dimensions, poses, vectors, joint vectors and records.

Inside, every quantity is in mm, rad, s and N (torque in N·mm); `UNITS` is the single conversion
point from what a program writes (`25 cm`, `80 mm/s`, `2 Nm`) and `in_unit` the way back.

Bare numbers are dimensionless. Where a builder or a motion expects a particular dimension (a
"slot", see `library`), a bare number takes that slot's default unit: mm for a length, degrees for
an angle, seconds for a time, mm/s and deg/s for speeds, N for a force, Nm for a torque.

Quantities and poses may hold arrays: a time quantity over M samples makes `trsl(0, v * t, 0)` a
stack of M poses (M, 4, 4), so a `func` term is evaluated once per trajectory, not once per sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import transforms as tf
from .errors import RclRuntimeError, RclTypeError, UnitError, UnknownName

__all__ = [
    "ANGLE",
    "ANGULAR_SPEED",
    "DIMENSIONLESS",
    "FORCE",
    "LENGTH",
    "PRINT_NOISE",
    "SPEED",
    "TIME",
    "TORQUE",
    "UNITS",
    "Joints",
    "Pose",
    "Quantity",
    "Record",
    "Vec",
    "arith",
    "combine_dims",
    "compare",
    "dim_text",
    "fixed",
    "get_field",
    "in_unit",
    "is_whole",
    "make_quantity",
    "mismatch_hint",
    "negate",
    "plural",
    "sequence_kind",
    "show",
    "truthy",
    "type_name",
    "unit_example",
    "whole_index",
]

# A dimension is its exponents over (length, angle, time, force).
Dim = tuple[int, int, int, int]
DIMENSIONLESS: Dim = (0, 0, 0, 0)
LENGTH: Dim = (1, 0, 0, 0)
ANGLE: Dim = (0, 1, 0, 0)
TIME: Dim = (0, 0, 1, 0)
SPEED: Dim = (1, 0, -1, 0)
ANGULAR_SPEED: Dim = (0, 1, -1, 0)
FORCE: Dim = (0, 0, 0, 1)
TORQUE: Dim = (1, 0, 0, 1)

_DEG = math.pi / 180.0

#: unit -> (internal value of one unit, dimension): the one place units are converted.
UNITS: dict[str, tuple[float, Dim]] = {
    "mm": (1.0, LENGTH),
    "cm": (10.0, LENGTH),
    "m": (1000.0, LENGTH),
    "deg": (_DEG, ANGLE),
    "rad": (1.0, ANGLE),
    "s": (1.0, TIME),
    "ms": (1e-3, TIME),
    "mm/s": (1.0, SPEED),
    "m/s": (1000.0, SPEED),
    "deg/s": (_DEG, ANGULAR_SPEED),
    "rad/s": (1.0, ANGULAR_SPEED),
    "N": (1.0, FORCE),
    "Nm": (1000.0, TORQUE),
}

#: How each named dimension is shown, and in which unit.
_NAMED = {
    LENGTH: ("a length", "mm"),
    ANGLE: ("an angle", "deg"),
    TIME: ("a time", "s"),
    SPEED: ("a speed", "mm/s"),
    ANGULAR_SPEED: ("an angular speed", "deg/s"),
    FORCE: ("a force", "N"),
    TORQUE: ("a torque", "Nm"),
    DIMENSIONLESS: ("a number", ""),
}
_BASE_UNITS = ("mm", "rad", "s", "N")


_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power(unit: str, e: int) -> str:
    return unit if e == 1 else unit + str(e).translate(_SUPERSCRIPT)


def _unit_of(dim: Dim) -> str:
    """The unit a dimension is shown in: a named one (`mm/s`), else a product of base units
    (`mm²`, `mm²/s`, `1/s`); compound units are for reading only, a program cannot write them."""
    if dim in _NAMED:
        return _NAMED[dim][1]
    pairs = list(zip(_BASE_UNITS, dim, strict=True))
    num = "·".join(_power(u, e) for u, e in pairs if e > 0) or "1"
    den = "·".join(_power(u, -e) for u, e in pairs if e < 0)
    return f"{num}/{den}" if den else num


def unit_example(dim: Dim, number: str = "3") -> str:
    """An rclang expression for `number` of the dimension, as a program can write it: `3 mm`, or
    for a dimension without a unit of its own a product of unit literals (`3 mm * 1 mm / 1 s`)."""
    if dim in _NAMED:
        return f"{number} {_NAMED[dim][1]}".rstrip()
    pairs = list(zip(_BASE_UNITS, dim, strict=True))
    num = [u for u, e in pairs for _ in range(max(e, 0))]
    den = [u for u, e in pairs for _ in range(max(-e, 0))]
    text = " * ".join([f"{number} {num[0]}", *(f"1 {u}" for u in num[1:])]) if num else number
    return text + "".join(f" / 1 {u}" for u in den)


def mismatch_hint(a: Dim, b: Dim) -> str | None:
    """The hint for adding or subtracting a bare number and a quantity (None otherwise)."""
    if DIMENSIONLESS not in (a, b) or a == b:
        return None
    return f"give the number a unit, e.g. `{unit_example(b if a == DIMENSIONLESS else a)}`"


def dim_text(dim: Dim) -> str:
    """`a length (mm)`, `an angle (deg)`; `a quantity in mm²` for unnamed ones."""
    if dim == DIMENSIONLESS:
        return "a number"
    if dim in _NAMED:
        name, unit = _NAMED[dim]
        return f"{name} ({unit})"
    return f"a quantity in {_unit_of(dim)}"


@dataclass(frozen=True, slots=True)
class Quantity:
    """A value with a dimension, in internal units; `value` is a float or an array of samples."""

    value: float | np.ndarray
    dim: Dim


def make_quantity(number: float, unit: str) -> Quantity:
    """`number unit` as written in a program, in internal units."""
    scale, dim = UNITS[unit]
    return Quantity(number * scale, dim)


def in_unit(q: Quantity, unit: str) -> float | np.ndarray:
    """The quantity's value expressed in `unit` (which must have its dimension)."""
    scale, dim = UNITS[unit]
    if q.dim != dim:
        raise UnitError(f"expected {dim_text(dim)}, got {dim_text(q.dim)}")
    return q.value / scale


def _display(q: Quantity) -> tuple[float | np.ndarray, str]:
    unit = _unit_of(q.dim)
    return (q.value / UNITS[unit][0] if unit in UNITS else q.value), unit


@dataclass(frozen=True, slots=True, eq=False)
class Vec:
    """A 3-vector (..., 3) with a dimension: positions are lengths, axes are dimensionless."""

    v: np.ndarray
    dim: Dim = LENGTH


@dataclass(frozen=True, slots=True, eq=False)
class Pose:
    """A rigid transform (4, 4), or a stack (M, 4, 4) over trajectory samples; lengths in mm."""

    m: np.ndarray


@dataclass(frozen=True, slots=True, eq=False)
class Joints:
    """A joint vector (n,), radians (revolute joints)."""

    q: np.ndarray


@dataclass(frozen=True, slots=True, eq=False)
class Record:
    """A host's structured value (a calibration report, a motion result): fields by name."""

    type_name: str
    fields: dict


def _q(value, dim):
    return value if dim == DIMENSIONLESS else Quantity(value, dim)


def _number(x) -> bool:
    return isinstance(x, (int, float, np.ndarray)) and not isinstance(x, bool)


def is_whole(x) -> bool:
    """A plain number that is a whole number; infinity and NaN are not (they have no int)."""
    return _number(x) and np.ndim(x) == 0 and math.isfinite(x) and float(x) == int(x)


def sequence_kind(v) -> str:
    """`list` or `tuple` for a sequence, else the value's type as messages name it."""
    if isinstance(v, list):
        return "list"
    return "tuple" if isinstance(v, tuple) else type_name(v)


def type_name(v) -> str:
    """How a value's type is named in messages."""
    if isinstance(v, bool):
        return "a boolean"
    if _number(v):
        return "a number"
    if isinstance(v, Quantity):
        return dim_text(v.dim)
    names = {
        Pose: "a pose",
        Vec: "a vector",
        Joints: "a joint vector",
        str: "a string",
        tuple: "a tuple",
        list: "a list",
    }
    for cls, name in names.items():
        if isinstance(v, cls):
            return name
    if isinstance(v, Record):
        return f"a {v.type_name}"
    if v is None:
        return "nothing"  # what a procedure without `return VALUE` gives, as the checker says
    return getattr(v, "type_name", "a value")


# ---- arithmetic ----------------------------------------------------------------------------------


def _dims_of(v) -> Dim | None:
    if _number(v):
        return DIMENSIONLESS
    if isinstance(v, Quantity):
        return v.dim
    return None


def _value_of(v):
    return v.value if isinstance(v, Quantity) else v


def combine_dims(op: str, a: Dim, b: Dim) -> Dim:
    """The dimension of `a op b` for op in * /."""
    sign = 1 if op == "*" else -1
    return tuple(x + sign * y for x, y in zip(a, b, strict=True))


def arith(op: str, a, b):
    """`a op b` for op in + - * /; raises UnitError or RclTypeError (unlocated)."""
    da, db = _dims_of(a), _dims_of(b)
    if da is not None and db is not None:
        x, y = _value_of(a), _value_of(b)
        if op in "+-":
            if da != db:
                verb = "add" if op == "+" else "subtract"
                hint = mismatch_hint(da, db)
                raise UnitError(f"cannot {verb} {dim_text(da)} and {dim_text(db)}", hint=hint)
            return _q(x + y if op == "+" else x - y, da)
        if op == "*":
            return _q(x * y, combine_dims("*", da, db))
        if np.any(np.asarray(y) == 0):
            raise RclRuntimeError("division by zero")
        result = x / y
        return _q(result, combine_dims("/", da, db))
    if op == "*":
        if isinstance(a, Pose) and isinstance(b, Pose):
            return Pose(np.matmul(a.m, b.m))
        if isinstance(a, Pose) and isinstance(b, Vec) and b.dim == LENGTH:
            p = np.einsum("...ij,...j->...i", a.m[..., :3, :3], b.v) + a.m[..., :3, 3]
            return Vec(p, LENGTH)
        if isinstance(b, Vec) and da is not None:
            return Vec(np.asarray(_value_of(a))[..., None] * b.v, combine_dims("*", da, b.dim))
        if isinstance(a, Vec) and db is not None:
            return Vec(a.v * np.asarray(_value_of(b))[..., None], combine_dims("*", a.dim, db))
    if op == "/" and isinstance(a, Vec) and db is not None:
        if np.any(np.asarray(_value_of(b)) == 0):
            raise RclRuntimeError("division by zero")
        return Vec(a.v / np.asarray(_value_of(b))[..., None], combine_dims("/", a.dim, db))
    if op in "+-" and isinstance(a, Vec) and isinstance(b, Vec):
        if a.dim != b.dim:
            raise UnitError(f"cannot combine vectors of {dim_text(a.dim)} and {dim_text(b.dim)}")
        return Vec(a.v + b.v if op == "+" else a.v - b.v, a.dim)
    if op == "+" and isinstance(a, str) and isinstance(b, str):
        return a + b
    # A new sequence: lists are values, so neither side is changed or shared.
    if op == "+" and isinstance(a, list) and isinstance(b, list):
        return [*a, *b]
    if op == "+" and isinstance(a, tuple) and isinstance(b, tuple):
        return (*a, *b)
    hint = (
        "poses compose with `*`; use `inv(A) * B` for a relative pose"
        if isinstance(a, Pose)
        else None
    )
    raise RclTypeError(f"cannot apply `{op}` to {type_name(a)} and {type_name(b)}", hint=hint)


def negate(a):
    if _number(a):
        return -a
    if isinstance(a, Quantity):
        return Quantity(-a.value, a.dim)
    if isinstance(a, Vec):
        return Vec(-a.v, a.dim)
    raise RclTypeError(f"cannot negate {type_name(a)}")


def compare(op: str, a, b) -> bool:
    """`a op b`: order for numbers and quantities of one dimension, equality for any two values."""
    da, db = _dims_of(a), _dims_of(b)
    if da is not None and db is not None:
        if da != db:
            raise UnitError(f"cannot compare {dim_text(da)} with {dim_text(db)}")
        x, y = _value_of(a), _value_of(b)
        result = {
            "<": np.less,
            "<=": np.less_equal,
            ">": np.greater,
            ">=": np.greater_equal,
            "==": np.equal,
            "!=": np.not_equal,
        }[op](x, y)
        return bool(result) if np.ndim(result) == 0 else result
    if op in ("==", "!="):
        if isinstance(a, (Pose, Vec, Joints)) or isinstance(b, (Pose, Vec, Joints)):
            geometric = a if isinstance(a, (Pose, Vec, Joints)) else b
            raise RclTypeError(
                f"cannot compare {type_name(geometric)} with `{op}`",
                hint=equality_hint(isinstance(geometric, Joints)),
            )
        same = type(a) is type(b) and a == b
        return same if op == "==" else not same
    raise RclTypeError(f"cannot order {type_name(a)} and {type_name(b)} with `{op}`")


def equality_hint(joints: bool) -> str:
    """What to write instead of `==` on geometric values; `near` and `distance` take no joints."""
    if joints:
        return "compare the joints one at a time: `abs(a[i] - b[i]) < 0.01 deg`"
    return "compare poses with `near(A, B, tolerance)` or `distance(A, B)`"


def truthy(v, what: str = "a condition") -> bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, np.bool_):
        return bool(v)
    raise RclTypeError(f"{what} must be true or false, got {type_name(v)}")


# ---- fields --------------------------------------------------------------------------------------


def _angles(values: np.ndarray) -> tuple[Quantity, ...]:
    return tuple(Quantity(values[..., i], ANGLE) for i in range(values.shape[-1]))


_POSE_FIELDS = {
    "p": lambda m: Vec(m[..., :3, 3], LENGTH),
    "x": lambda m: Quantity(m[..., 0, 3], LENGTH),
    "y": lambda m: Quantity(m[..., 1, 3], LENGTH),
    "z": lambda m: Quantity(m[..., 2, 3], LENGTH),
    "rpy": lambda m: _angles(tf.rpy_from_rotation(m[..., :3, :3])),
    "roll": lambda m: Quantity(tf.rpy_from_rotation(m[..., :3, :3])[..., 0], ANGLE),
    "pitch": lambda m: Quantity(tf.rpy_from_rotation(m[..., :3, :3])[..., 1], ANGLE),
    "yaw": lambda m: Quantity(tf.rpy_from_rotation(m[..., :3, :3])[..., 2], ANGLE),
    "eul": lambda m: _angles(tf.zyz_from_rotation(m[..., :3, :3])),
    "xaxis": lambda m: Vec(m[..., :3, 0], DIMENSIONLESS),
    "yaxis": lambda m: Vec(m[..., :3, 1], DIMENSIONLESS),
    "zaxis": lambda m: Vec(m[..., :3, 2], DIMENSIONLESS),
}

_VEC_FIELDS = {
    "x": lambda v: _q(v.v[..., 0], v.dim),
    "y": lambda v: _q(v.v[..., 1], v.dim),
    "z": lambda v: _q(v.v[..., 2], v.dim),
}

#: Fields a program can read, by value type (for the checker and the completer).
FIELDS = {"pose": tuple(_POSE_FIELDS), "vector": tuple(_VEC_FIELDS), "joints": ("n",)}


def get_field(v, name: str):
    """`v.name`, raising UnknownName (with the nearest fields) when the value has no such field."""
    if isinstance(v, Pose):
        if name in _POSE_FIELDS:
            return _POSE_FIELDS[name](v.m)
        raise UnknownName(name, _POSE_FIELDS, owner="a pose")
    if isinstance(v, Vec):
        if name in _VEC_FIELDS:
            return _VEC_FIELDS[name](v)
        raise UnknownName(name, _VEC_FIELDS, owner="a vector")
    if isinstance(v, Joints) and name == "n":
        return len(v.q)
    if isinstance(v, Record):
        if name in v.fields:
            return v.fields[name]
        raise UnknownName(name, v.fields, owner=f"{type_name(v)}")
    getter = getattr(v, "get_field", None)
    if getter is not None:
        return getter(name)
    raise RclTypeError(f"{type_name(v)} has no fields")


def whole_index(i) -> int:
    """An index as an int; raises RclTypeError (unlocated) for anything but a whole number."""
    if not is_whole(i):
        what = type_name(i) if not _number(i) or np.ndim(i) else show(i)
        raise RclTypeError(f"an index must be a whole number, got {what}")
    return int(i)


def index(v, i):
    """`v[i]`, 0-based, for tuples, lists, vectors and joint vectors."""
    i = whole_index(i)
    if isinstance(v, (tuple, list)):
        items = v
    elif isinstance(v, Vec):
        items = [_q(v.v[..., k], v.dim) for k in range(3)]
    elif isinstance(v, Joints):
        items = [Quantity(float(x), ANGLE) for x in v.q]
    else:
        raise RclTypeError(f"cannot index {type_name(v)}")
    if not 0 <= i < len(items):
        raise RclRuntimeError(f"index {i} is out of range for {len(items)} items (0-based)")
    return items[i]


# ---- printing ------------------------------------------------------------------------------------


def fixed(x: float, digits: int = 3, *, sign: bool = False) -> str:
    """`x` with `digits` decimals (a leading `+` or `-` with `sign`). Rounding first turns float
    noise like -1e-12 into 0.0 rather than printing `-0.000`."""
    return f"{round(float(x), digits) + 0.0:{'+' if sign else ''}.{digits}f}"


def show_fixed(v, digits: int) -> str:
    """A number, or a quantity in its display unit with the unit, with exactly `digits` decimals
    (the language's `fmt`)."""
    if isinstance(v, Quantity) and np.ndim(v.value) == 0:
        value, unit = _display(v)
        return f"{fixed(value, digits)} {unit}".rstrip()
    if _number(v) and np.ndim(v) == 0:
        return fixed(v, digits)
    raise RclTypeError(f"`fmt` formats a number or a quantity, got {type_name(v)}")


def plural(n: int, word: str) -> str:
    """`1 calibration`, `2 calibrations`."""
    return f"{n} {word}{'s' * (n != 1)}"


#: Float noise, relative to what a value is printed beside: a number printed beside others of
#: size S (an array's components beside the array's norm, a pose's angles beside a half turn)
#: prints as 0 within PRINT_NOISE * S of zero: the cell's computations leave errors of a few
#: 1e-16 of the values they combine, while a precise solution's 1e-9 mm residual beside a metre is
#: 1e-12 of it. A lone number has nothing beside it, so it prints as itself (`1e-15` as `1e-15`);
#: a lone angle is beside the half turn every angle lies within.
PRINT_NOISE = 1e-13


def _settled(x: float, beside: float) -> float:
    """`x` as printed beside values of size `beside`: 0 within float noise of it (never -0)."""
    return 0.0 if abs(x) < PRINT_NOISE * beside else float(x) + 0.0


def _half_turn(q: Quantity) -> float:
    """An angle lies on a circle: float noise in it is relative to a half turn (in the unit it is
    shown in), so a computed yaw of -3e-15 deg prints as 0 deg even alone."""
    return math.pi / UNITS[_unit_of(q.dim)][0] if q.dim == ANGLE else 0.0


def _general(x, beside: float = 0.0) -> str:
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return f"{_settled(x, beside):.6g}"


def _components(values: np.ndarray, beside: float = 0.0) -> str:
    """An array's components, each beside the array's norm (or `beside`, if larger)."""
    flat = np.ravel(values)
    norm = float(np.linalg.norm(flat)) if flat.dtype.kind == "f" else 0.0
    return "[" + ", ".join(_general(x, max(norm, beside)) for x in flat) + "]"


def show(v, *, nested: bool = False) -> str:
    """A value as `print` shows it, with units (poses read back as rclang)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"' if nested else v
    if isinstance(v, np.ndarray):
        return _components(v)
    if _number(v):
        return _general(v)
    if isinstance(v, Quantity):
        value, unit = _display(v)
        if np.ndim(value):
            return f"{_components(value, _half_turn(v))} {unit}"
        return f"{_general(value, _half_turn(v))} {unit}".rstrip()
    if isinstance(v, Pose):
        if v.m.ndim > 2:
            return f"{len(v.m)} poses"
        p = v.m[:3, 3]
        rpy = tf.rpy_from_rotation(v.m[:3, :3]) / _DEG
        # A half turn reads +180 whichever side of it float noise puts the angle.
        rpy = np.where(rpy + 180.0 < PRINT_NOISE * 180.0, rpy + 360.0, rpy)
        xyz = ", ".join(f"{fixed(c)} mm" for c in p)
        angles = ", ".join(f"{fixed(a)} deg" for a in rpy)
        return f"trsl({xyz}) * rpy({angles})"
    if isinstance(v, Vec):
        _, unit = _display(Quantity(0.0, v.dim))
        scale = UNITS[unit][0] if unit in UNITS else 1.0
        return "(" + ", ".join(fixed(c / scale) for c in np.ravel(v.v)) + f") {unit}".rstrip()
    if isinstance(v, Joints):
        return "joints(" + ", ".join(fixed(a / _DEG) for a in v.q) + ") deg"
    # Lists, not generators, inside: a generator adds a C call at each level of nesting, and
    # Python 3.12 limits those on their own.
    if isinstance(v, tuple):
        inner = ", ".join([show(x, nested=True) for x in v])
        return f"({inner},)" if len(v) == 1 else f"({inner})"
    if isinstance(v, list):
        return "[" + ", ".join([show(x, nested=True) for x in v]) + "]"
    if isinstance(v, Record):
        inner = ", ".join([f"{k}={show(x, nested=True)}" for k, x in v.fields.items()])
        return f"{v.type_name}({inner})"
    if v is None:
        return "nothing"
    shower = getattr(v, "show", None)
    return shower() if shower is not None else f"<{type_name(v)}>"
