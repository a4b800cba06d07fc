"""Checks over joint samples shared by every kind of segment: joint limits, speed and acceleration
ratios, and CELL.md's singularity thresholds (refuse and warn), in words that locate the failure."""

from __future__ import annotations

import math

import numpy as np

from ...kinematics import RobotModel, singularity_margins
from ..errors import JointLimit, Singular
from ..protocol import SERVO_DT_S
from .results import PlanWarning
from .state import MotionLimits

#: Relative slack on the velocity and acceleration limits for sampled and bridged motion.
_LIMIT_TOL = 1e-3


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
    ends = np.degrees([lo[j], hi[j]]) if revolute else np.array([lo[j], hi[j]])
    unit = "deg" if revolute else "mm"
    hint = f"joint {j + 1} ranges from {ends[0]:.4g} {unit} to {ends[1]:.4g} {unit}"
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
        hint=hint,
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


def _dynamics_ratio(q: np.ndarray, limits: MotionLimits) -> float:
    """The time stretch that brings sampled motion q (M, n) within the joint limits (velocity
    scales with 1/c, acceleration with 1/c²); <= 1 when it is within them."""
    v = np.diff(q, axis=0) / SERVO_DT_S
    a = np.diff(q, 2, axis=0) / SERVO_DT_S**2
    rv = np.max(np.abs(v) / limits.joint_speed_rad_s, initial=0.0)
    ra = np.max(np.abs(a) / limits.joint_accel_rad_s2, initial=0.0)
    return float(max(rv, math.sqrt(ra)))
