"""Jacobian-corrected inverse kinematics of a calibrated arm (MATH.md section 6, Newton form).

Start from the closed form of the nominal links (with the calibrated model's base and tool
stripped, so only the link errors are left to correct), then Newton steps

    δT = small_motion(f(q)⁻¹ · T)      tool-frame error of the calibrated model at the iterate
    δq = J(q)⁻¹ · δT                   J: the calibrated tool-frame Jacobian at the same iterate

until the tip is within `tol_mm` and the orientation within `tol_rad`. (Both δT and J are
computed in world axes: rotating both by the tool's orientation leaves the step unchanged.) Away from singularities
two or three steps reach 1e-6 mm. Near one (inside the planner's refusal zone: |sin θ5| < 0.02,
the elbow within 1°, ρ < 10 mm) the step is damped (least squares with a damping that grows to
`DAMPING_MAX` at the singularity, rotation rows weighted by `ROTATION_WEIGHT_MM`) and every step is
limited to `STEP_LIMIT_RAD` per joint, so an iterate never leaps to another branch. An iterate
that changes the configuration, or strays more than `DEVIATION_LIMIT_RAD` from the start, stops
with `not_converged`; one that runs out of iterations inside the damped zone reports the
singularity (`wrist_singular`, `elbow_singular`, `shoulder_singular`) and its best q.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, replace

import numpy as np

from .config import ALL_CONFIGS, Config, config_index_from_points, configs_from_index
from .fk import _jacobian_from_states, _states
from .ik import (
    _REASON_ARRAY,
    ELBOW_SINGULAR,
    IK_REASONS,
    JOINT_LIMIT,
    NOT_CONVERGED,
    OK,
    SHOULDER_SINGULAR,
    TOO_CLOSE,
    TOO_FAR,
    WRIST_SINGULAR,
    _all_branches,
    _as_near,
    _as_poses,
    _limit_margins,
    _nominal_arrays,
    puma_structure,
    singularity_margins,
)
from .model import RobotModel
from .transforms import so3_log

__all__ = ["PreciseResult", "ik_precise"]

#: Damping starts inside these distances from the singularities (the planner's refusal zone).
DAMPING_ZONE = {"wrist": 0.02, "elbow_rad": np.radians(1.0), "shoulder_mm": 10.0}
#: Damping at the singularity itself (mm, in the weighted least squares).
DAMPING_MAX = 50.0
#: Weight of the rotation rows, mm per rad: a rotation error of 1 mrad counts like 1 mm.
ROTATION_WEIGHT_MM = 1000.0
#: Largest change of any joint in one step, rad.
STEP_LIMIT_RAD = 0.2
#: Largest distance of an iterate from the start in any joint, rad.
DEVIATION_LIMIT_RAD = 0.5


@dataclass(frozen=True, eq=False)
class PreciseResult:
    """Result of `ik_precise`.

    Single pose: `q` (6,) rad, `ok` bool, `iterations` int (Newton steps taken),
    `position_residual_mm` and `orientation_residual_rad` floats (at the returned q, on the
    calibrated model), `dq_from_nominal` (6,) = q - the closed-form start, `reason` str
    (`IK_REASONS`), `config` Config (requested, or chosen by `near`). Batched: arrays over N.
    """

    q: np.ndarray
    ok: bool | np.ndarray
    iterations: int | np.ndarray
    position_residual_mm: float | np.ndarray
    orientation_residual_rad: float | np.ndarray
    dq_from_nominal: np.ndarray
    reason: str | np.ndarray
    config: Config | np.ndarray


_START_MODELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _start_model(calibrated: RobotModel, nominal: RobotModel) -> RobotModel:
    """The nominal structure carrying the calibrated lengths, offsets, frame 0, base and tool.

    The PUMA closed form solves it exactly; only what the closed form cannot express (the small
    twist errors, β2, a1, a4, a5, d5) is left to Newton. Cached per calibrated model.
    """
    cached = _START_MODELS.get(calibrated)
    if cached is not None and cached[0]() is nominal:
        return cached[1]
    puma_structure(nominal)
    links = []
    for k, (nom, cal) in enumerate(zip(nominal.links, calibrated.links, strict=True)):
        links.append(
            replace(
                nom,
                alpha_rad=cal.alpha_rad if k == 0 else nom.alpha_rad,
                a_mm=cal.a_mm if k in (0, 2, 3) else nom.a_mm,
                theta_rad=cal.theta_rad,
                d_mm=nom.d_mm if k == 4 else cal.d_mm,
            )
        )
    start = replace(nominal, links=tuple(links), base=calibrated.base, tool=calibrated.tool)
    _START_MODELS[calibrated] = (weakref.ref(nominal), start)
    return start


def _errors(S: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Errors (k, 6) of tool column stacks S (4, 3, k) against targets T (k, 4, 4), world axes.

    The tool-frame error of MATH.md section 6, rotated into the world: with the Jacobian in world
    axes as well, the Newton step J⁻¹·δT is the same as in tool axes.
    """
    Rk = S[:3].transpose(2, 1, 0)
    omega_tool = so3_log(Rk.swapaxes(1, 2) @ T[:, :3, :3])
    omega = (Rk @ omega_tool[..., None])[..., 0]
    return np.concatenate([T[:, :3, 3] - S[3].T, omega], axis=1)


def _config_of_states(St: np.ndarray, theta5: np.ndarray) -> np.ndarray:
    """Configuration index from the chain's column stacks (frames 1..4 and θ5)."""
    return config_index_from_points(
        up=St[0, 2].T,
        joint1=St[0, 3].T,
        z2=St[1, 2].T,
        shoulder=St[1, 3].T,
        elbow=St[2, 3].T,
        wrist=St[3, 3].T,
        theta5_rad=theta5,
    )


def _damping(nominal: RobotModel, q: np.ndarray) -> np.ndarray:
    """λ (k,) in mm: zero outside the damping zone, rising to DAMPING_MAX at a singularity."""
    m = singularity_margins(nominal, q)
    w = np.zeros(len(q))
    for name, zone in DAMPING_ZONE.items():
        w = np.maximum(w, 1.0 - np.asarray(getattr(m, name)) / zone)
    return DAMPING_MAX * np.clip(w, 0.0, 1.0)


def _step(J: np.ndarray, e: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Newton step δq (k, 6): J⁻¹ e where undamped, damped least squares where λ > 0."""
    plain = lam == 0.0
    if plain.all():
        dq = np.linalg.solve(J, e[..., None])[..., 0]
    else:
        dq = np.empty((len(J), 6))
        dq[plain] = np.linalg.solve(J[plain], e[plain][..., None])[..., 0]
        damped = ~plain
        W = np.array([1.0, 1.0, 1.0, ROTATION_WEIGHT_MM, ROTATION_WEIGHT_MM, ROTATION_WEIGHT_MM])
        Js = J[damped] * W[:, None]
        es = e[damped] * W
        A = Js.swapaxes(1, 2) @ Js + (lam[damped] ** 2)[:, None, None] * np.eye(6)
        b = np.einsum("kji,kj->ki", Js, es)
        dq[damped] = np.linalg.solve(A, b[..., None])[..., 0]
    biggest = np.max(np.abs(dq), axis=1)
    return dq * np.minimum(1.0, STEP_LIMIT_RAD / np.maximum(biggest, 1e-300))[:, None]


def ik_precise(
    calibrated: RobotModel,
    T,
    *,
    nominal: RobotModel,
    config: Config | str | None = None,
    near=None,
    tol_mm: float = 1e-6,
    tol_rad: float = 1e-9,
    max_iter: int = 10,
) -> PreciseResult:
    """Joint values that put the calibrated model's tool point at the world pose T (4, 4).

    `nominal` supplies the closed form (it must have the PUMA structure); `config` and `near`
    choose the branch as for `ik_nominal`. T (N, 4, 4) gives one result of arrays over N, all
    poses iterated together. Raises ValueError for a bad pose or tolerances.
    """
    if calibrated.n_joints != nominal.n_joints:
        raise ValueError("calibrated and nominal models must have the same joints")
    if not (tol_mm > 0 and tol_rad > 0 and int(max_iter) == max_iter and max_iter >= 0):
        raise ValueError("tol_mm and tol_rad must be positive and max_iter a whole number >= 0")
    T, single = _as_poses(T)
    N = len(T)
    near_b = _as_near(near, N)
    q0, start_code, want, _, _ = _nominal_arrays(
        puma_structure(_start_model(calibrated, nominal)), T, config, near_b
    )
    q_nom = _nominal_q(nominal, T, config, near_b, want)

    q = q0.copy()
    code = np.where((start_code == TOO_FAR) | (start_code == TOO_CLOSE), start_code, -1)
    iterations = np.zeros(N, dtype=int)
    pos = np.full(N, np.nan)
    rot = np.full(N, np.nan)
    theta5_offset = calibrated.links[4].theta_rad
    # The rows still iterating, kept compact so that finished rows cost nothing.
    rows = np.flatnonzero(code < 0)
    qa, q0a, Ta, wa = q[rows], q0[rows], T[rows], want[rows]
    for it in range(int(max_iter) + 1):
        if rows.size == 0:
            break
        St = _states(calibrated, qa, every=True)
        e = _errors(St[-1], Ta)
        pa = np.linalg.norm(e[:, :3], axis=1)
        ra = np.linalg.norm(e[:, 3:], axis=1)
        pos[rows], rot[rows] = pa, ra
        q[rows] = qa
        kept = _config_of_states(St, qa[:, 4] + theta5_offset) == wa
        lost = ~kept | (np.max(np.abs(qa - q0a), axis=1) > DEVIATION_LIMIT_RAD)
        done = (pa < tol_mm) & (ra < tol_rad) & ~lost
        code[rows[lost]] = NOT_CONVERGED
        code[rows[done]] = OK
        go = ~(done | lost)
        if it == max_iter or not go.any():
            break
        if not go.all():
            rows, qa, q0a, Ta, wa, e = rows[go], qa[go], q0a[go], Ta[go], wa[go], e[go]
            St = St[..., go]
        J = _jacobian_from_states(calibrated, St, "world")
        qa = qa + _step(J, e, _damping(nominal, qa))
        iterations[rows] += 1

    unfinished = code < 0
    if np.any(unfinished):
        code[unfinished] = _singular_code(nominal, q[unfinished])
    _, margin = _limit_margins(q, calibrated.joint_limits)
    code[(code == OK) & (margin < 0.0)] = JOINT_LIMIT
    dq = q - q_nom
    if single:
        return PreciseResult(
            q=q[0],
            ok=bool(code[0] == OK),
            iterations=int(iterations[0]),
            position_residual_mm=float(pos[0]),
            orientation_residual_rad=float(rot[0]),
            dq_from_nominal=dq[0],
            reason=IK_REASONS[int(code[0])],
            config=ALL_CONFIGS[int(want[0])],
        )
    return PreciseResult(
        q=q,
        ok=code == OK,
        iterations=iterations,
        position_residual_mm=pos,
        orientation_residual_rad=rot,
        dq_from_nominal=dq,
        reason=_REASON_ARRAY[code],
        config=configs_from_index(want),
    )


def _nominal_q(nominal, T, config, near_b, want) -> np.ndarray:
    """What the nominal model alone would command in the same configurations (N, 6)."""
    st = puma_structure(nominal)
    if near_b is None or config is not None:
        return _nominal_arrays(st, T, config, near_b)[0]
    q_all = _all_branches(st, T, near_b)[0]
    return q_all[np.arange(len(T)), want]


def _singular_code(nominal: RobotModel, q: np.ndarray) -> np.ndarray:
    """For iterates that ran out of steps: the singularity whose damping zone they are in."""
    m = singularity_margins(nominal, q)
    code = np.full(len(q), NOT_CONVERGED)
    code[np.asarray(m.wrist) < DAMPING_ZONE["wrist"]] = WRIST_SINGULAR
    code[np.asarray(m.elbow_rad) < DAMPING_ZONE["elbow_rad"]] = ELBOW_SINGULAR
    code[np.asarray(m.shoulder_mm) < DAMPING_ZONE["shoulder_mm"]] = SHOULDER_SINGULAR
    return code
