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

from .config import ALL_CONFIGS, Config, configs_from_index
from .fk import _AXIS_ROWS, _jacobian_from_states, _states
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
    _as_near,
    _as_poses,
    _limit_margins,
    _margins,
    _nominal_arrays,
    _singular_quantities,
    _stacked,
    puma_structure,
)
from .model import RobotModel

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


def _start_model(calibrated: RobotModel, nominal: RobotModel) -> RobotModel:
    """The nominal structure carrying the calibrated lengths, offsets, frame 0, base and tool.

    The PUMA closed form solves it exactly; only what the closed form cannot express (the small
    twist errors, β2, a1, a4, a5, d5) is left to Newton.
    """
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
    return replace(nominal, links=tuple(links), base=calibrated.base, tool=calibrated.tool)


@dataclass(frozen=True, eq=False)
class _Setup:
    """What `ik_precise` derives from a (calibrated, nominal) pair once."""

    closed_forms: object  # the start model's and the nominal's closed forms, stacked
    calibrated: object  # the start's constants: the calibrated lengths and offsets on the nominal
    # structure, for the configuration and the singularities of the iterates
    branch_signs: np.ndarray  # (8, 3): signs of (ρ, sin(θ3 - φ), sin θ5) in each configuration


def _setup(calibrated: RobotModel, nominal: RobotModel) -> _Setup:
    """Cached on the calibrated model, for as long as the same nominal model comes with it."""
    cached = calibrated._solver_cache.get("precise")
    if cached is not None and cached[0]() is nominal:
        return cached[1]
    start = puma_structure(_start_model(calibrated, nominal))
    setup = _Setup(
        closed_forms=_stacked((start, puma_structure(nominal))),
        calibrated=start,
        branch_signs=np.stack([start.kr, start.ke, start.kw], axis=1),
    )
    calibrated._solver_cache["precise"] = (weakref.ref(nominal), setup)
    return setup


def _errors(S: np.ndarray, R_half: np.ndarray, p_target: np.ndarray):
    """Errors (k, 6) of tool column stacks S (4, 3, k) against half the target rotations
    (k, 3, 3) and the target positions (k, 3), in world axes, and the residuals (k, 2): position
    mm, rotation angle rad.

    The tool-frame error of MATH.md section 6, rotated into the world: with the Jacobian in world
    axes as well, the Newton step J⁻¹·δT is the same as in tool axes. The rotation error of
    E = R_target·R_toolᵀ is taken as its axis·sin θ (E's antisymmetric part, which the halved
    target gives without a further product), the log to within θ²/6 (1e-7 relative at the
    milliradians Newton starts from); the residual is the angle θ itself, from sin θ and the
    trace.
    """
    E = (R_half @ S[:3].transpose(2, 0, 1)).reshape(-1, 9)  # E / 2
    e = np.empty((len(E), 6))
    np.subtract(p_target, S[3].T, out=e[:, :3])
    pairs = E.take(_VEE_PAIRS, axis=1)
    np.subtract(pairs[:, :3], pairs[:, 3:], out=e[:, 3:])
    res = np.sqrt((e * e) @ _SUM_OF_SQUARES)  # position, sin θ
    np.arctan2(res[:, 1], E @ _TRACE - 0.5, out=res[:, 1])
    return e, res


_VEE_PAIRS = np.array([7, 2, 3, 5, 6, 1])  # (E21, E02, E10) minus (E12, E20, E01)
_SUM_OF_SQUARES = np.kron(np.eye(2), np.ones((3, 1)))  # (6, 2): position rows, rotation rows
_TRACE = np.eye(3).ravel()


def _step(J: np.ndarray, e: np.ndarray, quantities: np.ndarray) -> np.ndarray:
    """Newton step δq (k, 6): J⁻¹ e, or damped least squares inside the damping zone (from the
    singular quantities (k, 3)), where the damping λ (mm) rises from zero at the zone's edge to
    DAMPING_MAX at a singularity."""
    if not (np.abs(quantities) < _ZONE_QUANTITIES).any():
        dq = np.linalg.solve(J, e[..., None])[..., 0]
    else:
        w = (1.0 - _margins(quantities) / _ZONE).max(axis=1)
        lam = DAMPING_MAX * np.minimum(np.maximum(w, 0.0), 1.0)
        plain = lam == 0.0
        dq = np.empty((len(J), 6))
        dq[plain] = np.linalg.solve(J[plain], e[plain][..., None])[..., 0]
        damped = ~plain
        Js = J[damped] * _ROW_WEIGHTS[:, None]
        es = e[damped] * _ROW_WEIGHTS
        A = Js.swapaxes(1, 2) @ Js + (lam[damped] ** 2)[:, None, None] * np.eye(6)
        b = np.einsum("kji,kj->ki", Js, es)
        dq[damped] = np.linalg.solve(A, b[..., None])[..., 0]
    largest = np.abs(dq).max(axis=1)
    if largest.max() > STEP_LIMIT_RAD:
        dq *= np.minimum(1.0, STEP_LIMIT_RAD / largest)[:, None]
    return dq


_ROW_WEIGHTS = np.array([1.0, 1.0, 1.0, ROTATION_WEIGHT_MM, ROTATION_WEIGHT_MM, ROTATION_WEIGHT_MM])
#: The damping zone in the order of `_margins`: ρ (shoulder), elbow, wrist.
_ZONE = np.array([DAMPING_ZONE["shoulder_mm"], DAMPING_ZONE["elbow_rad"], DAMPING_ZONE["wrist"]])
#: The same zone on the quantities themselves (the elbow's as a sine).
_ZONE_QUANTITIES = np.array([_ZONE[0], np.sin(_ZONE[1]), _ZONE[2]])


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
    setup = _setup(calibrated, nominal)
    # The start (calibrated lengths) and the nominal reference of dq_from_nominal in one pass.
    q_both, code_both, want, _, _ = _nominal_arrays(setup.closed_forms, T, config, near_b)
    q0, q_nom = q_both
    start_code = code_both[0]

    q = q0.copy()
    code = np.where((start_code == TOO_FAR) | (start_code == TOO_CLOSE), start_code, -1)
    iterations = np.zeros(N, dtype=int)
    residual = np.empty((N, 2))  # position mm, rotation rad
    residual.fill(np.nan)
    tolerance = np.array([tol_mm, tol_rad])
    # The rows still iterating, kept compact so that finished rows cost nothing.
    rows = (code < 0).nonzero()[0]
    qa, q0a = q0[rows], q0[rows]
    Ra, pa = 0.5 * T[rows, :3, :3], T[rows, :3, 3]  # half rotations: see `_errors`
    signs = setup.branch_signs[want[rows]]
    for it in range(int(max_iter) + 1):
        if rows.size == 0:
            break
        A, S = _states(calibrated, qa, _AXIS_ROWS)
        e, res = _errors(S, Ra, pa)
        quantities = _singular_quantities(setup.calibrated, qa)
        lost = ((quantities * signs) <= 0.0).any(axis=1)  # the configuration changed
        lost |= np.abs(qa - q0a).max(axis=1) > DEVIATION_LIMIT_RAD
        converged = (res < tolerance).all(axis=1)
        stop = converged | lost
        if it == max_iter:
            stop[:] = True
        if stop.any():
            done = converged & ~lost
            r = rows[stop]
            q[r], residual[r], iterations[r] = qa[stop], res[stop], it
            code[r] = np.where(done[stop], OK, np.where(lost[stop], NOT_CONVERGED, -1))
            go = ~stop
            if not go.any():
                break
            rows, qa, q0a, Ra, pa, signs = rows[go], qa[go], q0a[go], Ra[go], pa[go], signs[go]
            A, S, e, quantities = A[..., go], S[..., go], e[go], quantities[go]
        J = _jacobian_from_states(calibrated, A, S, "world")
        qa = qa + _step(J, e, quantities)

    unfinished = code < 0
    if unfinished.any():
        code[unfinished] = _singular_code(setup.calibrated, q[unfinished])
    _, margin = _limit_margins(q, *calibrated.joint_limits.T, axis=1)
    code[(code == OK) & (margin < 0.0)] = JOINT_LIMIT
    dq = q - q_nom
    if single:
        return PreciseResult(
            q=q[0],
            ok=bool(code[0] == OK),
            iterations=int(iterations[0]),
            position_residual_mm=float(residual[0, 0]),
            orientation_residual_rad=float(residual[0, 1]),
            dq_from_nominal=dq[0],
            reason=IK_REASONS[int(code[0])],
            config=ALL_CONFIGS[int(want[0])],
        )
    return PreciseResult(
        q=q,
        ok=code == OK,
        iterations=iterations,
        position_residual_mm=residual[:, 0],
        orientation_residual_rad=residual[:, 1],
        dq_from_nominal=dq,
        reason=_REASON_ARRAY[code],
        config=configs_from_index(want),
    )


def _singular_code(st, q: np.ndarray) -> np.ndarray:
    """For iterates that ran out of steps: the singularity whose damping zone they are in."""
    m = _margins(_singular_quantities(st, q))
    code = np.full(len(q), NOT_CONVERGED)
    code[m[:, 2] < DAMPING_ZONE["wrist"]] = WRIST_SINGULAR
    code[m[:, 1] < DAMPING_ZONE["elbow_rad"]] = ELBOW_SINGULAR
    code[m[:, 0] < DAMPING_ZONE["shoulder_mm"]] = SHOULDER_SINGULAR
    return code
