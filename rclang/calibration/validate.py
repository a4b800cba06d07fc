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

from ..kinematics import RobotModel, fk_frames
from .identify import tip_and_position_jacobian

__all__ = [
    "PLATE_SURFACE_Z_MM",
    "PredictedError",
    "SingularityMargins",
    "predicted_error",
    "singularity_margins",
    "workspace_joints",
]

#: The plate's top surface, world z (CELL.md).
PLATE_SURFACE_Z_MM = 200.0
#: MATH.md section 8's "away from singularities", used for the workspace set.
WORKSPACE_MARGINS = {"sin_q5": 0.1, "elbow_deg": 5.0, "rho_mm": 50.0}


@dataclass(frozen=True, eq=False)
class SingularityMargins:
    """Per pose: |sin| of the wrist angle, the elbow's angle from stretched/folded, and ρ.

    `rho_mm` is the wrist centre's distance from joint 1's axis within the arm's plane (MATH.md §8).
    """

    sin_q5: np.ndarray
    elbow_deg: np.ndarray
    rho_mm: np.ndarray

    def clear_of(self, sin_q5: float, elbow_deg: float, rho_mm: float) -> np.ndarray:
        """(N,) bool: every margin at least the given one."""
        return (self.sin_q5 >= sin_q5) & (self.elbow_deg >= elbow_deg) & (self.rho_mm >= rho_mm)


def _unit_perp(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    v = v - np.sum(v * axis, axis=-1, keepdims=True) * axis
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def singularity_margins(model: RobotModel, q) -> SingularityMargins:
    """Margins of joints q (N, 6) from the wrist, elbow and shoulder singularities of a PUMA-like arm.

    Computed from the frames, so they hold for the nominal and a calibrated model alike: the wrist
    is singular where z4 ∥ z6, the elbow where the wrist centre, joint 3's axis and joint 2's axis
    are coplanar, the shoulder where ρ = 0.
    """
    F = fk_frames(model, np.atleast_2d(q))
    z = F[:, :, :3, 2]
    o = F[:, :, :3, 3]
    wrist = o[:, 5]
    sin_q5 = np.linalg.norm(np.cross(z[:, 4], z[:, 6]), axis=-1)
    upper = _unit_perp(o[:, 3] - o[:, 2], z[:, 3])
    fore = _unit_perp(wrist - o[:, 3], z[:, 3])
    cos_elbow = np.abs(np.clip(np.sum(upper * fore, axis=-1), -1.0, 1.0))
    elbow_deg = np.degrees(np.arccos(cos_elbow))
    w = wrist - o[:, 1]
    along1 = np.sum(w * z[:, 1], axis=-1)
    r2 = np.sum(w * w, axis=-1) - along1**2
    offset = np.sum(w * z[:, 2], axis=-1)
    rho = np.sqrt(np.maximum(r2 - offset**2, 0.0))
    return SingularityMargins(sin_q5=sin_q5, elbow_deg=elbow_deg, rho_mm=rho)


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
