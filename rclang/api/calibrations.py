"""A robot's calibration as the host and the checker find and use it.

The store is asked for this robot's current calibration; poses are reported through it when it
is usable and stay nominal when it is not, while `pmove` refuses to run without one and says how
to get one (or past a store file that cannot be used). A calibration identifies the probe tool
it was made with: that tool is used as calibrated, any other rides on the calibrated flange with
its nominal geometry.
"""

from __future__ import annotations

import os

import numpy as np

from ..kinematics import CalibratedModel, CalibrationSource, CalibrationSourceError
from ..lang.errors import NotCalibrated
from ..lang.source import Span

__all__ = [
    "NOT_CALIBRATED_HINT",
    "calibrated_tool",
    "calibrated_with_tool",
    "calibration_for_pmove",
    "current_calibration",
    "is_probe_tool",
    "not_calibrated_hint",
    "unusable_store_hint",
]

NOT_CALIBRATED_HINT = (
    "calibrate first: `calibrate using PEG on PLATE` in the program, or `rclang calibrate` "
    "(then run with the same --store)"
)


def not_calibrated_hint(store: CalibrationSource, identity: str) -> str:
    """How to get a calibration of `identity`; when the store holds other robots' only, which
    (a calibration made with another `--truth` is the usual reason)."""
    try:
        present = tuple(store.identities()) if callable(getattr(store, "identities", None)) else ()
    except (CalibrationSourceError, OSError):
        present = ()
    others = [robot for robot in present if robot != identity]
    if not others:
        return NOT_CALIBRATED_HINT
    return (
        f"{NOT_CALIBRATED_HINT}; this store holds calibrations of {', '.join(others)} only (a "
        "simulated robot's are used with the --truth and --truth-seed they were made with)"
    )


def unusable_store_hint(store: CalibrationSource, identity: str) -> str:
    """How to get past a store file that cannot be used (corrupt, foreign): `calibrate` refuses
    to overwrite it, so calibrating first is no way out. Empty when the identity itself names no
    file (the error says why)."""
    try:
        where = store.where(identity) if callable(getattr(store, "where", None)) else "its file"
    except CalibrationSourceError:
        return ""
    if where != "its file" and not os.path.isdir(os.path.dirname(where)):
        return ""  # the store is not a directory: the error says so
    return (
        f"the store's file {where} cannot be used and is never overwritten: move it aside (then "
        f"calibrate again), see what it holds with `rclang params history --robot {identity}`, "
        "or run with another --store"
    )


def current_calibration(store: CalibrationSource, identity: str) -> CalibratedModel | None:
    """Robot `identity`'s current calibration in `store`, or None (also when the store cannot
    give a usable one)."""
    try:
        cal = store.current(identity)
    except CalibrationSourceError:
        return None
    return cal if cal is not None and cal.robot == identity else None


def calibration_for_pmove(
    store: CalibrationSource, identity: str, span: Span | None
) -> CalibratedModel:
    """The calibration `pmove` uses; `NotCalibrated` (saying how to get one) when there is none
    or the source's is unusable."""
    try:
        cal = store.current(identity)
    except CalibrationSourceError as e:
        raise NotCalibrated(
            f"the calibration store cannot be used: {e}",
            span,
            hint=unusable_store_hint(store, identity),
        ) from None
    if cal is None:
        raise NotCalibrated(
            f"no calibration for robot `{identity}` in the parameter store",
            span,
            hint=not_calibrated_hint(store, identity),
        )
    if cal.robot != identity:
        raise NotCalibrated(
            f"the store's calibration is for robot `{cal.robot}`, not `{identity}`",
            span,
            hint="use this robot's store (--store DIR) or calibrate this robot",
        )
    return cal


def calibrated_tool(model, cal: CalibratedModel | None) -> np.ndarray:
    """`model`'s tool as `cal` identified it (its tool offsets, d6 folded in) when `cal` was made
    with that tool; else the nominal one."""
    if cal is not None and np.allclose(cal.tool, model.tool, atol=1e-9):
        return np.asarray(cal.model.tool)
    return np.asarray(model.tool)


def is_probe_tool(tool: np.ndarray, cal: CalibratedModel) -> bool:
    """Whether `tool` is the one `cal` was made with, nominal or as calibrated."""
    return np.allclose(tool, cal.tool, atol=1e-9) or np.allclose(tool, cal.model.tool, atol=1e-9)


def calibrated_with_tool(cal: CalibratedModel, tool: np.ndarray):
    """The calibrated robot carrying `tool`: the calibrated probe tool itself, or another tool on
    the calibrated flange (whose own errors were not calibrated)."""
    return cal.model if is_probe_tool(tool, cal) else cal.model.with_base_tool(tool=tool)
