"""Sampling at the servo rate: profiles stretched to whole servo periods, the quintic bridge from a
moving start, and the finishing of a segment planned from rest into absolute-time samples."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...kinematics import RobotModel
from ..errors import MotionError
from ..profile import Profile, quintic_bridge, smooth_profile
from ..protocol import SERVO_DT_S, Trajectory
from .checks import _LIMIT_TOL, _check_joint_limits, _worst_ratio
from .results import PlanWarning
from .state import MotionLimits, MotionState, _derivatives

#: The longest one segment may last (s). Samples are held in memory, 250 a second; a segment of
#: hours only comes from a speed set by mistake (`speed 1e-9 mm/s`) and is refused, not sampled.
MAX_SEGMENT_S = 3600.0


def servo_periods(
    duration_s: float, what: str = "the motion", hint: str = "raise the speed, or split the motion"
) -> int:
    """The number K >= 1 of whole servo periods that cover duration_s; a `MotionError` (with
    `hint`) beyond `MAX_SEGMENT_S`."""
    if not duration_s <= MAX_SEGMENT_S:
        raise MotionError(
            f"{what} would last {duration_s:.4g} s, longer than the {MAX_SEGMENT_S:g} s one "
            "segment may take",
            duration_s=duration_s,
            hint=hint,
        )
    return max(1, math.ceil(duration_s / SERVO_DT_S - 1e-9))


def _sample_times(profile: Profile) -> tuple[Profile, np.ndarray]:
    """The profile stretched to a whole number K >= 1 of servo periods, and the local sample
    times k·dt, k = 1 … K (the last exactly at the end)."""
    K = servo_periods(profile.duration_s)
    return profile.scaled_to(K * SERVO_DT_S), np.arange(1, K + 1) * SERVO_DT_S


def _bridge_into(
    state: MotionState, q: np.ndarray, limits: MotionLimits
) -> tuple[np.ndarray, tuple[PlanWarning, ...], float]:
    """Samples q (K, n) of a segment planned from rest at state.q, its first part replaced by a
    quintic bridge from the moving state: continuous in q, qd and qdd with it. Also returns the
    bridge's duration (s).

    The bridge ends on the segment's own state at sample w (or at its goal, at rest, beyond its
    end); w grows from the time to brake the state's velocity until the bridge keeps the limits.
    """
    series = np.vstack([state.q, q])
    qd, qdd = _derivatives(series)
    qd[0] = qdd[0] = 0.0
    K = len(q)
    brake_s = float(np.max(2.0 * np.abs(state.qd) / limits.joint_accel_rad_s2))
    w0 = max(5, math.ceil(brake_s / SERVO_DT_S))
    best = None
    for w in sorted({math.ceil(w0 * 1.1**k) for k in range(23)}):
        times = np.arange(1, w + 1) * SERVO_DT_S
        if w < K:
            target = (series[w], qd[w], qdd[w])
        else:
            zero = np.zeros_like(state.q)
            target = (q[-1], zero, zero)
        x, v, a = quintic_bridge(state.q, state.qd, state.qdd, *target, w * SERVO_DT_S, times)
        ratio = _worst_ratio(v, a, limits)
        if w < K:
            out = np.vstack([x[:-1], q[w - 1 :]])
        else:
            out = x
            out[-1] = q[-1]
        if best is None or ratio < best[0]:
            best = (ratio, out, w)
        if ratio <= 1.0 + _LIMIT_TOL:
            return out, (), w * SERVO_DT_S
    ratio, out, w = best
    warning = PlanWarning(
        "limit_exceeded",
        f"starting from the arm's motion, a joint briefly exceeds its speed or acceleration "
        f"limit by {100 * (ratio - 1):.0f}%",
        value=ratio,
    )
    return out, (warning,), w * SERVO_DT_S


def _as_joints(model: RobotModel, q, name: str) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (model.n_joints,):
        raise ValueError(f"{name} must have shape ({model.n_joints},), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{name} contains NaN or infinity")
    return q


@dataclass(frozen=True, eq=False)
class _Sampled:
    trajectory: Trajectory
    warnings: tuple[PlanWarning, ...]
    ramp_in_s: float
    ramp_out_s: float


def _finish(
    model: RobotModel,
    start: MotionState,
    q: np.ndarray,
    s: np.ndarray,
    ramp_s: float,
    limits: MotionLimits,
    label: str,
    goal,
    warnings: tuple[PlanWarning, ...] = (),
) -> _Sampled:
    """Samples q (K, n) at path fractions s of a segment planned from rest at start.q, made to
    start from the (possibly moving) start state, checked for joint limits, at absolute times."""
    ramp_in_s = ramp_s
    if start.moving:
        q, bridge_warnings, bridge_s = _bridge_into(start, q, limits)
        s = np.concatenate([s, np.ones(len(q) - len(s))])
        warnings += bridge_warnings
        ramp_in_s = max(ramp_s, bridge_s)
    t = start.t_s + np.arange(1, len(q) + 1) * SERVO_DT_S
    _check_joint_limits(model, q, t, s, goal)
    return _Sampled(Trajectory(t, q, label), warnings, ramp_in_s, ramp_s)


def _joint_profile(delta: np.ndarray, limits: MotionLimits) -> Profile:
    """The one normalised profile u(t) in [0, 1] all joints share (q = q0 + u·Δ), as fast as the
    slowest joint allows."""
    moving = np.abs(delta) > 0.0
    if not np.any(moving):
        return smooth_profile(0.0, 1.0, 1.0)
    speed = float(np.min(limits.joint_speed_rad_s[moving] / np.abs(delta[moving])))
    accel = float(np.min(limits.joint_accel_rad_s2[moving] / np.abs(delta[moving])))
    return smooth_profile(1.0, speed, accel)
