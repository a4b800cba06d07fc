"""Helpers for the simulator's tests: straight joint interpolation and a small Newton IK.

Neither is a planner or a solver of the library: they only make inputs for the simulator.
"""

from __future__ import annotations

import numpy as np

from rclang.controller import SERVO_DT_S, Trajectory
from rclang.kinematics import fk_and_jacobian
from rclang.kinematics.transforms import so3_log, trans
from rclang.sim import mark_world
from rclang.sim.plate import MARK_DEPTH_MM

#: Joints with the peg pointing down over the plate's centre (elbow above): the Newton start.
NEAR_PLATE_RAD = np.radians([-17.35, -20.66, 193.62, 0.0, 7.04, 162.65])


def joint_line(q_from, q_to, t0_s: float, duration_s: float, label: str = "") -> Trajectory:
    """Linear joint interpolation from q_from (excluded) to q_to at the servo rate, after t0_s."""
    steps = max(1, int(np.ceil(duration_s / SERVO_DT_S)))
    s = np.arange(1, steps + 1) / steps
    q = np.asarray(q_from) + s[:, None] * (np.asarray(q_to) - np.asarray(q_from))
    return Trajectory(t0_s + np.arange(1, steps + 1) * SERVO_DT_S, q, label)


def move_time_s(q_from, q_to, speed_rad_s: float = np.radians(40.0)) -> float:
    """A duration that keeps every joint below speed_rad_s on a joint line."""
    return max(float(np.max(np.abs(np.asarray(q_to) - np.asarray(q_from)))) / speed_rad_s, 0.02)


def newton_ik(model, target, q0=NEAR_PLATE_RAD, iterations: int = 40) -> np.ndarray:
    """Joints placing `model`'s tool at the pose `target`, by (step-limited) Newton steps from q0."""
    q = np.array(q0, dtype=float)
    for _ in range(iterations):
        T, J = fk_and_jacobian(model, q, frame="world")
        err = np.concatenate([target[:3, 3] - T[:3, 3], so3_log(target[:3, :3] @ T[:3, :3].T)])
        step = np.linalg.lstsq(J, err, rcond=None)[0]
        q += step * min(1.0, 0.2 / max(np.abs(step).max(), 1e-12))
    return q


def above_mark(i: int, j: int, height_mm: float) -> np.ndarray:
    """The pose height_mm above the plate's surface over mark (i, j), the peg normal to the plate."""
    return mark_world(i, j) @ trans(0.0, 0.0, -(MARK_DEPTH_MM + height_mm))


def go_to(cell, q_goal, label: str = "approach", guard=None):
    """Execute a joint line from the cell's joints to q_goal, starting one servo period from now."""
    q_now = cell.joints()
    traj = joint_line(q_now, q_goal, cell.now(), move_time_s(q_now, q_goal), label)
    return cell.execute(traj, guard) if guard is not None else cell.execute(traj)
