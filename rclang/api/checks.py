"""The checker's motion hook: every goal known before running, checked as the planner would.

A goal whose previous motion is known is planned from where that motion ends, and the program's
first motion from where the arm is when the program starts, with the planner itself (so `rclang
check` uses its numbers: IK at every servo sample of a straight line, joint limits, singularity
thresholds, the configuration a line must keep, the precise IK for `pmove`); the planned tool
point is tested against the cell's obstacles at every sample (an unguarded path into the plate is
a protective stop). A goal with an unknown start is checked alone, and its findings then speak of
the goal. A goal
that its configuration cannot reach (a joint beyond its limit, a refused singularity) names the
configuration, with a hint naming one that reaches it when there is one. The lang checker decides
which findings are errors (certain to be reached, not caught) and which are warnings.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from ..controller import MotionError, Singular, Unreachable
from ..controller import planner as pl
from ..kinematics import (
    CalibrationSource,
    CalibrationSourceError,
    Config,
    fk,
    ik_nominal,
    ik_solutions,
)
from ..lang.host import Finding, GoalCheck, motion_named
from .advice import advised_text, reach_note
from .calibrations import (
    CELL_CALIBRATION,
    HowToCalibrate,
    calibrated_with_tool,
    not_calibrated_hint,
    unusable_store_hint,
)
from .repeats import figure_of

__all__ = ["MotionChecker"]

#: A goal this deep in the plate (mm, nominal model) is a certain protective stop if unguarded.
_COLLISION_DEPTH_MM = 0.5


class MotionChecker:
    """`MotionCheck` for a host: `model` the nominal robot, `store` the calibration source and
    `identity` the robot `pmove` would ask it about, `contact_depth(points (N, 3)) -> (N,)` mm the
    cell's obstacles (None: none known), `limits` the planner's, `start_joints` (n,) rad where
    the arm is when the program starts (None: unknown, its first motion is checked alone),
    `calibrating` how a program gets a calibration on the host (for `pmove`'s finding without
    one)."""

    def __init__(
        self,
        model,
        *,
        store: CalibrationSource,
        identity: str,
        contact_depth=None,
        limits: pl.MotionLimits = pl.DEFAULT_LIMITS,
        start_joints=None,
        calibrating: HowToCalibrate = CELL_CALIBRATION,
    ) -> None:
        self.model = model
        self.store = store
        self.identity = identity
        self.contact_depth = contact_depth
        self.limits = limits
        self.calibrating = calibrating
        self.start_joints = None if start_joints is None else np.asarray(start_joints, float)
        self._ends: dict[int, tuple[GoalCheck, np.ndarray]] = {}
        self._flange = model.with_base_tool(tool=np.eye(4))

    @property
    def calibrate_report(self) -> dict:
        """The fields a `calibrate` statement's report holds, for the checker."""
        return _calibrate_report_shape()

    def calibrate_points_problem(self, points: int) -> str | None:
        """Why a `calibrate` of `points` points is refused before the arm moves, in the words of
        the calibration's refusal (None: its points are enough)."""
        from .calibrate import foreseen_refusal

        return foreseen_refusal(self.model, points) or None

    def __call__(self, g: GoalCheck) -> list[Finding]:
        findings: list[Finding] = []
        calibrated = None
        if g.verb == "pmove":
            calibrated, finding = self._calibration(g)
            if finding is not None:
                findings.append(finding)
        q_prev = self._start(g)
        try:
            plan, warnings = self._plan(g, q_prev, calibrated)
        except MotionError as e:
            message = e.message if q_prev is not None else _alone(e.message)
            previous = g.previous if q_prev is not None else None
            message, hint = advised_text(
                self.model, e, message, g.settings, g.span, q_prev, previous, g.t6, g.settings.tool
            )
            note = reach_note(self.model, e, g.t6, g.settings.tool)
            notes = () if note is None else (note,)
            findings.append(Finding("error", _sentence(g, message), e.kind, hint, notes))
            return findings
        q_end = plan.end_q
        self._ends[id(g)] = (g, q_end)
        for w in warnings:
            message = w.message if q_prev is not None else _alone(w.message)
            findings.append(
                Finding("warning", _sentence(g, message), "Singular", figure=figure_of(w))
            )
        # A movej's joints are the configuration it asks for, which no `config` changes.
        if q_prev is not None and g.verb != "movej":
            before, after = Config.of(self.model, q_prev), Config.of(self.model, q_end)
            change = _unasked_change(g.settings, before, after)
            if change is not None:
                findings.append(change)
        if not g.guarded and self.contact_depth is not None:
            collision = self._collision(g, plan, along=q_prev is not None)
            if collision is not None:
                findings.append(collision)
        return findings

    def _start(self, g: GoalCheck) -> np.ndarray | None:
        """Where the motion starts: the end of the known motion before it, the arm's joints for
        the program's first motion, else unknown (None), as after a guarded motion, which ends
        wherever its guard stops it."""
        if g.previous is None:
            return self.start_joints if g.first else None
        if g.previous.guarded:
            return None
        previous = self._ends.get(id(g.previous))
        return None if previous is None or previous[0] is not g.previous else previous[1]

    def _collision(self, g: GoalCheck, plan, *, along: bool) -> Finding | None:
        """An unguarded motion that takes a tool point into the plate (by the nominal model): at
        its goal, or `along` its planned path (its start known), a protective stop. The mounted
        tool is always the probe peg (the model's tool), whatever tool point the program declares:
        the peg's tip is tested, and the declared tool point too when it is another."""
        points = _tool_points(self.model.tool, g.settings.tool)
        goal = g.t6 if g.t6 is not None else fk(self._flange, plan.end_q)
        depths = self._depths(goal[None], points)[0]
        if depths.max() > _COLLISION_DEPTH_MM:
            k = int(np.argmax(depths))
            return Finding(
                "error",
                f"the goal puts {points[k][0]} {depths[k]:.1f} mm into the plate: a protective "
                "stop",
                "Collision",
                "guard the motion (`until force z < -5 N`) to touch the plate",
            )
        if not along or len(plan.trajectory) == 0:
            return None
        path = plan.trajectory
        depths = self._depths(fk(self._flange, path.q), points)
        inside = (depths > _COLLISION_DEPTH_MM).any(axis=1)
        if not inside.any():
            return None
        k = int(np.argmax(inside))
        who = points[int(np.argmax(depths[k]))][0]
        way = "its straight line" if plan.kind == "cartesian" else "the joint motion's tool path"
        return Finding(
            "error",
            f"the path runs {who} into the plate {path.t_s[k] - plan.start.t_s:.2f} s into the "
            f"motion (up to {float(depths.max()):.1f} mm deep): a protective stop",
            "Collision",
            f"{way} crosses the plate: go by a point clear of it first",
        )

    def _depths(self, flanges: np.ndarray, points) -> np.ndarray:
        """Depth (N, P) mm in the plate of each named tool point at each flange pose (N, 4, 4)."""
        tips = np.stack([flanges[:, :3, :] @ tool[:, 3] for _, tool in points], axis=1)
        return self.contact_depth(tips.reshape(-1, 3)).reshape(len(flanges), len(points))

    def _calibration(self, g: GoalCheck):
        try:
            cal = self.store.current(self.identity)
        except CalibrationSourceError as e:
            return None, Finding("error", f"the calibration store cannot be used: {e}",
                                 "NotCalibrated",
                                 unusable_store_hint(self.store, self.identity))  # fmt: skip
        if cal is None:
            return None, Finding(
                "error",
                f"`pmove` needs a calibration of robot `{self.identity}`, and the store has none",
                "NotCalibrated",
                not_calibrated_hint(self.store, self.identity, self.calibrating),
            )
        if cal.robot != self.identity:
            return None, Finding(
                "error",
                f"the store's calibration is for robot `{cal.robot}`, not `{self.identity}`",
                "NotCalibrated",
                "use this robot's store (--store DIR) or calibrate this robot",
            )
        return calibrated_with_tool(cal, g.settings.tool), None

    def _plan(self, g: GoalCheck, q_prev, calibrated):
        """The planned motion and the planner's warnings, planned from q_prev (or alone)."""
        s = g.settings
        config = None if s.config == ("auto",) else s.config_text
        if g.verb == "movej":
            start = pl.MotionState.at_rest(g.joints_rad if q_prev is None else q_prev)
            plan = pl.plan_joint(self.model, start, g.joints_rad, limits=self.limits)
            return plan, ()
        tool = s.tool
        model = self.model.with_base_tool(tool=tool)
        target = g.t6 @ tool
        start = pl.MotionState.at_rest(
            _some_solution(model, target, config, s.mode != "cartesian")
            if q_prev is None
            else q_prev
        )
        how = pl.plan_line if s.mode == "cartesian" else pl.plan_to_pose
        plan = how(model, start, target, config=config, calibrated=calibrated, limits=self.limits)
        near = tuple(w for w in plan.warnings if w.kind == "near_singular")
        if s.mode != "cartesian":
            near = _goal_singularity(model, plan.end_q)
        return plan, near


def _unasked_change(settings, before: Config, after: Config) -> Finding | None:
    """The warning for a motion that takes the arm from configuration `before` to `after`
    where a bit changes that the program did not ask for (`settings.config_asked`): one it
    asked is intended. The hint names the bits nobody asked and the `config` that keeps them."""
    axes = [a for a in ("shoulder", "elbow", "wrist") if getattr(before, a) != getattr(after, a)]
    unasked = [a for a in axes if getattr(after, a) not in settings.config_asked]
    if not unasked:
        return None
    changes = " and ".join(
        f"the {a} from {getattr(before, a)} to {getattr(after, a)}" for a in unasked
    )
    if settings.config == ("auto",):
        # `config flip` alone would ask the default on the other axes: name the arm's whole one.
        keep, it = ", ".join(str(before).split(",")), "its configuration"
        cause = f"under `config auto` the motion changes {changes}"
    else:
        keep = ", ".join(getattr(before, a) for a in unasked)
        it = "it" if len(unasked) == 1 else "them"
        defaults = " or ".join(getattr(after, a) for a in unasked)
        which = " and ".join(unasked)
        cause = (
            f"no `config` asked for {defaults} (the default configuration's {which}), and the "
            f"motion changes {changes}"
        )
    return Finding(
        "warning",
        f"the arm changes configuration from {before} to {after}",
        "ConfigUnavailable",
        f"{cause}, which swings the arm through a singularity: write `config {keep}` to keep {it}",
    )


def _tool_points(peg: np.ndarray, tool: np.ndarray) -> tuple[tuple[str, np.ndarray], ...]:
    """The tool points a motion can put into the plate, named: the mounted peg's tip, and the
    declared tool point when it is another."""
    peg = np.asarray(peg, float)
    if np.allclose(tool, peg, atol=1e-9):
        return (("the peg", peg),)
    return (("the peg", peg), ("the tool point", np.asarray(tool, float)))


def _some_solution(model, target, config, joint: bool) -> np.ndarray:
    """A start for checking a goal alone: its nominal solution in the asked configuration (any
    that reaches, for `auto`; one beyond a joint limit, so the plan reports the joint). The IK's
    failure, typed as the planner types it, when there is none: for a `joint` motion, at the
    goal, as the run says it; a line's first sample that fails is not known without its start."""
    candidates = (
        [ik_nominal(model, target, config=config)] if config else ik_solutions(model, target)
    )
    for wanted in ("ok", "joint_limit"):
        for r in candidates:
            if str(r.reason) == wanted:
                return np.asarray(r.q)
    reasons = {str(r.reason) for r in candidates}
    where = " at the goal" if joint else ""
    if reasons & {"too_far", "too_close"}:
        reason = "too_far" if "too_far" in reasons else "too_close"
        which = "too far" if reason == "too_far" else "too close to the shoulder"
        raise Unreachable(f"out of reach ({which}){where}", reason=reason, fraction=1.0)
    which = sorted(r.removesuffix("_singular") for r in reasons)[0]
    raise Singular(f"at the {which} singularity{where}")


def _goal_singularity(model, q: np.ndarray) -> tuple:
    """Warnings for a joint motion's goal near a singularity (a joint motion is not refused),
    worded for the goal (its only sample)."""
    try:
        found = pl.singularity_check(model, q[None])
    except Singular as e:
        return (pl.PlanWarning("near_singular", _alone(e.message), which=e.which),)
    return tuple(replace(w, message=_alone(w.message)) for w in found)


def _alone(message: str) -> str:
    """A planner message about a goal checked alone (or a joint motion's goal checked by itself),
    whose only sample is the goal."""
    if "the motion passes" in message:
        return message.replace("the motion passes", "the goal is").rsplit(" at ", 1)[0]
    return message.replace("at the start", "at the goal").replace("at sample 0", "at the goal")


def _sentence(g: GoalCheck, message: str) -> str:
    return f"{g.named or motion_named(g.verb, None)}: {message}"


@functools.cache
def _calibrate_report_shape() -> dict:
    from ..lang.runtime import record_shape
    from .calibrate import CalibrationReport

    return record_shape(CalibrationReport)
