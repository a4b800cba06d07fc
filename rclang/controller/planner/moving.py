"""Goals as functions of time, and the chase of a moving goal: the end time at which the segment
meets it, refusing a goal that moves as fast as the segment."""

from __future__ import annotations

import math

import numpy as np

from ...kinematics import RobotModel
from ...kinematics.transforms import angle_between_rad, validate_pose
from ..errors import Unreachable
from ..profile import Profile
from ..protocol import SERVO_DT_S
from .solving import _unwrapped
from .state import MotionLimits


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
    raise _too_fast(
        f"the moving goal cannot be caught: the segment's end time does not settle in "
        f"{_SETTLE_ROUNDS} rounds",
        G,
    )


def _too_fast(message: str, goal: np.ndarray, **speeds) -> Unreachable:
    """The refusal of a moving goal the segment cannot catch, located at the goal."""
    return Unreachable(
        message,
        reason="too_fast",
        **speeds,
        hint="raise the `speed` well above the goal's",
        index=-1,
        t_s=float("nan"),
        fraction=1.0,
        goal=np.array(goal),
    )


def _line_outrun(limits: MotionLimits):
    """The `outrun` check of a line: the goal's linear or angular speed against the line's."""

    def outrun(G_a: np.ndarray, G_b: np.ndarray, dt_s: float) -> Unreachable | None:
        linear = float(np.linalg.norm(G_b[:3, 3] - G_a[:3, 3])) / dt_s
        angular = float(angle_between_rad(G_a, G_b)) / dt_s
        v, w = limits.linear_speed_mm_s, limits.angular_speed_rad_s
        if linear >= _OUTRUN_RATIO * v:
            return _too_fast(
                f"the goal moves at {linear:.0f} mm/s, faster than the line's {v:.0f} mm/s "
                "can catch",
                G_b,
                goal_speed_mm_s=linear,
                line_speed_mm_s=v,
            )
        if angular >= _OUTRUN_RATIO * w:
            return _too_fast(
                f"the goal turns at {math.degrees(angular):.0f} deg/s, faster than the line's "
                f"{math.degrees(w):.0f} deg/s can catch",
                G_b,
                goal_speed_rad_s=angular,
                line_speed_rad_s=w,
            )
        return None

    return outrun


def _joint_outrun(model: RobotModel, limits: MotionLimits, solve_goal):
    """The `outrun` check of a joint motion to a pose: the rate of the goal's joint solution
    (`solve_goal(poses) -> _Solved`) against each joint's speed limit."""

    def outrun(G_a: np.ndarray, G_b: np.ndarray, dt_s: float) -> Unreachable | None:
        q = solve_goal(np.stack([G_a, G_b])).q
        if not np.all(np.isfinite(q)):
            return None  # out of reach: the checked pass locates it
        rate = np.abs(np.diff(_unwrapped(model, q, q[0]), axis=0)[0]) / dt_s
        v = limits.joint_speed_rad_s
        j = int(np.argmax(rate / v))
        if rate[j] < _OUTRUN_RATIO * v[j]:
            return None
        revolute = bool(model.revolute[j])
        unit, scale, name = (
            ("deg/s", math.degrees(1.0), "rad_s") if revolute else ("mm/s", 1.0, "mm_s")
        )
        return _too_fast(
            f"the goal moves joint {j + 1} at {rate[j] * scale:.0f} {unit}, faster than its "
            f"{v[j] * scale:.0f} {unit} can catch",
            G_b,
            joint=j + 1,
            **{f"goal_speed_{name}": float(rate[j]), f"joint_speed_{name}": float(v[j])},
        )

    return outrun
