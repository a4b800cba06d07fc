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
    "WristReach",
    "ik_nominal",
    "ik_solutions",
    "singularity_margins",
    "wrist_reach",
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

    def clear_of(self, wrist: float, elbow_rad: float, shoulder_mm: float) -> bool | np.ndarray:
        """Every margin at least the given one (bool, or (N,) bool)."""
        return (
            (self.wrist >= wrist)
            & (self.elbow_rad >= elbow_rad)
            & (self.shoulder_mm >= shoulder_mm)
        )


@dataclass(frozen=True, eq=False)
class _Puma:
    """The constants of the closed form, read off a model once.

    Each field broadcasts against the solver's arrays (…, B) over poses and branches: 0-d arrays,
    (8,) branch tables and (6, 1, 1) joint tables for one model; for several models solved in one
    pass (`_stacked`) the same fields carry a model axis.
    """

    left: np.ndarray  # (4, 4): (base · Rot(x, α0) · Trans(x, a0))⁻¹
    right: (
        np.ndarray
    )  # (4, 4): tool⁻¹ · Trans(z, -d6), so left · T · right sits at the wrist centre
    # Scalars are 0-d arrays: numpy combines those with small arrays faster than Python floats.
    s1: np.ndarray  # signs of the ±90° twists α1, α3
    s3: np.ndarray
    D2: np.ndarray  # (d2 + d3)²
    mD: np.ndarray  # -σ1·(d2 + d3)
    s1d1: np.ndarray  # σ1·d1
    a2: np.ndarray
    L: np.ndarray
    phi: np.ndarray
    C0: np.ndarray  # a2² + L²
    C1: np.ndarray  # 1 / (2·a2·L)
    sgn_a2: np.ndarray
    alpha4: np.ndarray
    alpha5: np.ndarray
    # Per-branch sign tables (8,), in ALL_CONFIGS order:
    kr: np.ndarray  # sign of ρ (shoulder)
    ke: np.ndarray  # sign of sin(θ3 - φ) (elbow)
    kw4: np.ndarray  # θ4 = atan2(kw4·m23', kw5·m13): kw4 = kw·σ5·(-σ1σ3), m23 = -σ1σ3·a'y
    kw5: np.ndarray  # kw·σ5, with kw = -1 noflip (θ5 < 0), +1 flip
    kw: np.ndarray
    k5x: np.ndarray  # -σ4σ5σ3: θ5's cosine from v3 = m33 / σ3
    k6: np.ndarray  # (8, 2): θ6 = atan2(k6[1]·v2, k6[0]·v1)
    arm_offsets: np.ndarray  # (3,) what q2, q3, q5 add to give θ2, θ3 - φ, θ5
    # Joint tables (6, 1, 1), joint-major like the solver's θ (6, …, B):
    offsets: np.ndarray  # θ offsets
    lower: np.ndarray  # joint limits
    upper: np.ndarray
    turn_up_below: np.ndarray  # a joint below this moves up a turn (see `_place_in_limits`)
    turn_down_above: np.ndarray


#: How far a model may stray from the PUMA structure and still have singularity margins: a
#: calibrated arm (Table 1's errors are tenths of a degree and of a millimetre) qualifies.
_NEAR_STRUCTURE_TOL = {"rad": np.radians(5.0), "mm": 10.0}

_BRANCH_SHOULDER = np.array([1.0, 1, 1, 1, -1, -1, -1, -1])  # righty +, lefty -
_BRANCH_ELBOW = np.array([1.0, 1, -1, -1, 1, 1, -1, -1])  # above +, below -
_BRANCH_WRIST = np.array([-1.0, 1, -1, 1, -1, 1, -1, 1])  # noflip -, flip +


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
    key = "puma" if exact else "near-puma"
    cached = model._solver_cache.get(key)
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
    frame0 = rotx(alpha[0])  # Rot(x, α0) · Trans(x, a0)
    frame0[0, 3] = a[0]
    D = float(d[1] + d[2])
    a2 = float(a[2])
    L = float(np.hypot(a[3], d[3]))
    phi = float(np.arctan2(s3 * d[3], a[3]))
    right_sign = float(np.sign(s1 * D)) if D != 0.0 else 1.0
    kr = right_sign * _BRANCH_SHOULDER
    # "above" puts the elbow on the side of the shoulder-wrist line given by the sign convention
    # derived in config.py: sin(θ3 - φ) has the sign of -sgn(ρ)·σ1·sgn(a2).
    ke = -kr * s1 * np.sign(a2) * _BRANCH_ELBOW
    kw = _BRANCH_WRIST
    lower, upper = (np.array(model.joint_limits[:, k]) for k in (0, 1))
    middle = (lower + upper) / 2.0
    st = _Puma(
        left=inv(model.base @ frame0),
        right=inv(model.tool) @ _trans_z(-float(d[5])),
        s1=np.array(s1),
        s3=np.array(s3),
        D2=np.array(D * D),
        mD=np.array(-s1 * D),
        s1d1=np.array(s1 * float(d[0])),
        a2=np.array(a2),
        L=np.array(L),
        phi=np.array(phi),
        C0=np.array(a2 * a2 + L * L),
        C1=np.array(1.0 / (2.0 * a2 * L)),
        sgn_a2=np.array(np.sign(a2)),
        alpha4=np.array(float(alpha[4])),
        alpha5=np.array(float(alpha[5])),
        kr=kr,
        ke=ke,
        kw4=kw * s5 * -(s1 * s3),
        kw5=kw * s5,
        kw=kw,
        k5x=np.full(8, -s4 * s5 * s3),
        k6=np.stack([kw * s4 * s3, -kw * s4 * s3], axis=1),
        arm_offsets=la["theta_rad"][[1, 2, 4]] - np.array([0.0, phi, 0.0]),
        offsets=_joint_major(la["theta_rad"]),
        lower=_joint_major(lower),
        upper=_joint_major(upper),
        turn_up_below=_joint_major(np.minimum(lower, middle - np.pi)),
        turn_down_above=_joint_major(np.maximum(upper, middle + np.pi)),
    )
    model._solver_cache[key] = st
    return st


def _joint_major(values) -> np.ndarray:
    """(6, 1, 1) from six joint values, to broadcast against θ (6, …, B)."""
    return np.array(values, dtype=float).reshape(-1, 1, 1)


_JOINT_TABLES = ("offsets", "lower", "upper", "turn_up_below", "turn_down_above")


def _stacked(structures: tuple[_Puma, ...]) -> _Puma:
    """Several models' constants with a model axis, for one pass over (M, N, B) arrays (joint
    tables: (6, M, N, B))."""
    fields = {}
    for name in _Puma.__dataclass_fields__:
        v = np.stack([np.asarray(getattr(st, name), dtype=float) for st in structures])
        if name in ("left", "right"):
            v = v[:, None]  # (M, 1, 4, 4) against poses (M, N, 4, 4)
        elif name in _JOINT_TABLES:
            v = v.transpose(1, 0, 2, 3)  # (6, M, 1, 1)
        elif name == "arm_offsets":
            v = v[:, None, None]  # (M, 1, 1, 3) against joint values (M, N, B, 6)
        elif name == "k6":
            v = v[:, None]  # (M, 1, 8, 2)
        elif v.ndim == 2:
            v = v[:, None]  # (M, 1, 8) branch tables against (M, N, B)
        else:
            v = v[:, None, None]  # (M, 1, 1)
        fields[name] = v
    return _Puma(**fields)


def _trans_z(z: float) -> np.ndarray:
    T = np.eye(4)
    T[2, 3] = z
    return T


# ----- the closed form ---------------------------------------------------------------------------


def _solve(st: _Puma, TW: np.ndarray, sel: slice, q4_theta) -> tuple[np.ndarray, np.ndarray]:
    """θ (6, …, B), joint-major, and the closed form's own reason code (…, B) for wrist-centre
    poses TW (…, 4, 4) (`left · T · right`), on the branches `sel` of ALL_CONFIGS (all eight or
    one).

    All branches in one pass: the shoulder, elbow and wrist choices are sign tables over the
    branch axis. The code covers reach and singularities; limits come later. `q4_theta`
    (broadcasting to (…, 1)) is θ4 to take at a wrist singularity. For a single pose numpy's cost
    per call dominates, so θ is joint-major (each joint's row written contiguously) and the codes
    other than `ok` are worked out only for a batch that has some.
    """
    px, py, pz = TW[..., 0, 3:], TW[..., 1, 3:], TW[..., 2, 3:]  # (…, 1)
    rho2 = px * px + py * py - st.D2
    h = st.s1 * pz - st.s1d1
    c = (rho2 + h * h - st.C0) * st.C1  # cos(θ3 - φ), (…, 1)
    cc = np.minimum(np.maximum(c, _MINUS_ONE), _ONE)
    rho = np.sqrt(np.maximum(rho2, _ZERO))
    vx = st.kr[..., sel] * rho  # (…, B)
    e = st.ke[..., sel] * np.arccos(cc)  # θ3 - φ
    theta = np.empty((6, *vx.shape))
    np.subtract(np.arctan2(py, px), np.arctan2(st.mD, vx), out=theta[0])
    np.subtract(np.arctan2(h, vx), np.arctan2(st.L * np.sin(e), st.a2 + st.L * cc), out=theta[1])
    np.add(e, st.phi, out=theta[2])
    t23 = theta[1] + theta[2]
    c1, s1_, c23, s23 = np.cos(theta[0]), np.sin(theta[0]), np.cos(t23), np.sin(t23)

    # The wrist: R's rows turned by -θ1 about z, then by θ23 in the arm plane, give the entries of
    # M = (R_03·Rot(x, α3))ᵀ·R_06 that θ4..θ6 need.
    R = TW[..., None, :3, :3]  # (…, 1, 3, 3)
    r0, r1, r2 = R[..., 0, :], R[..., 1, :], R[..., 2, :]
    rx = c1[..., None] * r0 + s1_[..., None] * r1  # (…, B, 3): (n'x, o'x, a'x)
    ay = c1 * r1[..., 2] - s1_ * r0[..., 2]  # a'y
    m13 = c23 * rx[..., 2] + (st.s1 * s23) * r2[..., 2]
    v = s23[..., None] * rx - (st.s1 * c23)[..., None] * r2  # (m31, m32, m33) / σ3
    y4 = st.kw4[..., sel] * ay
    x4 = st.kw5[..., sel] * m13
    s5abs = np.hypot(y4, x4)
    np.arctan2(y4, x4, out=theta[3])
    np.arctan2(st.kw[..., sel] * s5abs, st.k5x[..., sel] * v[..., 2], out=theta[4])
    k6 = v[..., :2] * st.k6[..., sel, :]
    np.arctan2(k6[..., 1], k6[..., 0], out=theta[5])

    wrist_sing = s5abs < WRIST_SINGULAR_SIN
    # Unreachable poses are among these too: |c| > 1 clips to |cc| = 1, and ρ² < 0 gives ρ = 0.
    elbow_sing = np.abs(cc) >= _ELBOW_SINGULAR_COS
    shoulder_sing = rho < SHOULDER_SINGULAR_MM
    if not (elbow_sing | shoulder_sing | wrist_sing).any():
        return theta, np.zeros(wrist_sing.shape, dtype=np.intp)
    if wrist_sing.any():
        _fill_singular_wrist(st, TW, theta, wrist_sing, q4_theta)
    # Reasons of the closed form itself, the later ones taking precedence.
    code = np.where(wrist_sing, WRIST_SINGULAR, OK)
    code = np.where(elbow_sing, ELBOW_SINGULAR, code)
    code = np.where(shoulder_sing, SHOULDER_SINGULAR, code)
    reach = c * st.sgn_a2
    inside = rho2 < -1e-9
    # Beyond reach is the first thing to say of a pose that is also inside the shoulder cylinder.
    code = np.where((reach < -1.0 - 1e-12) | inside, TOO_CLOSE, code)
    code = np.where(reach > 1.0 + 1e-12, TOO_FAR, code)
    unreachable = (np.abs(c) > 1.0 + 1e-12) | inside
    theta[:, np.broadcast_to(unreachable, code.shape)] = np.nan
    return theta, code


_ZERO, _ONE, _MINUS_ONE = np.array(0.0), np.array(1.0), np.array(-1.0)

#: |cos(θ3 - φ)| at or beyond this counts as stretched or folded: within ELBOW_SINGULAR_RAD, or
#: closer than a pose resolves in float64 (its rounding moves cos(θ3 - φ) by a few ulps there,
#: the angle by about 3e-8 rad; 8 ulps is about 6e-8 rad).
_ELBOW_SINGULAR_COS = min(float(np.cos(ELBOW_SINGULAR_RAD)), 1.0 - 8.0 * np.finfo(float).eps)


def _fill_singular_wrist(st: _Puma, TW, theta, mask, q4_theta) -> None:
    """At s5 = 0 take θ4 from the hint and let θ6 complete the rotation (entries in `mask`)."""

    # Constants and poses of the singular entries, broadcast to the solver's (…, B) shape.
    def at(x):
        return np.broadcast_to(x, mask.shape)[mask]

    th = theta[:, mask]  # (6, k)
    R = np.broadcast_to(TW[..., None, :3, :3], (*mask.shape, 3, 3))[mask]
    s1, s3 = at(st.s1), at(st.s3)
    Q = (
        rotz(th[0])[:, :3, :3]
        @ rotx(s1 * np.pi / 2)[:, :3, :3]
        @ rotz(th[1] + th[2])[:, :3, :3]
        @ rotx(s3 * np.pi / 2)[:, :3, :3]
    )
    M = Q.swapaxes(1, 2) @ R
    t4 = at(q4_theta)
    t5 = np.where(np.cos(th[4]) >= 0.0, 0.0, np.pi)
    W = (
        rotz(t4)[:, :3, :3]
        @ rotx(at(st.alpha4))[:, :3, :3]
        @ rotz(t5)[:, :3, :3]
        @ rotx(at(st.alpha5))[:, :3, :3]
    )
    Z = W.swapaxes(1, 2) @ M
    th[3] = t4
    th[4] = t5
    th[5] = np.arctan2(Z[:, 1, 0], Z[:, 0, 0])
    theta[:, mask] = th


def _place_in_limits(st: _Puma, q: np.ndarray, ref) -> np.ndarray:
    """Shift each joint of q (6, …) by a multiple of 2π: nearest `ref` inside its limits when
    possible, else as little beyond them as possible (`ref` within the limits, or 0).

    From the turn nearest `ref`, a joint below its lower limit moves up a turn when that fits or
    overshoots the upper limit by less, i.e. when it lies below min(lower, middle - π); above the
    upper limit likewise, down a turn.
    """
    x = q + _TWO_PI * np.rint((ref - q) * _INV_TWO_PI)
    x += (x < st.turn_up_below) * _TWO_PI
    x -= (x > st.turn_down_above) * _TWO_PI
    return x


_TWO_PI = np.array(2.0 * np.pi)
_INV_TWO_PI = np.array(0.5 / np.pi)


def _limit_margins(q: np.ndarray, lower, upper, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Worst joint (1-based, 0 where q is NaN) and its margin inside the limits (rad, < 0 beyond),
    over the joint axis `axis` of q."""
    m = np.minimum(q - lower, upper - q)
    margin = m.min(axis=axis)
    return (m.argmin(axis=axis) + 1) * (margin == margin), margin


def _finish(st: _Puma, theta: np.ndarray, code: np.ndarray, ref) -> tuple:
    """Joint values (6, …) in the model's convention, placed within limits; codes with
    `joint_limit`; the worst joint (1-based, 0 where q is NaN) and its margin inside the limits
    (rad)."""
    q = _place_in_limits(st, theta - st.offsets, ref)
    joint, margin = _limit_margins(q, st.lower, st.upper, axis=0)
    code = np.where(margin < 0.0, JOINT_LIMIT, code)
    return q, code, joint, margin


def _joint_last(q: np.ndarray) -> np.ndarray:
    """(…, 6) from joint-major (6, …), contiguous."""
    return np.ascontiguousarray(q.transpose(*range(1, q.ndim), 0))


def _as_poses(T) -> tuple[np.ndarray, bool]:
    T = validate_pose(T, name="target pose")
    return (T[None], True) if T.ndim == 2 else (T, False)


def _as_near(near, N: int) -> np.ndarray | None:
    if near is None:
        return None
    near = np.asarray(near, dtype=float)
    if near.shape not in ((6,), (N, 6)) or not np.isfinite(near).all():
        raise ValueError(f"near must be 6 finite joint values or ({N}, 6), got shape {near.shape}")
    if near.ndim == 2:
        return near
    return near[None] if N == 1 else np.broadcast_to(near, (N, 6))


def _q4_hint(st: _Puma, near: np.ndarray | None):
    """θ4 to take at a wrist singularity, broadcasting to (…, N, 1): from `near`, else q4 = 0."""
    if near is None:
        return st.offsets[3]
    return near[:, 3:4] + st.offsets[3]


_ALL = slice(None)


def ik_solutions(model: RobotModel, T) -> tuple[IKResult, ...]:
    """All eight closed-form solutions for a world pose T of the tool point (4, 4).

    Order (righty, lefty) x (above, below) x (noflip, flip), i.e. `ALL_CONFIGS`. For T (N, 4, 4)
    each of the eight results holds arrays over N. Raises ValueError for a bad pose and
    `NoClosedForm` for a model without the PUMA structure.
    """
    st = puma_structure(model)
    T, single = _as_poses(T)
    theta, code = _solve(st, st.left @ T @ st.right, _ALL, _q4_hint(st, None))
    q, code, joint, margin = _finish(st, theta, code, _ZERO)
    q = _joint_last(q)  # (N, 8, 6)
    if single:
        codes, joints, margins = code[0].tolist(), joint[0].tolist(), margin[0].tolist()
        return tuple(
            IKResult(q, c == OK, config, IK_REASONS[c], j, m)
            for q, c, config, j, m in zip(q[0], codes, ALL_CONFIGS, joints, margins, strict=True)
        )
    N = len(T)
    return tuple(
        IKResult(
            q=q[:, b],
            ok=code[:, b] == OK,
            config=configs_from_index(np.full(N, b)),
            reason=_REASON_ARRAY[code[:, b]],
            joint=joint[:, b],
            margin=margin[:, b],
        )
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
    q, code, idx, joint, margin = _nominal_arrays(st, T, config, near_b)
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


def _nominal_arrays(st: _Puma, T: np.ndarray, config, near_b: np.ndarray | None):
    """`ik_nominal` as arrays over N: q (…, N, 6), code (…, N), config index (N,), joint, margin.

    With a stacked structure (leading model axis M) every model is solved for the same poses in
    one pass, and `near` chooses the branch by the first model's solutions.
    """
    N = len(T)
    TW = st.left @ T @ st.right
    # near as (6, N, 1), or (6, 1, N, 1) against a stacked structure's (6, M, N, B).
    lead = (1,) * (st.offsets.ndim - 3)
    ref = _ZERO if near_b is None else near_b.T.reshape(6, *lead, N, 1)
    if near_b is not None and config is None:
        theta, code = _solve(st, TW, _ALL, _q4_hint(st, near_b))
        q, code, joint, margin = _finish(st, theta, code, ref)
        d = q - ref
        # Nearest first; a solution that is not ok only after every ok one, NaN ones last.
        cost = np.fmin((d * d).sum(axis=0) + (code != OK) * 1e200, 1e300)
        b = cost.reshape(-1, N, 8)[0].argmin(axis=1)
        rows = np.arange(N)
        q = _joint_last(q[..., rows, b])
        return q, code[..., rows, b], b, joint[..., rows, b], margin[..., rows, b]
    k = Config.coerce(config).index
    theta, code = _solve(st, TW, slice(k, k + 1), _q4_hint(st, near_b))
    q, code, joint, margin = _finish(st, theta, code, ref)
    return _joint_last(q[..., 0]), code[..., 0], np.full(N, k), joint[..., 0], margin[..., 0]


@dataclass(frozen=True, eq=False)
class WristReach:
    """What `too_far` and `too_close` measure of a pose: its wrist centre's distance from the
    shoulder (`distance_mm`, from where joint 2's axis crosses the arm plane), which the arm spans
    from `least_mm` (folded) to `most_mm` (stretched), and its distance from joint 1's axis
    (`from_axis_mm`), which the shoulder offset keeps at least `offset_mm`. mm."""

    distance_mm: float
    least_mm: float
    most_mm: float
    from_axis_mm: float
    offset_mm: float


def wrist_reach(model: RobotModel, T) -> WristReach:
    """The reach rule's distances for a world pose T (4, 4) of the tool point."""
    st = puma_structure(model)
    TW = st.left @ np.asarray(T, dtype=float) @ st.right
    px, py, pz = (float(v) for v in TW[:3, 3])
    h = float(st.s1 * pz - st.s1d1)
    in_plane2 = px * px + py * py - float(st.D2)
    a2, L = abs(float(st.a2)), float(st.L)
    return WristReach(
        distance_mm=float(np.sqrt(max(in_plane2, 0.0) + h * h)),
        least_mm=abs(a2 - L),
        most_mm=a2 + L,
        from_axis_mm=float(np.hypot(px, py)),
        offset_mm=float(np.sqrt(st.D2)),
    )


# ----- singularity distances and the configuration of joint values -------------------------------


def _singular_quantities(st: _Puma, q: np.ndarray) -> np.ndarray:
    """(…, 3) from joint values (…, 6): ρ's signed value (the wrist centre's forward reach in the
    arm plane), sin(θ3 - φ) and sin θ5. Their signs are the shoulder, elbow and wrist bits of the
    configuration (`kr`, `ke`, `kw` of the branch), their sizes the distances from the three
    singularities (`_margins`)."""
    a = q.take(_ARM_ANGLES, axis=-1) + st.arm_offsets  # θ2, θ3 - φ, θ5
    c, s = np.cos(a), np.sin(a)
    ux = st.a2 + st.L * c[..., 1]
    uy = st.L * s[..., 1]
    s[..., 0] = c[..., 0] * ux - s[..., 0] * uy
    return s


_ARM_ANGLES = np.array([1, 2, 4])


def _margins(quantities: np.ndarray) -> np.ndarray:
    """(…, 3) distances from the singularities: ρ (mm), the elbow's angle from stretched or folded
    (rad), |sin θ5|."""
    m = np.abs(quantities)
    m[..., 1] = np.arcsin(np.minimum(m[..., 1], 1.0))
    return m


def singularity_margins(model: RobotModel, q) -> SingularityMargins:
    """How far joint values q (6,) or (N, 6) are from the wrist, elbow and shoulder singularities.

    Compare with CELL.md's thresholds (the planner refuses |sin θ5| < 0.02, 1°, 10 mm). A
    calibrated model (near the PUMA structure) is measured with its own lengths and offsets.
    """
    st = puma_structure(model, exact=False)
    q = _as_joints(q)
    m = _margins(_singular_quantities(st, q))
    if q.ndim == 1:
        return SingularityMargins(float(m[2]), float(m[1]), float(m[0]))
    return SingularityMargins(m[:, 2], m[:, 1], m[:, 0])


def _as_joints(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (6,) or q.ndim not in (1, 2):
        raise ValueError(f"q must have shape (6,) or (N, 6), got {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError("q contains NaN or infinity")
    return q
