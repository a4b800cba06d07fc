"""Homogeneous transforms and small-motion vectors, as small pure functions over numpy arrays.

Lengths are mm and angles radians throughout. A pose is a 4x4 array `[[R, p], [0, 1]]`; every function
that builds one also accepts array arguments and then returns a stack of shape (..., 4, 4).
A small motion ("error 6-vector") is `(dx, dy, dz, δx, δy, δz)`: translation first, rotation second.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "PoseError",
    "angle_between_rad",
    "from_rotation_translation",
    "inv",
    "rot_axis_angle",
    "rotation_from_rpy",
    "rotation_from_zyz",
    "rotx",
    "roty",
    "rotz",
    "rpy_from_rotation",
    "skew",
    "slerp_rotation",
    "small_motion",
    "small_motion_to_transform",
    "so3_exp",
    "so3_log",
    "trans",
    "validate_pose",
    "zyz_from_rotation",
]


def _stack(shape: tuple[int, ...]) -> np.ndarray:
    T = np.zeros((*shape, 4, 4))
    T[..., 3, 3] = 1.0
    return T


def trans(x_mm=0.0, y_mm=0.0, z_mm=0.0) -> np.ndarray:
    """Pure translation; broadcasts over array arguments."""
    x, y, z = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x_mm, y_mm, z_mm)))
    T = _stack(x.shape)
    T[..., 0, 0] = T[..., 1, 1] = T[..., 2, 2] = 1.0
    T[..., 0, 3], T[..., 1, 3], T[..., 2, 3] = x, y, z
    return T


def _rot(angle_rad, i: int, j: int) -> np.ndarray:
    a = np.asarray(angle_rad, dtype=float)
    T = _stack(a.shape)
    c, s = np.cos(a), np.sin(a)
    k = 3 - i - j
    T[..., k, k] = 1.0
    T[..., i, i] = c
    T[..., j, j] = c
    T[..., i, j] = -s
    T[..., j, i] = s
    return T


def rotx(angle_rad) -> np.ndarray:
    """Rotation about x."""
    return _rot(angle_rad, 1, 2)


def roty(angle_rad) -> np.ndarray:
    """Rotation about y."""
    return _rot(angle_rad, 2, 0)


def rotz(angle_rad) -> np.ndarray:
    """Rotation about z."""
    return _rot(angle_rad, 0, 1)


def skew(v) -> np.ndarray:
    """[v]x for v of shape (..., 3): the matrix with [v]x w = v x w."""
    v = np.asarray(v, dtype=float)
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def so3_exp(omega_rad) -> np.ndarray:
    """Rotation matrix exp([ω]x) for a rotation vector ω (..., 3) (Rodrigues)."""
    w = np.asarray(omega_rad, dtype=float)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    K = skew(w)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * K + b * (K @ K)


def so3_log(R) -> np.ndarray:
    """Rotation vector ω (..., 3) with exp([ω]x) = R, |ω| <= π."""
    R = np.asarray(R, dtype=float)
    cos_t = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos_t)
    vee = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    sin_t = np.sin(theta)
    small = theta < 1e-6
    factor = np.where(small, 0.5 + theta**2 / 12.0, theta / (2.0 * np.where(small, 1.0, sin_t)))
    omega = factor[..., None] * vee
    # Near π the antisymmetric part vanishes: take the axis from the symmetric part instead.
    near_pi = theta > np.pi - 1e-4
    if np.any(near_pi):
        B = (R[near_pi] + np.eye(3)) / 2.0
        col = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        axis = B[np.arange(len(col)), :, col]
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        sign = np.sign(np.einsum("...i,...i->...", axis, vee[near_pi]))
        sign = np.where(sign == 0, 1.0, sign)
        omega[near_pi] = axis * (theta[near_pi] * sign)[..., None]
    return omega


def rot_axis_angle(axis, angle_rad) -> np.ndarray:
    """4x4 rotation by angle about a (not necessarily unit) axis."""
    axis = np.asarray(axis, dtype=float)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("rotation axis must not be zero")
    T = _stack(np.broadcast_shapes(axis.shape[:-1], np.shape(angle_rad)))
    T[..., :3, :3] = so3_exp(axis / n * np.asarray(angle_rad, dtype=float)[..., None])
    return T


def from_rotation_translation(R, p_mm) -> np.ndarray:
    """Pose from a rotation (..., 3, 3) and a translation (..., 3)."""
    R = np.asarray(R, dtype=float)
    p = np.asarray(p_mm, dtype=float)
    T = _stack(np.broadcast_shapes(R.shape[:-2], p.shape[:-1]))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    return T


def inv(T) -> np.ndarray:
    """Inverse of a rigid transform (..., 4, 4), using R^T."""
    T = np.asarray(T, dtype=float)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out = _stack(T.shape[:-2])
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    return out


def small_motion(T) -> np.ndarray:
    """The 6-vector (dx, dy, dz, δx, δy, δz) of a transform close to identity.

    The translation is read off directly and the rotation through the matrix logarithm, so the
    result is exact for `small_motion_to_transform` and first-order correct for `I + [e]`.
    """
    T = np.asarray(T, dtype=float)
    return np.concatenate([T[..., :3, 3], so3_log(T[..., :3, :3])], axis=-1)


def small_motion_to_transform(e) -> np.ndarray:
    """Trans(e[:3]) · Rot(exp [e[3:]]): the inverse of `small_motion`."""
    e = np.asarray(e, dtype=float)
    return from_rotation_translation(so3_exp(e[..., 3:]), e[..., :3])


def rotation_from_rpy(roll_rad, pitch_rad, yaw_rad) -> np.ndarray:
    """R = Rz(yaw) · Ry(pitch) · Rx(roll) (fixed-axis x-y-z roll, pitch, yaw), as 4x4."""
    return rotz(yaw_rad) @ roty(pitch_rad) @ rotx(roll_rad)


def rpy_from_rotation(R) -> np.ndarray:
    """(roll, pitch, yaw) in radians for `rotation_from_rpy`; pitch in [-π/2, π/2]."""
    R = np.asarray(R, dtype=float)
    pitch = np.arctan2(-R[..., 2, 0], np.hypot(R[..., 0, 0], R[..., 1, 0]))
    gimbal = np.hypot(R[..., 0, 0], R[..., 1, 0]) < 1e-12
    roll = np.where(gimbal, 0.0, np.arctan2(R[..., 2, 1], R[..., 2, 2]))
    yaw = np.where(
        gimbal, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), np.arctan2(R[..., 1, 0], R[..., 0, 0])
    )
    return np.stack([roll, pitch, yaw], axis=-1)


def rotation_from_zyz(phi_rad, theta_rad, psi_rad) -> np.ndarray:
    """Euler z-y-z: R = Rz(φ) · Ry(θ) · Rz(ψ), as 4x4."""
    return rotz(phi_rad) @ roty(theta_rad) @ rotz(psi_rad)


def zyz_from_rotation(R) -> np.ndarray:
    """(φ, θ, ψ) in radians for `rotation_from_zyz`, θ in [0, π]."""
    R = np.asarray(R, dtype=float)
    theta = np.arctan2(np.hypot(R[..., 0, 2], R[..., 1, 2]), R[..., 2, 2])
    gimbal = np.hypot(R[..., 0, 2], R[..., 1, 2]) < 1e-12
    phi = np.where(gimbal, 0.0, np.arctan2(R[..., 1, 2], R[..., 0, 2]))
    psi = np.where(
        gimbal,
        np.arctan2(R[..., 1, 0], R[..., 0, 0]) * np.where(R[..., 2, 2] > 0, 1.0, -1.0),
        np.arctan2(R[..., 2, 1], -R[..., 2, 0]),
    )
    return np.stack([phi, theta, psi], axis=-1)


def angle_between_rad(Ra, Rb) -> np.ndarray:
    """The rotation angle of Ra^T Rb, in [0, π]."""
    Ra = np.asarray(Ra, dtype=float)[..., :3, :3]
    Rb = np.asarray(Rb, dtype=float)[..., :3, :3]
    c = (np.einsum("...ij,...ij->...", Ra, Rb) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def slerp_rotation(Ra, Rb, s) -> np.ndarray:
    """Rotations from Ra to Rb at fractions s (shape (N,)): Ra · exp(s · log(Ra^T Rb)), (N, 3, 3).

    Rb may also be a stack (N, 3, 3) (or (N, 4, 4)): one end rotation per fraction, for a goal that
    moves while the path is followed.
    """
    Ra = np.asarray(Ra, dtype=float)[:3, :3]
    Rb = np.asarray(Rb, dtype=float)[..., :3, :3]
    omega = so3_log(Ra.T @ Rb)
    return Ra @ so3_exp(np.asarray(s, dtype=float)[..., None] * omega)


class PoseError(ValueError):
    """A pose `validate_pose` refuses. `check` names the first check it fails: "shape",
    "finite", "homogeneous", "orthonormal" or "right-handed"; `off` is the largest entry of
    |RᵀR - I| (how far the rotation's columns are from unit vectors at right angles; NaN before
    the rotation is looked at), for a caller that words its own message."""

    def __init__(self, message: str, check: str, off: float = float("nan")):
        super().__init__(message)
        self.check = check
        self.off = off


def validate_pose(T, *, name: str = "pose", tol: float = 1e-6) -> np.ndarray:
    """Check a pose (4, 4) or stack (N, 4, 4): finite, homogeneous, orthonormal, right-handed.

    Returns it as a float array; raises `PoseError` (a ValueError) naming the first problem.
    """
    T = np.asarray(T, dtype=float)
    if T.ndim not in (2, 3) or T.shape[-2:] != (4, 4):
        raise PoseError(f"{name} must have shape (4, 4) or (N, 4, 4), got {T.shape}", "shape")
    if T.size == 0:
        return T
    if not np.isfinite(T).all():
        raise PoseError(f"{name} contains NaN or infinity", "finite")
    last = T[..., 3, :]
    if not (last == _HOMOGENEOUS_ROW).all() and np.abs(last - _HOMOGENEOUS_ROW).max() > tol:
        raise PoseError(
            f"{name} is not homogeneous: its last row must be (0, 0, 0, 1)", "homogeneous"
        )
    R = T[..., :3, :3]
    off = float(np.abs(R.swapaxes(-1, -2) @ R - _I3).max())
    rotation = f"{name} has a rotation part that is not orthonormal and right-handed"
    if off > tol:
        raise PoseError(rotation, "orthonormal", off)
    # Orthonormal columns leave det(R) = ±1; the sign tells a rotation from a reflection.
    if (np.linalg.det(R) < 0.0).any():
        raise PoseError(rotation, "right-handed", off)
    return T


_HOMOGENEOUS_ROW = np.array([0.0, 0.0, 0.0, 1.0])
_I3 = np.eye(3)
