"""What a running program holds beyond plain values: closures, position equations, caught errors,
motion results read lazily, and the one way of calling the host.

A motion queues and returns; a result bound with `=` (or `last`) is read lazily: reading a field
waits for the motion.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, fields, is_dataclass

import numpy as np

from ..controller import MotionError
from . import ast
from .errors import (
    ERROR_FIELDS,
    MotionFailed,
    RclError,
    RclRuntimeError,
    RclTypeError,
    UnknownName,
    error_has_no_field,
)
from .host import MotionHandle, MotionHost, MotionRequest, MotionResult
from .scope import Scope
from .source import Span
from .values import FORCE, LENGTH, TIME, TORQUE, Joints, Pose, Quantity, Record, Vec, plural

__all__ = [
    "RESULT_FIELDS",
    "UNKNOWN",
    "Closure",
    "ErrorValue",
    "PosValue",
    "ResultRef",
    "Unknowable",
    "host_call",
    "to_value",
]


class _Unknown:
    """A value the checker cannot know before running (its evaluation stops)."""

    def __repr__(self) -> str:
        return "UNKNOWN"


UNKNOWN = _Unknown()


class Unknowable(Exception):
    """Raised when a static evaluation meets an UNKNOWN value."""


@dataclass(frozen=True, slots=True, eq=False)
class Closure:
    """A `func` term (an expression of its parameters, evaluated vectorised when read) or a
    `proc`, with the scope it was declared in."""

    decl: ast.FuncDecl | ast.Proc
    scope: Scope

    @property
    def is_func(self) -> bool:
        return isinstance(self.decl, ast.FuncDecl)

    @property
    def type_name(self) -> str:
        return "a func term" if self.is_func else "a procedure"

    def show(self) -> str:
        params = f"({', '.join(self.decl.params)})" if self.is_func else ""
        return f"<{'func' if self.is_func else 'proc'} {self.decl.name}{params}>"

    def frame(self, args: list, span: Span) -> Scope:
        """A scope inside the closure's that binds the parameters to `args`."""
        decl = self.decl
        if len(args) != len(decl.params):
            raise RclTypeError(
                f"`{decl.name}` takes {plural(len(decl.params), 'argument')}, got {len(args)}", span
            )
        local = Scope(self.scope)
        for p, a in zip(decl.params, args, strict=True):
            local.declare(p, "param", a, decl.span)
        return local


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
        plain = dict(
            zip(
                ERROR_FIELDS,
                (e.kind, e.message, e.span.shown_line if e.span else 0, e.hint or ""),
                strict=True,
            )
        )
        if name in plain:
            return plain[name]
        details = e.motion.details if isinstance(e, MotionFailed) else {}
        if name in details:
            return to_value(details[name])
        raise error_has_no_field(name, [e.kind], dict.fromkeys([*plain, *details]))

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
    "precise",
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
            raise RclTypeError(
                f"`{name}` is reported by a precise motion only (`pmove`, and a `depart` that "
                f"leaves one); this was a nominal `{r.verb}`"
            )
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
        "precise": lambda: precise is not None,
    }
    if name not in getters:
        raise UnknownName(name, RESULT_FIELDS, owner="a motion result")
    return getters[name]()


class ResultRef:
    """A motion's result as a program holds it: reading a field waits for the motion."""

    __slots__ = ("handle", "host", "span")
    type_name = "a motion result"

    def __init__(self, host: MotionHost, handle: MotionHandle, span: Span | None) -> None:
        self.host = host
        self.handle = handle
        self.span = span

    def resolve(self) -> MotionResult:
        return host_call(self.host, lambda h: h.result(self.handle), self.span)

    def get_field(self, name: str):
        return _result_field(self.resolve(), name)

    def show(self) -> str:
        r = self.resolve()
        return f"{r.verb}: {'ok' if r.ok else 'failed'}, reason {r.reason}, config {r.config}"


def record_shape(cls) -> dict:
    """The fields of the Record `to_value` makes of an instance of the dataclass `cls`: {name:
    the nested shape of a field that holds a dataclass (or None), else None}; for the checker,
    which a host tells what a structured value it returns will hold."""
    hints = typing.get_type_hints(cls)
    shape = {}
    for f in fields(cls):
        t = hints.get(f.name)
        union = typing.get_origin(t) in (typing.Union, types.UnionType)
        classes = [c for c in (typing.get_args(t) if union else (t,)) if _is_dataclass_type(c)]
        shape[f.name] = record_shape(classes[0]) if classes else None
    return shape


def _is_dataclass_type(t) -> bool:
    return isinstance(t, type) and is_dataclass(t)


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


def host_call(host: MotionHost | None, fn, span: Span | None, *, submitting=None):
    """`fn(host)`, its motion errors turned into errors located at `span`. `submitting`: the
    MotionRequest `fn` queues; an error of an earlier motion met while it waited for room in a
    full queue is located at that motion's statement, the one whose motion failed."""
    if host is None:
        raise RclRuntimeError("this session has no arm to move", span)
    try:
        return fn(host)
    except MotionError as e:
        notes = []
        request = e.details.get("request")
        earlier = submitting is not None and request is not submitting
        if isinstance(request, MotionRequest) and earlier and request.span is not None:
            notes.append(
                f"the arm ran it while the motion at {span} waited for room in the full motion "
                f"queue: {submitting.text}"
            )
            span = request.span
        elif isinstance(request, MotionRequest) and request.span not in (None, span):
            notes.append(f"the motion was queued at {request.span}: {request.text}")
        notes.extend(e.details.get("notes", ()))
        failed = MotionFailed(e, span, notes=notes, hint=e.details.get("hint"))
        failed.of_its_statement = submitting is not None and request in (None, submitting)
        raise failed from None
