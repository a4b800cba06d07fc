"""Synthetic measurement sets drawn from a known true model, for tests and Monte Carlo benches.

A set costs one batched forward kinematics (milliseconds), so claims over many seeds stay cheap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import Measurements, RobotModel, fk
from ..kinematics.transforms import rotx, trans

__all__ = [
    "Trial",
    "calibration_trial",
    "plate_mark_frames",
    "random_errors",
    "random_joints",
    "synthetic_measurements",
]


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


def plate_mark_frames(
    centre_xy_mm=(500.0, 0.0),
    surface_z_mm: float = 200.0,
    n: int = 7,
    pitch_mm: float = 75.0,
    depth_mm: float = 12.0,
) -> tuple[np.ndarray, np.ndarray]:
    """CELL.md's plate for synthetic sets: mark frames (n², 4, 4) and ids (n², 2), i along x.

    Each frame's origin is the cone's apex, `depth_mm` below the surface, z into the plate.
    """
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    ids = np.column_stack([i.ravel(), j.ravel()])
    x = centre_xy_mm[0] + (ids[:, 0] - (n - 1) / 2) * pitch_mm
    y = centre_xy_mm[1] + (ids[:, 1] - (n - 1) / 2) * pitch_mm
    frames = trans(x, y, np.full(len(x), surface_z_mm - depth_mm)) @ rotx(np.pi)
    return frames, ids


@dataclass(frozen=True)
class Trial:
    """One synthetic calibration: 3D tip errors of the calibrated model against the truth (mm).

    `heldout_*` over the design's validation points (first configuration of each),
    `workspace_rms_mm` over the given workspace poses, `nominal_*` for the uncalibrated model.
    """

    heldout_rms_mm: float
    heldout_max_mm: float
    heldout_predicted_rms_mm: float
    workspace_rms_mm: float
    workspace_predicted_rms_mm: float
    nominal_heldout_rms_mm: float
    nominal_heldout_max_mm: float
    condition_number: float
    sigma_mm: float


def calibration_trial(
    nominal: RobotModel,
    true_model: RobotModel,
    design,
    workspace_q: np.ndarray,
    rng: np.random.Generator,
    *,
    sigma_mm: float = 0.1,
) -> Trial:
    """Measure the design on the true model with noise, identify, and score against the truth."""
    from .design import validation_joints
    from .identify import identify
    from .validate import predicted_error

    fit = identify(nominal, synthetic_measurements(true_model, design.q, rng, sigma_mm=sigma_mm))
    qv = validation_joints(nominal, design)

    def err(model, q):
        return np.linalg.norm(fk(model, q)[:, :3, 3] - fk(true_model, q)[:, :3, 3], axis=1)

    def rms(e):
        return float(np.sqrt(np.mean(e**2)))

    held, nominal_held, ws = err(fit.model, qv), err(nominal, qv), err(fit.model, workspace_q)
    return Trial(
        heldout_rms_mm=rms(held),
        heldout_max_mm=float(held.max()),
        heldout_predicted_rms_mm=predicted_error(nominal, fit.estimate, fit.covariance, qv).rms_mm,
        workspace_rms_mm=rms(ws),
        workspace_predicted_rms_mm=predicted_error(
            nominal, fit.estimate, fit.covariance, workspace_q
        ).rms_mm,
        nominal_heldout_rms_mm=rms(nominal_held),
        nominal_heldout_max_mm=float(nominal_held.max()),
        condition_number=fit.condition_number,
        sigma_mm=fit.sigma_mm,
    )
