"""Forward kinematics, the geometric Jacobian and the paper's observation matrix H.

One code path serves a single configuration and a batch: every function takes q of shape (n,) or
(N, n) and loops only over the links (and over blocks of `_BLOCK` configurations), never over the
configurations one by one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import RobotModel
from .transforms import skew

__all__ = [
    "fk",
    "fk_frames",
    "jacobian",
    "link_transforms",
    "observation_matrix",
    "tip_observation_matrix",
]


def _as_batch(model: RobotModel, q) -> tuple[np.ndarray, bool]:
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q2 = q[None, :] if single else q
    if q2.ndim != 2 or q2.shape[1] != model.n_joints:
        raise ValueError(
            f"q must have shape ({model.n_joints},) or (N, {model.n_joints}), got {q.shape}"
        )
    if not np.isfinite(q2).all():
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
    M = Trans(z, d) for a prismatic one (C_i = [base ·] A_i · Rot(z, θ_i)).

    A pose is kept as its four columns (3 components each, over the batch: S (4, 3, N)). Right-
    multiplying by C_i gives columns A = C_iᵀ @ S; the joint's motion then mixes them with weights
    that depend on q_i only: a revolute joint gives (c·A0 + s·A1, c·A1 - s·A0, A2, A3), a prismatic
    one (A0, A1, A2, A3 + d·A2). Both are "six rows U = G_i @ S, the first four weighted by
    (c, c, s, s), then summed back to four columns by K_i" (a prismatic joint has c = 1, s = d), so
    each link costs one 6x6 product of the weighted rows V and one weighting:
    V_i = (G_i @ K_{i-1}) @ V_{i-1} · W_i, and S_i = K_i @ V_i.
    """

    first: np.ndarray  # (6, 3, 1): G_1 applied to the identity's columns
    factors: tuple[np.ndarray, ...]  # G_i @ K_{i-1} (6, 6) for links 2..n
    tool: np.ndarray  # (4, 6): toolᵀ @ K_n, the tool's columns from V_n
    phases: np.ndarray  # (n, 2, 1, 1): the offsets θ_i + (π/2, 0), or (·, d_i) if prismatic
    revolute_mask: np.ndarray
    all_revolute: bool


_G_REVOLUTE = np.array([0, 1, 1, 0, 2, 3]), np.array([1, 1, 1, -1, 1, 1.0])
_G_PRISMATIC = np.array([0, 1, 2, 0, 2, 3]), np.array([1, 1, 1, 0, 1, 1.0])
_K_REVOLUTE = np.array(
    [[1, 0, 1, 0, 0, 0], [0, 1, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1.0]]
)
_K_PRISMATIC = np.array(
    [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 1, 0, 0, 1.0]]
)


def _chain(model: RobotModel) -> _Chain:
    cached = model._solver_cache.get("chain")
    if cached is not None:
        return cached
    la = model.link_arrays
    A = model.constant_link_parts
    G, K = [], []
    for i, rev in enumerate(model.revolute):
        M = np.eye(4)
        if rev:
            M[2, 3] = la["d_mm"][i]
        else:
            c, s = np.cos(la["theta_rad"][i]), np.sin(la["theta_rad"][i])
            M[:2, :2] = [[c, -s], [s, c]]
        C = A[i] @ M
        Ct = (model.base @ C if i == 0 else C).T
        rows, signs = _G_REVOLUTE if rev else _G_PRISMATIC
        G.append(Ct[rows] * signs[:, None])
        K.append(_K_REVOLUTE if rev else _K_PRISMATIC)
    chain = _Chain(
        first=G[0][:, :3, None],
        factors=tuple(G[i] @ K[i - 1] for i in range(1, len(G))),
        tool=model.tool.T @ K[-1],
        phases=_phases(model).reshape(-1, 2, 1, 1),
        revolute_mask=np.array(model.revolute),
        all_revolute=bool(np.all(model.revolute)),
    )
    model._solver_cache["chain"] = chain
    return chain


def _phases(model: RobotModel) -> np.ndarray:
    la = model.link_arrays
    rev = model.revolute
    return np.stack(
        [
            np.where(rev, la["theta_rad"] + np.pi / 2, 0.0),
            np.where(rev, la["theta_rad"], la["d_mm"]),
        ],
        axis=1,
    )


def _states(
    model: RobotModel, q2: np.ndarray, keep: slice | None
) -> tuple[np.ndarray | None, np.ndarray]:
    """One pass down the chain for joint values q2 (N, n): (V, S).

    S (4, 3, N) is the tool's pose as a column stack (S[j] is column j, S[3] the origin). With
    `keep` (`_FRAME_ROWS` or `_AXIS_ROWS`), V (n, k, 3, N) holds those of every link's weighted
    rows (see `_Chain`): `_AXIS_ROWS` are frame i's z axis and, for a revolute joint, its origin,
    which is all the Jacobian needs; `_frames` makes whole frames of `_FRAME_ROWS`.
    """
    N = len(q2)
    if N <= _BLOCK:
        V, S = _states_block(model, q2, keep is not None)
        return (None if keep is None else V[:, keep]), S
    n = model.n_joints
    V = None if keep is None else np.empty((n, len(range(6)[keep]), 3, N))
    S = np.empty((4, 3, N))
    for lo in range(0, N, _BLOCK):
        hi = min(lo + _BLOCK, N)
        Vb, S[..., lo:hi] = _states_block(model, q2[lo:hi], keep is not None)
        if keep is not None:
            V[..., lo:hi] = Vb[:, keep]
    return V, S


_FRAME_ROWS = slice(0, 6)
_AXIS_ROWS = slice(4, 6)

#: Configurations per pass down the chain. A block keeps each link's 6 x 3·_BLOCK product in the
#: cache and below the size at which BLAS starts threads, which for such thin products cost more
#: than they bring (and much more on a loaded machine).
_BLOCK = 1024


def _states_block(model: RobotModel, q2: np.ndarray, every: bool):
    """`_states` for one block: every link's rows V (n, 6, 3, N) if `every`, and S."""
    ch = _chain(model)
    N = q2.shape[0]
    n = len(ch.phases)
    # (n, 2, 1, N): per link the weights (c, s) of rows 0-1 and 2-3, as one sine: c = sin(θ + π/2).
    # A prismatic joint has c = 1 and s = d.
    var = q2.T[:, None, None, :] + ch.phases
    W = np.sin(var)
    if not ch.all_revolute:
        prismatic = ~ch.revolute_mask
        W[prismatic, 0] = 1.0
        W[prismatic, 1] = var[prismatic, 1]
    V = np.empty((n if every else 2, 6, 3 * N))
    V.reshape(len(V), 6, 3, N)[0] = ch.first
    weighted = V.reshape(len(V), 3, 6, N)[:, :2]  # rows 0-1 (weight c) and 2-3 (weight s)
    np.multiply(weighted[0], W[0], out=weighted[0])
    prev = V[0]
    for i, (F, w) in enumerate(zip(ch.factors, W[1:], strict=True), start=1):
        k = i if every else i % 2
        np.matmul(F, prev, out=V[k])
        np.multiply(weighted[k], w, out=weighted[k])
        prev = V[k]
    S = (ch.tool @ prev).reshape(4, 3, N)
    return (V.reshape(n, 6, 3, N) if every else None), S


def _poses(S: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses from a column stack (4, 3, N)."""
    T = np.zeros((S.shape[2], 4, 4))
    T[:, :3, :] = S.transpose(2, 1, 0)
    T[:, 3, 3] = 1.0
    return T


def fk(model: RobotModel, q) -> np.ndarray:
    """World pose of the tool point: (4, 4) for q (n,), (N, 4, 4) for q (N, n). mm, rad."""
    q2, single = _as_batch(model, q)
    T = _poses(_states(model, q2, None)[1])
    return T[0] if single else T


def fk_frames(model: RobotModel, q) -> np.ndarray:
    """Every frame in the world: frame 0 (the base), frames 1..n, then the tool point.

    Shape (n + 2, 4, 4) for q (n,), (N, n + 2, 4, 4) for q (N, n).
    """
    q2, single = _as_batch(model, q)
    F = _frames(model, *_states(model, q2, _FRAME_ROWS))
    return F[0] if single else F


def _frames(model: RobotModel, V: np.ndarray, S: np.ndarray) -> np.ndarray:
    """(N, n + 2, 4, 4) frames from the rows V and the tool's columns S of `_states`: frame i's
    columns are K_i @ V_i, (V0 + V2, V1 + V3, V4, V5) for a revolute joint and
    (V0, V1, V4, V5 + V2) for a prismatic one."""
    n, N = len(V), S.shape[2]
    rev = model.revolute
    cols = np.empty((n + 1, 4, 3, N))
    cols[:n, 0:2] = V[:, 0:2]
    cols[:n][rev, 0:2] += V[rev, 2:4]
    cols[:n, 2:4] = V[:, 4:6]
    cols[:n][~rev, 3] += V[~rev, 2]
    cols[n] = S
    F = np.zeros((N, n + 2, 4, 4))
    F[:, 0] = model.base
    F[:, 1:, :3, :] = cols.transpose(3, 0, 2, 1)
    F[:, 1:, 3, 3] = 1.0
    return F


#: z x d as one product of two gathered copies: (z1, z2, z0, z2, z0, z1) * (d2, d0, d1, d1, d2, d0).
_CROSS_Z = np.array([1, 2, 0, 2, 0, 1])
_CROSS_D = np.array([2, 0, 1, 1, 2, 0])


def _jacobian_from_states(
    model: RobotModel, A: np.ndarray, S: np.ndarray, frame: str
) -> np.ndarray:
    """Geometric Jacobian (N, 6, n) from the `_AXIS_ROWS` A and the tool's columns S of `_states`."""
    n, N = len(A), S.shape[2]
    z = A[:, 0]  # (n, 3, N): joint i moves about / along z of frame i
    Jc = np.empty((n, 2, 3, N))  # (joint, v | ω, axis, sample), computed with N contiguous
    # z x d block by block, as `_states` goes: a whole batch's gathered copies leave the cache
    # and cost three times as much.
    for lo in range(0, N, _BLOCK):
        b = slice(lo, lo + _BLOCK)
        d = S[3, :, b] - A[:, 1, :, b]  # from frame i's origin (a revolute joint's) to the tool
        zd = z[..., b].take(_CROSS_Z, axis=1)
        zd *= d.take(_CROSS_D, axis=1)
        np.subtract(zd[:, :3], zd[:, 3:], out=Jc[:, 0, :, b])
    Jc[:, 1] = z
    if not _chain(model).all_revolute:
        prismatic = ~model.revolute
        Jc[prismatic, 0] = Jc[prismatic, 1]
        Jc[prismatic, 1] = 0.0
    J = Jc.transpose(3, 1, 2, 0)  # (N, 2, 3, n)
    if frame == "tool":
        Rt = S[:3].transpose(2, 0, 1)  # (N, 3, 3): R_toolᵀ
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
    J = _jacobian_from_states(model, *_states(model, q2, _AXIS_ROWS), frame)
    return J[0] if single else J


def fk_and_jacobian(model: RobotModel, q, frame: str = "world") -> tuple[np.ndarray, np.ndarray]:
    """`fk` and `jacobian` from one pass over the chain (what iterative solvers need)."""
    _check_frame(frame)
    q2, single = _as_batch(model, q)
    A, S = _states(model, q2, _AXIS_ROWS)
    J = _jacobian_from_states(model, A, S, frame)
    T = _poses(S)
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


def _world_tip_motion_maps(F: np.ndarray) -> np.ndarray:
    """(N, k, 3, 6) carrying a small motion (d, δ) in frame i to the world tip's displacement,
    R_i d + (R_i δ) × (p_tip - o_i): the position rows of t_J_i rotated into the world."""
    R = F[:, :-1, :3, :3]
    r = F[:, -1:, :3, 3] - F[:, :-1, :3, 3]
    maps = np.empty((*R.shape[:2], 3, 6))
    maps[..., :3] = R
    maps[..., 3:] = -skew(r) @ R
    return maps


def _columns(model: RobotModel, q2: np.ndarray, maps: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """H's columns in `parameter_names()` order from the maps of frames 0..n (N, n + 1, k, 6)
    and the tool block (N, k, 6): base, then the links' (α, a, [β], θ, d), then the tool."""
    n = q2.shape[1]
    link_cols = maps[:, 1:] @ _error_jacobians_G(model, q2)  # (N, n, k, 5)
    keep = np.ones((n, 5), dtype=bool)
    keep[:, 2] = model.link_arrays["parallel"]
    link_part = link_cols.transpose(0, 2, 1, 3)[:, :, keep]  # link-major
    return np.concatenate([maps[:, 0], link_part, tool], axis=2)


def observation_matrix(model: RobotModel, q) -> np.ndarray:
    """The paper's H in the tool frame: (6, P) for q (n,), (N, 6, P) for q (N, n).

    Columns follow `model.parameter_names()`; `H @ x` is the tool-frame small motion
    (dx, dy, dz, δx, δy, δz) that the errors x (mm, rad) cause, to first order (MATH.md §3).
    """
    q2, single = _as_batch(model, q)
    F = fk_frames(model, q2)
    tJ = _tool_frame_twist_maps(F)  # frames 0..n
    H = _columns(model, q2, tJ, np.broadcast_to(np.eye(6), (len(q2), 6, 6)))
    return H[0] if single else H


def tip_observation_matrix(model: RobotModel, q) -> tuple[np.ndarray, np.ndarray]:
    """The world tip positions, (3,) or (N, 3) mm, and the position rows of H in world axes,
    world_R_tool · H[0:3], (3, P) or (N, 3, P): what tip measurements observe.

    Built in the world directly (less work than rotating the tool-frame H back), from
    the one pass over the chain that gives the tips.
    """
    q2, single = _as_batch(model, q)
    F = fk_frames(model, q2)
    R_tool = F[:, -1, :3, :3]
    tool = np.concatenate([R_tool, np.zeros_like(R_tool)], axis=2)
    J = _columns(model, q2, _world_tip_motion_maps(F), tool)
    tip = F[:, -1, :3, 3]
    return (tip[0], J[0]) if single else (tip, J)
