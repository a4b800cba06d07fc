"""Planning speed against motion time: how many times faster than real time the planner is.

Target (issue 3): a 500 mm Cartesian `pmove` line at the servo rate plans at least 100 times faster
than the motion lasts. Run: `python bench/bench_planner.py`.
"""

from __future__ import annotations

import math

import numpy as np
from timing import best_of

from rclang.controller.planner import (
    MotionState,
    blend,
    plan_joint,
    plan_line,
    plan_to_pose,
    state_at,
)
from rclang.kinematics import fk, puma560
from rclang.kinematics.puma import PUMA560_HOME_RAD
from rclang.kinematics.transforms import rotz, trans

#: Runs of each plan timed, the best kept.
REPEATS = 7


def _row(name: str, seconds: float, motion_s: float, samples: int) -> str:
    return (
        f"{name:<44} {seconds * 1e3:8.2f} ms  motion {motion_s:6.3f} s  {samples:5d} samples  "
        f"{motion_s / seconds:8.0f}x real time"
    )


def main() -> None:
    model = puma560()
    rng = np.random.default_rng(0)
    sigma = np.where(model.parameter_is_angle(), math.radians(0.1), 0.5)
    calibrated = model.perturb(rng.normal(0.0, sigma))
    q0 = PUMA560_HOME_RAD + np.radians([-20.0, 15.0, -20.0, 10.0, 15.0, 10.0])
    start = MotionState.at_rest(q0)
    T0 = fk(model, q0)
    # 500 mm in a straight line, turning the tool by 20 degrees on the way.
    direction = np.array([0.0, 0.8, -0.6])
    goal = trans(*(500.0 * direction)) @ T0 @ rotz(math.radians(20.0))

    print(f"{'case':<44} {'plan':>11}")
    cases = {
        "pmove line 500 mm (precise IK every sample)": lambda: plan_line(
            model, start, goal, calibrated=calibrated
        ),
        "move line 500 mm (nominal IK every sample)": lambda: plan_line(model, start, goal),
        "move line 500 mm to a moving goal (80 mm/s)": lambda: plan_line(
            model, start, lambda t: trans(0.0, 80.0 * np.asarray(t), 0.0) @ goal
        ),
        "move in joint mode to a pose (one IK)": lambda: plan_to_pose(model, start, goal),
        "movej": lambda: plan_joint(
            model, start, PUMA560_HOME_RAD + np.radians([60, 20, 40, -30, 50, 90])
        ),
    }
    for name, fn in cases.items():
        plan = fn()
        print(_row(name, best_of(fn, REPEATS), plan.duration_s, len(plan.trajectory)))

    first = plan_line(model, start, goal, calibrated=calibrated)
    k = len(first.trajectory) // 2
    state = state_at(first.trajectory, first.trajectory.t_s[k], start=first.start)
    new_goal = trans(40.0, 0.0, 30.0) @ goal
    again = plan_line(model, state, new_goal, calibrated=calibrated)
    print(
        _row(
            "pmove re-plan from mid-line (moving start)",
            best_of(lambda: plan_line(model, state, new_goal, calibrated=calibrated), REPEATS),
            again.duration_s,
            len(again.trajectory),
        )
    )
    second = plan_line(model, first.end_state, trans(150.0, 0.0, 0.0) @ T0)
    print(
        _row(
            "blend of two lines, 200 ms transition",
            best_of(lambda: blend(first, second, 0.2, model=model), REPEATS),
            first.duration_s + second.duration_s,
            len(first.trajectory) + len(second.trajectory),
        )
    )


if __name__ == "__main__":
    main()
