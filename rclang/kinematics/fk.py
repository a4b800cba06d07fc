"""Forward kinematics, the geometric Jacobian and the paper's observation matrix H.

One code path serves a single configuration and a batch: every function takes q of shape (n,) or
(N, n) and loops only over the links, never over N.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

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


@dataclass(frozen=True, eq=False)
class _Chain:
    """The chain as constant factors between the joint motions, base folded into the first.

    world_T_tool = C_1 · M_1(q_1) · C_2 · M_2(q_2) ··· C_n · M_n(q_n) · tool, with
    M = Rot(z, θ) for a revolute joint (C_i = [base ·] A_i · Trans(z, d_i): the two commute) and
    M = Trans(z, d) for a prismatic one (C_i = [base ·] A_i · Rot(z, θ_i)). Stored transposed,
    because a pose is kept as its four columns and right-multiplication mixes columns.
    """

    factors_t: tuple[np.ndarray, ...]  # Cᵢᵀ (4, 4)
    variable: np.ndarray  # (n,) θ or d offsets that the joint values add to
    revolute: tuple[bool, ...]
    revolute_mask: np.ndarray
    all_revolute: bool
    tool_t: np.ndarray


_CHAINS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _chain(model: RobotModel) -> _Chain:
    cached = _CHAINS.get(model)
    if cached is not None:
        return cached
    la = model.link_arrays
    A = model.constant_link_parts
    factors = []
    for i, rev in enumerate(model.revolute):
        M = np.eye(4)
        if rev:
            M[2, 3] = la["d_mm"][i]
        else:
            c, s = np.cos(la["theta_rad"][i]), np.sin(la["theta_rad"][i])
            M[:2, :2] = [[c, -s], [s, c]]
        C = A[i] @ M
        factors.append(np.ascontiguousarray((model.base @ C if i == 0 else C).T))
    chain = _Chain(
        factors_t=tuple(factors),
        variable=np.where(model.revolute, la["theta_rad"], la["d_mm"]),
        revolute=tuple(bool(r) for r in model.revolute),
        revolute_mask=np.array(model.revolute),
        all_revolute=bool(np.all(model.revolute)),
        tool_t=np.ascontiguousarray(model.tool.T),
    )
    _CHAINS[model] = chain
    return chain


def _states(model: RobotModel, q2: np.ndarray, every: bool) -> np.ndarray:
    """World poses along the chain as column stacks S (4, 3, N): S[j] is column j (S[3] the origin).

    Right-multiplying a pose by a constant C is one matrix product, Cᵀ @ S; by Rot(z, θ) it mixes
    columns 0 and 1; by Trans(z, d) it adds d·column 2 to the origin. Returns the poses after every
    link and the tool, (n + 1, 4, 3, N) (`every`), or only the tool's (4, 3, N).
    """
    ch = _chain(model)
    N = q2.shape[0]
    n = len(ch.factors_t)
    var = (q2 + ch.variable).T  # (n, N)
    rev = ch.revolute_mask
    c = np.cos(var) if ch.all_revolute else np.where(rev[:, None], np.cos(var), 1.0)
    # (n, 2, 1, N): sin θ for column 0 and -sin θ for column 1 of the mixed pair.
    s = np.sin(var) if ch.all_revolute else np.where(rev[:, None], np.sin(var), 0.0)
    s = s[:, None, None, :] * _MIX_SIGN
    out = np.empty((n + 1 if every else 2, 4, 3, N))
    S = None
    for i, Ct in enumerate(ch.factors_t):
        Si = out[i if every else i % 2]
        if S is None:
            Si[...] = Ct[:, :3, None]
        else:
            np.matmul(Ct, S.reshape(4, -1), out=Si.reshape(4, -1))
        if ch.revolute[i]:
            pair = Si[:2]
            swapped = pair[::-1] * s[i]
            pair *= c[i]
            pair += swapped
        else:
            Si[3] += Si[2] * var[i]
        S = Si
    tool = out[-1] if every else out[1 - (n - 1) % 2]
    np.matmul(ch.tool_t, S.reshape(4, -1), out=tool.reshape(4, -1))
    return out if every else tool


_MIX_SIGN = np.array([1.0, -1.0])[:, None, None]


def _poses(S: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses from a column stack (4, 3, N)."""
    T = np.zeros((S.shape[2], 4, 4))
    T[:, :3, :] = S.transpose(2, 1, 0)
    T[:, 3, 3] = 1.0
    return T


def fk(model: RobotModel, q) -> np.ndarray:
    """World pose of the tool point: (4, 4) for q (n,), (N, 4, 4) for q (N, n). mm, rad."""
    q2, single = _as_batch(model, q)
    T = _poses(_states(model, q2, every=False))
    return T[0] if single else T


def fk_frames(model: RobotModel, q) -> np.ndarray:
    """Every frame in the world: frame 0 (the base), frames 1..n, then the tool point.

    Shape (n + 2, 4, 4) for q (n,), (N, n + 2, 4, 4) for q (N, n).
    """
    q2, single = _as_batch(model, q)
    F = _frames_from_states(model, _states(model, q2, every=True))
    return F[0] if single else F


def _frames_from_states(model: RobotModel, St: np.ndarray) -> np.ndarray:
    N = St.shape[3]
    F = np.zeros((N, len(St) + 1, 4, 4))
    F[:, 0] = model.base
    F[:, 1:, :3, :] = St.transpose(3, 0, 2, 1)
    F[:, 1:, 3, 3] = 1.0
    return F


def _jacobian_from_states(model: RobotModel, St: np.ndarray, frame: str) -> np.ndarray:
    """Geometric Jacobian (N, 6, n) from the column stacks St (n + 1, 4, 3, N) of `_states`."""
    n = model.n_joints
    z = St[:n, 2]  # (n, 3, N): joint i moves about / along z of frame i
    d = St[n, 3] - St[:n, 3]
    N = St.shape[3]
    Jc = np.empty((2, 3, n, N))  # (v | ω, axis, joint, sample), computed with N contiguous
    np.multiply(z[:, 1], d[:, 2], out=Jc[0, 0])
    Jc[0, 0] -= z[:, 2] * d[:, 1]
    np.multiply(z[:, 2], d[:, 0], out=Jc[0, 1])
    Jc[0, 1] -= z[:, 0] * d[:, 2]
    np.multiply(z[:, 0], d[:, 1], out=Jc[0, 2])
    Jc[0, 2] -= z[:, 1] * d[:, 0]
    Jc[1] = z.transpose(1, 0, 2)
    if not np.all(model.revolute):
        prismatic = ~model.revolute
        Jc[0, :, prismatic] = Jc[1, :, prismatic]
        Jc[1, :, prismatic] = 0.0
    J = Jc.transpose(3, 0, 1, 2)  # (N, 2, 3, n)
    if frame == "tool":
        Rt = St[n, :3].transpose(2, 0, 1)  # (N, 3, 3): R_toolᵀ
        J = Rt[:, None] @ J
    return J.reshape(N, 6, n)


def _check_frame(frame: str) -> None:
    if frame not in ("world", "tool"):
        raise ValueError(f"frame must be 'world' or 'tool', got {frame!r}")


def jacobian(model: RobotModel, q, frame: str = "world") -> np.ndarray:
    """Geometric Jacobian of the tool point, rows (v, ω), columns per joint: (6, n) or (N, 6, n).

    `frame="world"` expresses v and ω in world axes (roboticstoolbox's `jacob0`), `"tool"` in the
    tool's axes (`jacobe`). Units: mm/rad (or mm/mm) for v, rad/rad (or rad/mm) for ω.
    """
    _check_frame(frame)
    q2, single = _as_batch(model, q)
    J = _jacobian_from_states(model, _states(model, q2, every=True), frame)
    return J[0] if single else J


def fk_and_jacobian(model: RobotModel, q, frame: str = "world") -> tuple[np.ndarray, np.ndarray]:
    """`fk` and `jacobian` from one pass over the chain (what iterative solvers need)."""
    _check_frame(frame)
    q2, single = _as_batch(model, q)
    St = _states(model, q2, every=True)
    J = _jacobian_from_states(model, St, frame)
    T = _poses(St[-1])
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
