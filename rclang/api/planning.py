"""The queue's planning: each request planned and checked whole into a queue entry, and the rest
of the queue planned again when something changes it.

The queue is kept consistent at all times: each queued plan starts where the one before it ends,
blended over the transition time when asked (Paul's blend, in the planner), except where a blend
would change samples already run. A dwell holds the pose the motion before it commands, and a
`depart` leaving a motion whose pose was defined through the calibrated model (a `pmove`, or a
dwell or `depart` after one) is planned through it too, with the calibration current then and
the precision of the motion it leaves. Re-planning (after a `var` term a goal reads changed, or
a guarded motion stopped early) goes through the same steps from the new start, blending into no
motion that has begun; a remainder that fails its checks is an error, and the host stops the arm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..controller import Execution, MotionError
from ..controller import planner as pl
from ..kinematics import CalibratedModel
from ..lang.errors import NotCalibrated
from ..lang.host import MotionHandle, MotionRequest, MotionResult, motion_named
from ..lang.source import Diagnostic, Span
from .advice import advised
from .calibrations import calibrated_with_tool, is_probe_tool
from .repeats import figure_of

__all__ = ["EPS_S", "Entry", "Held", "QueuePlanner", "about", "what"]

#: Times on the controller's clock this close (s) are the same time.
EPS_S = 1e-9


@dataclass(eq=False)
class Entry:
    """One queued motion: its request, its current plan and, once it has ended, its outcome."""

    handle: MotionHandle
    request: MotionRequest
    plan: pl.PlannedMotion
    tool: np.ndarray  # flange to the tool point the motion commands
    report_model: object  # the RobotModel that gives the commanded tool pose (nominal/calibrated)
    calibration: CalibratedModel | None = None
    # Set when the motion's poses are defined through the calibrated model (a `pmove`, a `depart`
    # from one, a dwell holding one): the precision a `depart` leaving it is planned with.
    precision: pl.Precision | None = None
    t_begin: float | None = None
    config_before: str = ""
    last: Execution | None = None
    result: MotionResult | None = None
    error: MotionError | None = None


@dataclass(frozen=True)
class Held:
    """What the arm holds while it stands still, from the motion it ran last: `report`, the
    RobotModel that gives its commanded pose (a `pmove`'s calibrated one), and `precision`, the
    precision that pose was defined with (None: nominal)."""

    report: object
    precision: pl.Precision | None = None


class QueuePlanner:
    """Plans requests into queue entries with `model` (nominal) and the planner's `limits`;
    `warn(diagnostic)` receives the planner's warnings (located, with the figure they report) and
    a calibration made with another tool, `calibration(span)` gives the calibration a `pmove`
    uses (or raises `NotCalibrated`)."""

    def __init__(
        self,
        model,
        limits: pl.MotionLimits,
        warn: Callable[[Diagnostic], None],
        calibration: Callable[[Span | None], CalibratedModel],
    ) -> None:
        self.model = model
        self.limits = limits
        self.warn = warn
        self.calibration = calibration

    def plan(
        self,
        request: MotionRequest,
        handle: MotionHandle,
        start: pl.MotionState,
        previous: Entry | None,
        held: Held,
        ran_until_s: float,
    ) -> Entry:
        """The entry for `request` queued after `previous` (None: the arm at rest, holding
        `held`), planned from `start` and blended into `previous` as asked; `ran_until_s`: the
        last sample run. A failure is a located MotionError."""
        entry = self._plan(request, handle, start, previous, held)
        if previous is not None:
            self._blend(previous, entry, ran_until_s)
        return entry

    def replan(
        self, queue: list[Entry], k: int, start: pl.MotionState, held: Held, ran_until_s: float
    ) -> None:
        """Plan queue entries k, k+1, ... again, the first from `start`, blending as asked (not
        into a motion that has begun)."""
        previous = queue[k - 1] if k > 0 else None
        for e in queue[k:]:
            fresh = self._plan(e.request, e.handle, start, previous, held)
            e.plan, e.tool, e.report_model = fresh.plan, fresh.tool, fresh.report_model
            e.calibration, e.precision = fresh.calibration, fresh.precision
            if previous is not None and previous.t_begin is None:
                self._blend(previous, e, ran_until_s)
            previous = e
            start = e.plan.end_state

    def _plan(self, request: MotionRequest, handle: MotionHandle, start, previous, held) -> Entry:
        """Plan one request from `start`, leaving the queued motion `previous` (None: the arm at
        rest): the entry, or a located MotionError."""
        try:
            return self._plan_checked(request, handle, start, _left(previous, held))
        except MotionError as e:
            before = None if previous is None else previous.request
            raise about(advised(self.model, e, request, start, before), request) from None
        except ValueError as e:  # a plan the planner cannot make from this state
            raise MotionError(f"{what(request)}: {e}", request=request) from None

    def _plan_checked(self, request: MotionRequest, handle, start, left: Held) -> Entry:
        cal = calibrated = precision = None
        tool = request.settings.tool if request.goal is None else request.goal.tool
        if request.verb == "pmove":
            cal = self.calibration(request.span)
            calibrated = calibrated_with_tool(cal, tool)
            precision = pl.DEFAULT_PRECISION
            if request.tol_mm is not None:
                precision = replace(precision, tol_mm=request.tol_mm)
            if not is_probe_tool(tool, cal):
                self.warn(
                    Diagnostic(
                        "warning",
                        "the calibration was made with another tool: only the probe tool's tip "
                        f"position was calibrated, `{request.goal.tool_name}` moves on the "
                        "calibrated arm with its nominal geometry",
                        request.span,
                        code="NotCalibrated",
                    )
                )
        elif request.verb == "depart" and left.precision is not None:
            # The pose it leaves was defined through the calibrated model: so is the line back.
            cal = self._calibration_for_depart(request)
            calibrated, precision = calibrated_with_tool(cal, tool), left.precision
        plan = _plan_segment(
            self.model,
            request,
            start,
            calibrated,
            precision or pl.DEFAULT_PRECISION,
            self.limits,
            f"{request.verb}#{handle.id}",
        )
        for w in plan.warnings:
            self.warn(_warning(request, w))
        report = self.model.with_base_tool(tool=tool) if cal is None else calibrated
        if request.verb == "stop":
            # A dwell reports the pose the motion before it commands (a `pmove`'s through the
            # calibrated model), not the nominal model's view of the same joints, and a `depart`
            # after it leaves that motion's pose.
            report, precision = left.report, left.precision
        return Entry(handle, request, plan, np.asarray(tool), report, cal, precision=precision)

    def _calibration_for_depart(self, request: MotionRequest) -> CalibratedModel:
        """The calibration a `depart` leaving a precise motion uses, pmove's; when there is none
        any more, `NotCalibrated`: a nominal line would back off askew of the tool's true z."""
        try:
            return self.calibration(request.span)
        except NotCalibrated as e:
            s = request.settings
            raise NotCalibrated(
                f"this `depart` follows a `pmove`, so it backs off along the tool's z through "
                f"the calibrated model, which is no longer available: {e.message}",
                request.span,
                hint=f"{e.hint}; or, once the arm stands still, back off by the nominal model: "
                f"`move T6 * {s.tool_name} * trsl(0, 0, -{request.distance_mm:g} mm) mode "
                "cartesian`",
            ) from None

    def _blend(self, previous: Entry, entry: Entry, ran_until_s: float) -> None:
        """Paul's blend of the new segment into the one queued before it, where it can apply."""
        transition = entry.request.settings.transition_s
        if (
            transition <= 0.0
            or "stop" in (previous.request.verb, entry.request.verb)
            or previous.request.guard
            or entry.request.guard
        ):
            return
        first, second = pl.blend(
            previous.plan, entry.plan, transition, model=self.model, limits=self.limits
        )
        ran = previous.plan.trajectory.t_s <= ran_until_s + EPS_S
        if previous.t_begin is not None and not np.array_equal(
            first.trajectory.q[: int(ran.sum())], previous.plan.trajectory.q[ran]
        ):
            return  # the blend would change samples already run: keep the exact stop
        for w in second.warnings[len(entry.plan.warnings) :]:
            self.warn(_warning(entry.request, w))
        previous.plan, entry.plan = first, second


def _warning(request: MotionRequest, w: pl.PlanWarning) -> Diagnostic:
    """The planner's warning about `request`'s motion, at its statement; a near-singular one is of
    the class its refusal would be, as the check says it."""
    code = "Singular" if w.kind == "near_singular" else ""
    return Diagnostic(
        "warning", f"{what(request)}: {w.message}", request.span, code=code, figure=figure_of(w)
    )


def _left(previous: Entry | None, held: Held) -> Held:
    """What a new motion leaves: the pose the one queued before it commands, else the one the
    arm holds from the last one run."""
    return held if previous is None else Held(previous.report_model, previous.precision)


def _limits(limits: pl.MotionLimits, request: MotionRequest) -> pl.MotionLimits:
    """The language's `speed`: a joint cap for joint motions, the line speeds for lines."""
    s = request.settings
    if request.verb == "movej" or (s.mode == "joint" and request.verb != "depart"):
        return limits.with_speed(joint_rad_s=s.speed_rad_s)
    return limits.with_speed(linear_mm_s=s.speed_mm_s, angular_rad_s=s.speed_rad_s)


def _plan_segment(model, request: MotionRequest, start, calibrated, precision, limits, label):
    """The planner's checked segment for one request from `start` (`calibrated`: the robot a
    precise motion solves with, to `precision`)."""
    verb, s = request.verb, request.settings
    limits = _limits(limits, request)
    if verb == "stop":
        return pl.dwell(model, start, request.dwell_s, label=label)
    if verb == "movej":
        return pl.plan_joint(model, start, request.joints_rad, limits=limits, label=label)
    if verb == "depart":
        return pl.depart(
            model.with_base_tool(tool=s.tool),
            start,
            request.distance_mm,
            calibrated=calibrated,
            limits=limits,
            precision=precision,
            label=label,
        )
    goal = request.goal
    tool = goal.tool
    target = (lambda t: goal.at(t) @ tool) if goal.moving else goal.t6(start.t_s) @ tool
    how = pl.plan_line if s.mode == "cartesian" else pl.plan_to_pose
    return how(
        model.with_base_tool(tool=tool),
        start,
        target,
        config=None if s.config == ("auto",) else s.config_text,
        calibrated=calibrated,
        limits=limits,
        precision=precision,
        label=label,
    )


def what(request: MotionRequest) -> str:
    """The motion as a message names it: its verb and goal."""
    goal_text = None if request.goal is None else request.goal.text
    return motion_named(request.verb, goal_text, request.text)


def about(e: MotionError, request: MotionRequest) -> MotionError:
    """The same error, its message naming the motion and its details the request."""
    if e.details.get("request") is request:
        return e
    message = e.message if e.message.startswith("`") else f"{what(request)}: {e.message}"
    return type(e)(message, **dict(e.details, request=request))
