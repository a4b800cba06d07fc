"""Paul's blend of two queued segments: one quintic in joint space through the via point."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ...kinematics import RobotModel
from ..profile import quintic_bridge
from ..protocol import SERVO_DT_S, Trajectory
from .checks import _LIMIT_TOL, _check_joint_limits, _worst_ratio
from .results import PlannedMotion, PlanWarning
from .state import DEFAULT_LIMITS, MotionLimits, MotionState, _derivatives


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

    As in Paul's constant-velocity scheme, each segment gives up the part it would travel in
    transition/2 at the speed it has where the blend takes over, and at least its ramp (its
    decelerating end, the other's accelerating start: the parts where a rest-to-rest segment slows
    for the via), so the quintic joins the two segments' travelling motions. The quintic lasts as
    long as those parts take at those speeds (the transition, or the two ramps at cruise speed when
    they are longer), so the arm keeps its pace through the via instead of hurrying over the ramps'
    length; longer, up to the time the replaced parts took, where a joint would otherwise pass its
    speed or acceleration limit. The time saved moves `second` earlier (a moving goal is then
    tracked with that lead). `first` now ends at the middle of the blend, and `second` starts from
    there. Segments too short for the transition give up all they can (`transition_shortened`
    warning). Transition 0 is an exact stop: both come back unchanged. The quintic is checked for
    joint limits.
    """
    limits = limits.for_model(model)
    if not (transition_s >= 0.0 and math.isfinite(transition_s)):
        raise ValueError(f"a transition needs a finite duration >= 0 s, got {transition_s}")
    A, B = first.trajectory, second.trajectory
    if abs(second.start.t_s - A.end_t) > 1e-9 or np.max(np.abs(second.start.q - A.q[-1])) > 1e-9:
        raise ValueError("the second segment must be planned from where the first one ends")
    # Half the transition in servo periods; one so long that their count overflows (1e307 s)
    # asks each segment for all it has, as any transition longer than the segments does.
    periods = transition_s / 2.0 / SERVO_DT_S
    h = round(periods) if math.isfinite(periods) else math.inf
    K, L = len(A), len(B)
    if h == 0 or K < 2 or L < 2:
        return first, second
    SA = np.vstack([first.start.q, A.q])
    SB = np.vstack([A.q[-1], B.q])
    qdA, qddA = _derivatives(SA)
    qdB, qddB = _derivatives(SB)
    # Servo periods each part takes at the speed where the blend takes it over, by its length.
    pace_A = _periods_at_pace(SA[::-1], qdA[::-1])
    pace_B = _periods_at_pace(SB, qdB)
    cA, dA = _part_for(pace_A, h, first.ramp_out_s)
    cB, dB = _part_for(pace_B, h, second.ramp_in_s)
    i0, i1 = K - cA, cB  # bridge from SA[i0] (A's sample at t0) to SB[i1] (B's sample)
    t0 = float(A.t_s[i0 - 1])
    full = cA + cB  # a quintic as long as what it replaces saves no time
    d0 = max(2, min(math.ceil(dA + dB - 1e-9), full))
    warnings: tuple[PlanWarning, ...] = ()
    if _cut_short(pace_A, cA, h) or _cut_short(pace_B, cB, h):
        used = d0 * SERVO_DT_S
        warnings = (
            PlanWarning(
                "transition_shortened",
                f"transition shortened to {used * 1000:.0f} ms to fit the segments",
                value=used,
                threshold=transition_s,
            ),
        )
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


def _periods_at_pace(S: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """For samples S (M, n) running away from a via at S[0], entry c: the servo periods the
    path from S[0] to S[c] takes at the fastest joint speed on it (inf where the arm is at rest)."""
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(S, axis=0), axis=1))])
    speed = np.maximum.accumulate(np.linalg.norm(qd, axis=1)) * SERVO_DT_S
    with np.errstate(divide="ignore", invalid="ignore"):
        pace = np.where(speed > 0.0, length / speed, np.inf)
    pace[0] = 0.0
    return pace


def _part_for(pace: np.ndarray, h: float, ramp_s: float) -> tuple[int, float]:
    """The samples a segment gives up (at least its ramp, then until the part takes h periods at
    its pace), and the periods the blend may spend on them: their pace, or the time they took
    when they are the whole segment (it starts from rest there, so no faster than it did)."""
    last = len(pace) - 2
    ramp = min(math.ceil(ramp_s / SERVO_DT_S - 1e-9), last)
    enough = np.flatnonzero(pace[ramp:last] >= h - 1e-9)
    if len(enough):
        part = ramp + int(enough[0])
        return part, float(pace[part])
    return last, float(last)


def _cut_short(pace: np.ndarray, part: int, h: float) -> bool:
    """Whether a segment gave up all it has, shorter than h periods."""
    return part == len(pace) - 2 and part < h
