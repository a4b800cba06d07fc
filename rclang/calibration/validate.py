"""Validation figures: the covariance-predicted tip error, and the whole-workspace pose set.

The predicted error of the tip at joints q is what the estimate's covariance C implies through the
world position rows J_p of H: the expected 3D error is sqrt(trace(J_p C J_pᵀ)) (mm).

The workspace set (CELL.md): 1,000 joint vectors uniform within the joint limits, seed 0, keeping
MATH.md section 8's margins from the singularities (|sin q5| >= 0.1, the elbow 5° from stretched and
folded, ρ >= 50 mm) and the tip above the plate's plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import RobotModel, fk_frames, singularity_margins
from .identify import tip_and_position_jacobian

__all__ = [
    "PLATE_SURFACE_Z_MM",
    "PredictedError",
    "predicted_error",
    "workspace_joints",
]

#: The plate's top surface, world z (CELL.md).
PLATE_SURFACE_Z_MM = 200.0
#: MATH.md section 8's "away from singularities", used for the workspace set.
WORKSPACE_MARGINS = {"wrist": 0.1, "elbow_rad": np.radians(5.0), "shoulder_mm": 50.0}


def workspace_joints(
    model: RobotModel,
    n: int = 1000,
    *,
    seed: int = 0,
    above_z_mm: float = PLATE_SURFACE_Z_MM,
) -> np.ndarray:
    """(n, 6) joint vectors uniform within the limits, clear of the singularities, tip above z."""
    rng = np.random.default_rng(seed)
    lim = model.joint_limits
    kept = np.zeros((0, model.n_joints))
    while len(kept) < n:
        q = rng.uniform(lim[:, 0], lim[:, 1], size=(4 * n, model.n_joints))
        ok = singularity_margins(model, q).clear_of(**WORKSPACE_MARGINS)
        ok &= fk_frames(model, q)[:, -1, 2, 3] > above_z_mm
        kept = np.concatenate([kept, q[ok]])
    return kept[:n]


@dataclass(frozen=True, eq=False)
class PredictedError:
    """Covariance-predicted 3D tip error per pose (mm), its RMS and maximum over the poses."""

    per_pose_mm: np.ndarray
    rms_mm: float
    max_mm: float


def predicted_error(nominal: RobotModel, errors, covariance, q) -> PredictedError:
    """The expected 3D tip error at joints q (N, n) of the model `nominal.perturb(errors)`.

    `covariance` (P, P) is the estimate's, zero in held rows and columns.
    """
    _, J = tip_and_position_jacobian(nominal, np.asarray(errors, dtype=float), np.atleast_2d(q))
    per_pose = np.sqrt(np.einsum("nip,pr,nir->n", J, np.asarray(covariance), J))
    return PredictedError(
        per_pose_mm=per_pose,
        rms_mm=float(np.sqrt(np.mean(per_pose**2))),
        max_mm=float(per_pose.max()),
    )
