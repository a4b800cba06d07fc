"""Symmetric JSON encoding of `RobotModel`, `Measurements` and `CalibratedModel`.

The encoding uses the package's one unit system: lengths mm, angles rad, joint values in the
model's own joint units (rad for a revolute joint, mm for a prismatic one); keys carry the unit.
Every float is written as a JSON number with Python's shortest round-trip repr, so
`decode(encode(x))` reproduces every bit. JSON has no NaN or infinity: NaN (a held parameter's
standard deviation, an unknown noise level) is `null`, and an infinite joint limit is the string
`"inf"` or `"-inf"`.

Decoding is strict: a missing or unknown key, a wrong type or a wrong shape raises `CodecError`
naming the place in the document (for example `current.parameters[3].std`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from itertools import chain

import numpy as np

from ..kinematics import CalibratedModel, Link, Measurements, RobotModel
from ..kinematics.transforms import validate_pose

__all__ = [
    "CodecError",
    "decode_calibration",
    "decode_measurements",
    "decode_model",
    "encode_calibration",
    "encode_measurements",
    "encode_model",
    "jsonable",
]


class CodecError(ValueError):
    """A document that does not decode; `where` is the path of the offending value."""

    def __init__(self, where: str, problem: str):
        super().__init__(f"{where}: {problem}")
        self.where = where
        self.problem = problem


# ----- scalars ----------------------------------------------------------------------------------


def _encode_float(x) -> float | str | None:
    x = float(x)
    if math.isnan(x):
        return None
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def _decode_float(v, where: str, *, allow_nan: bool, allow_inf: bool) -> float:
    if v is None and allow_nan:
        return math.nan
    if allow_inf and v in ("inf", "-inf"):
        return math.inf if v == "inf" else -math.inf
    # bool is an int in Python, but a JSON true is never a number
    if isinstance(v, bool) or not isinstance(v, int | float):
        expected = "a number" + (" or null" if allow_nan else "")
        raise CodecError(where, f"expected {expected}, got {_describe(v)}")
    return float(v)


def _describe(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f"the string {v[:40]!r}"
    if isinstance(v, list):
        return f"a list of {len(v)}"
    if isinstance(v, dict):
        return "an object"
    return repr(v)


def _fields(data, where: str, required: set[str], optional: frozenset[str] = frozenset()) -> dict:
    if not isinstance(data, dict):
        raise CodecError(where, f"expected an object, got {_describe(data)}")
    missing = required - data.keys()
    if missing:
        raise CodecError(where, f"missing {', '.join(sorted(missing))}")
    unknown = data.keys() - required - optional
    if unknown:
        raise CodecError(where, f"unknown key(s) {', '.join(sorted(unknown))}")
    return data


def _str(v, where: str) -> str:
    if not isinstance(v, str):
        raise CodecError(where, f"expected a string, got {_describe(v)}")
    return v


def _bool(v, where: str) -> bool:
    if not isinstance(v, bool):
        raise CodecError(where, f"expected true or false, got {_describe(v)}")
    return v


def _int(v, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise CodecError(where, f"expected an integer, got {_describe(v)}")
    return v


# ----- arrays -----------------------------------------------------------------------------------

# exact types: a JSON true is a bool, which is an int to isinstance but never a number here
_NUMBERS = frozenset({float, int})
_INTEGERS = frozenset({int})


def is_number_table(data, kinds: frozenset[type] = _NUMBERS) -> bool:
    """Whether `data` is a list of rows, each a list whose every value's type is one of `kinds`
    (by default a plain number: int or float, never a bool): the tables of measurements that
    are read and written whole rather than value by value."""
    return (
        isinstance(data, list)
        and all(type(r) is list for r in data)
        and set(map(type, chain.from_iterable(data))) <= kinds
    )


def _leaves(data, shape: tuple[int | None, ...], where: str) -> list:
    """The leaves of nested lists of the given shape (None: any length), row-major."""
    if not shape:
        return [(data, where)]
    n = shape[0]
    if not isinstance(data, list):
        raise CodecError(where, f"expected a list, got {_describe(data)}")
    if n is not None and len(data) != n:
        raise CodecError(where, f"expected {n} entries, got {len(data)}")
    out = []
    for k, item in enumerate(data):
        out += _leaves(item, shape[1:], f"{where}[{k}]")
    return out


def _table(data, shape, kinds: frozenset[type]) -> np.ndarray | None:
    """A (rows, columns) list of lists whose every leaf's type is one of `kinds`, as an array
    converted in one numpy call; None when it is anything else, for the leaf-by-leaf path to
    name the bad value. A table of measurements has a million numbers: one Python call per
    number is what made a large calibration slow to load."""
    if len(shape) != 2 or not is_number_table(data, kinds) or not data:
        return None
    rows, columns = shape
    if (rows is not None and len(data) != rows) or set(map(len, data)) != {columns}:
        return None
    try:
        return np.array(data, dtype=float if float in kinds else int)
    except OverflowError:
        return None


def _decode_floats(
    data, shape, where: str, *, allow_nan: bool = False, allow_inf: bool = False
) -> np.ndarray:
    """Nested lists of numbers as an array; only the leading dimension may be open (None)."""
    fast = _table(data, shape, _NUMBERS)
    if fast is not None and np.isfinite(fast).all():
        return fast
    leaves = _leaves(data, shape, where)
    values = [_decode_float(v, w, allow_nan=allow_nan, allow_inf=allow_inf) for v, w in leaves]
    return np.array(values, dtype=float).reshape(_full_shape(data, shape))


def _full_shape(data, shape) -> tuple[int, ...]:
    return (len(data), *shape[1:]) if shape[0] is None else tuple(shape)


def _decode_ints(data, shape, where: str) -> np.ndarray:
    fast = _table(data, shape, _INTEGERS)
    if fast is not None:
        return fast
    leaves = _leaves(data, shape, where)
    values = [_int(v, w) for v, w in leaves]
    return np.array(values, dtype=int).reshape(_full_shape(data, shape))


def _encode_floats(a) -> list:
    a = np.asarray(a, dtype=float)
    if np.isfinite(a).all():
        return a.tolist()
    out = a.astype(object)
    out[np.isnan(a)] = None
    out[a == math.inf] = "inf"
    out[a == -math.inf] = "-inf"
    return out.tolist()


def _pose(data, where: str) -> np.ndarray:
    try:
        return validate_pose(_decode_floats(data, (4, 4), where), name="the pose")
    except ValueError as e:
        raise CodecError(where, str(e)) from None


# ----- models -----------------------------------------------------------------------------------

_LINK_KEYS = {"joint_type", "parallel", "alpha_rad", "a_mm", "beta_rad", "theta_rad", "d_mm"}
_MODEL_KEYS = {"name", "provenance", "links", "joint_limits", "base", "tool"}


def encode_model(model: RobotModel) -> dict:
    """A `RobotModel` as JSON data: links (rad, mm), joint limits, base and tool (4x4, mm)."""
    return {
        "name": model.name,
        "provenance": model.provenance,
        "links": [
            {
                "joint_type": link.joint_type,
                "parallel": link.parallel,
                "alpha_rad": _encode_float(link.alpha_rad),
                "a_mm": _encode_float(link.a_mm),
                "beta_rad": _encode_float(link.beta_rad),
                "theta_rad": _encode_float(link.theta_rad),
                "d_mm": _encode_float(link.d_mm),
            }
            for link in model.links
        ],
        "joint_limits": _encode_floats(model.joint_limits),
        "base": _encode_floats(model.base),
        "tool": _encode_floats(model.tool),
    }


def decode_model(data, where: str = "model") -> RobotModel:
    """The inverse of `encode_model`; raises `CodecError` naming the bad value."""
    d = _fields(data, where, _MODEL_KEYS)
    if not isinstance(d["links"], list) or not d["links"]:
        raise CodecError(f"{where}.links", "expected a non-empty list of links")
    links = []
    for k, raw in enumerate(d["links"]):
        w = f"{where}.links[{k}]"
        ld = _fields(raw, w, _LINK_KEYS)
        num = {
            key: _decode_float(ld[key], f"{w}.{key}", allow_nan=False, allow_inf=False)
            for key in ("alpha_rad", "a_mm", "beta_rad", "theta_rad", "d_mm")
        }
        joint_type = _str(ld["joint_type"], f"{w}.joint_type")
        parallel = _bool(ld["parallel"], f"{w}.parallel")
        try:
            links.append(Link(**num, parallel=parallel, joint_type=joint_type))
        except ValueError as e:
            raise CodecError(w, str(e)) from None
    n = len(links)
    limits = _decode_floats(
        d["joint_limits"], (n, 2), f"{where}.joint_limits", allow_nan=False, allow_inf=True
    )
    fields = dict(
        links=tuple(links),
        joint_limits=limits,
        base=_pose(d["base"], f"{where}.base"),
        tool=_pose(d["tool"], f"{where}.tool"),
        name=_str(d["name"], f"{where}.name"),
        provenance=_str(d["provenance"], f"{where}.provenance"),
    )
    try:
        return RobotModel(**fields)
    except ValueError as e:
        raise CodecError(where, str(e)) from None


# ----- measurements -----------------------------------------------------------------------------


def encode_measurements(m: Measurements) -> dict:
    """Joints `q` (M, n) in joint units, tips (M, 3) in world mm, marks (M, 2) (-1: none)."""
    return {
        "q": _encode_floats(m.q),
        "tip_mm": _encode_floats(m.tip_mm),
        "marks": m.marks.tolist(),
    }


def decode_measurements(data, n_joints: int, where: str = "measurements") -> Measurements:
    d = _fields(data, where, {"q", "tip_mm", "marks"})
    q = _decode_floats(d["q"], (None, n_joints), f"{where}.q")
    m = len(q)
    tip = _decode_floats(d["tip_mm"], (m, 3), f"{where}.tip_mm")
    marks = _decode_ints(d["marks"], (m, 2), f"{where}.marks")
    return Measurements(q=q, tip_mm=tip, marks=marks)


# ----- calibrations -----------------------------------------------------------------------------

_CAL_KEYS = {
    "version",
    "robot",
    "created",
    "nominal",
    "tool",
    "sigma_mm",
    "parameters",
    "covariance",
    "measurement_count",
    "measurements",
    "residuals_mm",
    "info",
}
_PARAM_KEYS = {"name", "unit", "error", "std", "identifiable"}


def jsonable(value, where: str = "info"):
    """`value` as JSON data: numpy arrays become lists, numpy scalars Python numbers, tuples lists.

    Non-finite floats become null. Raises TypeError for anything JSON cannot hold, so a
    calibration whose `info` would not survive the store is refused before anything is written.
    """
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: keys must be strings, got {k!r}")
            out[k] = jsonable(v, f"{where}.{k}")
        return out
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist(), where)
    if isinstance(value, list | tuple):
        return [jsonable(v, f"{where}[{k}]") for k, v in enumerate(value)]
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        x = float(value)
        return x if math.isfinite(x) else None
    raise TypeError(f"{where}: {type(value).__name__} cannot be stored as JSON")


def encode_calibration(cal: CalibratedModel) -> dict:
    """A `CalibratedModel` as JSON data (mm and rad), self-contained with its nominal model."""
    names = cal.nominal.parameter_names()
    is_angle = cal.nominal.parameter_is_angle()
    return {
        "version": int(cal.version),
        "robot": cal.robot,
        "created": cal.created,
        "nominal": encode_model(cal.nominal),
        "tool": _encode_floats(cal.tool),
        "sigma_mm": _encode_float(cal.sigma_mm),
        "parameters": [
            {
                "name": name,
                "unit": "rad" if angle else "mm",
                "error": _encode_float(e),
                "std": _encode_float(s),
                "identifiable": bool(i),
            }
            for name, angle, e, s, i in zip(
                names, is_angle, cal.errors, cal.std, cal.identifiable, strict=True
            )
        ],
        "covariance": _encode_floats(cal.covariance),
        "measurement_count": 0 if cal.measurements is None else len(cal.measurements),
        "measurements": None if cal.measurements is None else encode_measurements(cal.measurements),
        "residuals_mm": None if cal.residuals_mm is None else _encode_floats(cal.residuals_mm),
        "info": jsonable(cal.info),
    }


def decode_calibration(data, where: str = "calibration") -> CalibratedModel:
    """The inverse of `encode_calibration`; raises `CodecError` naming the bad value."""
    d = _fields(data, where, _CAL_KEYS)
    nominal = decode_model(d["nominal"], f"{where}.nominal")
    names = nominal.parameter_names()
    is_angle = nominal.parameter_is_angle()
    P = len(names)
    rows = d["parameters"]
    if not isinstance(rows, list) or len(rows) != P:
        raise CodecError(
            f"{where}.parameters",
            f"expected {P} parameters for this nominal model, got {_describe(rows)}",
        )
    errors, std, ident = np.empty(P), np.empty(P), np.empty(P, dtype=bool)
    for k, (row, name, angle) in enumerate(zip(rows, names, is_angle, strict=True)):
        w = f"{where}.parameters[{k}]"
        r = _fields(row, w, _PARAM_KEYS)
        if r["name"] != name:
            raise CodecError(f"{w}.name", f"expected {name!r}, got {_describe(r['name'])}")
        unit = "rad" if angle else "mm"
        if r["unit"] != unit:
            raise CodecError(f"{w}.unit", f"expected {unit!r}, got {_describe(r['unit'])}")
        errors[k] = _decode_float(r["error"], f"{w}.error", allow_nan=False, allow_inf=False)
        std[k] = _decode_float(r["std"], f"{w}.std", allow_nan=True, allow_inf=False)
        ident[k] = _bool(r["identifiable"], f"{w}.identifiable")
    covariance = _decode_floats(d["covariance"], (P, P), f"{where}.covariance")
    measurements = None
    if d["measurements"] is not None:
        measurements = decode_measurements(
            d["measurements"], nominal.n_joints, f"{where}.measurements"
        )
    count = _int(d["measurement_count"], f"{where}.measurement_count")
    if count != (0 if measurements is None else len(measurements)):
        raise CodecError(
            f"{where}.measurement_count", f"{count} does not match the measurements recorded"
        )
    residuals = None
    if d["residuals_mm"] is not None:
        residuals = _decode_floats(d["residuals_mm"], (None, 3), f"{where}.residuals_mm")
    info = d["info"]
    if not isinstance(info, dict):
        raise CodecError(f"{where}.info", f"expected an object, got {_describe(info)}")
    fields = dict(
        nominal=nominal,
        errors=errors,
        std=std,
        identifiable=ident,
        covariance=covariance,
        robot=_str(d["robot"], f"{where}.robot"),
        version=_int(d["version"], f"{where}.version"),
        tool=_pose(d["tool"], f"{where}.tool"),
        sigma_mm=_decode_float(d["sigma_mm"], f"{where}.sigma_mm", allow_nan=True, allow_inf=False),
        measurements=measurements,
        created=_str(d["created"], f"{where}.created"),
        info=info,
        residuals_mm=residuals,
    )
    try:
        return CalibratedModel(**fields)
    except ValueError as e:
        raise CodecError(where, str(e)) from None
