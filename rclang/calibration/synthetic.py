"""Synthetic measurement sets drawn from a known true model, for tests and Monte Carlo benches.

A set costs one batched forward kinematics (milliseconds), so claims over many seeds stay cheap.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import Measurements, RobotModel, fk

__all__ = ["random_errors", "random_joints", "synthetic_measurements"]


def random_errors(
    model: RobotModel,
    rng: np.random.Generator,
    *,
    length_sd_mm: float = 0.5,
    angle_sd_rad: float = np.radians(0.1),
) -> np.ndarray:
    """Errors for all P parameters, N(0, length_sd_mm) or N(0, angle_sd_rad), the unseen included."""
    sd = np.where(model.parameter_is_angle(), angle_sd_rad, length_sd_mm)
    return rng.normal(0.0, sd)


def random_joints(model: RobotModel, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, joints) joint vectors uniform within the model's joint limits."""
    lim = model.joint_limits
    return rng.uniform(lim[:, 0], lim[:, 1], size=(n, model.n_joints))


def synthetic_measurements(
    true_model: RobotModel,
    q: np.ndarray,
    rng: np.random.Generator,
    *,
    sigma_mm: float = 0.1,
    marks: np.ndarray | None = None,
) -> Measurements:
    """The true model's tips at joints q (N, n), with N(0, sigma_mm) noise on each world axis."""
    q = np.asarray(q, dtype=float)
    tip = fk(true_model, q)[:, :3, 3] + rng.normal(0.0, sigma_mm, size=(len(q), 3))
    return Measurements(q=q, tip_mm=tip, marks=marks)
