"""Identification of the geometric errors from measured tip positions (MATH.md sections 2 to 5).

The observation equation is the paper's, position rows only, rotated into the world frame:

    p_measured - p_model(x) = world_R_tool · H[0:3, :] · δx + noise

iterated (Gauss-Newton with step halving) until the step is negligible, each row weighted by the
inverse of its assumed noise variance (the paper's minimum-variance estimate). The noise is then
estimated from the residuals, σ̂² = σ² · rᵀWr / (3N - p), and the covariance of the estimate is
`(rᵀWr / (3N - p)) · (Jᵀ W J)⁻¹`: the deviations follow the noise the measurements show, not the
one assumed (which sets only the rows' relative weights and the warnings' yardstick).

Which parameters the data can see is found numerically from the stacked, whitened position H at the
nominal model: columns whose effect is zero up to rounding (θ6 and the tool's orientation for a tip
on the joint-6 axis) are set aside first, the rest are scaled to unit norm, and columns enter a
Gram-Schmidt basis in a fixed order; a column that adds no rank is held at nominal. The order is the
documented preference (`HOLD_LAST`): base, links and tool position first, then the members we prefer
to hold, so that of a dependent set the later member is held — link 1 before the base, d3 before
d2, d6 before tool.z, θ5 and α5 before a5 and d5, the tool's orientation last.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ..kinematics import CalibratedModel, Measurements, RobotModel, fk, tip_observation_matrix

__all__ = [
    "HOLD_LAST",
    "MIN_SIGMA_MM",
    "CalibrationRefused",
    "Identifiability",
    "Identification",
    "Rejected",
    "Unidentifiable",
    "analyse_identifiability",
    "identifiability",
    "identify",
    "reference_identifiability",
    "reference_rank",
    "sigma_per_axis",
    "tip_and_position_jacobian",
    "too_few_points",
    "worst_point",
]

#: Columns that enter the identifiability basis last, in this order: of a dependent set the member
#: entering later is the one held at nominal. Names follow `RobotModel.parameter_names()`.
HOLD_LAST = (
    "d6",
    "d3",
    "theta5",
    "alpha5",
    "alpha0",
    "a0",
    "theta1",
    "d1",
    "theta6",
    "tool.rx",
    "tool.ry",
    "tool.rz",
)

#: The least measurement noise a design or fit assumes, mm: no instrument that touches a plate
#: measures finer than a nanometre, and far below it the rows whitened by 1/sigma overflow.
MIN_SIGMA_MM = 1e-6

#: A column this small relative to the largest has no effect on the tip (rounding only).
ZERO_COLUMN_RTOL = 1e-9
#: Singular values (of the unit-column matrix) below this are null directions.
RANK_RTOL = 1e-8
#: Coefficients of a held column on the kept ones below this (relative) are not dependencies.
DEPENDENCY_RTOL = 1e-6
#: Condition numbers of the identifiable, column-normalised position H.
CONDITION_WARN = 100.0
CONDITION_REFUSE = 1e4
#: At least this many degrees of freedom (3N - p) to estimate the noise.
MIN_DOF = 10
#: Poses in the random design whose rank a usable pose set must reach (CELL.md "degenerate").
REFERENCE_POSES = 200
#: What every refusal of a pose set as degenerate or ill-conditioned ends by advising.
VARY_THE_POSES = "vary the poses (marks across the plate, arm configurations, tilt, q6)"
#: Tips whose second principal spread is below this fraction of the first lie along one line.
COLLINEAR_RTOL = 0.05
#: A measured tip this far (mm) from the nominal model's is no geometry error: a wrong row.
GROSS_MISFIT_MM = 100.0


class CalibrationRefused(Exception):
    """The measurements cannot give a trustworthy calibration; `reason` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class Unidentifiable:
    """A parameter held at nominal, why, and the identifiable parameters that absorb its effect."""

    name: str
    reason: str
    dependent_on: tuple[str, ...]


@dataclass(frozen=True)
class Rejected:
    """A measurement left out of the fit by the robust option; `source` is where it came from
    (a file's line, as `FILE:LINE`), None when not known."""

    index: int
    mark: tuple[int, int] | None
    residual_mm: float
    reason: str
    source: str | None = None

    @property
    def point(self) -> str:
        """`point i`, with its mark and where it came from when known."""
        return _point_label(self.index, self.mark, self.source)


@dataclass(frozen=True, eq=False)
class Identifiability:
    """What a set of poses can identify.

    `null_space` (P, P - rank) spans, in parameter units (mm, rad), the error directions that leave
    every measured tip unchanged to first order. `condition_number` is that of the identifiable
    columns of the whitened position H, each scaled to unit norm.
    """

    names: tuple[str, ...]
    identifiable: np.ndarray
    rank: int
    condition_number: float
    singular_values: np.ndarray
    column_norms: np.ndarray
    null_space: np.ndarray
    unidentifiable: tuple[Unidentifiable, ...]


@dataclass(frozen=True, eq=False)
class Identification:
    """The result of `identify`: errors from nominal in `parameter_names()` order, mm and rad.

    `std` is NaN and `covariance` zero where a parameter is held. `residuals_mm` (M, 3) are the world
    tip residuals (measured minus model) of every point, rejected ones included; `used` marks the
    points in the fit. Fit RMS figures are over the used points.
    """

    nominal: RobotModel
    estimate: np.ndarray
    std: np.ndarray
    identifiable: np.ndarray
    covariance: np.ndarray
    rank: int
    condition_number: float
    sigma_mm: float
    sigma_expected_mm: float
    residuals_mm: np.ndarray
    used: np.ndarray
    fit_rms_xyz_mm: np.ndarray
    fit_rms_mm: float
    fit_rms_3d_mm: float
    iterations: int
    dof: int
    rejected: tuple[Rejected, ...]
    unidentifiable: tuple[Unidentifiable, ...]
    warnings: tuple[str, ...]
    ok: bool = True
    names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.nominal.parameter_names()))

    @property
    def points_used(self) -> int:
        return int(np.count_nonzero(self.used))

    @property
    def model(self) -> RobotModel:
        """The identified robot."""
        return self.nominal.perturb(self.estimate)

    def to_calibrated_model(
        self,
        robot: str,
        version: int = 0,
        measurements: Measurements | None = None,
        tool=None,
        created: str = "",
    ) -> CalibratedModel:
        """The `CalibratedModel` that the store keeps and `pmove` uses.

        `tool` is the probe tool the calibration was made with (default: the nominal model's).
        `measurements` must be the set this identification was made from (residuals match it).
        """
        return CalibratedModel(
            nominal=self.nominal,
            errors=self.estimate,
            std=self.std,
            identifiable=self.identifiable,
            covariance=self.covariance,
            robot=robot,
            version=version,
            tool=self.nominal.tool if tool is None else tool,
            sigma_mm=self.sigma_mm,
            measurements=measurements,
            created=created,
            residuals_mm=self.residuals_mm,
            info={
                "rank": self.rank,
                "condition_number": self.condition_number,
                "points_used": self.points_used,
                "fit_rms_mm": self.fit_rms_mm,
                "fit_rms_xyz_mm": self.fit_rms_xyz_mm.tolist(),
                "fit_rms_3d_mm": self.fit_rms_3d_mm,
                "sigma_expected_mm": self.sigma_expected_mm,
                "iterations": self.iterations,
                "rejected": [
                    {
                        "index": r.index,
                        "mark": r.mark,
                        "residual_mm": r.residual_mm,
                        "reason": r.reason,
                    }
                    for r in self.rejected
                ],
                "unidentifiable": [
                    {"name": u.name, "reason": u.reason, "dependent_on": list(u.dependent_on)}
                    for u in self.unidentifiable
                ],
                "warnings": list(self.warnings),
            },
        )


# ----- the observation equation ------------------------------------------------------------------


def _right_jacobian_so3(w: np.ndarray) -> np.ndarray:
    """J_r(w) with exp(w + dw) = exp(w) · exp(J_r(w) dw) to first order."""
    from ..kinematics.transforms import skew

    th = float(np.linalg.norm(w))
    K = skew(w)
    if th < 1e-8:
        return np.eye(3) - 0.5 * K
    return np.eye(3) - (1 - np.cos(th)) / th**2 * K + (th - np.sin(th)) / th**3 * (K @ K)


def _chart_correction(model: RobotModel, x: np.ndarray) -> np.ndarray:
    """(P, P) map from a change of x to the right-acting small motion that H's columns describe.

    Link errors add, so H is exact for them; base and tool errors compose as Trans(p)·Rot(exp w),
    so a change (dp, dw) acts as Trans(R(w)ᵀ dp)·Rot(J_r(w) dw) on the already perturbed frame.
    """
    from ..kinematics.transforms import so3_exp

    P = model.n_parameters
    A = np.eye(P)
    for k in (0, P - 6):
        w = x[k + 3 : k + 6]
        A[k : k + 3, k : k + 3] = so3_exp(w).T
        A[k + 3 : k + 6, k + 3 : k + 6] = _right_jacobian_so3(w)
    return A


def tip_and_position_jacobian(
    nominal: RobotModel, x: np.ndarray, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World tip positions (N, 3) of `nominal.perturb(x)` and d tip / d x (N, 3, P), mm per mm/rad.

    The Jacobian is world_R_tool · H[0:3] of the perturbed model, made exact in x for the base
    and tool blocks.
    """
    tip, J = tip_observation_matrix(nominal.perturb(x), q)
    if np.any(x[:6] != 0) or np.any(x[-6:] != 0):
        J = J @ _chart_correction(nominal, x)
    return tip, J


def sigma_per_axis(sigma_mm, n: int) -> np.ndarray:
    """The noise per axis of `n` points, (n, 3) mm, from one number, one per point or (n, 3);
    ValueError when any is not finite or is below `MIN_SIGMA_MM`."""
    s = np.asarray(sigma_mm, dtype=float)
    s = np.broadcast_to(s[:, None] if s.ndim == 1 else s, (n, 3))
    if not np.all(np.isfinite(s)) or np.any(s < MIN_SIGMA_MM):
        raise ValueError(f"measurement noise sigma must be finite and at least {MIN_SIGMA_MM:g} mm")
    return np.array(s)


# ----- identifiability -----------------------------------------------------------------------------


def _entry_order(names: list[str]) -> list[int]:
    last = [names.index(n) for n in HOLD_LAST if n in names]
    return [k for k in range(len(names)) if k not in last] + last


def _r_factor(A: np.ndarray) -> np.ndarray:
    """The R of A's QR when A (K, P) is tall, else A: R has A's singular values and right
    singular vectors, as has any subset of its columns those of the same columns of A, and its
    SVD is P x P (QR first takes a third of the time of the SVD of 15,000 x 25)."""
    return np.linalg.qr(A, mode="r") if A.shape[0] > A.shape[1] else A


def _column_norms(J: np.ndarray) -> np.ndarray:
    """The norms of J's columns, each scaled by its largest entry first, so that the squares of
    entries above 1e154 (the Jacobian of a tool some 1e160 mm long) do not overflow."""
    scale = np.max(np.abs(J), axis=0)
    return scale * np.linalg.norm(J / np.where(scale > 0.0, scale, 1.0), axis=0)


def analyse_identifiability(J_whitened: np.ndarray, names: list[str]) -> Identifiability:
    """Identifiability of the parameters from a stacked whitened position Jacobian (K, P)."""
    K, P = J_whitened.shape
    norms = _column_norms(J_whitened)
    zero = norms <= ZERO_COLUMN_RTOL * norms.max()
    live = np.flatnonzero(~zero)
    Js = J_whitened[:, live] / norms[live]
    Rs = _r_factor(Js)
    _, s, Vt = np.linalg.svd(Rs, full_matrices=len(live) > K)
    rank = int(np.count_nonzero(s > RANK_RTOL * s[0]))
    # S·Vᵀ has the same column geometry as Js: the greedy basis is built in its small space.
    R = s[:, None] * Vt[: len(s)]
    pos = {k: j for j, k in enumerate(live)}
    basis = np.zeros((R.shape[0], 0))
    kept: list[int] = []
    held: list[int] = []
    for k in _entry_order(names):
        if zero[k]:
            continue
        c = R[:, pos[k]]
        for _ in range(2):  # Gram-Schmidt twice keeps the basis orthonormal to rounding
            c = c - basis @ (basis.T @ c)
        if np.linalg.norm(c) > RANK_RTOL * s[0] and len(kept) < rank:
            basis = np.column_stack([basis, c / np.linalg.norm(c)])
            kept.append(k)
        else:
            held.append(k)
    kept_sorted = sorted(kept)
    ident = np.zeros(P, dtype=bool)
    ident[kept_sorted] = True
    Rk = R[:, [pos[k] for k in kept_sorted]]
    unid = []
    for k in range(P):
        if zero[k]:
            unid.append(Unidentifiable(names[k], "no effect on the measured tip position", ()))
        elif k in held:
            coef, *_ = np.linalg.lstsq(Rk, R[:, pos[k]], rcond=None)
            big = np.abs(coef) > DEPENDENCY_RTOL * np.abs(coef).max()
            dep = tuple(names[kept_sorted[j]] for j in np.flatnonzero(big))
            unid.append(
                Unidentifiable(
                    names[k],
                    "its effect on the tip equals a combination of identifiable parameters",
                    dep,
                )
            )
    sk = np.linalg.svd(Rs[:, [pos[k] for k in kept_sorted]], compute_uv=False)
    null = np.zeros((P, P - rank))
    nz = int(zero.sum())
    null[np.flatnonzero(zero), np.arange(nz)] = 1.0
    null[live, nz:] = (Vt[rank:] / norms[live]).T
    null /= _column_norms(null)
    return Identifiability(
        names=tuple(names),
        identifiable=ident,
        rank=rank,
        condition_number=float(sk[0] / sk[-1]),
        singular_values=s,
        column_norms=norms,
        null_space=null,
        unidentifiable=tuple(unid),
    )


def identifiability(model: RobotModel, q, sigma_mm=0.1) -> Identifiability:
    """Identifiability of `model`'s parameters from tip positions at joints q (N, n)."""
    q = np.asarray(q, dtype=float)
    _, J = tip_and_position_jacobian(model, np.zeros(model.n_parameters), q)
    sig = sigma_per_axis(sigma_mm, len(q))
    return analyse_identifiability(
        (J / sig[..., None]).reshape(-1, model.n_parameters), model.parameter_names()
    )


#: Reference analyses kept, the least recently used dropped first: a session calibrates one arm
#: with a few tools, and each analysis (the H of 200 poses and its SVD) took a quarter of the time
#: of identifying 50 points, nine tenths with OpenBLAS's threads on a loaded machine.
REFERENCE_CACHE_SIZE = 8
_reference_cache: OrderedDict[tuple, Identifiability] = OrderedDict()
_reference_lock = threading.Lock()


def _geometry_key(model: RobotModel) -> tuple:
    """What the reference design and its analysis depend on (not the name or provenance): models
    are frozen, and one built again from the same numbers (`with_base_tool`, `puma560()`) hits."""
    return (
        model.links,
        model.joint_limits.tobytes(),
        model.base.tobytes(),
        model.tool.tobytes(),
    )


def _frozen(ana: Identifiability) -> Identifiability:
    """The analysis with read-only arrays, safe to hand to every caller."""
    arrays = {}
    for name in ("identifiable", "singular_values", "column_norms", "null_space"):
        a = np.array(getattr(ana, name))
        a.setflags(write=False)
        arrays[name] = a
    return replace(ana, **arrays)


def _reference_design(model: RobotModel) -> np.ndarray:
    """The 200 random joint vectors (REFERENCE_POSES, n) within the limits, the same every time."""
    rng = np.random.default_rng(0)
    lim = model.joint_limits
    return rng.uniform(lim[:, 0], lim[:, 1], size=(REFERENCE_POSES, model.n_joints))


def reference_identifiability(model: RobotModel) -> Identifiability:
    """What a 200-pose random design within the joint limits identifies for this model and tool.

    Computed once per geometry (the last REFERENCE_CACHE_SIZE kept); the arrays are read-only.
    """
    key = _geometry_key(model)
    with _reference_lock:
        found = _reference_cache.get(key)
        if found is not None:
            _reference_cache.move_to_end(key)
            return found
    ana = _frozen(identifiability(model, _reference_design(model)))
    with _reference_lock:
        _reference_cache[key] = ana
        while len(_reference_cache) > REFERENCE_CACHE_SIZE:
            _reference_cache.popitem(last=False)
    return ana


def reference_rank(model: RobotModel) -> int:
    """The rank a 200-pose random design within the joint limits reaches for this model and tool."""
    return reference_identifiability(model).rank


def _collinear(tip: np.ndarray) -> bool:
    """Whether the tips lie along one straight line (their second principal spread is small)."""
    spread = np.linalg.svd(tip - tip.mean(axis=0), compute_uv=False)
    return bool(spread[1] <= COLLINEAR_RTOL * spread[0])


def _degenerate(ana: Identifiability, reference: Identifiability, collinear: bool) -> str:
    """Why a pose set cannot be used: the rank it reaches against the random design's, the
    parameters that design identifies and these poses cannot tell from others, and whether the
    tips lie on one line (a rotation about it moves them only by their few mm off the line)."""
    seen = dict(zip(reference.names, reference.identifiable, strict=True))
    parts = [
        f"{u.name} from {', '.join(u.dependent_on)}" if u.dependent_on else f"{u.name} at all"
        for u in ana.unidentifiable
        if seen[u.name]
    ]
    problems = []
    if ana.rank < reference.rank:
        problems.append(
            f"it identifies {ana.rank} of {len(ana.names)} parameters where a random design "
            f"reaches {reference.rank}"
        )
    if parts:
        problems.append(f"these poses cannot tell {'; '.join(parts)}")
    if collinear:
        problems.append(
            "the measured tips lie along one straight line, so no rotation about it is seen"
        )
    return f"degenerate pose set: {'; '.join(problems)}; {VARY_THE_POSES}"


def _ill_conditioned(condition: float, where: str) -> str:
    return (
        f"degenerate pose set: condition number {condition:.3g} of the identifiable position H "
        f"{where} is above {CONDITION_REFUSE:g}; {VARY_THE_POSES}"
    )


# ----- the fit -------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Fit:
    x: np.ndarray
    iterations: int
    A: np.ndarray  # whitened position Jacobian of the free parameters, columns scaled to unit norm
    scale: np.ndarray  # the column norms taken off
    r: np.ndarray  # whitened residuals (3m,)

    @cached_property
    def singular(self) -> tuple[np.ndarray, np.ndarray]:
        """(s, Vt) of A, which both the leverages and the covariance need."""
        _, s, Vt = np.linalg.svd(_r_factor(self.A), full_matrices=False)
        return s, Vt


def _whiten(
    tip: np.ndarray, sig: np.ndarray, free: np.ndarray, p: np.ndarray, J: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The residuals of tips (m, 3) mm from the model's p, and the model's Jacobian J (m, 3, P)
    restricted to the `free` columns, each row divided by its noise sig (m, 3) mm."""
    r = ((tip - p) / sig).ravel()
    Jw = (J / sig[..., None]).reshape(-1, J.shape[-1])[:, free]
    return r, Jw


def _without_points(fit: _Fit, points: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The fit's whitened residuals and Jacobian at its estimate, the three rows of each of
    `points` left out: where the fit without those points starts."""
    rows = np.ones(len(fit.r) // 3, dtype=bool)
    rows[points] = False
    rows = np.repeat(rows, 3)
    return fit.r[rows], (fit.A * fit.scale)[rows]


def _gauss_newton(nominal, q, tip, sig, free, x0, max_iter, start=None) -> _Fit:
    """`start`: the whitened residuals (3m,) and Jacobian (3m, free) at x0 or nominal, if known."""
    P = nominal.n_parameters

    def evaluate(x):
        return _whiten(tip, sig, free, *tip_and_position_jacobian(nominal, x, q))

    x = np.zeros(P) if x0 is None else np.array(x0, dtype=float)
    r, Jw = evaluate(x) if start is None else start
    cost = r @ r
    for it in range(1, max_iter + 1):
        scale = _column_norms(Jw)
        A = Jw / scale
        step_s, *_ = np.linalg.lstsq(A, r, rcond=None)
        predicted = float(np.linalg.norm(A @ step_s))
        t = 1.0
        for _ in range(30):
            xt = x.copy()
            xt[free] += t * step_s / scale
            rt, Jt = evaluate(xt)
            ct = rt @ rt
            if np.isfinite(ct) and ct <= cost * (1 + 1e-12):
                break
            t /= 2
        else:
            raise CalibrationRefused("the fit failed: no step reduces the residual")
        x, r, Jw, cost = xt, rt, Jt, ct
        if t * predicted <= 1e-9 * (1.0 + np.sqrt(cost)):
            scale = _column_norms(Jw)
            return _Fit(x=x, iterations=it, A=Jw / scale, scale=scale, r=r)
    raise CalibrationRefused(f"the fit did not converge in {max_iter} iterations")


def _covariance(
    fit: _Fit, free: np.ndarray, n_parameters: int, variance_factor: float
) -> tuple[np.ndarray, np.ndarray]:
    """The estimate's covariance (P, P) and standard deviations (P,) in the parameters' units
    (mm, rad), zero and NaN for the parameters held. It takes the noise the residuals show (the
    a-posteriori `variance_factor`), not the one assumed: a noisier (or quieter) cell than
    assumed still gets honest deviations."""
    s, Vt = fit.singular
    cov_s = variance_factor * (Vt.T / s**2) @ Vt
    cov = np.zeros((n_parameters, n_parameters))
    # Divided by each scale in turn: their product overflows for columns above 1e154.
    cov[np.ix_(free, free)] = cov_s / fit.scale[:, None] / fit.scale[None, :]
    std = np.full(n_parameters, np.nan)
    std[free] = np.sqrt(np.diag(cov)[free])
    return cov, std


def _studentized(fit: _Fit) -> np.ndarray:
    """Per point, the 3D whitened residual with its leverage taken out: ~ sqrt(chi2(3)) if clean."""
    m = len(fit.r) // 3
    s, Vt = fit.singular
    return _studentized_from((fit.A @ Vt.T / s).reshape(m, 3, -1), fit.r.reshape(m, 3))


def _studentized_from(B: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Per point, sqrt(eᵢᵀ (I - Hᵢᵢ)⁻¹ eᵢ) of residuals e (m, 3) whose hat blocks are
    Hᵢᵢ = Bᵢ Bᵢᵀ, B (m, 3, p) the whitened Jacobian's rows times a square root of (JᵀJ)⁻¹."""
    hat = B @ B.swapaxes(1, 2)
    r = e[..., None]
    g = np.linalg.pinv(np.eye(3) - hat, hermitian=True) @ r
    return np.sqrt(np.maximum((r * g).sum(axis=(1, 2)), 0.0))


def _rejections_linearised(
    fit: _Fit, t: np.ndarray, threshold: float, may_reject: Callable[[int], bool]
) -> list[tuple[int, float]]:
    """The fit's points (indices into it) to leave out, worst first, each with its outlyingness
    when it went (`t`, the fit's own, for the first): the rejection loop run on the fit
    linearised at its estimate, while the worst is beyond `threshold` and `may_reject(k)` lets a
    (k + 1)-th point go.

    Leaving out a point takes its rows out of the normal equations (a rank-3 downdate of AᵀA and
    Aᵀr), so each step costs a p x p factorisation and a pass over the rows instead of evaluating
    the kinematics and fitting again: a few bad touches move the estimate by hundredths of a mm,
    over which the tips' second-order change is far below the noise."""
    A, r, G, b = _normal_equations(fit)
    kept = np.ones(len(r), dtype=bool)
    out: list[tuple[int, float]] = []
    while True:
        worst = int(np.argmax(t))
        if t[worst] <= threshold or not may_reject(len(out)):
            return out
        kept[worst] = False
        G -= A[worst].T @ A[worst]
        b -= A[worst].T @ r[worst]
        out.append((worst, float(t[worst])))
        t_kept = _studentized_linearised(A, r, G, b, kept)
        if t_kept is None:
            return out
        t = np.zeros(len(r))
        t[kept] = t_kept
        t = _outlyingness(A, r, G, b, kept, t)


def _normal_equations(fit: _Fit) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The fit's whitened Jacobian per point (m, 3, p) and residuals (m, 3), with AᵀA and Aᵀr."""
    m = len(fit.r) // 3
    return fit.A.reshape(m, 3, -1), fit.r.reshape(m, 3), fit.A.T @ fit.A, fit.A.T @ fit.r


def _solve_linearised(G, b) -> tuple[np.ndarray, np.ndarray] | None:
    """A square root of G⁻¹ (root @ rootᵀ = G⁻¹) and the step G⁻¹b of the fit linearised at the
    estimate whose normal equations over the points kept are G = AᵀA and b = Aᵀr; None where
    those points no longer determine the free parameters (G singular)."""
    lam, V = np.linalg.eigh(G)
    if lam[0] <= 1e-12 * lam[-1]:
        return None
    root = V / np.sqrt(lam)
    return root, root @ (root.T @ b)


def _studentized_linearised(A, r, G, b, kept) -> np.ndarray | None:
    """The `kept` points' studentized residuals on the fit linearised at the estimate whose
    normal equations, G = AᵀA and b = Aᵀr over the kept points' rows, are given; None where the
    kept points no longer determine the free parameters (G singular)."""
    if (solved := _solve_linearised(G, b)) is None:
        return None
    root, step = solved
    return _studentized_from(A[kept] @ root, r[kept] - A[kept] @ step)


def _predicted_from(B: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Per point left out of a fit, sqrt(eᵢᵀ (I + Bᵢ Bᵢᵀ)⁻¹ eᵢ) of its residuals e (m, 3) from
    the fit's prediction, B as `_studentized_from`'s: each residual in units of its own
    prediction error, the same figure as a fitted point's studentized residual on the fit
    without it."""
    g = np.linalg.solve(np.eye(3) + B @ B.swapaxes(1, 2), e[..., None])
    return np.sqrt(np.maximum((e[..., None] * g).sum(axis=(1, 2)), 0.0))


#: The robust start's losses on a point's 3D whitened residual z² (in the noise assumed), as the
#: weight each gives the point (the loss's derivative in z²), with the scale c² of z²: soft_l1
#: first (convex: one minimum, found from the least-squares fit), then Cauchy's (redescending: a
#: gross outlier's weight falls toward zero, so several cannot share out their pull), from soft_l1's.
ROBUST_LOSSES = (
    (lambda u: 1.0 / np.sqrt(1.0 + u), 3.0),
    (lambda u: 1.0 / (1.0 + u), 3.0 * 2.385**2),
)
#: Iterations of reweighting per loss, at most (each a p x p solve over all the points).
ROBUST_ITERATIONS = 30


def _robust_residuals(A, r) -> np.ndarray:
    """Per point, the 3D whitened residual (m,) of the robust fit (`ROBUST_LOSSES`, reweighted
    least squares) of the fit linearised at its estimate, A (m, 3, p) and r (m, 3)."""
    m, _, p = A.shape
    rows, r_rows = A.reshape(-1, p), r.ravel()
    w = np.ones(m)
    e = r
    for weight, c2 in ROBUST_LOSSES:
        for _ in range(ROBUST_ITERATIONS):
            # the weighted normal equations, as the linearised rejections solve theirs: a
            # factorisation of the (3m, p) rows at each pass costs seconds on a large file
            weighted = rows * np.repeat(w, 3)[:, None]
            step = np.linalg.lstsq(weighted.T @ rows, weighted.T @ r_rows, rcond=None)[0]
            e = r - A @ step
            w_next = weight(np.sum(e**2, axis=1) / c2)
            if np.max(np.abs(w_next - w)) < 1e-6:
                break
            w = w_next
    return np.linalg.norm(e, axis=1)


def _rejections_robust(
    fit: _Fit, threshold: float, may_reject: Callable[[int], bool]
) -> list[tuple[int, float]]:
    """The fit's points (indices into it) to leave out at once, worst first, each with its
    outlyingness on the fit without them all: the points whose residual from the robust fit
    (`_robust_residuals`) is beyond `threshold` in the larger of the assumed noise and the
    noise that fit shows, as many as `may_reject` lets go, less those which, judged from the
    least-squares fit of the others (`_predicted_from`, in the noise the kept points show),
    are not beyond it after all: the least outlying of them goes back in, one at a time."""
    A, r, G, b = _normal_equations(fit)
    e = _robust_residuals(A, r)
    shown = max(1.0, _noise_shown(e))
    out: list[int] = []
    for k in np.argsort(-e):
        if e[k] <= threshold * np.sqrt(shown) or not may_reject(len(out)):
            break
        out.append(int(k))
    kept = np.ones(len(r), dtype=bool)
    kept[out] = False
    G = G - np.einsum("kip,kiq->pq", A[out], A[out])
    b = b - np.einsum("kip,ki->p", A[out], r[out])
    while out:
        if (solved := _solve_linearised(G, b)) is None:
            return []
        root, step = solved
        B, res = A @ root, r - A @ step
        t = np.zeros(len(r))
        t[kept] = _studentized_from(B[kept], res[kept])
        t_out = _predicted_from(B[out], res[out]) / _noise_factor(A, r, G, b, kept, t)
        least = int(np.argmin(t_out))
        if t_out[least] > threshold:
            return sorted(zip(out, t_out.tolist(), strict=True), key=lambda kt: -kt[1])
        k = out.pop(least)
        kept[k] = True
        G += A[k].T @ A[k]
        b += A[k].T @ r[k]
    return []


def _outlyingness(A, r, G, b, kept, t: np.ndarray) -> np.ndarray:
    """The kept points' studentized residuals `t` (zero elsewhere) in units of the larger of the
    assumed noise and the noise the other points show (their median against chi2(3)'s) on the
    fit without the most outlying point. A cell noisier than assumed has no outliers for it,
    while a bad touch leaves the median alone; judged with the bad touch in the fit, its pull
    would raise every other point's residual, and among few points (20 touches, 25 parameters)
    that raises the median enough to hide it and others beside it."""
    return t / _noise_factor(A, r, G, b, kept, t)


def _noise_factor(A, r, G, b, kept, t: np.ndarray) -> float:
    """The larger of 1 and the noise the `kept` points show against the noise assumed, from their
    studentized residuals `t` (zero elsewhere): `_outlyingness`'s unit."""
    if _noise_shown(t[kept]) <= 1.0:
        # a bad touch's pull can hide it only by raising the noise shown above the assumed
        return 1.0
    worst = int(np.argmax(t))
    others = kept.copy()
    others[worst] = False
    shown = _studentized_linearised(
        A, r, G - A[worst].T @ A[worst], b - A[worst].T @ r[worst], others
    )
    if shown is None:
        shown = t[others]
    return float(np.sqrt(max(1.0, _noise_shown(shown))))


def _noise_shown(t: np.ndarray) -> float:
    """The noise variance points of 3D whitened (or studentized) residuals `t` show against the
    noise assumed: their median square against chi2(3)'s."""
    from scipy.special import chdtri

    return float(np.median(t**2)) / chdtri(3, 0.5)


def _chi2_3_for_sigma(k: float) -> float:
    """The 3D studentized residual as rare as a k-sigma deviation on one axis."""
    # scipy.special, not scipy.stats: the same functions at a fraction of the import time
    from scipy.special import chdtri, ndtr

    return float(np.sqrt(chdtri(3, 2 * ndtr(-k))))


def _mark_of(measurements: Measurements, i: int) -> tuple[int, int] | None:
    m = measurements.marks[i]
    return None if np.any(m < 0) else (int(m[0]), int(m[1]))


#: Where point i came from (a file's line, as `FILE:LINE`), named beside its index; or None.
PointSource = Callable[[int], str] | None

#: Copies named in the warning on exact copies; the rest are counted.
COPIES_NAMED = 3


def _point_label(i: int, mark: tuple[int, int] | None, source: str | None) -> str:
    about = ([f"mark {mark[0]}:{mark[1]}"] if mark is not None else []) + (
        [source] if source is not None else []
    )
    return f"point {i}" + (f" ({', '.join(about)})" if about else "")


def _point(i: int, where: PointSource, mark: tuple[int, int] | None = None) -> str:
    """`point i`, with its mark and where it came from when known."""
    return _point_label(i, mark, None if where is None else where(i))


def worst_point(fit: Identification, measurements: Measurements, where: PointSource = None) -> str:
    """The fitted point farthest from the fit, named as the warnings name points, with its 3D
    residual: `point 3 (mark 1:2, meas.csv:6), 4.02 mm from the fit`. `measurements` are those
    `fit` was made from."""
    residual = np.where(fit.used, np.linalg.norm(fit.residuals_mm, axis=1), -np.inf)
    i = int(np.argmax(residual))
    name = _point(i, where, _mark_of(measurements, i))
    return f"{name}, {residual[i]:.3g} mm from the fit"


def _refuse_gross_misfits(
    measurements: Measurements, p0: np.ndarray, where: PointSource, slip: Callable[[], str]
) -> None:
    """Refuse, naming the worst, points whose tip the nominal model (at p0) misses by more than
    GROSS_MISFIT_MM: the linearised fit cannot converge from there, and no --robust helps. When
    a quarter of the points or more miss, `slip()` says which mix-up of units or joint convention
    would explain them ('' when none does)."""
    with np.errstate(over="ignore", invalid="ignore"):
        miss = np.linalg.norm(measurements.tip_mm - p0, axis=1)
    gross = np.flatnonzero(~(miss <= GROSS_MISFIT_MM))
    if len(gross):
        worst = int(gross[np.argmax(miss[gross])])
        # a file-wide slip shows on many points, a few wrong rows on few
        hint = slip() if 4 * len(gross) >= len(miss) else ""
        raise CalibrationRefused(
            f"{len(gross)} {'point lies' if len(gross) == 1 else 'points lie'} more than "
            f"{GROSS_MISFIT_MM:g} mm from where the nominal model puts the tip, the worst "
            f"{_point(worst, where, _mark_of(measurements, worst))} at {miss[worst]:.4g} mm: no "
            "geometry error explains that; "
            + (hint or "check those rows' joints and positions, and the robot and model")
        )


#: The unit mix-ups a measurement file can make, as (what is scaled, factor, the unit the values
#: look like in, the column suffix that names it, the unit the columns name): the joints
#: (revolute ones) or the tips read as given, and what they would be in the other unit.
UNIT_SLIPS = (
    ("joints", 180.0 / np.pi, "radians", "rad", "degrees"),
    ("joints", np.pi / 180.0, "degrees", "deg", "radians"),
    ("tips", 1000.0, "metres", "m", "mm"),
    ("tips", 0.001, "mm", "mm", "metres"),
)


def _unit_slip_hint(what: str, looks: str, suffix: str, named: str, revolute: np.ndarray) -> str:
    """What to say when the joints (or tips) fit read in the unit `looks` (columns ending in
    `suffix`) rather than the one their columns name: the columns that say so, or the values
    to give in the unit `named`."""
    if what == "tips":
        columns = ", ".join(f"{axis}_{suffix}" for axis in "xyz")
    else:
        joints = [f"q{j + 1}_{suffix}" for j in np.flatnonzero(revolute)]
        whole = len(joints) > 2 and len(joints) == len(revolute)
        columns = f"{joints[0]} ... {joints[-1]}" if whole else ", ".join(joints)
    return f"the {what} look like {looks}: name the columns {columns}, or give them in {named}"


#: Points the convention slips are judged on (evenly spaced over the file): a file-wide slip
#: shows on every one, and 42 joint hypotheses over 100,000 points would take seconds.
SLIP_POINTS = 500


def _joint_zero_slips(revolute: np.ndarray):
    """(joint index, sign, offset deg) for each other convention of one joint tried: another
    zero k · 90° (as -180 to 90) of a revolute joint, its sign flipped, or both; a prismatic
    joint's sign flipped (a file's joint j read as sign · q_j + offset in the model's
    convention)."""
    for j, rev in enumerate(revolute):
        for sign in (1.0, -1.0):
            for k in range(4) if rev else range(1):
                if sign < 0 or k:
                    yield j, sign, float(np.remainder(k * 90.0 + 180.0, 360.0) - 180.0)


def _joint_zero_hint(j: int, sign: float, offset_deg: float, revolute: bool) -> str:
    """What to say when the file's joint j fits as sign · q + offset (deg) in the model's
    convention, and what to change."""
    q = f"q{j + 1}"
    parts = [f"{q}'s sign flipped (it turns the other way in the file's convention)"] * (sign < 0)
    if offset_deg:
        way = "added to" if offset_deg > 0 else "taken from"
        parts.append(f"{abs(offset_deg):g} deg {way} {'it' if sign < 0 else q}")
    if sign > 0:
        parts[-1] += f" (another zero for joint {j + 1}, as another maker's convention has)"
    model = (
        f", or a --model MODEL.json with {offset_deg:+g} deg on row {j + 1}'s theta"
        if sign > 0 and revolute
        else ""
    )
    return f"the joints fit with {' and '.join(parts)}: give {q} in the model's convention{model}"


def _slip(nominal: RobotModel, q: np.ndarray, tip_mm: np.ndarray) -> str:
    """Which of `UNIT_SLIPS`, or else which other convention of one joint
    (`_joint_zero_slips`), brings the nominal model's tips at joints q (rad) within a tenth of
    GROSS_MISFIT_MM of the measured ones (mm) at most points, and every point but a few within
    GROSS_MISFIT_MM: what to say, or ''. Judged on SLIP_POINTS of the points."""
    pick = np.unique(np.linspace(0, len(q) - 1, min(len(q), SLIP_POINTS)).astype(int))
    q, tip_mm = q[pick], tip_mm[pick]

    def fits(q2: np.ndarray, tip2: np.ndarray) -> float:
        """The median miss (mm) when the points fit, else infinity."""
        with np.errstate(over="ignore", invalid="ignore"):
            if not (np.all(np.isfinite(q2)) and np.all(np.isfinite(tip2))):
                return np.inf
            miss = np.linalg.norm(tip2 - fk(nominal, q2)[:, :3, 3], axis=1)
        ok = np.median(miss) < 0.1 * GROSS_MISFIT_MM and np.mean(miss > GROSS_MISFIT_MM) < 0.05
        return float(np.median(miss)) if ok else np.inf

    for what, factor, looks, suffix, named in UNIT_SLIPS:
        q2 = np.where(nominal.revolute, q * factor, q) if what == "joints" else q
        if np.isfinite(fits(q2, tip_mm * factor if what == "tips" else tip_mm)):
            return _unit_slip_hint(what, looks, suffix, named, nominal.revolute)
    found = []
    for j, sign, offset_deg in _joint_zero_slips(nominal.revolute):
        q2 = np.array(q)
        q2[:, j] = sign * q[:, j] + np.radians(offset_deg)
        if np.isfinite(miss := fits(q2, tip_mm)):
            found.append((miss, _joint_zero_hint(j, sign, offset_deg, nominal.revolute[j])))
    # the tips cannot tell some apart (q4 + 180 deg moves a tip on the joint-6 axis as q5's
    # sign flipped does): each that fits is said, the closest first
    return "; or ".join(hint for _, hint in sorted(found))


def _originals(q: np.ndarray, tip_mm: np.ndarray) -> np.ndarray:
    """(M,) int: for each point, the first point it is an exact copy of (itself when none;
    joints in rad, tips in mm).

    Noise never repeats to the last digit: a copy is the same touch recorded twice, and fitting it
    would shrink the standard deviations as if it were a second measurement."""
    _, first, inverse = np.unique(
        np.column_stack([q, tip_mm]), axis=0, return_index=True, return_inverse=True
    )
    return first[inverse.ravel()]


def _copies(original: np.ndarray, where: PointSource) -> str:
    """The first COPIES_NAMED exact copies, each with the point it repeats ('' when none)."""
    copies = np.flatnonzero(original != np.arange(len(original)))
    named = [
        f"{_point(int(c), where)} repeats {_point(int(original[c]), where)}"
        for c in copies[:COPIES_NAMED]
    ]
    more = len(copies) - len(named)
    return "; ".join(named) + (f"; and {more} more" if more else "")


def _span(m: int, where: PointSource, copies: str) -> str:
    """Where the `m` points came from (first to last) and which are copies, for a refusal."""
    span = (
        "" if where is None or m == 0 else where(0) if m == 1 else f"{where(0)} to {where(m - 1)}"
    )
    return "; ".join(part for part in (span, copies) if part)


def too_few_points(points: int, n_parameters: int, copies: int = 0, span: str = "") -> str:
    """Why `points` distinct points (3 coordinates each) cannot identify `n_parameters`: fewer
    than MIN_DOF degrees of freedom are left to estimate the noise ('' when enough are); `copies`
    exact copies were left out; `span` says where the points are (a file's lines)."""
    if 3 * points - n_parameters >= MIN_DOF:
        return ""
    left_out = f" ({copies} exact copies left out)" if copies else ""
    needed = -(-(n_parameters + MIN_DOF) // 3)
    return (
        f"too few points: {points} {'point gives' if points == 1 else 'points give'}"
        f"{left_out} {3 * points} coordinates for {n_parameters} parameters, fewer than "
        f"{MIN_DOF} degrees of freedom to estimate the noise; at least {needed} distinct points "
        "are needed" + (f" ({span})" if span else "")
    )


def _parameter_mask(
    ana: Identifiability,
    reference: Identifiability | None,
    identifiable: np.ndarray | None,
    tip_mm: np.ndarray,
) -> tuple[np.ndarray, tuple[Unidentifiable, ...]]:
    """The (P,) mask of the parameters to fit and why each other one is held.

    Found from the analysis `ana` of the used points (tips (N, 3) mm), refused when it falls short
    of the random design's `reference`, unless `identifiable` forces the mask (then `reference` is
    None and the held ones the analysis does not explain are held by request)."""
    if identifiable is None:
        collinear = _collinear(tip_mm)
        if ana.rank < reference.rank or collinear:
            raise CalibrationRefused(_degenerate(ana, reference, collinear))
        if ana.condition_number > CONDITION_REFUSE:
            raise CalibrationRefused(_ill_conditioned(ana.condition_number, "at the nominal model"))
        return ana.identifiable, ana.unidentifiable
    mask = np.asarray(identifiable, dtype=bool)
    found = {u.name: u for u in ana.unidentifiable}
    names = ana.names
    unid = tuple(
        found.get(names[k], Unidentifiable(names[k], "held by request", ()))
        for k in np.flatnonzero(~mask)
    )
    return mask, unid


@dataclass(frozen=True, eq=False)
class _RobustFit:
    """The last fit of the rejection loop, the points in it, and the points left out in order."""

    fit: _Fit
    used: np.ndarray  # (M,) bool
    order: tuple[tuple[int, float], ...]  # (point index, its outlyingness in sigma) per rejection
    warnings: tuple[str, ...]


def _fit_rejecting_outliers(
    nominal: RobotModel,
    q: np.ndarray,
    tip_mm: np.ndarray,
    sig_mm: np.ndarray,
    free: np.ndarray,
    used: np.ndarray,
    x0: np.ndarray | None,
    start: tuple[np.ndarray, np.ndarray] | None,
    max_iter: int,
    *,
    robust: bool,
    reject_sigma: float,
    max_reject_fraction: float,
    where: PointSource,
) -> _RobustFit:
    """Fit the `used` points (joints (M, n) rad, tips and noise (M, 3) mm), then, while the most
    outlying point is beyond `reject_sigma` (in sigma of one axis), leave it out, at most
    `max_reject_fraction` of the points and never below MIN_DOF. With `robust`, the points a
    robust fit finds beyond it leave first, together (`_rejections_robust`). The points are then
    judged one at a time on the fit linearised at its estimate (`_rejections_linearised`), then the kept ones are
    fitted again from that estimate, and judged again on that fit (its estimate, covariance and
    residuals are the result). Without `robust` the first such point is only warned of. `start`:
    the tips and Jacobian (`tip_and_position_jacobian`) of the used points at x0 or nominal, if
    known."""
    used = used.copy()
    distinct = int(used.sum())
    threshold = _chi2_3_for_sigma(reject_sigma)
    order: list[tuple[int, float]] = []
    warnings: list[str] = []

    def may_reject(more: int) -> bool:
        count = len(order) + more + 1
        return (
            count <= max_reject_fraction * distinct
            and 3 * (distinct - count) - len(free) >= MIN_DOF
        )

    if start is not None:
        start = _whiten(tip_mm[used], sig_mm[used], free, *start)
    robust_start = robust
    while True:
        fit = _gauss_newton(nominal, q[used], tip_mm[used], sig_mm[used], free, x0, max_iter, start)
        if robust_start:
            # several bad touches among few points pull the least-squares fit toward them until
            # none stands out: the robust fit, which they cannot pull, names them all at once
            robust_start = False
            if dropped := _rejections_robust(fit, threshold, may_reject):
                rows = np.flatnonzero(used)
                for k, t_k in dropped:
                    used[rows[k]] = False
                    order.append((int(rows[k]), t_k))
                x0, start = fit.x, _without_points(fit, [k for k, _ in dropped])
                continue
        everyone = np.ones(len(fit.r) // 3, dtype=bool)
        t = _outlyingness(*_normal_equations(fit), everyone, _studentized(fit))
        worst = int(np.argmax(t))
        if t[worst] <= threshold:
            break
        index = int(np.flatnonzero(used)[worst])
        if not robust:
            warnings.append(
                f"{_point(index, where)} is {t[worst]:.1f} sigma from the fit (a mis-seated "
                "touch?); "
                "the robust option would reject it"
            )
            break
        if not may_reject(0):
            warnings.append(
                f"{_point(index, where)} is {t[worst]:.1f} sigma from the fit, but no more "
                "points may be rejected"
            )
            break
        dropped = _rejections_linearised(fit, t, threshold, may_reject)
        rows = np.flatnonzero(used)
        for k, t_k in dropped:
            used[rows[k]] = False
            order.append((int(rows[k]), t_k))
        # the rows at the estimate are known: the refit does not evaluate them again
        x0, start = fit.x, _without_points(fit, [k for k, _ in dropped])
    return _RobustFit(fit=fit, used=used, order=tuple(order), warnings=tuple(warnings))


def _rejected(
    measurements: Measurements,
    residuals_mm: np.ndarray,
    order: tuple[tuple[int, float], ...],
    reject_sigma: float,
    where: PointSource,
) -> tuple[Rejected, ...]:
    """The `Rejected` record of each (point index, outlyingness in sigma) in `order`, with the
    point's 3D residual (mm) from the world tip residuals (M, 3) of the final fit and where it
    came from."""
    return tuple(
        Rejected(
            index=i,
            mark=_mark_of(measurements, i),
            residual_mm=float(np.linalg.norm(residuals_mm[i])),
            reason=f"{t_i:.1f} sigma from the fit without it, beyond {reject_sigma:g} sigma",
            source=None if where is None else where(i),
        )
        for i, t_i in order
    )


def _expected_sigma_mm(sig_mm: np.ndarray) -> float:
    """The RMS of the assumed noise per axis (N, 3), mm, taken relative to the largest so that a
    noise given as one number is reported exactly as given."""
    largest = float(sig_mm.max())
    return largest * float(np.sqrt(np.mean((sig_mm / largest) ** 2)))


def _fit_warnings(
    variance_factor: float, dof: int, sigma_mm: float, sigma_expected_mm: float, condition: float
) -> list[str]:
    """Warnings on a fit whose residuals show (a-posteriori noise `sigma_mm`, over `dof` degrees
    of freedom) far more or far less noise than `sigma_expected_mm` (beyond the chi-square 0.999
    or 0.001 quantile), or whose identifiable H's `condition` number is above CONDITION_WARN."""
    from scipy.special import chdtri

    warnings = []
    if variance_factor > chdtri(dof, 1e-3) / dof:
        warnings.append(
            f"the fit residual (sigma {sigma_mm:.3g} mm) is well above the expected measurement "
            f"noise ({sigma_expected_mm:.3g} mm): the measurements are noisier than expected, or "
            "the model does not explain them (wrong model, tool, units or joint convention?); the "
            "standard deviations are those of the noise found"
        )
    elif variance_factor < chdtri(dof, 1.0 - 1e-3) / dof:
        # the outlier test's yardstick is the noise assumed: a quiet instrument's bad touch hides
        warnings.append(
            f"the fit residual (sigma {sigma_mm:.3g} mm) is well below the expected measurement "
            f"noise ({sigma_expected_mm:.3g} mm): the instrument is quieter than assumed, and "
            f"touches off by less than {4 * sigma_expected_mm:.3g} mm pass the outlier test; "
            "give the instrument's noise to find them"
        )
    if condition > CONDITION_WARN:
        warnings.append(
            f"condition number {condition:.0f} of the identifiable position H is above "
            f"{CONDITION_WARN:g}: some parameters are poorly observed; vary the poses more"
        )
    return warnings


def identify(
    nominal: RobotModel,
    measurements: Measurements,
    *,
    sigma_mm=0.1,
    robust: bool = False,
    reject_sigma: float = 4.0,
    max_reject_fraction: float = 0.2,
    identifiable: np.ndarray | None = None,
    x0: np.ndarray | None = None,
    max_iter: int = 50,
    where: PointSource = None,
) -> Identification:
    """Identify `nominal`'s errors from measured world tip positions.

    `nominal.tool` must be the probe tool the measurements were made with. `sigma_mm` is the
    measurement noise per world axis (scalar, (M,) or (M, 3)). `robust` rejects points whose
    studentized residual is beyond `reject_sigma` (at most `max_reject_fraction` of them): first
    those a robust fit finds at once (`_rejections_robust`), then one at a time, worst first. `identifiable` forces the parameter mask (default: found from
    the data). `where(i)` names where point i came from (as `FILE:LINE`) in the refusals and
    warnings that name a point. Raises `CalibrationRefused` on too few points, a degenerate pose
    set or a failed fit.
    """
    q, tip = measurements.q, measurements.tip_mm
    M, P = len(q), nominal.n_parameters
    if q.shape[1] != nominal.n_joints:
        raise ValueError(f"measurements have {q.shape[1]} joints, the model {nominal.n_joints}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(tip))):
        raise ValueError("measurements contain NaN or infinity")
    sig = sigma_per_axis(sigma_mm, M)
    warnings: list[str] = []
    original = _originals(q, tip)
    used = original == np.arange(M)
    # the kinematics runs on the distinct points only, each copy taking its original's figures
    keep = np.flatnonzero(used)
    row = np.searchsorted(keep, original)  # each point's row among the distinct ones
    distinct = len(keep)
    # the nominal model's tips and Jacobian serve the misfit check, the analysis and the first step
    p0, J0 = tip_and_position_jacobian(nominal, np.zeros(P), q[keep])
    _refuse_gross_misfits(measurements, p0[row], where, lambda: _slip(nominal, q[keep], tip[keep]))
    copies = _copies(original, where)
    if distinct < M:
        repeats = M - distinct
        warnings.append(
            f"{repeats} {'point repeats' if repeats == 1 else 'points repeat'} an earlier one "
            f"exactly (the same touch recorded twice?): the copies are left out of the fit: {copies}"
        )

    reference = None if identifiable is not None else reference_identifiability(nominal)
    ref = int(np.count_nonzero(identifiable)) if reference is None else reference.rank
    if refusal := too_few_points(distinct, ref, M - distinct, _span(M, where, copies)):
        raise CalibrationRefused(refusal)
    ana = analyse_identifiability(
        (J0 / sig[keep, :, None]).reshape(-1, P), nominal.parameter_names()
    )
    mask, unid = _parameter_mask(ana, reference, identifiable, tip[used])
    free = np.flatnonzero(mask)

    robust_fit = _fit_rejecting_outliers(
        nominal,
        q,
        tip,
        sig,
        free,
        used,
        x0,
        None if x0 is not None else (p0, J0),
        max_iter,
        robust=robust,
        reject_sigma=reject_sigma,
        max_reject_fraction=max_reject_fraction,
        where=where,
    )
    fit, used = robust_fit.fit, robust_fit.used
    warnings.extend(robust_fit.warnings)
    residuals = tip - fk(nominal.perturb(fit.x), q[keep])[row, :3, 3]

    dof = 3 * int(used.sum()) - len(free)
    variance_factor = float(fit.r @ fit.r) / dof
    sigma_expected = _expected_sigma_mm(sig[used])
    sigma_hat = sigma_expected * np.sqrt(variance_factor)
    cov, std = _covariance(fit, free, P, variance_factor)
    s, _ = fit.singular
    condition = float(s[0] / s[-1])
    if identifiable is None and condition > CONDITION_REFUSE:
        # near a degenerate set the conditioning moves with the errors: the fit's own counts too
        raise CalibrationRefused(_ill_conditioned(condition, "at the fitted model"))
    warnings.extend(_fit_warnings(variance_factor, dof, sigma_hat, sigma_expected, condition))
    ru = residuals[used]
    return Identification(
        nominal=nominal,
        estimate=fit.x,
        std=std,
        identifiable=mask,
        covariance=cov,
        rank=len(free),
        condition_number=condition,
        sigma_mm=float(sigma_hat),
        sigma_expected_mm=sigma_expected,
        residuals_mm=residuals,
        used=used,
        fit_rms_xyz_mm=np.sqrt(np.mean(ru**2, axis=0)),
        fit_rms_mm=float(np.sqrt(np.mean(ru**2))),
        fit_rms_3d_mm=float(np.sqrt(np.mean(np.sum(ru**2, axis=1)))),
        iterations=fit.iterations,
        dof=dof,
        rejected=_rejected(measurements, residuals, robust_fit.order, reject_sigma, where),
        unidentifiable=unid,
        warnings=tuple(warnings),
    )
