"""Motions to pose goals: Cartesian straight lines (`move`, `pmove`, `depart`) and joint motions."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...kinematics import Config, RobotModel, fk
from ...kinematics.transforms import angle_between_rad, slerp_rotation, trans, validate_pose
from ..errors import ConfigUnavailable, Unreachable
from ..profile import Profile, smooth_profile
from .checks import _check_joint_limits
from .joint import plan_joint
from .moving import _goal_function, _joint_outrun, _line_outrun, _settled_profile
from .results import PlannedMotion
from .sampling import _joint_profile
from .solving import (
    DEFAULT_PRECISION,
    Precision,
    _checked_pass,
    _coerce_config,
    _finished,
    _ik_error,
    _precise_stats,
    _solve,
    _Solved,
    _unwrapped,
)
from .state import DEFAULT_LIMITS, MotionLimits, MotionState


def _line_profile(T0: np.ndarray, G: np.ndarray, limits: MotionLimits) -> Profile:
    """The normalised profile s(t) in [0, 1] of the line from T0 to G: the slower of the linear
    and the angular limits governs."""
    with np.errstate(over="ignore"):
        length_mm = float(np.linalg.norm(G[:3, 3] - T0[:3, 3]))
    if not np.isfinite(length_mm):
        # The length's square overflows (a goal some 1e154 mm away): far out of any arm's reach.
        raise Unreachable(
            "out of reach (too far) at the goal",
            reason="too_far",
            index=-1,
            t_s=float("nan"),
            fraction=1.0,
            goal=np.array(G),
        )
    angle_rad = float(angle_between_rad(T0, G))
    speed, accel = [], []
    if length_mm > 0.0:
        speed.append(limits.linear_speed_mm_s / length_mm)
        accel.append(limits.linear_accel_mm_s2 / length_mm)
    if angle_rad > 0.0:
        speed.append(limits.angular_speed_rad_s / angle_rad)
        accel.append(limits.angular_accel_rad_s2 / angle_rad)
    if not speed:
        return smooth_profile(0.0, 1.0, 1.0)
    return smooth_profile(1.0, min(speed), min(accel))


def plan_line(
    model: RobotModel,
    start: MotionState,
    goal,
    *,
    config=None,
    calibrated: RobotModel | None = None,
    limits: MotionLimits = DEFAULT_LIMITS,
    precision: Precision = DEFAULT_PRECISION,
    label: str = "move",
) -> PlannedMotion:
    """A Cartesian straight line of the tool point from where the arm is to `goal`.

    `goal`: a world pose (4, 4), or a function of absolute sample times (M,) -> (M, 4, 4) (a
    moving goal, e.g. a conveyor: the line's end tracks it and the segment ends moving with it).
    The position runs linearly and the orientation by slerp, on one smooth profile in path length
    whose speed is the slower of `limits.linear_speed_mm_s` and `limits.angular_speed_rad_s`;
    inverse kinematics at every sample in one batch: nominal, or with `calibrated` (the calibrated
    `RobotModel`, e.g. `CalibratedModel.model`) precise, `model` giving the closed form. The line
    keeps the arm's configuration: `config` (a Config, its string form, or None / "auto" for the
    present one) must be the one the arm is in. If a joint would exceed its speed or acceleration
    limit the whole line is slowed (`slowed` warning).

    A moving goal as fast as the line (90% of its linear or angular speed) is refused before
    sampling: Unreachable, `reason` too_fast, with `goal_speed_mm_s` and `line_speed_mm_s` (or
    `_rad_s` for turning).

    Raises, located at the first failing sample: Unreachable (`reason` too_far or too_close),
    JointLimit, Singular (CELL.md's thresholds; near-singular samples only warn),
    ConfigUnavailable (another configuration asked, or a branch change on the way), NotConverged
    (precise, with `residual_mm`).
    """
    limits = limits.for_model(model)
    ik_model = calibrated if calibrated is not None else model
    goal_at, moving = _goal_function(goal)
    T0 = fk(ik_model, start.q)
    present = Config.of(model, start.q)
    wanted = _coerce_config(config) or present
    if wanted != present:
        raise ConfigUnavailable(
            f"a straight line keeps the arm's configuration: the arm is {present}, not {wanted} "
            "(use a joint motion to change it)",
            index=-1,
            t_s=start.t_s,
            fraction=0.0,
            goal=np.array(goal_at(start.t_s)[0]),
            config=str(wanted),
            present=str(present),
        )
    p0, R0 = T0[:3, 3], T0[:3, :3]

    def solve_rows(t_abs, s, G):
        poses = np.empty((len(s) + 1, 4, 4))
        poses[0] = T0
        poses[1:, :3, :3] = slerp_rotation(R0, G, s)
        poses[1:, :3, 3] = p0 + s[:, None] * (G[:, :3, 3] - p0)
        poses[1:, 3] = (0.0, 0.0, 0.0, 1.0)
        sol = _solve(model, calibrated, poses, wanted, start.q, precision)
        return sol.q, sol, poses

    profile = _settled_profile(
        lambda G: _line_profile(T0, G, limits), goal_at, start.t_s, _line_outrun(limits)
    )
    p = _checked_pass(model, start, profile, goal_at, solve_rows, limits, singular=True)
    return _finished(
        model, calibrated, start, p, limits, label, "cartesian", moving_goal=moving, config=wanted
    )


def plan_to_pose(
    model: RobotModel,
    start: MotionState,
    goal,
    *,
    config=None,
    calibrated: RobotModel | None = None,
    limits: MotionLimits = DEFAULT_LIMITS,
    precision: Precision = DEFAULT_PRECISION,
    label: str = "move",
) -> PlannedMotion:
    """A joint-interpolated motion to a pose goal (the language's `move` in joint mode): inverse
    kinematics of the goal (nominal, or precise with `calibrated`) in `config` (None or "auto":
    the solution nearest the arm's joints), then the synchronised smooth joint motion of
    `plan_joint`. A moving goal (a function of time, as for `plan_line`) is solved at every sample
    and the joints interpolate toward its moving solution.

    Raises Unreachable, JointLimit, NotConverged, Singular (only where the inverse kinematics
    itself fails: a joint motion may pass near singularities), located at the goal or the sample.
    A moving goal that needs a joint at 90% of its speed limit or more is refused before sampling
    (Unreachable, `reason` too_fast, with `joint`, `goal_speed_rad_s` and `joint_speed_rad_s`).
    """
    limits = limits.for_model(model)
    goal_at, moving = _goal_function(goal)
    wanted = _coerce_config(config)

    def solve_goal(G):
        return _solve(model, calibrated, G, wanted, start.q, precision)

    if not moving:
        G = goal_at(start.t_s)
        sol = solve_goal(G)
        if str(sol.reason[0]) not in ("ok", "joint_limit"):
            raise _ik_error(sol, 0, index=-1, t_s=np.nan, fraction=1.0, goal=G[0], pose=G[0])
        q_goal = sol.q[0]  # already the solution nearest the arm's joints, placed in limits
        _check_joint_limits(model, q_goal[None], None, None, np.array(G[0]))
        # plan_joint's configurations are those of the same model and joints.
        plan = plan_joint(model, start, q_goal, limits=limits, label=label)
        return replace(
            plan,
            ik="nominal" if calibrated is None else "precise",
            end_pose=plan.end_pose if calibrated is None else fk(calibrated, q_goal),
            **_precise_stats(sol, calibrated),
        )

    def solve_rows(t_abs, s, G):
        sol_g = solve_goal(G)
        # The goal's solution must run continuously in time from its first sample.
        q_g = _unwrapped(model, sol_g.q, sol_g.q[0])
        q = np.vstack([start.q, start.q + s[:, None] * (q_g - start.q)])
        zero = np.zeros(1)
        sol = _Solved(
            q,
            np.concatenate([["ok"], sol_g.reason]),
            np.concatenate([zero.astype(int), sol_g.iterations]),
            np.concatenate([zero, sol_g.residual_mm]),
            np.concatenate([zero, sol_g.dq_from_nominal_rad]),
        )
        return q, sol, np.concatenate([fk(model, start.q)[None], G])

    def profile_to(G):
        q_g = solve_goal(G[None]).q[0]
        if not np.all(np.isfinite(q_g)):
            return _joint_profile(np.zeros_like(start.q), limits)
        return _joint_profile(q_g - start.q, limits)

    profile = _settled_profile(
        profile_to, goal_at, start.t_s, _joint_outrun(model, limits, solve_goal)
    )
    p = _checked_pass(model, start, profile, goal_at, solve_rows, limits, singular=False)
    return _finished(model, calibrated, start, p, limits, label, "joint", moving_goal=True)


def approach(goal, distance_mm: float):
    """The `approach` offset: `distance_mm` back from the goal along its tool z,
    goal · Trans(0, 0, -distance). A moving goal gives a moving offset goal."""
    offset = trans(0.0, 0.0, -float(distance_mm))
    if callable(goal):
        return lambda t_s: np.asarray(goal(t_s), dtype=float) @ offset
    return validate_pose(goal, name="goal") @ offset


def depart(
    model: RobotModel,
    start: MotionState,
    distance_mm: float,
    *,
    calibrated: RobotModel | None = None,
    limits: MotionLimits = DEFAULT_LIMITS,
    precision: Precision = DEFAULT_PRECISION,
    label: str = "depart",
) -> PlannedMotion:
    """`depart 50 mm`: a straight line back along the tool's present z by distance_mm."""
    T = fk(calibrated if calibrated is not None else model, start.q)
    return plan_line(
        model,
        start,
        approach(T, distance_mm),
        calibrated=calibrated,
        limits=limits,
        precision=precision,
        label=label,
    )
