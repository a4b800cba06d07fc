"""A robot's calibration as the host and the checker find and use it.

The store is asked for this robot's current calibration; poses are reported through it when it
is usable and stay nominal when it is not, while `pmove` refuses to run without one and says how
to get one (or past a store file that cannot be used). A calibration identifies the probe tool
it was made with: that tool is used as calibrated, any other rides on the calibrated flange with
its nominal geometry.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..controller import capabilities
from ..kinematics import CalibratedModel, CalibrationSource, CalibrationSourceError
from ..lang.errors import NotCalibrated
from ..lang.source import Span

__all__ = [
    "CELL_CALIBRATION",
    "HowToCalibrate",
    "calibrated_tool",
    "calibrated_with_tool",
    "calibration_for_pmove",
    "current_calibration",
    "host_calibration",
    "is_probe_tool",
    "not_calibrated_hint",
    "refused_calibration_hint",
    "unusable_store_hint",
]


@dataclass(frozen=True)
class HowToCalibrate:
    """What a host offers a program that needs a calibration: a `plate` named `PLATE` among its
    names, whether a `calibrate` statement can run on it (`calibrates`: a calibration service of
    its own, or an arm the probe routine can drive), and whether it is the simulated cell that
    `rclang calibrate` calibrates (`command_line`)."""

    plate: bool = True
    calibrates: bool = True
    command_line: bool = True

    def hint(self) -> str:
        """How to get a calibration here, in the names this host has."""
        if not self.calibrates:
            return (
                "this host provides no calibration: `pmove` uses the one current in its store "
                "(`store.save(calibrated)` of `rclang.params` puts one there; `rclang params "
                "history --store DIR` lists what a store directory holds)"
            )
        if not self.plate:
            return (
                "calibrate first: `calibrate using PEG on FRAME` in the program, FRAME the pose "
                "of the plate the host's calibration probes (this host provides no `PLATE`)"
            )
        hint = "calibrate first: `calibrate using PEG on PLATE` in the program"
        if self.command_line:
            hint += ", or `rclang calibrate` (then run with the same --store)"
        return hint


#: The simulated cell's way, which the command line runs.
CELL_CALIBRATION = HowToCalibrate()


def host_calibration(controller, *, plate: bool | None = None, service: bool) -> HowToCalibrate:
    """How a host over `controller` calibrates: with its own calibration `service`, or with the
    probe routine, which needs guarded motions and an instrument. `plate`: whether `PLATE` is
    among the host's names (None: on the simulated cell only, as the cell's names are)."""
    from ..sim import SimulatedCell

    cell = isinstance(controller, SimulatedCell)
    probes = {"guard", "instrument"} <= capabilities(controller)
    return HowToCalibrate(
        plate=cell if plate is None else plate,
        calibrates=service or probes,
        command_line=cell,
    )


def not_calibrated_hint(
    store: CalibrationSource, identity: str, how: HowToCalibrate = CELL_CALIBRATION
) -> str:
    """How to get a calibration of `identity` on a host that offers `how`; when the store holds
    other robots' only, which (a calibration made with another `--truth` is the usual reason on
    the command line)."""
    try:
        present = tuple(store.identities()) if callable(getattr(store, "identities", None)) else ()
    except (CalibrationSourceError, OSError):
        present = ()
    others = [robot for robot in present if robot != identity]
    if not others:
        return how.hint()
    why = (
        " (a simulated robot's are used with the --truth and --truth-seed they were made with)"
        if how.command_line
        else ""
    )
    return f"{how.hint()}; this store holds calibrations of {', '.join(others)} only{why}"


def refused_calibration_hint(report: object, span: Span | None) -> str | None:
    """Why a program whose `calibrate` at `span` gave `report` has no calibration, when the
    report is a refusal (`ok` false), and what to do: `accept` saves one that a rule (its
    `refused`) found evidently wrong; the report's `error` says what else would do. None for a
    report that is none."""
    if getattr(report, "ok", None) is not False:
        return None
    where = f"the `calibrate` at {span}" if span is not None else "the program's `calibrate`"
    rule = getattr(report, "refused", None)
    if rule is None:
        return f"{where} was refused and saved nothing: its report's `error` says why"
    return (
        f"{where} was refused by its `{rule}` rule and saved nothing: its report's `error` gives "
        "the remedies, or `accept` on the statement saves it all the same"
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
    store: CalibrationSource,
    identity: str,
    span: Span | None,
    how: HowToCalibrate = CELL_CALIBRATION,
    refused: str | None = None,
) -> CalibratedModel:
    """The calibration `pmove` uses; `NotCalibrated` (saying how to get one on a host that offers
    `how`, or `refused`: why the program's own `calibrate` gave none) when there is none or the
    source's is unusable."""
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
            hint=refused or not_calibrated_hint(store, identity, how),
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
