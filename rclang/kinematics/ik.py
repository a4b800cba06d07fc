"""Closed-form inverse kinematics of a PUMA-structured arm in this modified-DH parameterization.

The structure required (`NoClosedForm` otherwise): six revolute joints; joint 2 perpendicular to
joint 1 and meeting it (a1 = 0, α1 = ±90°); joints 2 and 3 parallel (α2 = 0, β2 = 0); α3 = ±90°;
a spherical wrist (a4 = a5 = d5 = 0, α4 = α5 = ±90°). Frame 0 (α0, a0), the shoulder offset
d2 + d3, the elbow offset a3, d4, d6, the joint offsets θi, base and tool are general.

The solution strips base, tool, frame 0's constant part and d6 to reach the wrist centre p (in the
frame after Rot(x, α0)·Trans(x, a0)), then (σ = sign of a ±90° twist, D = d2 + d3,
L = hypot(a3, d4), φ = atan2(σ3·d4, a3)):

    ρ = ±sqrt(px² + py² - D²)            (sign: shoulder; ρ = 0 is the shoulder singularity)
    θ1 = atan2(py, px) - atan2(-σ1·D, ρ)
    h = σ1·(pz - d1),  cos(θ3 - φ) = (ρ² + h² - a2² - L²) / (2·a2·L)   (sign of the sine: elbow)
    θ2 = atan2(h, ρ) - atan2(L·sin(θ3 - φ), a2 + L·cos(θ3 - φ))
    M = (R_03·Rot(x, α3))ᵀ·R_06 = Rot(z, θ4)·Rot(x, α4)·Rot(z, θ5)·Rot(x, α5)·Rot(z, θ6)
    θ5 = atan2(±hypot(m13, m23), -σ4σ5·m33),  θ4 = atan2(σ5·m23/s5, σ5·m13/s5),
    θ6 = atan2(-σ4·m32/s5, σ4·m31/s5)

θ3 - φ = 0 or π are the elbow singularities (for Table 1: q3 = +92.7° stretched, -87.3° folded) and
s5 = 0 the wrist singularity, where only θ4 + θ6 (or θ4 - θ6) is defined: there q4 is taken from
`near` (or 0) and q6 completes the rotation.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from .config import ALL_CONFIGS, Config, configs_from_index
from .model import RobotModel
from .transforms import inv, rotx, rotz, validate_pose

__all__ = [
    "IK_REASONS",
    "IKResult",
    "NoClosedForm",
    "SingularityMargins",
    "ik_nominal",
    "ik_solutions",
    "singularity_margins",
]

#: The reason vocabulary of every IK result, in order of precedence when several apply:
#: `ok`; `too_far` (beyond the arm's reach); `too_close` (inside the cylinder of radius |d2 + d3|
#: about joint 1's axis, or closer to the shoulder than the folded arm); `joint_limit` (a joint
#: beyond its limits: `.joint` names it, 1-based, `.margin` < 0 says by how much, rad);
#: `shoulder_singular` (ρ < 1e-6 mm); `elbow_singular` (within 1e-9 rad of stretched or folded);
#: `wrist_singular` (|sin θ5| < 1e-9); `not_converged` (the iterative solver).
IK_REASONS: tuple[str, ...] = (
    "ok",
    "too_far",
    "too_close",
    "joint_limit",
    "shoulder_singular",
    "elbow_singular",
    "wrist_singular",
    "not_converged",
)
OK, TOO_FAR, TOO_CLOSE, JOINT_LIMIT, SHOULDER_SINGULAR, ELBOW_SINGULAR, WRIST_SINGULAR = range(7)
NOT_CONVERGED = 7
_REASON_ARRAY = np.array(IK_REASONS)

#: Closed-form singularity thresholds (CELL.md): where the formulas themselves become ill-defined.
WRIST_SINGULAR_SIN = 1e-9
ELBOW_SINGULAR_RAD = 1e-9
SHOULDER_SINGULAR_MM = 1e-6

_STRUCTURE_TOL = 1e-12


class NoClosedForm(ValueError):
    """The model lacks the PUMA structure that the closed-form solution needs."""


@dataclass(frozen=True, eq=False)
class IKResult:
    """One closed-form solution.

    Single pose: `q` (6,) rad, `ok` bool, `config` Config, `reason` str (`IK_REASONS`), `joint`
    int and `margin` float. Batched (N poses): `q` (N, 6), `ok` (N,), `config` (N,) object array
    of Config, `reason` (N,) str array, `joint` (N,), `margin` (N,).

    `joint` (1-based) is the joint closest to (or furthest beyond) its limits and `margin` its
    distance inside them in rad (negative: beyond); `joint` is 0 and `margin` NaN where no q
    exists (`too_far`, `too_close`, whose q is NaN).
    """

    q: np.ndarray
    ok: bool | np.ndarray
    config: Config | np.ndarray
    reason: str | np.ndarray
    joint: int | np.ndarray
    margin: float | np.ndarray


@dataclass(frozen=True, eq=False)
class SingularityMargins:
    """Distances from the three singularities: `wrist` = |sin θ5|, `elbow_rad` = distance of θ3
    from the stretched or folded angle, `shoulder_mm` = ρ, the wrist centre's distance from joint
    1's axis within the arm plane. Floats for q (6,), (N,) arrays for q (N, 6)."""

    wrist: float | np.ndarray
    elbow_rad: float | np.ndarray
    shoulder_mm: float | np.ndarray


@dataclass(frozen=True, eq=False)
class _Puma:
    """The constants of the closed form, read off a model once."""

    left: np.ndarray  # (4, 4): (base · Rot(x, α0) · Trans(x, a0))⁻¹
    right: np.ndarray  # (4, 4): tool⁻¹
    d1: float
    s1: float
    D: float
    a2: float
    L: float
    phi: float
    s3: float
    s4: float
    s5: float
    d6: float
    alpha4: float
    alpha5: float
    offsets: np.ndarray  # (6,) θ offsets
    limits: np.ndarray  # (6, 2)
    right_sign: float  # sign of ρ on the righty branch


#: How far a model may stray from the PUMA structure and still have singularity margins: a
#: calibrated arm (Table 1's errors are tenths of a degree and of a millimetre) qualifies.
_NEAR_STRUCTURE_TOL = {"rad": np.radians(5.0), "mm": 10.0}

_STRUCTURES: dict[bool, weakref.WeakKeyDictionary] = {
    True: weakref.WeakKeyDictionary(),
    False: weakref.WeakKeyDictionary(),
}


def _quarter_sign(alpha: float, what: str, tol: float) -> float:
    s = np.sin(alpha)
    if abs(np.cos(alpha)) > tol:
        raise NoClosedForm(f"no closed form: {what} must be ±90°, got {np.degrees(alpha):.6g}°")
    return float(np.sign(s))


def puma_structure(model: RobotModel, *, exact: bool = True) -> _Puma:
    """Check the PUMA structure of `model` and return the closed form's constants (cached).

    `exact=False` accepts a model within `_NEAR_STRUCTURE_TOL` of the structure (a calibrated
    arm): enough for singularity margins and configurations, not for the closed form.
    """
    cached = _STRUCTURES[exact].get(model)
    if cached is not None:
        return cached
    tol_rad = _STRUCTURE_TOL if exact else _NEAR_STRUCTURE_TOL["rad"]
    tol_mm = _STRUCTURE_TOL if exact else _NEAR_STRUCTURE_TOL["mm"]
    if model.n_joints != 6 or not np.all(model.revolute):
        raise NoClosedForm("no closed form: the PUMA solution needs six revolute joints")
    la = model.link_arrays
    alpha, a, d, beta = la["alpha_rad"], la["a_mm"], la["d_mm"], la["beta_rad"]
    zero = {"a1": a[1], "alpha2": alpha[2], "beta2": beta[2], "a4": a[4], "a5": a[5], "d5": d[4]}
    for name, value in zero.items():
        if abs(value) > (tol_rad if name.startswith(("alpha", "beta")) else tol_mm):
            raise NoClosedForm(
                f"no closed form: the PUMA solution needs {name} = 0 (joint 2 meeting joint 1, "
                f"joints 2 and 3 parallel, a spherical wrist), got {value:.6g}"
            )
    if abs(a[2]) <= _STRUCTURE_TOL:
        raise NoClosedForm("no closed form: the PUMA solution needs an upper arm (a2 != 0)")
    s1, s3, s4, s5 = (_quarter_sign(alpha[k], f"alpha{k}", tol_rad) for k in (1, 3, 4, 5))
    frame0 = rotx(alpha[0]) @ _trans_x(a[0])
    D = float(d[1] + d[2])
    right_sign = float(np.sign(s1 * D)) if D != 0.0 else 1.0
    st = _Puma(
        left=inv(model.base @ frame0),
        right=inv(model.tool),
        d1=float(d[0]),
        s1=s1,
        D=D,
        a2=float(a[2]),
        L=float(np.hypot(a[3], d[3])),
        phi=float(np.arctan2(s3 * d[3], a[3])),
        s3=s3,
        s4=s4,
        s5=s5,
        d6=float(d[5]),
        alpha4=float(alpha[4]),
        alpha5=float(alpha[5]),
        offsets=np.array(la["theta_rad"]),
        limits=np.array(model.joint_limits),
        right_sign=right_sign,
    )
    _STRUCTURES[exact][model] = st
    return st


def _trans_x(x: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = x
    return T


# ----- the closed form ---------------------------------------------------------------------------


def _solve(st: _Puma, R: np.ndarray, p: np.ndarray, arms: np.ndarray, q4_theta: np.ndarray):
    """All wrist solutions for the arm branches `arms` (A,) of frame-0'-to-6 poses R (N,3,3), p (N,3).

    Returns θ (N, 2A, 6) with columns ordered (arm0 noflip, arm0 flip, arm1 noflip, ...) and the
    reason code (N, 2A) of the closed form itself (reach and singularities; limits come later).
    `q4_theta` (N, 1) is θ4 to take at a wrist singularity.
    """
    w = p - st.d6 * R[:, :, 2]
    px, py, pz = w[:, 0:1], w[:, 1:2], w[:, 2:3]
    lefty = arms // 2
    below = arms % 2
    rho_sign = np.where(lefty == 1, -st.right_sign, st.right_sign)  # (A,)
    rho2 = px * px + py * py - st.D * st.D
    rho = np.sqrt(np.maximum(rho2, 0.0))
    vx = rho_sign * rho  # (N, A)
    theta1 = np.arctan2(py, px) - np.arctan2(-st.s1 * st.D, vx)
    h = st.s1 * (pz - st.d1)
    c = (rho2 + h * h - st.a2 * st.a2 - st.L * st.L) / (2.0 * st.a2 * st.L)  # (N, 1)
    reach = c * np.sign(st.a2)
    cc = np.clip(c, -1.0, 1.0)
    acos_c = np.arccos(cc)
    # "above" puts the elbow on the side of the shoulder-wrist line given by the sign convention
    # derived in config.py: sin(θ3 - φ) has the sign of -sgn(ρ)·σ1·sgn(a2).
    above_sign = -rho_sign * st.s1 * np.sign(st.a2)
    k_elbow = np.where(below == 1, -above_sign, above_sign)  # (A,)
    sin_e = k_elbow * np.sqrt(np.maximum(1.0 - cc * cc, 0.0))  # (N, A)
    theta3 = st.phi + k_elbow * acos_c
    ux = st.a2 + st.L * cc
    uy = st.L * sin_e
    theta2 = np.arctan2(h, vx) - np.arctan2(uy, ux)

    t23 = theta2 + theta3
    c1, s1_ = np.cos(theta1), np.sin(theta1)
    c23, s23 = np.cos(t23), np.sin(t23)
    n, o, a = R[:, None, :, 0], R[:, None, :, 1], R[:, None, :, 2]  # (N, 1, 3)
    sg1, sg3 = st.s1, st.s3
    # Columns of Q = R_03 · Rot(x, α3), frame 4's axes at θ4 = 0.
    m13 = c1 * c23 * a[..., 0] + s1_ * c23 * a[..., 1] + sg1 * s23 * a[..., 2]
    m23 = sg1 * sg3 * (s1_ * a[..., 0] - c1 * a[..., 1])
    q2x, q2y, q2z = sg3 * c1 * s23, sg3 * s1_ * s23, -sg1 * sg3 * c23
    m33 = q2x * a[..., 0] + q2y * a[..., 1] + q2z * a[..., 2]
    m31 = q2x * n[..., 0] + q2y * n[..., 1] + q2z * n[..., 2]
    m32 = q2x * o[..., 0] + q2y * o[..., 1] + q2z * o[..., 2]
    s5abs = np.hypot(m13, m23)
    theta5 = np.arctan2(s5abs, -st.s4 * st.s5 * m33)  # the flip branch: θ5 in [0, π]
    theta4 = np.arctan2(st.s5 * m23, st.s5 * m13)
    theta6 = np.arctan2(-st.s4 * m32, st.s4 * m31)

    N, A = vx.shape
    theta = np.empty((N, A, 2, 6))
    theta[..., 0] = theta1[..., None]
    theta[..., 1] = theta2[..., None]
    theta[..., 2] = theta3[..., None]
    theta[:, :, 0, 3] = theta4 + np.pi
    theta[:, :, 0, 4] = -theta5
    theta[:, :, 0, 5] = theta6 + np.pi
    theta[:, :, 1, 3] = theta4
    theta[:, :, 1, 4] = theta5
    theta[:, :, 1, 5] = theta6

    wrist_sing = s5abs < WRIST_SINGULAR_SIN
    if np.any(wrist_sing):
        _fill_singular_wrist(st, R, theta, wrist_sing, q4_theta)

    code = np.zeros((N, A), dtype=np.int8)
    code[wrist_sing] = WRIST_SINGULAR
    code[np.broadcast_to(np.minimum(acos_c, np.pi - acos_c) < ELBOW_SINGULAR_RAD, (N, A))] = (
        ELBOW_SINGULAR
    )
    code[np.broadcast_to(rho < SHOULDER_SINGULAR_MM, (N, A))] = SHOULDER_SINGULAR
    code[np.broadcast_to(reach < -1.0 - 1e-12, (N, A))] = TOO_CLOSE
    code[np.broadcast_to(reach > 1.0 + 1e-12, (N, A))] = TOO_FAR
    code[np.broadcast_to(rho2 < -1e-9, (N, A))] = TOO_CLOSE
    unreachable = code[..., None] == TOO_FAR
    unreachable |= code[..., None] == TOO_CLOSE
    theta[np.broadcast_to(unreachable[..., None], theta.shape)] = np.nan
    return theta.reshape(N, 2 * A, 6), np.repeat(code, 2, axis=1)


def _fill_singular_wrist(st: _Puma, R, theta, mask, q4_theta) -> None:
    """At s5 = 0 take θ4 from the hint and let θ6 complete the rotation (rows in `mask`)."""
    rows, arms = np.nonzero(mask)
    th = theta[rows, arms]  # (k, 2, 6)
    t23 = th[:, 0, 1] + th[:, 0, 2]
    Q = (
        rotz(th[:, 0, 0])[:, :3, :3]
        @ rotx(st.s1 * np.pi / 2)[:3, :3]
        @ rotz(t23)[:, :3, :3]
        @ rotx(st.s3 * np.pi / 2)[:3, :3]
    )
    M = Q.swapaxes(1, 2) @ R[rows]
    t4 = np.broadcast_to(q4_theta, (R.shape[0], 1))[rows, 0]
    for wrist in (0, 1):
        t5 = np.where(np.cos(th[:, wrist, 4]) >= 0.0, 0.0, np.pi)
        W = (
            rotz(t4)[:, :3, :3]
            @ rotx(st.alpha4)[:3, :3]
            @ rotz(t5)[:, :3, :3]
            @ rotx(st.alpha5)[:3, :3]
        )
        Z = W.swapaxes(1, 2) @ M
        th[:, wrist, 3] = t4
        th[:, wrist, 4] = t5
        th[:, wrist, 5] = np.arctan2(Z[:, 1, 0], Z[:, 0, 0])
    theta[rows, arms] = th


def _strip(st: _Puma, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frame 0' to frame 6 of world poses T (N, 4, 4): rotation (N, 3, 3), position (N, 3)."""
    Lr, Lp = st.left[:3, :3], st.left[:3, 3]
    Rr, Rp = st.right[:3, :3], st.right[:3, 3]
    RT = Lr @ T[:, :3, :3]
    R = RT @ Rr
    p = RT @ Rp + (T[:, :3, 3] @ Lr.T) + Lp
    return R, p


def _place_in_limits(q: np.ndarray, limits: np.ndarray, ref) -> np.ndarray:
    """Shift each joint by a multiple of 2π: nearest `ref` inside its limits when possible, else
    as little beyond them as possible (`ref` within the limits, or 0)."""
    lo, hi = limits[:, 0], limits[:, 1]
    two_pi = 2.0 * np.pi
    x = q + two_pi * np.rint((ref - q) * (1.0 / two_pi))
    # Nearest to ref but outside: one turn towards the range, if that fits or overshoots less.
    up = x + two_pi
    x = np.where((x < lo) & ((up <= hi) | (up - hi < lo - x)), up, x)
    down = x - two_pi
    return np.where((x > hi) & ((down >= lo) | (lo - down < x - hi)), down, x)


def _limit_margins(q: np.ndarray, limits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Worst joint (1-based) and its margin inside the limits (rad, negative beyond)."""
    m = np.minimum(q - limits[:, 0], limits[:, 1] - q)
    j = np.argmin(np.nan_to_num(m, nan=np.inf), axis=-1)
    margin = np.take_along_axis(m, j[..., None], axis=-1)[..., 0]
    joint = np.where(np.isnan(margin), 0, j + 1)
    return joint, margin


def _finish(st: _Puma, theta: np.ndarray, code: np.ndarray, ref) -> tuple:
    """Joint values in the model's convention, placed within limits; codes with `joint_limit`."""
    q = _place_in_limits(theta - st.offsets, st.limits, ref)
    joint, margin = _limit_margins(q, st.limits)
    beyond = (margin < 0.0) & (code != TOO_FAR) & (code != TOO_CLOSE)
    code = np.where(beyond, JOINT_LIMIT, code)
    return q, code, joint, margin


def _as_poses(T) -> tuple[np.ndarray, bool]:
    T = validate_pose(T, name="target pose")
    return (T[None], True) if T.ndim == 2 else (T, False)


def _as_near(near, N: int) -> np.ndarray | None:
    if near is None:
        return None
    near = np.asarray(near, dtype=float)
    if near.shape not in ((6,), (N, 6)) or not np.all(np.isfinite(near)):
        raise ValueError(f"near must be 6 finite joint values or ({N}, 6), got shape {near.shape}")
    return np.broadcast_to(near, (N, 6))


def _q4_hint(st: _Puma, near: np.ndarray | None, N: int) -> np.ndarray:
    if near is None:
        return np.full((N, 1), st.offsets[3])
    return near[:, 3:4] + st.offsets[3]


def _result(q, code, idx, joint, margin, single: bool) -> IKResult:
    if single:
        return IKResult(
            q=q[0],
            ok=bool(code[0] == OK),
            config=ALL_CONFIGS[int(idx[0])],
            reason=IK_REASONS[int(code[0])],
            joint=int(joint[0]),
            margin=float(margin[0]),
        )
    return IKResult(
        q=q,
        ok=code == OK,
        config=configs_from_index(idx),
        reason=_REASON_ARRAY[code],
        joint=joint,
        margin=margin,
    )


def _all_branches(st: _Puma, T: np.ndarray, near: np.ndarray | None):
    R, p = _strip(st, T)
    theta, code = _solve(st, R, p, np.arange(4), _q4_hint(st, near, len(T)))
    ref = 0.0 if near is None else near[:, None, :]
    return _finish(st, theta, code, ref)


def ik_solutions(model: RobotModel, T) -> tuple[IKResult, ...]:
    """All eight closed-form solutions for a world pose T of the tool point (4, 4).

    Order (righty, lefty) x (above, below) x (noflip, flip), i.e. `ALL_CONFIGS`. For T (N, 4, 4)
    each of the eight results holds arrays over N. Raises ValueError for a bad pose and
    `NoClosedForm` for a model without the PUMA structure.
    """
    st = puma_structure(model)
    T, single = _as_poses(T)
    q, code, joint, margin = _all_branches(st, T, None)
    return tuple(
        _result(q[:, b], code[:, b], np.full(len(T), b), joint[:, b], margin[:, b], single)
        for b in range(8)
    )


def ik_nominal(model: RobotModel, T, config: Config | str | None = None, near=None) -> IKResult:
    """One closed-form solution for a world pose T (4, 4), or one batched result for (N, 4, 4).

    By configuration (a `Config` or a string such as "righty,above,noflip"; the default), or, with
    `near` (6,) or (N, 6) and no `config`, the solution nearest to `near` in joint space among the
    eight (an `ok` one if any exists, else the nearest with joint values, else the first). With
    `near`, joints are shifted by multiples of 2π (within limits) to lie nearest to it, and at a
    wrist singularity q4 is taken from it (else q4 = 0).
    """
    st = puma_structure(model)
    T, single = _as_poses(T)
    near_b = _as_near(near, len(T))
    return _result(*_nominal_arrays(st, T, config, near_b), single)


def _nominal_arrays(st: _Puma, T: np.ndarray, config, near_b: np.ndarray | None):
    """`ik_nominal` as arrays over N: q (N, 6), code (N,), config index (N,), joint, margin."""
    N = len(T)
    if near_b is not None and config is None:
        q, code, joint, margin = _all_branches(st, T, near_b)
        dist = np.sum((q - near_b[:, None, :]) ** 2, axis=-1)
        cost = np.where(np.isnan(dist), 1e300, dist + np.where(code == OK, 0.0, 1e200))
        b = np.argmin(cost, axis=1)
        rows = np.arange(N)
        return q[rows, b], code[rows, b], b, joint[rows, b], margin[rows, b]
    cfg = Config.coerce(config)
    R, p = _strip(st, T)
    theta, code = _solve(st, R, p, np.array([cfg.index // 2]), _q4_hint(st, near_b, N))
    w = cfg.index % 2
    ref = 0.0 if near_b is None else near_b
    q, code, joint, margin = _finish(st, theta[:, w], code[:, w], ref)
    return q, code, np.full(N, cfg.index), joint, margin


# ----- singularity distances and the configuration of joint values -------------------------------


def _arm_geometry(st: _Puma, q: np.ndarray):
    """θ (…, 6), sin(θ3 - φ) and ρ's signed value (the wrist centre's forward reach) from q."""
    theta = q + st.offsets
    e = theta[..., 2] - st.phi
    ux = st.a2 + st.L * np.cos(e)
    uy = st.L * np.sin(e)
    t2 = theta[..., 1]
    vx = np.cos(t2) * ux - np.sin(t2) * uy
    return theta, e, vx


def singularity_margins(model: RobotModel, q) -> SingularityMargins:
    """How far joint values q (6,) or (N, 6) are from the wrist, elbow and shoulder singularities.

    Compare with CELL.md's thresholds (the planner refuses |sin θ5| < 0.02, 1°, 10 mm). A
    calibrated model (near the PUMA structure) is measured with its own lengths and offsets.
    """
    st = puma_structure(model, exact=False)
    q = _as_joints(q)
    theta, e, vx = _arm_geometry(st, q)
    x = np.mod(e, np.pi)
    wrist = np.abs(np.sin(theta[..., 4]))
    elbow = np.minimum(x, np.pi - x)
    rho = np.abs(vx)
    if q.ndim == 1:
        return SingularityMargins(float(wrist), float(elbow), float(rho))
    return SingularityMargins(wrist, elbow, rho)


def _as_joints(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (6,) or q.ndim not in (1, 2):
        raise ValueError(f"q must have shape (6,) or (N, 6), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("q contains NaN or infinity")
    return q
