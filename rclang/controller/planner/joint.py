"""Joint-interpolated motions to joint values, and dwells."""

from __future__ import annotations

import math

import numpy as np

from ...kinematics import Config, RobotModel, fk
from ..protocol import SERVO_DT_S, Trajectory
from .checks import _check_joint_limits
from .results import PlannedMotion
from .sampling import (
    MAX_SEGMENT_S,
    _as_joints,
    _finish,
    _joint_profile,
    _sample_times,
    servo_periods,
)
from .state import DEFAULT_LIMITS, MotionLimits, MotionState


def plan_joint(
    model: RobotModel,
    start: MotionState,
    q_goal,
    *,
    limits: MotionLimits = DEFAULT_LIMITS,
    label: str = "movej",
) -> PlannedMotion:
    """A joint-interpolated motion to joint values q_goal (n,): all joints start and end together
    on one smooth profile, each within its speed and acceleration limits; ends exactly at q_goal.

    Raises JointLimit (located at the goal) when q_goal is outside the model's limits.
    """
    limits = limits.for_model(model)
    q_goal = _as_joints(model, q_goal, "joint goal")
    _check_joint_limits(model, q_goal[None], None, None, q_goal)
    profile, t_local = _sample_times(_joint_profile(q_goal - start.q, limits))
    u, _, _ = profile.evaluate(t_local)
    q = start.q + u[:, None] * (q_goal - start.q)
    q[-1] = q_goal
    done = _finish(model, start, q, u, profile.accel_time_s, limits, label, q_goal)
    configs = Config.of(model, np.stack([q_goal, start.q]))  # one pass for both ends
    config, start_config = (None, None) if configs is None else configs
    return PlannedMotion(
        trajectory=done.trajectory,
        kind="joint",
        ik="none",
        start=start,
        end_state=MotionState.at_rest(q_goal, done.trajectory.end_t),
        end_q=q_goal,
        end_pose=fk(model, q_goal),
        config=config,
        config_changed=config != start_config,
        warnings=done.warnings,
        ramp_in_s=done.ramp_in_s,
        ramp_out_s=done.ramp_out_s,
    )


def dwell(
    model: RobotModel, start: MotionState, duration_s: float, *, label: str = "stop"
) -> PlannedMotion:
    """A stationary segment (`stop 300 ms`): the arm holds start.q for duration_s (rounded up to
    whole servo periods, at least one). The start must be at rest: a dwell is an exact stop."""
    if not (duration_s >= 0.0 and math.isfinite(duration_s)):
        raise ValueError(f"a dwell needs a finite duration >= 0 s, got {duration_s}")
    if start.moving:
        raise ValueError("a dwell starts from rest: plan it after a segment that stops")
    K = servo_periods(
        duration_s, "the dwell", f"wait in steps of at most {MAX_SEGMENT_S:g} s (a loop of them)"
    )
    t = start.t_s + np.arange(1, K + 1) * SERVO_DT_S
    return PlannedMotion(
        trajectory=Trajectory(t, np.repeat(start.q[None], K, axis=0), label),
        kind="dwell",
        ik="none",
        start=start,
        end_state=MotionState.at_rest(start.q, t[-1]),
        end_q=start.q,
        end_pose=fk(model, start.q),
        config=Config.of(model, start.q),
        config_changed=False,
    )
