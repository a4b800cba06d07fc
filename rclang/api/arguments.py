"""The embedding API's arguments, checked where they are given: a wrong type is a `TypeError`
(a value out of range a `ValueError`) that names the argument and what it takes, instead of an
AttributeError from deep inside a run, or a value quietly misread."""

from __future__ import annotations

import operator
import os
import re
from collections.abc import Mapping

import numpy as np

from ..kinematics import RobotModel
from ..lang.library import Builtin
from ..lang.scope import RESERVED
from ..lang.values import Joints, Pose, Quantity, Vec

__all__ = [
    "callable_or_none",
    "checked_controller",
    "checked_limits",
    "checked_model",
    "checked_pace",
    "checked_predeclared",
    "checked_seed",
    "checked_store",
    "checked_stream",
    "source_text",
    "whole_number",
]

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
#: Names only the language defines; the host's own `BASE` and `PEG` may be given.
_LANGUAGE_NAMES = frozenset(RESERVED) - {"BASE"}
_CONTROLLER_MEMBERS = ("identity", "model", "joints", "now", "execute", "stop")


def _kind(value) -> str:
    return type(value).__name__


def source_text(source, what: str = "source") -> str:
    """The program's text; bytes or a path are refused with the way to get the text."""
    if isinstance(source, str):
        return source
    if isinstance(source, (bytes, bytearray)):
        raise TypeError(f"{what} must be the program's text (str), got bytes: decode it first")
    if isinstance(source, os.PathLike):
        raise TypeError(
            f"{what} must be the program's text (str), got a path: pass Path(...).read_text()"
        )
    raise TypeError(f"{what} must be the program's text (str), got {_kind(source)}")


def checked_seed(seed) -> int:
    """A whole number >= 0 (None: 0); a float or a string is refused, never truncated."""
    return 0 if seed is None else whole_number(seed, "seed", 0)


def checked_history(history) -> int:
    """A whole number >= 1: how many recent results, lines and warnings a session keeps."""
    return whole_number(history, "history", 1)


def whole_number(value, what: str, minimum: int) -> int:
    """`value` as an int >= `minimum`; a bool, a float or a string is refused, never truncated."""
    wanted = f"{what} must be a whole number >= {minimum}"
    if isinstance(value, bool):
        raise TypeError(f"{wanted}, got a bool")
    try:
        number = operator.index(value)
    except TypeError:
        raise TypeError(f"{wanted}, got {_kind(value)} {value!r}") from None
    if number < minimum:
        raise ValueError(f"{wanted}, got {number}")
    return number


def checked_pace(pace) -> float:
    if isinstance(pace, bool) or not isinstance(pace, (int, float, np.integer, np.floating)):
        raise TypeError(f"pace must be a number of seconds >= 0, got {_kind(pace)}")
    return pace


def checked_store(store):
    """A `CalibrationSource`: anything with `current(identity)`."""
    if store is not None and not callable(getattr(store, "current", None)):
        hint = (
            ": pass rclang.params.ParameterStore(directory)"
            if isinstance(store, (str, os.PathLike))
            else ""
        )
        raise TypeError(
            f"store must be a calibration source with current(identity), got {_kind(store)}{hint}"
        )
    return store


def checked_limits(limits):
    from .session import Limits

    if limits is not None and not isinstance(limits, Limits):
        raise TypeError(f"limits must be an rclang.Limits, got {_kind(limits)}")
    return limits


def checked_model(model):
    if model is not None and not isinstance(model, RobotModel):
        hint = ": rclang.kinematics.puma560() is the PUMA 560" if isinstance(model, str) else ""
        raise TypeError(f"model must be a RobotModel, got {_kind(model)}{hint}")
    return model


def checked_controller(controller):
    """An arm with the `Controller` protocol's members (docs/embedding.md)."""
    if controller is None:
        return None
    missing = [m for m in _CONTROLLER_MEMBERS if not hasattr(controller, m)]
    if missing:
        raise TypeError(
            f"controller must implement the Controller protocol; {_kind(controller)} lacks "
            + ", ".join(missing)
        )
    if not isinstance(controller.model, RobotModel):
        raise TypeError(f"controller.model must be a RobotModel, got {_kind(controller.model)}")
    if not isinstance(controller.identity, str) or not controller.identity:
        raise TypeError(
            "controller.identity must be a non-empty string naming the robot (its calibrations "
            f"are stored under it), got {_kind(controller.identity)}"
        )
    return controller


def checked_stream(stream, what: str):
    if stream is not None and not callable(getattr(stream, "write", None)):
        raise TypeError(f"{what} must be a text stream (with write), got {_kind(stream)}")
    return stream


def callable_or_none(fn, what: str):
    if fn is not None and not callable(fn):
        raise TypeError(f"{what} must be a callable or None, got {_kind(fn)}")
    return fn


def _is_value(v) -> bool:
    if isinstance(v, (tuple, list)):
        return all(_is_value(x) for x in v)
    if isinstance(v, (int, float, np.integer, np.floating)):
        return True
    return isinstance(v, (bool, str, Quantity, Vec, Pose, Joints, Builtin))


def checked_predeclared(predeclared) -> dict[str, object]:
    """The host's own names: rclang names, none of the language's own, each an rclang value."""
    if predeclared is None:
        return {}
    if not isinstance(predeclared, Mapping):
        raise TypeError(
            f"predeclared must be a mapping of names to values, got {_kind(predeclared)}"
        )
    for name, value in predeclared.items():
        if not (isinstance(name, str) and _NAME.match(name)):
            raise ValueError(f"predeclared name {name!r} is not a name ([A-Za-z_][A-Za-z0-9_]*)")
        if name in _LANGUAGE_NAMES:
            raise ValueError(f"predeclared name {name!r} is the language's own: {RESERVED[name]}")
        if not _is_value(value):
            hint = ""
            if np.shape(value) == (4, 4):
                hint = ": wrap a 4x4 transform as rclang.lang.values.Pose(m)"
            elif np.ndim(value) == 1:
                hint = ": wrap a position as Vec(p) (mm), joints as Joints(q) (rad)"
            raise TypeError(
                f"predeclared {name!r} must be an rclang value (a number, Quantity, Vec, Pose, "
                f"Joints, string, bool, tuple or list of them, or a Builtin), got "
                f"{_kind(value)}{hint}"
            )
    return dict(predeclared)
