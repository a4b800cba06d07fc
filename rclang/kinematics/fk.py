"""Forward kinematics, the geometric Jacobian and the paper's observation matrix H.

One code path serves a single configuration and a batch: every function takes q of shape (n,) or
(N, n) and loops only over the links, never over N.
"""

from __future__ import annotations

import numpy as np

from .model import RobotModel
from .transforms import skew

__all__ = ["fk", "fk_frames", "jacobian", "link_transforms", "observation_matrix"]


def _as_batch(model: RobotModel, q) -> tuple[np.ndarray, bool]:
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q2 = q[None, :] if single else q
    if q2.ndim != 2 or q2.shape[1] != model.n_joints:
        raise ValueError(
            f"q must have shape ({model.n_joints},) or (N, {model.n_joints}), got {q.shape}"
        )
    if not np.all(np.isfinite(q2)):
        raise ValueError("q contains NaN or infinity")
    return q2, single


def _joint_values(model: RobotModel, q2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """θ_i and d_i (N, n) for joint values q (N, n)."""
    la = model.link_arrays
    rev = model.revolute
    theta = la["theta_rad"] + np.where(rev, q2, 0.0)
    d = la["d_mm"] + np.where(rev, 0.0, q2)
    return theta, d


def link_transforms(model: RobotModel, q) -> np.ndarray:
    """T_i(q_i) for every link: (n, 4, 4) for q (n,), (N, n, 4, 4) for q (N, n)."""
    q2, single = _as_batch(model, q)
    theta, d = _joint_values(model, q2)
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    A = model.constant_link_parts
    # A · Rot(z, θ) · Trans(z, d), column by column.
    T = np.empty((*theta.shape, 4, 4))
    T[..., :, 0] = c * A[:, :, 0] + s * A[:, :, 1]
    T[..., :, 1] = c * A[:, :, 1] - s * A[:, :, 0]
    T[..., :, 2] = A[:, :, 2]
    T[..., :, 3] = d[..., None] * A[:, :, 2] + A[:, :, 3]
    return T[0] if single else T


def fk(model: RobotModel, q) -> np.ndarray:
    """World pose of the tool point: (4, 4) for q (n,), (N, 4, 4) for q (N, n). mm, rad."""
    q2, single = _as_batch(model, q)
    L = link_transforms(model, q2)
    T = model.base @ L[:, 0]
    for i in range(1, model.n_joints):
        T = T @ L[:, i]
    T = T @ model.tool
    return T[0] if single else T


def fk_frames(model: RobotModel, q) -> np.ndarray:
    """Every frame in the world: frame 0 (the base), frames 1..n, then the tool point.

    Shape (n + 2, 4, 4) for q (n,), (N, n + 2, 4, 4) for q (N, n).
    """
    q2, single = _as_batch(model, q)
    L = link_transforms(model, q2)
    N, n = q2.shape
    F = np.empty((N, n + 2, 4, 4))
    F[:, 0] = model.base
    for i in range(n):
        F[:, i + 1] = F[:, i] @ L[:, i]
    F[:, n + 1] = F[:, n] @ model.tool
    return F[0] if single else F


def _jacobian_from_frames(model: RobotModel, F: np.ndarray, frame: str) -> np.ndarray:
    n = model.n_joints
    z = F[:, 1 : n + 1, :3, 2]  # joint i moves about / along z of frame i
    o = F[:, 1 : n + 1, :3, 3]
    p_tool = F[:, n + 1, :3, 3]
    rev = model.revolute[None, :, None]
    v = np.where(rev, np.cross(z, p_tool[:, None, :] - o), z)
    w = np.where(rev, z, 0.0)
    J = np.concatenate([v, w], axis=-1).swapaxes(1, 2)  # (N, 6, n)
    if frame == "tool":
        Rt = F[:, n + 1, :3, :3].swapaxes(1, 2)
        J = np.concatenate([Rt @ J[:, :3], Rt @ J[:, 3:]], axis=1)
    return J


def jacobian(model: RobotModel, q, frame: str = "world") -> np.ndarray:
    """Geometric Jacobian of the tool point, rows (v, ω), columns per joint: (6, n) or (N, 6, n).

    `frame="world"` expresses v and ω in world axes (roboticstoolbox's `jacob0`), `"tool"` in the
    tool's axes (`jacobe`). Units: mm/rad (or mm/mm) for v, rad/rad (or rad/mm) for ω.
    """
    if frame not in ("world", "tool"):
        raise ValueError(f"frame must be 'world' or 'tool', got {frame!r}")
    q2, single = _as_batch(model, q)
    J = _jacobian_from_frames(model, fk_frames(model, q2), frame)
    return J[0] if single else J


def fk_and_jacobian(model: RobotModel, q, frame: str = "world") -> tuple[np.ndarray, np.ndarray]:
    """`fk` and `jacobian` from one pass over the frames (what iterative solvers need)."""
    q2, single = _as_batch(model, q)
    F = fk_frames(model, q2)
    J = _jacobian_from_frames(model, F, frame)
    T = F[:, -1]
    return (T[0], J[0]) if single else (T, J)


def _error_jacobians_G(model: RobotModel, q2: np.ndarray) -> np.ndarray:
    """G_i for every link (N, n, 6, 5), columns (δα, δa, δβ, δθ, δd), in frame i (MATH.md §2).

    On an ordinary link β = 0 and the β column is dropped later, which leaves the 4-column G.
    """
    theta, d = _joint_values(model, q2)
    beta = model.link_arrays["beta_rad"]
    ct, st = np.cos(theta), np.sin(theta)
    cb, sb = np.cos(beta), np.sin(beta)
    N, n = theta.shape
    G = np.zeros((N, n, 6, 5))
    G[..., 0, 0] = -st * cb * d
    G[..., 1, 0] = -ct * cb * d
    G[..., 3, 0] = ct * cb
    G[..., 4, 0] = -st * cb
    G[..., 5, 0] = sb
    G[..., 0, 1] = ct * cb
    G[..., 1, 1] = -st * cb
    G[..., 2, 1] = sb
    G[..., 0, 2] = ct * d
    G[..., 1, 2] = -st * d
    G[..., 3, 2] = st
    G[..., 4, 2] = ct
    G[..., 5, 3] = 1.0
    G[..., 2, 4] = 1.0
    return G


def _tool_frame_twist_maps(F: np.ndarray) -> np.ndarray:
    """t_J_i (N, k, 6, 6) carrying a small motion in frame i to the tool frame (MATH.md §3)."""
    Rt = F[:, -1:, :3, :3]
    pt = F[:, -1:, :3, 3]
    RtT = Rt.swapaxes(-1, -2)
    R = RtT @ F[:, :-1, :3, :3]
    p = np.einsum("nkij,nkj->nki", RtT, F[:, :-1, :3, 3] - pt)
    tJ = np.zeros((*R.shape[:2], 6, 6))
    tJ[..., :3, :3] = R
    tJ[..., :3, 3:] = skew(p) @ R
    tJ[..., 3:, 3:] = R
    return tJ


def observation_matrix(model: RobotModel, q) -> np.ndarray:
    """The paper's H in the tool frame: (6, P) for q (n,), (N, 6, P) for q (N, n).

    Columns follow `model.parameter_names()`; `H @ x` is the tool-frame small motion
    (dx, dy, dz, δx, δy, δz) that the errors x (mm, rad) cause, to first order (MATH.md §3).
    """
    q2, single = _as_batch(model, q)
    F = fk_frames(model, q2)
    N, n = q2.shape
    tJ = _tool_frame_twist_maps(F)  # frames 0..n
    link_cols = tJ[:, 1:] @ _error_jacobians_G(model, q2)  # (N, n, 6, 5)
    keep = np.ones((n, 5), dtype=bool)
    keep[:, 2] = model.link_arrays["parallel"]
    link_part = link_cols.transpose(0, 2, 1, 3)[:, :, keep]  # link-major, (α, a, [β], θ, d)
    H = np.concatenate([tJ[:, 0], link_part, np.broadcast_to(np.eye(6), (N, 6, 6))], axis=2)
    return H[0] if single else H
