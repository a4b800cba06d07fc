"""The REPL's texts about the arm: a motion's compact result, `:where`, `:show`'s eight inverse
kinematics solutions, `:explain` and the bottom toolbar. Pure functions of the data they describe.

Angles are shown in degrees and lengths in mm, as a program writes them.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import ik_solutions
from ..lang.host import DEFAULT_CONFIG, MotionResult
from ..lang.values import Pose, Record, fixed, plural, show
from .protocol import ArmState

__all__ = [
    "explain_text",
    "failure_text",
    "joints_text",
    "result_line",
    "solutions_text",
    "toolbar_text",
    "value_text",
    "where_text",
]


def _deg(q_rad) -> np.ndarray:
    return np.degrees(np.asarray(q_rad, dtype=float))


def joints_text(q_rad, digits: int = 2) -> str:
    """`(0.00, -90.00, ...) deg`."""
    return "(" + ", ".join(fixed(x, digits) for x in _deg(q_rad)) + ") deg"


def _xyz(values, digits: int = 2, unit: str = "mm") -> str:
    return "(" + ", ".join(fixed(x, digits) for x in np.asarray(values, float)) + f") {unit}"


def _version(version: int | None) -> str:
    return "not calibrated" if version is None else f"calibration v{version}"


#: A value whose text is longer than this is shown field by field, long fields elided.
_LONG_TEXT = 200


def value_text(value) -> str:
    """A value as the REPL echoes it: as `print` shows it, but a long record (a calibration
    report) one field a line, lists and nested records summarised, so it fits a screen."""
    text = show(value)
    if not isinstance(value, Record) or len(text) <= _LONG_TEXT:
        return text
    lines = [f"{value.type_name}:"]
    for name, field in value.fields.items():
        if isinstance(field, list):
            many = f"[{plural(len(field), 'item')}]"
            shown = many if len(show(field)) > 60 else show(field)
        elif isinstance(field, Record):
            shown = f"{field.type_name}(...)"
        else:
            shown = show(field, nested=True)
        lines.append(f"  {name} = {shown}")
    return "\n".join(lines)


def result_line(r: MotionResult) -> str:
    """One line for a finished motion: how it ended, how long it took, where T6 ended."""
    how = "done" if r.reason == "done" else f"stopped by {r.triggered or r.reason}"
    if not r.ok:
        how = f"failed: {r.reason}"
    parts = [f"{r.verb}: {how} in {r.duration_s:.2f} s", f"T6 at {_xyz(r.t6[:3, 3])}"]
    parts.append(f"config {r.config}" + (" (changed)" if r.config_changed else ""))
    if r.precise is not None:
        p = r.precise
        parts.append(
            f"residual {p.residual_mm:.2g} mm after {p.iterations} iterations, "
            f"calibration v{p.calibration_version}"
        )
    return ", ".join(parts)


def where_text(state: ArmState) -> str:
    """`:where`: joints, T6, the tool tip, the configuration, the calibration in use."""
    return "\n".join(
        [
            f"joints  {joints_text(state.joints_rad)}",
            f"T6      {show(Pose(np.asarray(state.t6, dtype=float)))}",
            f"tip     {_xyz(state.tip_mm)}",
            f"config  {state.config}",
            f"model   {_version(state.calibration_version)}",
        ]
    )


def toolbar_text(state: ArmState) -> str:
    """The bottom toolbar: the arm's state on one line."""
    q = " ".join(fixed(x, 1) for x in _deg(state.joints_rad))
    tip = " ".join(fixed(x, 1) for x in np.asarray(state.tip_mm, float))
    return (
        f" q [{q}] deg | tip [{tip}] mm | {state.config} | {_version(state.calibration_version)} "
    )


def solutions_text(model, t6: np.ndarray, name: str) -> str:
    """`:show NAME` for a goal: the eight closed-form solutions for the flange pose `t6` with the
    joint nearest its limits and its margin (negative: beyond), the default configuration marked."""
    flange = model.with_base_tool(tool=np.eye(4))
    default = ",".join(DEFAULT_CONFIG)
    lines = [f"{name}: T6 = {show(Pose(t6))}", "   configuration         joints (deg)"]
    for sol in ik_solutions(flange, t6):
        config = str(sol.config)
        mark = "*" if config == default else " "
        if np.all(np.isfinite(sol.q)):
            joints = " ".join(f"{fixed(x, 2):>8}" for x in _deg(sol.q))
            limit = f"joint {sol.joint} {fixed(np.degrees(sol.margin), 2, sign=True)} deg from its limit"
            text = f"{joints}   {limit}"
        else:
            text = "no solution"
        lines.append(f" {mark} {config:<20} {text}   {'' if sol.ok else sol.reason}".rstrip())
    lines.append(" * the default configuration; a negative margin is beyond the limit")
    return "\n".join(lines)


def failure_text(e, state) -> str:
    """`:explain` after a motion that failed: the error, and where the failure left the arm."""
    lines = [f"the last motion failed ({e.kind}): {e.message}"]
    if e.hint:
        lines.append(f"hint: {e.hint}")
    lines += [
        f"the arm is at joints {joints_text(state.joints_rad, 3)}, configuration {state.config}",
        "`last` still holds the motion before it",
    ]
    return "\n".join(lines)


def explain_text(r: MotionResult | None) -> str:
    """`:explain`: why the last motion ended, the configuration chosen, and for a precision move
    the joint difference between the nominal and the calibrated solutions."""
    if r is None:
        return "no motion has run yet"
    if r.reason == "done":
        why = "it reached its goal"
    elif r.ok:
        why = f"its guard ended it: {r.triggered or r.reason}"
    else:
        why = f"it failed: {r.reason}"
    lines = [f"{r.verb} ended after {r.duration_s:.3f} s because {why}"]
    if r.wrench is not None and r.reason != "done":
        lines.append(f"force at the end {_xyz(r.wrench[:3], 3, 'N')}")
    changed = "a change from the one before" if r.config_changed else "the same as before"
    lines.append(f"configuration {r.config} ({changed})")
    lines.append(f"ended at joints {joints_text(r.q, 3)}")
    if r.precise is None:
        if r.verb == "depart":
            lines.append(
                "a nominal depart: it leaves a nominal motion, so it backs off along the nominal "
                "model's tool z"
            )
        else:
            lines.append("a nominal move: the nominal model's inverse kinematics, no correction")
        return "\n".join(lines)
    p = r.precise
    dq = np.asarray(p.dq_from_nominal, dtype=float)
    if r.verb == "depart":
        lines.append(
            "a precise depart: it leaves a precise motion, so it backs off along the tool's z "
            "through the calibrated model"
        )
    lines += [
        f"precise minus nominal joints {joints_text(dq, 4)}",
        f"largest difference {np.degrees(np.max(np.abs(dq))):.4f} deg at joint "
        f"{int(np.argmax(np.abs(dq))) + 1}",
        f"predicted residual {p.residual_mm:.2g} mm, {np.degrees(p.residual_rad):.2g} deg "
        f"after {p.iterations} iterations, calibration v{p.calibration_version}",
    ]
    if r.t6_nominal is not None:
        offset = np.linalg.norm(np.asarray(r.t6_nominal)[:3, 3] - np.asarray(r.t6)[:3, 3])
        lines.append(
            f"the nominal model puts this flange {offset:.3f} mm from where the calibrated model "
            f"has it: the correction {r.verb} made"
        )
    return "\n".join(lines)
