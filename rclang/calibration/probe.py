"""The probe routine: touch each planned mark, seat the peg, read the joints.

It is written against `ProbeRobot`, a small motion-level protocol declared here (so calibration
imports no controller code); `api` implements it over a controller and the planner. For each
planned touch: a nominal move to the hover pose, a guarded descent down the mark's axis until the
wrist force passes a threshold, seating (the arm's compliance), reading the joints, and a move
back to the hover pose. A touch that never happens, a peg that does not seat, a force spike or a
motion error is reported and that point skipped, never silently kept; where the failure is one of
the touch's pose (a motion error, a peg that does not seat), the design's best spare touch is
taken in its place, so that the plan's number of measurements is still reached. The recorded tip
position is the mark's apex: the seat is where the cone puts the tip.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..kinematics import Measurements
from .design import DESCENT_OVERTRAVEL_MM, Design, descent_end, replacements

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

    `wrench` is (K, 6) samples of (force N, torque N·mm) in tool axes, possibly empty. An outcome
    may also carry a `note` (str) saying why the peg did not seat; the skip's reason quotes it.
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
    """A touch that gave no measurement, and why: its index in the design (planned below N, a
    spare from N on), mark and configuration; `replacement` the index of the spare touch taken
    in its place, or -1 when none was (the reason is not one of its pose, or no spare was left)."""

    index: int
    mark: tuple[int, int]
    reason: str
    config: str = ""
    replacement: int = -1


@dataclass(frozen=True, eq=False)
class ProbeRun:
    """The measurements taken (joints, mark ids, mark apex positions) and the touches skipped.

    `planned` maps each measurement back to its touch index in the design (spares from N on).
    """

    measurements: Measurements
    planned: np.ndarray
    skipped: tuple[Skipped, ...]
    ok: bool


ProgressCallback = Callable[[int, int, str], None]

#: Failures that say the cell is not as the model has it (the plate elsewhere, something in the
#: way): another touch would meet the same, so none is taken in the touch's place.
_NOT_THE_POSE = ("no contact", "force spike")


def _motion_failure(exc: Exception) -> str | None:
    kind = getattr(exc, "kind", None)
    return None if kind is None else f"{kind}: {exc}"


def _touch(robot: ProbeRobot, touch, guard, spike_force_n, overtravel_mm):
    """One touch: (None, seated joints) or (why not, None)."""
    try:
        robot.move_to(touch.hover, touch.config)
        outcome = robot.guarded_move(descent_end(touch.hover, touch.seat, overtravel_mm), guard)
        wrench = np.asarray(outcome.wrench, dtype=float).reshape(-1, 6)
        peak = float(np.linalg.norm(wrench[:, :3], axis=1).max()) if len(wrench) else 0.0
        reason, q_seated = None, None
        if not outcome.triggered:
            reason = "no contact: the descent reached its end without touching"
        elif peak > spike_force_n:
            reason = f"force spike: {peak:.0f} N above {spike_force_n:g} N"
        elif not outcome.seated:
            note = getattr(outcome, "note", "")
            reason = "the peg did not seat in the mark" + (f" ({note})" if note else "")
        else:
            q_seated = np.array(robot.joints(), dtype=float)
        robot.move_to(touch.hover, touch.config)
    except Exception as exc:
        reason = _motion_failure(exc)
        if reason is None:
            raise
        q_seated = None
    return reason, q_seated


def probe(
    robot: ProbeRobot,
    design: Design,
    *,
    on_progress: ProgressCallback | None = None,
    contact_force_n: float = 5.0,
    spike_force_n: float = 60.0,
    overtravel_mm: float = DESCENT_OVERTRAVEL_MM,
    max_replacements: int | None = None,
) -> ProbeRun:
    """Take the design's measurements. `on_progress(i, n, status)` is called before each touch
    and once at the end with i == n (n grows by one with each replacement).

    The descent aims `overtravel_mm` beyond the apex down the mark's axis, guarded by |force| >
    `contact_force_n`; a force above `spike_force_n` in the samples skips the point. A touch that
    fails for a reason of its pose (a motion error, a peg that does not seat) is replaced by the
    design's spare touch of best D-optimal gain given the touches kept (`replacements`), queued
    at the end; at most `max_replacements` (default: a fifth of the plan) are taken. Each failed
    touch is reported in `skipped`, with the replacement it got.
    """
    n = len(design.q)
    budget = n // 5 if max_replacements is None else int(max_replacements)
    report = on_progress or (lambda i, n, status: None)
    guard = [("force_norm", ">", contact_force_n)]
    qs, tips, marks, planned = [], [], [], []
    skipped: list[Skipped] = []
    queue = list(range(n))
    kept = list(range(n))  # measured, or still to come
    failed: list[int] = []
    done = 0
    while done < len(queue):
        i = queue[done]
        t = design.touch(i)
        report(done, len(queue), f"mark {t.mark[0]},{t.mark[1]} ({t.config})")
        done += 1
        reason, q_seated = _touch(robot, t, guard, spike_force_n, overtravel_mm)
        if reason is None:
            qs.append(q_seated)
            tips.append(t.seat[:3, 3])
            marks.append(t.mark)
            planned.append(i)
            continue
        kept.remove(i)
        failed.append(i)
        new = -1
        if budget > len(queue) - n and not reason.startswith(_NOT_THE_POSE):
            ranked = replacements(design, kept, failed)
            if len(ranked):
                new = int(ranked[0])
                queue.append(new)
                kept.append(new)
        skipped.append(Skipped(i, t.mark, reason, config=t.config, replacement=new))
    report(len(queue), len(queue), f"{len(qs)} measured, {len(skipped)} skipped")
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
