"""The probe routine: touch each planned mark, seat the peg, read the joints.

It is written against `ProbeRobot`, a small motion-level protocol declared here (so calibration
imports no controller code); `api` implements it over a controller and the planner. For each
planned touch: a nominal move to the hover pose, a guarded descent along the peg until the wrist
force passes a threshold, seating (the arm's compliance), reading the joints, and a move back to
the hover pose. A touch that never happens, a peg that does not seat, a force spike or a motion
error is reported and that point skipped, never silently kept. The recorded tip position is the
mark's apex: the seat is where the cone puts the tip.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..kinematics import Measurements
from ..kinematics.transforms import trans
from .design import Design

__all__ = [
    "GuardedOutcome",
    "ProbeRobot",
    "ProbeRun",
    "Skipped",
    "probe",
]

#: A guard: any-of (quantity, "<" or ">", threshold), quantities as CELL.md names them.
Guard = Sequence[tuple[str, str, float]]


@runtime_checkable
class GuardedOutcome(Protocol):
    """What a guarded move reports: whether a guard fired, whether the peg seated, the wrench.

    `wrench` is (K, 6) samples of (force N, torque N·mm) in tool axes, possibly empty.
    """

    triggered: bool
    seated: bool
    wrench: np.ndarray


@runtime_checkable
class ProbeRobot(Protocol):
    """The motions the probe routine needs. Failures raise an exception carrying a `kind`."""

    def move_to(self, T: np.ndarray, config: str) -> None:
        """Nominal move of the tool to the world pose T (4, 4) in the named configuration."""

    def guarded_move(self, T: np.ndarray, guard: Guard) -> GuardedOutcome:
        """Straight-line move towards T, stopping when a guard fires, then seating."""

    def joints(self) -> np.ndarray:
        """The present joint values (n,), rad or mm."""

    def measure_tip(self) -> np.ndarray:
        """The tip's world position (3,) mm, from the external instrument."""


@dataclass(frozen=True)
class Skipped:
    """A planned touch that gave no measurement, and why."""

    index: int
    mark: tuple[int, int]
    reason: str


@dataclass(frozen=True, eq=False)
class ProbeRun:
    """The measurements taken (joints, mark ids, mark apex positions) and the touches skipped.

    `planned` maps each measurement back to its index in the design.
    """

    measurements: Measurements
    planned: np.ndarray
    skipped: tuple[Skipped, ...]
    ok: bool


ProgressCallback = Callable[[int, int, str], None]


def _motion_failure(exc: Exception) -> str | None:
    kind = getattr(exc, "kind", None)
    return None if kind is None else f"{kind}: {exc}"


def probe(
    robot: ProbeRobot,
    design: Design,
    *,
    on_progress: ProgressCallback | None = None,
    contact_force_n: float = 5.0,
    spike_force_n: float = 60.0,
    overtravel_mm: float = 10.0,
) -> ProbeRun:
    """Take the design's measurements. `on_progress(i, n, status)` is called before each touch
    and once at the end with i == n.

    The descent aims `overtravel_mm` beyond the apex along the peg, guarded by |force| >
    `contact_force_n`; a force above `spike_force_n` in the samples skips the point.
    """
    n = len(design.q)
    report = on_progress or (lambda i, n, status: None)
    guard = [("force_norm", ">", contact_force_n)]
    qs, tips, marks, planned = [], [], [], []
    skipped: list[Skipped] = []
    for i in range(n):
        mark = (int(design.marks[i][0]), int(design.marks[i][1]))
        report(i, n, f"mark {mark[0]},{mark[1]} ({design.config[i]})")
        reason, q_seated = None, None
        try:
            robot.move_to(design.hover[i], design.config[i])
            outcome = robot.guarded_move(design.seat[i] @ trans(0.0, 0.0, overtravel_mm), guard)
            wrench = np.asarray(outcome.wrench, dtype=float).reshape(-1, 6)
            peak = float(np.linalg.norm(wrench[:, :3], axis=1).max()) if len(wrench) else 0.0
            if not outcome.triggered:
                reason = "no contact: the descent reached its end without touching"
            elif peak > spike_force_n:
                reason = f"force spike: {peak:.0f} N above {spike_force_n:g} N"
            elif not outcome.seated:
                reason = "the peg did not seat in the mark"
            else:
                q_seated = np.array(robot.joints(), dtype=float)
            robot.move_to(design.hover[i], design.config[i])
        except Exception as exc:
            reason = _motion_failure(exc)
            if reason is None:
                raise
        if reason is None:
            qs.append(q_seated)
            tips.append(design.seat[i][:3, 3])
            marks.append(mark)
            planned.append(i)
        else:
            skipped.append(Skipped(index=i, mark=mark, reason=reason))
    report(n, n, f"{len(qs)} measured, {len(skipped)} skipped")
    n_joints = design.q.shape[1]
    meas = Measurements(
        q=np.array(qs).reshape(-1, n_joints),
        tip_mm=np.array(tips).reshape(-1, 3),
        marks=np.array(marks, dtype=int).reshape(-1, 2),
    )
    return ProbeRun(
        measurements=meas,
        planned=np.array(planned, dtype=int),
        skipped=tuple(skipped),
        ok=len(qs) > 0,
    )
