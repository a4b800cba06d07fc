"""Motion limits and joint states: what every segment starts from and must keep."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ...kinematics import RobotModel
from ...kinematics.puma import PUMA560_JOINT_ACCEL_LIMITS_RAD_S2, PUMA560_JOINT_SPEED_LIMITS_RAD_S
from ..protocol import SERVO_DT_S, Trajectory, _frozen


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
