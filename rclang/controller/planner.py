"""The motion planner: goals in, checked joint trajectories out, for any controller.

Every plan is sampled at the servo rate (`SERVO_DT_S`) at absolute virtual times: a plan from the
state at time t0 has its samples at t0 + k·dt, k = 1 … K, the last one exactly at the goal. A plan is
checked whole before it is returned; a failed check raises a typed `MotionError` (controller.errors)
whose details locate the failure (`index`, `t_s`, `fraction` along the segment, `goal`), never a
half-planned trajectory.

Segments start from a `MotionState` (q, qdot, qddot at a time). From rest the segment follows its
smooth profile; from a moving state (re-planning the remainder of a running motion) the first part
of the segment is replaced by a quintic bridge in joint space, continuous in position, velocity and
acceleration with the state. Queued segments blend by Paul's scheme (`blend`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..kinematics import Config, RobotModel, fk, ik_nominal, ik_precise, singularity_margins
from ..kinematics.puma import PUMA560_JOINT_ACCEL_LIMITS_RAD_S2, PUMA560_JOINT_SPEED_LIMITS_RAD_S
from ..kinematics.transforms import angle_between_rad, slerp_rotation, trans, validate_pose
from .errors import ConfigUnavailable, JointLimit, NotConverged, Singular, Unreachable
from .profile import Profile, quintic_bridge, smooth_profile
from .protocol import SERVO_DT_S, Trajectory

__all__ = [
    "DEFAULT_LIMITS",
    "DEFAULT_PRECISION",
    "REFUSE_ELBOW_RAD",
    "REFUSE_SHOULDER_MM",
    "REFUSE_WRIST_SIN",
    "WARN_ELBOW_RAD",
    "WARN_SHOULDER_MM",
    "WARN_WRIST_SIN",
    "MotionLimits",
    "MotionState",
    "PlanWarning",
    "PlannedMotion",
    "Precision",
    "approach",
    "blend",
    "depart",
    "dwell",
    "plan_joint",
    "plan_line",
    "plan_to_pose",
    "singularity_check",
    "state_at",
]

#: Relative slack on the velocity and acceleration limits for sampled and bridged motion.
_LIMIT_TOL = 1e-3


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# ----- limits and states -------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MotionLimits:
    """Speed and acceleration limits: per joint (rad/s, rad/s², mm/s and mm/s² for a prismatic
    joint) and for the tool point along a Cartesian line (mm/s, rad/s and their accelerations).

    Defaults: the PUMA 560's joint limits (`rclang.kinematics.puma`); 250 mm/s and 90 °/s along a
    line, reached in 0.5 s (accelerations 1000 mm/s², 360 °/s² at the profile's peak).
    """

    joint_speed_rad_s: np.ndarray = field(default_factory=lambda: PUMA560_JOINT_SPEED_LIMITS_RAD_S)
    joint_accel_rad_s2: np.ndarray = field(
        default_factory=lambda: PUMA560_JOINT_ACCEL_LIMITS_RAD_S2
    )
    linear_speed_mm_s: float = 250.0
    angular_speed_rad_s: float = math.radians(90.0)
    linear_accel_mm_s2: float = 1000.0
    angular_accel_rad_s2: float = math.radians(360.0)

    def __post_init__(self) -> None:
        v, a = _frozen(self.joint_speed_rad_s), _frozen(self.joint_accel_rad_s2)
        if v.ndim != 1 or v.shape != a.shape:
            raise ValueError("joint speed and acceleration limits need the same shape (n,)")
        scalars = (
            self.linear_speed_mm_s,
            self.angular_speed_rad_s,
            self.linear_accel_mm_s2,
            self.angular_accel_rad_s2,
        )
        if not (np.all(v > 0) and np.all(a > 0) and all(x > 0 for x in scalars)):
            raise ValueError("speed and acceleration limits must be positive")
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
            raise ValueError("joint speed and acceleration limits must be finite")
        object.__setattr__(self, "joint_speed_rad_s", v)
        object.__setattr__(self, "joint_accel_rad_s2", a)

    def with_speed(
        self,
        *,
        joint_rad_s: float | None = None,
        linear_mm_s: float | None = None,
        angular_rad_s: float | None = None,
        scale: float = 1.0,
    ) -> MotionLimits:
        """The language's `speed`: `joint_rad_s` caps every joint's speed (a joint motion's `speed
        30 deg/s`); `linear_mm_s` and `angular_rad_s` set the line speeds (the joint limits still
        hold); `scale` in (0, 1] multiplies all speeds."""
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"speed scale must be in (0, 1], got {scale}")
        v = (
            self.joint_speed_rad_s
            if joint_rad_s is None
            else np.minimum(self.joint_speed_rad_s, joint_rad_s)
        )
        return replace(
            self,
            joint_speed_rad_s=v * scale,
            linear_speed_mm_s=(self.linear_speed_mm_s if linear_mm_s is None else linear_mm_s)
            * scale,
            angular_speed_rad_s=(
                self.angular_speed_rad_s if angular_rad_s is None else angular_rad_s
            )
            * scale,
        )

    def for_model(self, model: RobotModel) -> MotionLimits:
        """These limits, refusing a model with another number of joints."""
        if len(self.joint_speed_rad_s) != model.n_joints:
            raise ValueError(
                f"the motion limits are for {len(self.joint_speed_rad_s)} joints, "
                f"the model {model.name!r} has {model.n_joints}"
            )
        return self


DEFAULT_LIMITS = MotionLimits()


@dataclass(frozen=True, eq=False)
class MotionState:
    """The arm's joint state at a virtual time: `q` (n,), `qd` (n,) per s, `qdd` (n,) per s²."""

    t_s: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    def __post_init__(self) -> None:
        q, qd, qdd = _frozen(self.q), _frozen(self.qd), _frozen(self.qdd)
        if q.ndim != 1 or qd.shape != q.shape or qdd.shape != q.shape:
            raise ValueError(f"a motion state needs q, qd, qdd of one shape (n,), got {q.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
            raise ValueError("a motion state must be finite")
        object.__setattr__(self, "t_s", float(self.t_s))
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "qd", qd)
        object.__setattr__(self, "qdd", qdd)

    @classmethod
    def at_rest(cls, q, t_s: float = 0.0) -> MotionState:
        q = np.asarray(q, dtype=float)
        return cls(t_s, q, np.zeros_like(q), np.zeros_like(q))

    @property
    def moving(self) -> bool:
        return bool(np.any(self.qd != 0.0) or np.any(self.qdd != 0.0))


def _derivatives(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration (M, n) of samples q (M, n) at the servo period, second order."""
    if len(q) < 3:
        z = np.zeros_like(q)
        return z, z
    qd = np.gradient(q, SERVO_DT_S, axis=0, edge_order=2)
    return qd, np.gradient(qd, SERVO_DT_S, axis=0, edge_order=2)


def state_at(
    trajectory: Trajectory, t_s: float, *, start: MotionState | None = None
) -> MotionState:
    """The joint state (q, qd, qdd) of a trajectory at time t_s, from its samples.

    Derivatives are second-order finite differences of the samples (the `start` state the
    trajectory was planned from, if given, serves as the sample before the first). Between samples
    the state is interpolated linearly; t_s must lie within the trajectory's span (from `start`).
    """
    t, q = trajectory.t_s, trajectory.q
    if start is not None:
        t = np.concatenate([[start.t_s], t])
        q = np.vstack([start.q, q])
    if len(t) == 0:
        raise ValueError("an empty trajectory has no state")
    tol = 1e-9
    if not t[0] - tol <= t_s <= t[-1] + tol:
        raise ValueError(
            f"time {t_s:.6g} s lies outside the trajectory [{t[0]:.6g}, {t[-1]:.6g}] s"
        )
    qd, qdd = _derivatives(q)
    if start is not None:
        qd[0], qdd[0] = start.qd, start.qdd
    k = int(np.clip(np.searchsorted(t, t_s, side="right") - 1, 0, len(t) - 1))
    if k == len(t) - 1 or abs(t_s - t[k]) <= tol:
        return MotionState(t_s, q[k], qd[k], qdd[k])
    w = (t_s - t[k]) / (t[k + 1] - t[k])
    lerp = lambda x: (1.0 - w) * x[k] + w * x[k + 1]  # noqa: E731
    return MotionState(t_s, lerp(q), lerp(qd), lerp(qdd))


# ----- results -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlanWarning:
    """Something the planner accepted but the user should hear about.

    `kind`: `near_singular` (`which`: wrist, elbow or shoulder; `value` and `threshold` in the
    margin's unit: |sin q5|, rad, mm), `slowed` (a line slowed so no joint exceeds its limits;
    `value` is the slow-down factor), `transition_shortened` (`value`, `threshold`: the transition
    used and asked, s), `limit_exceeded` (a bridge could not keep every limit; `value` the worst
    ratio to the limit). `index`, `t_s`, `fraction` locate it where it has one place.
    """

    kind: str
    message: str
    which: str = ""
    index: int = -1
    t_s: float = float("nan")
    fraction: float = float("nan")
    value: float = float("nan")
    threshold: float = float("nan")


@dataclass(frozen=True, eq=False)
class PlannedMotion:
    """A checked segment, ready for any controller.

    `kind`: joint, cartesian or dwell; `ik`: none (joint targets), nominal or precise. `end_state`
    is the state at the trajectory's last sample, where the next queued segment starts (at rest
    unless the goal moves or the segment was blended into the next). `end_q` and
    `end_pose` are the segment's goal (joints; the tool pose by the model the IK used, the nominal
    one without IK); after `blend` the trajectory hands over to the next segment before reaching
    them. `config` is the arm configuration at the goal, `config_changed` whether it differs from
    the start's. For precise plans: `iterations_max`, `residual_mm_max` (the calibrated model's
    predicted position residual) and `dq_from_nominal_max_rad` over all samples; otherwise 0, NaN
    and NaN. `ramp_in_s` and `ramp_out_s`: how long the segment accelerates at its start and
    decelerates at its end (what a blend may replace).
    """

    trajectory: Trajectory
    kind: str
    ik: str
    start: MotionState
    end_state: MotionState
    end_q: np.ndarray
    end_pose: np.ndarray
    config: Config
    config_changed: bool
    warnings: tuple[PlanWarning, ...] = ()
    ramp_in_s: float = 0.0
    ramp_out_s: float = 0.0
    iterations_max: int = 0
    residual_mm_max: float = float("nan")
    dq_from_nominal_max_rad: float = float("nan")

    def __post_init__(self) -> None:
        object.__setattr__(self, "end_q", _frozen(self.end_q))
        object.__setattr__(self, "end_pose", _frozen(self.end_pose))

    @property
    def end_t(self) -> float:
        return self.trajectory.end_t

    @property
    def duration_s(self) -> float:
        return self.trajectory.end_t - self.start.t_s


# ----- sampling and checks shared by every kind of segment ---------------------------------------


def _sample_times(profile: Profile) -> tuple[Profile, np.ndarray]:
    """The profile stretched to a whole number K >= 1 of servo periods, and the local sample
    times k·dt, k = 1 … K (the last exactly at the end)."""
    K = max(1, math.ceil(profile.duration_s / SERVO_DT_S - 1e-9))
    return profile.scaled_to(K * SERVO_DT_S), np.arange(1, K + 1) * SERVO_DT_S


def _joint_limit_error(model: RobotModel, q: np.ndarray, t_s, fraction, goal) -> JointLimit | None:
    """The first sample of q (M, n) beyond a joint limit as a located JointLimit, or None.

    With t_s None, q is the goal alone (located as `index` -1, `fraction` 1).
    """
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    margin = np.minimum(q - lo, hi - q)
    bad = np.any(margin < 0.0, axis=1)
    if not np.any(bad):
        return None
    k = int(np.argmax(bad))
    j = int(np.argmin(margin[k]))
    # The joint's worst excursion along the whole segment is what the user must correct.
    worst = float(margin[:, j].min())
    side = "upper" if q[k, j] > hi[j] else "lower"
    revolute = bool(model.revolute[j])
    by = f"{math.degrees(-worst):.3g} deg" if revolute else f"{-worst:.3g} mm"
    if t_s is None:
        index, t, frac = -1, float("nan"), 1.0
    else:
        index, t, frac = k, float(t_s[k]), float(fraction[k])
    return JointLimit(
        f"joint {j + 1} would pass its {side} limit by {by} at {_where(frac, index)}",
        joint=j + 1,
        **{"margin_rad" if revolute else "margin_mm": worst},
        side=side,
        index=index,
        t_s=t,
        fraction=frac,
        goal=goal,
    )


def _check_joint_limits(model, q, t_s, fraction, goal) -> None:
    error = _joint_limit_error(model, q, t_s, fraction, goal)
    if error is not None:
        raise error


def _worst_ratio(v: np.ndarray, a: np.ndarray, limits: MotionLimits) -> float:
    """The largest ratio of |velocity| or |acceleration| to its joint limit."""
    rv = np.max(np.abs(v) / limits.joint_speed_rad_s, initial=0.0)
    ra = np.max(np.abs(a) / limits.joint_accel_rad_s2, initial=0.0)
    return float(max(rv, ra))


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


# ----- joint motions -----------------------------------------------------------------------------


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
    return PlannedMotion(
        trajectory=done.trajectory,
        kind="joint",
        ik="none",
        start=start,
        end_state=MotionState.at_rest(q_goal, done.trajectory.end_t),
        end_q=q_goal,
        end_pose=fk(model, q_goal),
        config=Config.of(model, q_goal),
        config_changed=Config.of(model, q_goal) != Config.of(model, start.q),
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
    K = max(1, math.ceil(duration_s / SERVO_DT_S - 1e-9))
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


# ----- blending ----------------------------------------------------------------------------------


def blend(
    first: PlannedMotion,
    second: PlannedMotion,
    transition_s: float,
    *,
    model: RobotModel,
    limits: MotionLimits = DEFAULT_LIMITS,
) -> tuple[PlannedMotion, PlannedMotion]:
    """Paul's blend of two queued segments (`second` planned from `first`'s end): the end of
    `first` and the start of `second` are replaced by one quintic in joint space that matches
    position, velocity and acceleration at both ends, so the arm passes near the via point without
    stopping.

    Each segment gives up at least transition/2, and at least its ramp (its decelerating end, the
    other's accelerating start: the parts where a rest-to-rest segment slows for the via), so the
    quintic joins the two segments' travelling motions as in Paul's constant-velocity scheme. The
    quintic lasts the transition if every joint then keeps its speed and acceleration limits, and
    longer, up to the time the replaced parts took, when not; the time saved moves `second`
    earlier (a moving goal is then tracked with that lead). `first` now ends at the middle of the
    blend, and `second` starts from there. Segments too short for the transition give up all they
    can (`transition_shortened` warning). Transition 0 is an exact stop: both come back unchanged.
    The quintic is checked for joint limits.
    """
    limits = limits.for_model(model)
    if not (transition_s >= 0.0 and math.isfinite(transition_s)):
        raise ValueError(f"a transition needs a finite duration >= 0 s, got {transition_s}")
    A, B = first.trajectory, second.trajectory
    if abs(second.start.t_s - A.end_t) > 1e-9 or np.max(np.abs(second.start.q - A.q[-1])) > 1e-9:
        raise ValueError("the second segment must be planned from where the first one ends")
    h = round(transition_s / 2.0 / SERVO_DT_S)
    K, L = len(A), len(B)
    if h == 0 or K < 2 or L < 2:
        return first, second
    cA = min(max(h, math.ceil(first.ramp_out_s / SERVO_DT_S - 1e-9)), K - 1)
    cB = min(max(h, math.ceil(second.ramp_in_s / SERVO_DT_S - 1e-9)), L - 1)
    warnings: tuple[PlanWarning, ...] = ()
    if min(cA, cB) < h:
        used = 2 * min(cA, cB) * SERVO_DT_S
        warnings = (
            PlanWarning(
                "transition_shortened",
                f"transition shortened to {used * 1000:.0f} ms to fit the segments",
                value=used,
                threshold=transition_s,
            ),
        )
    SA = np.vstack([first.start.q, A.q])
    SB = np.vstack([A.q[-1], B.q])
    qdA, qddA = _derivatives(SA)
    qdB, qddB = _derivatives(SB)
    i0, i1 = K - cA, cB  # bridge from SA[i0] (A's sample at t0) to SB[i1] (B's sample)
    t0 = float(A.t_s[i0 - 1])
    full = cA + cB  # a quintic as long as what it replaces saves no time
    d0 = min(2 * min(h, cA, cB), full)
    candidates = sorted({min(full, math.ceil(d0 * 1.05**k)) for k in range(60)} | {full})
    best = None
    for d in candidates:
        times = np.arange(1, d) * SERVO_DT_S
        x, v, a = quintic_bridge(
            SA[i0], qdA[i0], qddA[i0], SB[i1], qdB[i1], qddB[i1], d * SERVO_DT_S, times
        )
        ratio = _worst_ratio(v, a, limits)
        if best is None or ratio < best[0]:
            best = (ratio, d, x, v, a, times)
        if ratio <= 1.0 + _LIMIT_TOL:
            break
    ratio, d, x, v, a, times = best
    if ratio > 1.0 + _LIMIT_TOL:
        warnings += (
            PlanWarning(
                "limit_exceeded",
                f"the blend exceeds a joint's speed or acceleration limit by {100 * (ratio - 1):.0f}%",
                value=ratio,
            ),
        )
    # The quintic cuts the corner in joint space, so it may leave the box the segments kept.
    _check_joint_limits(model, x, t0 + times, np.zeros(len(x)), second.end_q)
    saved_s = (full - d) * SERVO_DT_S
    half = d // 2
    hand_over = MotionState(t0 + half * SERVO_DT_S, x[half - 1], v[half - 1], a[half - 1])
    qA = np.vstack([A.q[: K - cA], x[:half]])
    tA = np.concatenate([A.t_s[: K - cA], t0 + times[:half]])
    qB = np.vstack([x[half:], B.q[cB - 1 :]])
    tB = np.concatenate([t0 + times[half:], B.t_s[cB - 1 :] - saved_s])
    end = second.end_state
    return (
        replace(
            first,
            trajectory=Trajectory(tA, qA, A.label),
            end_state=hand_over,
            ramp_out_s=0.0,
        ),
        replace(
            second,
            trajectory=Trajectory(tB, qB, B.label),
            start=hand_over,
            end_state=replace(end, t_s=end.t_s - saved_s),
            ramp_in_s=0.0,
            warnings=second.warnings + warnings,
        ),
    )


# ----- singularities ---------------------------------------------------------------------------

#: CELL.md (MATH.md section 8): a Cartesian sample this close to a singularity is refused ...
REFUSE_WRIST_SIN = 0.02
REFUSE_ELBOW_RAD = math.radians(1.0)
REFUSE_SHOULDER_MM = 10.0
#: ... and one this close is accepted with a warning. `rclang check` uses the same numbers.
WARN_WRIST_SIN = 0.1
WARN_ELBOW_RAD = math.radians(5.0)
WARN_SHOULDER_MM = 50.0

_SINGULARITIES = (
    # which, margin field, refuse, warn, how the margin reads
    ("wrist", "wrist", REFUSE_WRIST_SIN, WARN_WRIST_SIN, lambda m: f"|sin q5| = {m:.2g}"),
    (
        "elbow",
        "elbow_rad",
        REFUSE_ELBOW_RAD,
        WARN_ELBOW_RAD,
        lambda m: f"the elbow {math.degrees(m):.2g} deg from stretched or folded",
    ),
    (
        "shoulder",
        "shoulder_mm",
        REFUSE_SHOULDER_MM,
        WARN_SHOULDER_MM,
        lambda m: f"the wrist centre {m:.3g} mm from joint 1's axis",
    ),
)


def singularity_check(
    model: RobotModel, q, *, t_s=None, fraction=None, goal=None
) -> tuple[PlanWarning, ...]:
    """Check joint samples q (M, 6) against CELL.md's singularity thresholds.

    Raises `Singular` (`which`: wrist, elbow or shoulder; `margin` and `threshold` in the margin's
    unit: |sin q5|, rad, mm; located by `index`, `t_s`, `fraction`) at the first sample inside a
    refusal threshold; returns one `near_singular` warning per singularity whose warning threshold
    the samples enter (at the closest sample).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    M = len(q)
    t_s = np.full(M, np.nan) if t_s is None else np.asarray(t_s, dtype=float)
    fraction = np.full(M, np.nan) if fraction is None else np.asarray(fraction, dtype=float)
    margins = singularity_margins(model, q)
    first_bad, refusal = M, None
    warnings = []
    for which, attr, refuse, warn, shown in _SINGULARITIES:
        m = np.atleast_1d(np.asarray(getattr(margins, attr), dtype=float))
        bad = m < refuse
        if np.any(bad) and int(np.argmax(bad)) < first_bad:
            first_bad = int(np.argmax(bad))
            refusal = (which, float(m[first_bad]), refuse, shown)
        k = int(np.argmin(m))
        if m[k] < warn:
            warnings.append(
                PlanWarning(
                    "near_singular",
                    f"the motion passes near the {which} singularity ({shown(m[k])}) "
                    f"at {_where(fraction[k], k)}",
                    which=which,
                    index=k,
                    t_s=float(t_s[k]),
                    fraction=float(fraction[k]),
                    value=float(m[k]),
                    threshold=warn,
                )
            )
    if refusal is not None:
        which, value, refuse, shown = refusal
        k = first_bad
        raise Singular(
            f"the motion passes too close to the {which} singularity ({shown(value)}) "
            f"at {_where(fraction[k], k)}",
            which=which,
            margin=value,
            threshold=refuse,
            index=k,
            t_s=float(t_s[k]),
            fraction=float(fraction[k]),
            goal=goal,
        )
    return tuple(warnings)


def _where(fraction: float, index: int = -1) -> str:
    """Where along a segment, in words: the start, the goal, a percentage or a sample."""
    if math.isnan(fraction):
        return f"sample {index}"
    if fraction == 0.0:
        return "the start"
    if fraction == 1.0:
        return "the goal"
    return f"{100 * fraction:.0f}% of the motion"


# ----- inverse kinematics over samples ----------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Solved:
    """IK over samples: q (M, n) (NaN where none), reason (M,) str, and for precise solutions the
    iterations (M,), predicted position residual (M,) mm and |q - nominal| (M,) rad."""

    q: np.ndarray
    reason: np.ndarray
    iterations: np.ndarray
    residual_mm: np.ndarray
    dq_from_nominal_rad: np.ndarray


@dataclass(frozen=True)
class Precision:
    """How `pmove` solves: `ik_precise`'s tolerances and iteration limit."""

    tol_mm: float = 1e-6
    tol_rad: float = 1e-9
    max_iter: int = 10


DEFAULT_PRECISION = Precision()


def _solve(model, calibrated, poses, config, near, precision: Precision) -> _Solved:
    M = len(poses)
    if calibrated is None:
        r = ik_nominal(model, poses, config=config, near=near)
        zero = np.zeros(M)
        return _Solved(
            np.asarray(r.q), np.asarray(r.reason), zero.astype(int), zero + np.nan, zero + np.nan
        )
    r = ik_precise(
        calibrated,
        poses,
        nominal=model,
        config=config,
        near=near,
        tol_mm=precision.tol_mm,
        tol_rad=precision.tol_rad,
        max_iter=precision.max_iter,
    )
    dq = np.max(np.abs(np.asarray(r.dq_from_nominal)), axis=1)
    return _Solved(
        np.asarray(r.q),
        np.asarray(r.reason),
        np.asarray(r.iterations),
        np.asarray(r.position_residual_mm, dtype=float),
        dq,
    )


def _ik_error(sol: _Solved, k: int, index: int, t_s: float, fraction: float, goal, pose):
    """The located error for the IK failure at series row k (not a joint limit: checked apart)."""
    reason = str(sol.reason[k])
    where = _where(fraction)
    located = dict(index=index, t_s=t_s, fraction=fraction, goal=goal, pose=pose)
    if reason in ("too_far", "too_close"):
        words = "too far" if reason == "too_far" else "too close to the shoulder"
        return Unreachable(f"out of reach ({words}) at {where}", reason=reason, **located)
    if reason.endswith("_singular"):
        which = reason.removesuffix("_singular")
        return Singular(f"at the {which} singularity at {where}", which=which, **located)
    return NotConverged(
        f"the precise inverse kinematics did not converge at {where} "
        f"(residual {sol.residual_mm[k]:.3g} mm after {int(sol.iterations[k])} iterations)",
        residual_mm=float(sol.residual_mm[k]),
        iterations=int(sol.iterations[k]),
        **located,
    )


def _unwrapped(model: RobotModel, q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Revolute joints of samples q (M, n) shifted by multiples of 2π to run continuously from
    the reference joints ref (n,) (the arm's own joints at the start of the path)."""
    rev = model.revolute
    first = ref + np.mod(q[0] - ref + np.pi, 2.0 * np.pi) - np.pi
    steps = np.mod(np.diff(q, axis=0) + np.pi, 2.0 * np.pi) - np.pi
    cont = np.vstack([first, first + np.cumsum(steps, axis=0)])
    out = q.copy()
    out[:, rev] = cont[:, rev]
    return out


#: A step between neighbouring samples this large (rad) is a change of solution branch, not motion.
_BRANCH_JUMP_RAD = 0.5
#: The arm's joints and the solution at the start pose must agree this well (rad).
_START_MATCH_RAD = 1e-4


def _coerce_config(config) -> Config | None:
    """None or "auto": the arm's present configuration; else a Config or its string form."""
    if config is None or (isinstance(config, str) and config.strip() == "auto"):
        return None
    return config if isinstance(config, Config) else Config.parse(config)


def _goal_function(goal):
    """A goal as a function of absolute times (M,) -> poses (M, 4, 4), and whether it moves."""
    if callable(goal):

        def at(t_s):
            t = np.atleast_1d(np.asarray(t_s, dtype=float))
            T = np.asarray(goal(t), dtype=float)
            if T.shape == (4, 4):
                T = np.broadcast_to(T, (len(t), 4, 4))
            if T.shape != (len(t), 4, 4):
                raise ValueError(f"a moving goal must give ({len(t)}, 4, 4) poses, got {T.shape}")
            return validate_pose(T, name="moving goal")

        return at, True
    T = validate_pose(goal, name="goal")
    if T.ndim != 2:
        raise ValueError(f"a goal must be one pose (4, 4) or a function of time, got {T.shape}")
    return (lambda t_s: np.broadcast_to(T, (len(np.atleast_1d(t_s)), 4, 4))), False


def _line_profile(T0: np.ndarray, G: np.ndarray, limits: MotionLimits) -> Profile:
    """The normalised profile s(t) in [0, 1] of the line from T0 to G: the slower of the linear
    and the angular limits governs."""
    length_mm = float(np.linalg.norm(G[:3, 3] - T0[:3, 3]))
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


#: A goal moving at this fraction of the segment's speed or more is refused: at the speed itself the
#: chase never ends, and close below it the segment's duration grows without useful bound.
_OUTRUN_RATIO = 0.9
#: Rounds end time -> goal -> duration before a chase counts as not settling.
_SETTLE_ROUNDS = 30


def _settled_profile(profile_to, goal_at, t0: float, outrun) -> Profile:
    """The profile toward a goal that may move: its duration depends on where the goal is at the
    end, so solve end time d = duration(goal at t0 + d), by secant steps on duration(d) - d (plain
    iteration when a secant step is unusable) until it settles within half a servo period.

    `outrun(G_a, G_b, dt_s)` gives the error refusing a goal that moves from pose G_a to G_b in
    dt_s too fast for the segment to catch, or None; it is asked between every two goal poses the
    iteration visits, so a goal that outruns the segment is refused before the duration grows. A
    chase that does not settle in `_SETTLE_ROUNDS` rounds is refused as Unreachable too.
    """
    d, G = 0.0, goal_at(t0)[0]
    profile = profile_to(G)
    seen = []  # (d, duration(d) - d)
    for _ in range(_SETTLE_ROUNDS):
        gap = profile.duration_s - d
        seen.append((d, gap))
        nxt_d = profile.duration_s
        if len(seen) > 1:
            (d0, g0), (d1, g1) = seen[-2:]
            if g1 != g0:
                secant = d1 - g1 * (d1 - d0) / (g1 - g0)
                if math.isfinite(secant) and secant >= 0.0:
                    nxt_d = secant
        nxt_G = goal_at(t0 + nxt_d)[0]
        if nxt_d != d:
            error = outrun(G, nxt_G, abs(nxt_d - d))
            if error is not None:
                raise error
        d, G = nxt_d, nxt_G
        nxt = profile_to(G)
        if abs(nxt.duration_s - d) < SERVO_DT_S / 2:
            return nxt
        profile = nxt
    raise Unreachable(
        f"the moving goal cannot be caught: the segment's end time does not settle in "
        f"{_SETTLE_ROUNDS} rounds",
        reason="too_fast",
        index=-1,
        t_s=float("nan"),
        fraction=1.0,
        goal=np.array(G),
    )


def _line_outrun(limits: MotionLimits):
    """The `outrun` check of a line: the goal's linear or angular speed against the line's."""

    def outrun(G_a: np.ndarray, G_b: np.ndarray, dt_s: float) -> Unreachable | None:
        linear = float(np.linalg.norm(G_b[:3, 3] - G_a[:3, 3])) / dt_s
        angular = float(angle_between_rad(G_a, G_b)) / dt_s
        if linear >= _OUTRUN_RATIO * limits.linear_speed_mm_s:
            words = (
                f"the goal moves at {linear:.0f} mm/s, faster than the line's "
                f"{limits.linear_speed_mm_s:.0f} mm/s can catch"
            )
            speeds = dict(goal_speed_mm_s=linear, line_speed_mm_s=limits.linear_speed_mm_s)
        elif angular >= _OUTRUN_RATIO * limits.angular_speed_rad_s:
            words = (
                f"the goal turns at {math.degrees(angular):.0f} deg/s, faster than the line's "
                f"{math.degrees(limits.angular_speed_rad_s):.0f} deg/s can catch"
            )
            speeds = dict(goal_speed_rad_s=angular, line_speed_rad_s=limits.angular_speed_rad_s)
        else:
            return None
        return Unreachable(
            words,
            reason="too_fast",
            **speeds,
            hint="raise the `speed` well above the goal's",
            index=-1,
            t_s=float("nan"),
            fraction=1.0,
            goal=np.array(G_b),
        )

    return outrun


def _dynamics_ratio(q: np.ndarray, limits: MotionLimits) -> float:
    """The time stretch that brings sampled motion q (M, n) within the joint limits (velocity
    scales with 1/c, acceleration with 1/c²); <= 1 when it is within them."""
    v = np.diff(q, axis=0) / SERVO_DT_S
    a = np.diff(q, 2, axis=0) / SERVO_DT_S**2
    rv = np.max(np.abs(v) / limits.joint_speed_rad_s, initial=0.0)
    ra = np.max(np.abs(a) / limits.joint_accel_rad_s2, initial=0.0)
    return float(max(rv, math.sqrt(ra)))


def _inspect(model, start, q, sol, tt, fr, goal_end, poses, *, singular: bool):
    """Check solved series rows 0 … K (row 0 the start state) and locate the earliest failure.

    Returns (q unwrapped, the earliest error or None, warnings). Errors carry `index` = row - 1.
    """
    rows = len(q)
    found = []
    failed = ~np.isin(sol.reason, ("ok", "joint_limit"))
    good = int(np.argmax(failed)) if np.any(failed) else rows
    if good < rows:
        pose = None if poses is None else np.array(poses[good])
        loc = dict(index=good, t_s=float(tt[good]), fraction=float(fr[good]), goal=goal_end)
        found.append(_ik_error(sol, good, **loc, pose=pose))
    q = q.copy()
    warnings: tuple[PlanWarning, ...] = ()
    if good > 0:
        q[:good] = _unwrapped(model, q[:good], start.q)
        if np.max(np.abs(q[0] - start.q)) > _START_MATCH_RAD:
            found.append(
                ConfigUnavailable(
                    "the arm's joints are not the solution of its own pose in this configuration",
                    index=0,
                    t_s=float(tt[0]),
                    fraction=0.0,
                    goal=goal_end,
                )
            )
        q[0] = start.q
        jumps = np.max(np.abs(np.diff(q[:good], axis=0)), axis=1, initial=0.0)
        if np.any(jumps > _BRANCH_JUMP_RAD):
            k = int(np.argmax(jumps > _BRANCH_JUMP_RAD)) + 1
            found.append(
                ConfigUnavailable(
                    f"the path would need a change of arm configuration at {_where(fr[k])}",
                    index=k,
                    t_s=float(tt[k]),
                    fraction=float(fr[k]),
                    goal=goal_end,
                )
            )
        limit = _joint_limit_error(model, q[:good], tt[:good], fr[:good], goal_end)
        if limit is not None:
            found.append(limit)
        if singular:
            try:
                warnings = singularity_check(
                    model, q[:good], t_s=tt[:good], fraction=fr[:good], goal=goal_end
                )
            except Singular as e:
                found.append(e)
    warnings = tuple(replace(w, index=w.index - 1) for w in warnings)
    if not found:
        return q, None, warnings
    error = min(found, key=lambda e: e.details["index"])
    error.details["index"] -= 1
    return q, error, warnings


@dataclass(frozen=True, eq=False)
class _Pass:
    """One sampling of a segment from rest that passed every check."""

    profile: Profile
    s: np.ndarray  # (K,) path fractions of the samples
    q: np.ndarray  # (K + 1, n): row 0 the start
    sol: _Solved  # over rows 0 … K
    goal_end: np.ndarray
    warnings: tuple[PlanWarning, ...]


def _checked_pass(model, start, profile, goal_at, solve_rows, limits, *, singular) -> _Pass:
    """Sample the profile, solve and check every row; slow the whole segment down uniformly
    (and solve again) until no joint exceeds its speed or acceleration limit."""
    stretch = 1.0
    for attempt in range(4):
        profile, t_local = _sample_times(profile)
        t_abs = start.t_s + t_local
        s, _, _ = profile.evaluate(t_local)
        s[-1] = 1.0
        G = goal_at(t_abs)
        q, sol, poses = solve_rows(t_abs, s, G)
        tt = np.concatenate([[start.t_s], t_abs])
        fr = np.concatenate([[0.0], s])
        q, error, warnings = _inspect(
            model, start, q, sol, tt, fr, np.array(G[-1]), poses, singular=singular
        )
        if error is not None:
            raise error
        c = _dynamics_ratio(q, limits)
        if c <= 1.0 + _LIMIT_TOL or attempt == 3:
            break
        stretch *= c * 1.02
        profile = profile.scaled_to(profile.duration_s * c * 1.02)
    if stretch > 1.0:
        warnings += (
            PlanWarning(
                "slowed",
                f"slowed to {100 / stretch:.0f}% of the requested speed so that no joint exceeds "
                "its speed or acceleration limit",
                value=stretch,
            ),
        )
    if c > 1.0 + _LIMIT_TOL:
        warnings += (
            PlanWarning(
                "limit_exceeded",
                f"a joint exceeds its speed or acceleration limit by {100 * (c - 1):.0f}%",
                value=c,
            ),
        )
    return _Pass(profile, s, q, sol, np.array(G[-1]), warnings)


def _precise_stats(sol: _Solved, calibrated) -> dict:
    if calibrated is None:
        return {}
    return dict(
        iterations_max=int(np.max(sol.iterations)),
        residual_mm_max=float(np.max(sol.residual_mm)),
        dq_from_nominal_max_rad=float(np.max(sol.dq_from_nominal_rad)),
    )


def _result(model, calibrated, start, p: _Pass, done: _Sampled, kind, moving_goal, config, changed):
    end_q = done.trajectory.q[-1]
    end_state = (
        state_at(done.trajectory, done.trajectory.end_t, start=start)
        if moving_goal
        else MotionState.at_rest(end_q, done.trajectory.end_t)
    )
    return PlannedMotion(
        trajectory=done.trajectory,
        kind=kind,
        ik="nominal" if calibrated is None else "precise",
        start=start,
        end_state=end_state,
        end_q=end_q,
        end_pose=fk(calibrated or model, end_q),
        config=config,
        config_changed=changed,
        warnings=done.warnings,
        ramp_in_s=done.ramp_in_s,
        ramp_out_s=done.ramp_out_s,
        **_precise_stats(p.sol, calibrated),
    )


# ----- Cartesian straight lines and joint motions to poses ---------------------------------------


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
    done = _finish(
        model, start, p.q[1:], p.s, p.profile.accel_time_s, limits, label, p.goal_end, p.warnings
    )
    return _result(model, calibrated, start, p, done, "cartesian", moving, wanted, False)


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
        plan = plan_joint(model, start, q_goal, limits=limits, label=label)
        cfg = Config.of(model, q_goal)
        return replace(
            plan,
            ik="nominal" if calibrated is None else "precise",
            end_pose=fk(calibrated if calibrated is not None else model, q_goal),
            config=cfg,
            config_changed=cfg != Config.of(model, start.q),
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

    def outrun(G_a, G_b, dt_s):
        q = solve_goal(np.stack([G_a, G_b])).q
        if not np.all(np.isfinite(q)):
            return None  # out of reach: the checked pass locates it
        rate = np.abs(np.diff(_unwrapped(model, q, q[0]), axis=0)[0]) / dt_s
        v = limits.joint_speed_rad_s
        j = int(np.argmax(rate / v))
        if rate[j] < _OUTRUN_RATIO * v[j]:
            return None
        revolute = bool(model.revolute[j])
        unit, scale = ("deg/s", math.degrees(1.0)) if revolute else ("mm/s", 1.0)
        name = "rad_s" if revolute else "mm_s"
        return Unreachable(
            f"the goal moves joint {j + 1} at {rate[j] * scale:.0f} {unit}, faster than its "
            f"{v[j] * scale:.0f} {unit} can catch",
            reason="too_fast",
            joint=j + 1,
            **{f"goal_speed_{name}": float(rate[j]), f"joint_speed_{name}": float(v[j])},
            hint="raise the `speed` well above the goal's",
            index=-1,
            t_s=float("nan"),
            fraction=1.0,
            goal=np.array(G_b),
        )

    profile = _settled_profile(profile_to, goal_at, start.t_s, outrun)
    p = _checked_pass(model, start, profile, goal_at, solve_rows, limits, singular=False)
    done = _finish(
        model, start, p.q[1:], p.s, p.profile.accel_time_s, limits, label, p.goal_end, p.warnings
    )
    cfg = Config.of(model, done.trajectory.q[-1])
    return _result(
        model, calibrated, start, p, done, "joint", True, cfg, cfg != Config.of(model, start.q)
    )


# ----- the language's helpers ------------------------------------------------------------------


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
