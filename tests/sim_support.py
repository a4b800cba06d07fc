"""Helpers for the simulator's tests: straight joint interpolation (not a planner: it only makes
inputs for the simulator) and inverse kinematics on the nominal and the true model."""

from __future__ import annotations

import numpy as np

from rclang.controller import SERVO_DT_S, Trajectory
from rclang.kinematics import ik_nominal, ik_precise, puma560
from rclang.kinematics.transforms import trans
from rclang.sim import mark_world, true_model
from rclang.sim.plate import MARK_DEPTH_MM

NOMINAL = puma560()
TRUE = true_model()


def joint_line(q_from, q_to, t0_s: float, duration_s: float, label: str = "") -> Trajectory:
    """Linear joint interpolation from q_from (excluded) to q_to at the servo rate, after t0_s."""
    steps = max(1, int(np.ceil(duration_s / SERVO_DT_S)))
    s = np.arange(1, steps + 1) / steps
    q = np.asarray(q_from) + s[:, None] * (np.asarray(q_to) - np.asarray(q_from))
    return Trajectory(t0_s + np.arange(1, steps + 1) * SERVO_DT_S, q, label)


def move_time_s(q_from, q_to, speed_rad_s: float = np.radians(40.0)) -> float:
    """A duration that keeps every joint below speed_rad_s on a joint line."""
    return max(float(np.max(np.abs(np.asarray(q_to) - np.asarray(q_from)))) / speed_rad_s, 0.02)


def nominal_ik(target) -> np.ndarray:
    """The nominal model's joints for a pose, default configuration (what `move` would use)."""
    result = ik_nominal(NOMINAL, target)
    assert result.ok, result.reason
    return result.q


def true_ik(target) -> np.ndarray:
    """The TRUE model's joints for a pose (test-only knowledge of the truth), default configuration."""
    result = ik_precise(TRUE, target, nominal=NOMINAL)
    assert result.ok, result.reason
    return result.q


def above_mark(i: int, j: int, height_mm: float) -> np.ndarray:
    """The pose height_mm above the plate's surface over mark (i, j), the peg normal to the plate."""
    return mark_world(i, j) @ trans(0.0, 0.0, -(MARK_DEPTH_MM + height_mm))


def go_to(cell, q_goal, label: str = "approach", guard=None):
    """Execute a joint line from the cell's joints to q_goal, starting one servo period from now."""
    q_now = cell.joints()
    traj = joint_line(q_now, q_goal, cell.now(), move_time_s(q_now, q_goal), label)
    return cell.execute(traj, guard) if guard is not None else cell.execute(traj)
