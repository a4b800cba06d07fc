"""Pose planning for observability: which touches of the plate's marks to measure.

Candidates: every fit mark, in each of the 8 arm configurations where the nominal closed form
reaches it, with the peg normal to the plate or tilted (at most `max_tilt_rad`, 30° by default,
inside the mark's 45° cone) about several azimuths, and rotated about its own axis so that q6
varies. Each candidate is checked before it is offered: the seat pose and the hover pose 30 mm
above the surface are reachable in the same configuration, within the joint limits, and clear of
the singularities by comfortable margins (|sin q5| >= 0.1, the elbow 5° from stretched/folded,
ρ >= 50 mm: the planner's warning thresholds, not its refusal ones). So is the whole descent the
probe will drive (`descent_check`): the straight line down the mark's axis from
`CLEAR_ABOVE_SURFACE_MM` (where the probe rises to between marks) through the hover pose to
`DESCENT_OVERTRAVEL_MM` beyond the apex (`descent_end`), sampled, stays in the candidate's
configuration, within the joint limits and clear of the singularities by twice the planner's
refusal thresholds; and at the seat every joint keeps inside its limits by what the true robot may
need there (its tip up to `TRUTH_POSITION_MM` and `TRUTH_ROTATION_RAD` from the nominal's, through
the inverse Jacobian) plus a planning margin.

Selection: D-optimal (maximum det of the information matrix Σ AᵢᵀAᵢ, Aᵢ the whitened, column-scaled
world position H of the identifiable parameters at candidate i), by a greedy build followed by
Fedorov exchange passes; the determinant lemma makes every trial a 3x3 determinant.

Validation marks are chosen first and never touched in the fit (at least 20).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import product

import numpy as np

from ..kinematics import RobotModel, jacobian, singularity_margins
from ..kinematics.transforms import roty, rotz, trans
from .identify import analyse_identifiability, sigma_per_axis, tip_and_position_jacobian

__all__ = [
    "CLEAR_ABOVE_SURFACE_MM",
    "CONFIGS",
    "DEFAULT_CONFIG",
    "DESCENT_OVERTRAVEL_MM",
    "DescentCheck",
    "Design",
    "DesignError",
    "Spares",
    "Touch",
    "candidate_poses",
    "d_optimal",
    "descent_check",
    "descent_end",
    "plan_design",
    "replacements",
    "validation_joints",
]

#: The 8 arm configurations, in `ik_solutions`' order.
CONFIGS = tuple(
    ",".join(c) for c in product(("righty", "lefty"), ("above", "below"), ("noflip", "flip"))
)
DEFAULT_CONFIG = "righty,above,noflip"
#: Comfortable margins from the singularities for a planned touch (CELL.md warning thresholds).
COMFORT = {"wrist": 0.1, "elbow_rad": np.radians(5.0), "shoulder_mm": 50.0}
#: The planner's refusal thresholds (CELL.md); a descent keeps `DESCENT_SINGULAR_FACTOR` times them.
REFUSE = {"wrist": 0.02, "elbow_rad": np.radians(1.0), "shoulder_mm": 10.0}
DESCENT_SINGULAR_FACTOR = 2.0
HOVER_ABOVE_SURFACE_MM = 30.0
#: Between marks the probe rises this high above the surface, straight up the mark's axis.
CLEAR_ABOVE_SURFACE_MM = 60.0
#: The guarded descent aims this far beyond the apex (the probe's overtravel).
DESCENT_OVERTRAVEL_MM = 10.0
#: Samples along a descent (4 mm apart): away from the singularities a joint's path is smooth on
#: that scale, far within `LIMIT_MARGIN_RAD` of straight between samples.
DESCENT_SAMPLES = 21
#: Every joint keeps this far inside its limits along the descent and at the seat, rad.
LIMIT_MARGIN_RAD = np.radians(1.0)
#: How far the true robot's tip may lie from the nominal's at the same joints: the seating moves
#: the joints by the inverse Jacobian of that (simulated truths reach 10 mm and 0.8° at the plate).
TRUTH_POSITION_MM = 10.0
TRUTH_ROTATION_RAD = np.radians(1.0)
#: Neighbouring samples of a descent closer than this in every joint: no jump of branch, rad.
BRANCH_JUMP_RAD = 0.2
VALIDATION_ABOVE_SURFACE_MM = 10.0
#: Depth of the cone's apex below the plate's surface (the mark frame's origin, CELL.md).
MARK_DEPTH_MM = 12.0


class DesignError(ValueError):
    """No usable design: too few reachable candidates or validation marks."""


@dataclass(frozen=True, eq=False)
class Candidates:
    """Checked candidate touches: joints at the seat (N, 6), the seat and hover poses (N, 4, 4)."""

    q: np.ndarray
    seat: np.ndarray
    hover: np.ndarray
    config: np.ndarray  # (N,) indices into CONFIGS
    mark_index: np.ndarray  # (N,) indices into the caller's marks
    tilt_rad: np.ndarray


@dataclass(frozen=True, eq=False)
class Spares:
    """Checked candidates a design did not choose, kept to replace touches that fail: `q` (K, n)
    nominal joints at the seat, `seat` and `hover` (K, 4, 4), `config` names, `marks` (K, 2),
    `tilt_rad` (K,), and `info` (K, 3, p) their whitened, column-scaled position H blocks (the
    design's own scaling)."""

    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    seat: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    hover: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    config: tuple[str, ...] = ()
    marks: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int))
    tilt_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    info: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 0)))


@dataclass(frozen=True)
class Touch:
    """One touch of a design, planned or spare: the hover and seat poses (4, 4), world, the arm
    configuration, the mark's id and the peg's tilt."""

    hover: np.ndarray
    seat: np.ndarray
    config: str
    mark: tuple[int, int]
    tilt_rad: float


@dataclass(frozen=True, eq=False)
class Design:
    """A measurement plan and its held-out validation marks.

    Touches (N): `q` nominal joints at the seat, `seat` and `hover` tool poses (world), `config`
    names, `marks` (N, 2) ids, `tilt_rad`, `info` (N, 3, p) their whitened, column-scaled position
    H blocks. Validation (V): `validation_marks` (V, 2) ids, `validation_poses` (V, 4, 4), the
    validation points (10 mm above the surface, peg normal), and `validation_configs`, per mark the
    configurations that reach it (the default first if it does). `condition_number` and `rank` are
    those of the identification on the planned joints. `spares`: the other checked candidates;
    touch index N + k is spare k (`touch`, `replacements`).
    """

    q: np.ndarray
    seat: np.ndarray
    hover: np.ndarray
    config: tuple[str, ...]
    marks: np.ndarray
    tilt_rad: np.ndarray
    validation_marks: np.ndarray
    validation_poses: np.ndarray
    validation_configs: tuple[tuple[str, ...], ...]
    rank: int
    condition_number: float
    candidates: int
    info: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 0)))
    spares: Spares = field(default_factory=Spares)
    ok: bool = True

    def touch(self, index: int) -> Touch:
        """Touch `index`: planned below N, spare `index - N` from N on."""
        n = len(self.q)
        src, k = (self, index) if index < n else (self.spares, index - n)
        return Touch(
            hover=src.hover[k],
            seat=src.seat[k],
            config=src.config[k],
            mark=(int(src.marks[k][0]), int(src.marks[k][1])),
            tilt_rad=float(src.tilt_rad[k]),
        )


def replacements(design: Design, kept: Sequence[int], failed: Sequence[int] = ()) -> np.ndarray:
    """Spare touches (indices from N on) ranked, best first, by the D-optimal gain each adds to
    the touches `kept` (indices, planned or spare): det(I + Aₖ M⁻¹ Aₖᵀ) with M the information of
    the kept ones. Left out: the kept and `failed` touches themselves, and spares at the mark and
    in the configuration of a failed one (they would meet the same limit or obstacle)."""
    n, spares = len(design.q), design.spares
    K = len(spares.q)
    if K == 0:
        return np.zeros(0, dtype=int)
    blocks = np.concatenate([design.info, spares.info])
    A = spares.info
    p = A.shape[2]
    M = 1e-6 * np.einsum("kip,kip->", A, A) / K * np.eye(p)
    kept = np.asarray(kept, dtype=int)
    M += np.einsum("kip,kiq->pq", blocks[kept], blocks[kept])
    gain = _gains(A, np.linalg.inv(M))
    out = np.zeros(K, dtype=bool)
    used = np.concatenate([kept, np.asarray(failed, dtype=int)])
    out[used[used >= n] - n] = True
    for f in failed:
        t = design.touch(int(f))
        same = (spares.marks == t.mark).all(axis=1) & (np.array(spares.config) == t.config)
        out |= same
    order = np.argsort(-gain, kind="stable")
    return n + order[~out[order]]


def _peg_rotations(max_tilt_rad: float, tilts: int, azimuths: int, spins: int) -> np.ndarray:
    """(K, 4, 4) peg orientations in the mark frame: tilt about an azimuth, then a spin about z."""
    out = []
    spin = np.linspace(0.0, 2 * np.pi, spins, endpoint=False)
    for t in np.unique(np.linspace(0.0, max_tilt_rad, tilts + 1)):
        for phi in [0.0] if t == 0 else np.linspace(0.0, 2 * np.pi, azimuths, endpoint=False):
            for s in spin:
                out.append(rotz(phi) @ roty(t) @ rotz(s - phi))
    return np.array(out)


def _ik_in_config(model: RobotModel, T: np.ndarray, config: str) -> tuple[np.ndarray, np.ndarray]:
    from ..kinematics import ik_nominal

    res = ik_nominal(model, T, config=config)
    return np.asarray(res.q), np.asarray(res.ok, dtype=bool)


def candidate_poses(
    model: RobotModel,
    mark_frames: np.ndarray,
    *,
    max_tilt_rad: float = np.radians(30.0),
    tilts: int = 2,
    azimuths: int = 6,
    spins: int = 3,
    configs: Sequence[str] = CONFIGS,
) -> Candidates:
    """Every checked touch of the marks (mark frames (M, 4, 4), world, z into the plate)."""
    F = np.asarray(mark_frames, dtype=float)
    R = _peg_rotations(max_tilt_rad, tilts, azimuths, spins)
    seat = (F[:, None] @ R[None]).reshape(-1, 4, 4)
    mark_index = np.repeat(np.arange(len(F)), len(R))
    tilt = np.tile(np.arccos(np.clip(R[:, 2, 2], -1, 1)), len(F))
    # Hover: the tip on the mark's axis 30 mm above the surface, the peg as at the seat.
    up = trans(0.0, 0.0, -(MARK_DEPTH_MM + HOVER_ABOVE_SURFACE_MM))
    hover_frames = (F @ up)[mark_index]
    hover = hover_frames.copy()
    hover[:, :3, :3] = seat[:, :3, :3]
    parts = []
    for c, config in enumerate(CONFIGS):
        if config not in configs:
            continue
        q, ok = _ik_in_config(model, seat, config)
        qh, okh = _ik_in_config(model, hover, config)
        ok &= okh
        ok &= _comfortable(model, q, ok) & _comfortable(model, qh, ok)
        k = np.flatnonzero(ok)
        descent = descent_check(model, hover[k], seat[k], config)
        parts.append((descent.q_seat[descent.ok], k[descent.ok], np.full(int(descent.ok.sum()), c)))
    q = np.concatenate([p[0] for p in parts])
    k = np.concatenate([p[1] for p in parts])
    return Candidates(
        q=q,
        seat=seat[k],
        hover=hover[k],
        config=np.concatenate([p[2] for p in parts]),
        mark_index=mark_index[k],
        tilt_rad=tilt[k],
    )


@dataclass(frozen=True, eq=False)
class DescentCheck:
    """The descents of K candidates checked (`descent_check`): per candidate, `reachable` (the
    closed form solves every sample), `within_limits` (reachable, within the limits along the
    descent and, with the truth's margin, at the seat), `clear` (of the singularities),
    `same_config` (continuous in the joints, so on one branch), and `ok` all of them; `q_seat`
    (K, n) the nominal joints at the seat as the descent reaches them (NaN where unreachable) and
    `seat_margin_rad` (K, n) the margin each joint needs there."""

    ok: np.ndarray
    reachable: np.ndarray
    within_limits: np.ndarray
    clear: np.ndarray
    same_config: np.ndarray
    q_seat: np.ndarray
    seat_margin_rad: np.ndarray


def descent_end(
    hover: np.ndarray, seat: np.ndarray, overtravel_mm: float = DESCENT_OVERTRAVEL_MM
) -> np.ndarray:
    """Where a guarded descent aims: `overtravel_mm` beyond the seat on the line from the hover
    pose through it (the mark's axis, so that a tilted peg's tip still runs into the apex), the peg
    as at the seat. hover, seat (4, 4) or (K, 4, 4)."""
    hover = np.asarray(hover, dtype=float)
    end = np.array(seat, dtype=float)
    way = end[..., :3, 3] - hover[..., :3, 3]
    end[..., :3, 3] += overtravel_mm * way / np.linalg.norm(way, axis=-1, keepdims=True)
    return end


def descent_check(
    model: RobotModel,
    hover: np.ndarray,
    seat: np.ndarray,
    config: str,
    *,
    overtravel_mm: float = DESCENT_OVERTRAVEL_MM,
    rise_mm: float = CLEAR_ABOVE_SURFACE_MM - HOVER_ABOVE_SURFACE_MM,
    samples: int = DESCENT_SAMPLES,
) -> DescentCheck:
    """Check the descents through `hover` (K, 4, 4) toward `seat` (K, 4, 4) in `config`.

    The probe arrives `rise_mm` above the hover pose (the wrist joints placed mid-range), comes
    down to it, descends along the straight line to `descent_end` (the orientation held: hover
    and seat share it) until the touch, and after the seating rises back the same way; the planner
    checks each of these lines whole. So the one line from `rise_mm` above the hover pose to the
    descent's end is sampled, solved in one batch, its joints unwrapped from the top and checked.
    At the seat the true robot's joints differ from the nominal's by up to
    |J⁻¹|·(`TRUTH_POSITION_MM`, `TRUTH_ROTATION_RAD`) per joint (rows of the inverse Jacobian,
    worst case over directions): the seat keeps that inside the limits on top of
    `LIMIT_MARGIN_RAD`.
    """
    from ..kinematics import ik_nominal

    hover = np.asarray(hover, dtype=float)
    seat = np.asarray(seat, dtype=float)
    K, S, n = len(seat), int(samples), model.n_joints
    end = descent_end(hover, seat, overtravel_mm)[:, :3, 3]
    top = descent_end(seat, hover, rise_mm)[:, :3, 3]
    s = np.linspace(0.0, 1.0, S)
    poses = np.repeat(seat[:, None], S, axis=1)
    poses[:, :, :3, 3] = top[:, None] + s[None, :, None] * (end - top)[:, None]
    lo, hi = model.joint_limits.T
    middle = (lo + hi) / 2
    line = ik_nominal(model, poses.reshape(-1, 4, 4), config=config, near=middle)
    solved = np.isin(np.asarray(line.reason), ("ok", "joint_limit")).reshape(K, S)
    reachable = solved.all(axis=1)
    q = np.where(solved[..., None], np.asarray(line.q).reshape(K, S, n), middle)
    steps = np.diff(q, axis=1)
    steps[..., model.revolute] = np.mod(steps[..., model.revolute] + np.pi, 2 * np.pi) - np.pi
    q = np.concatenate([q[:, :1], q[:, :1] + np.cumsum(steps, axis=1)], axis=1)
    # The closed form keeps every sample on the configuration's branch, and a branch changes only
    # through a singularity: a path continuous in the joints and clear of the singularities keeps
    # its configuration.
    same_config = np.all(np.abs(steps) <= BRANCH_JUMP_RAD, axis=(1, 2))
    refuse = {k: v * DESCENT_SINGULAR_FACTOR for k, v in REFUSE.items()}
    clear = singularity_margins(model, q.reshape(-1, n)).clear_of(**refuse)
    clear = clear.reshape(K, S).all(axis=1)
    along = np.all((q >= lo + LIMIT_MARGIN_RAD) & (q <= hi - LIMIT_MARGIN_RAD), axis=(1, 2))

    nearest = np.argmin(np.linalg.norm(poses[:, :, :3, 3] - seat[:, None, :3, 3], axis=2), axis=1)
    at_seat = ik_nominal(model, seat, config=config, near=q[np.arange(K), nearest])
    q_seat = np.where(reachable[:, None], np.asarray(at_seat.q).reshape(K, n), np.nan)
    Jinv = np.linalg.pinv(jacobian(model, np.where(reachable[:, None], q_seat, middle)))
    seat_margin = (
        np.linalg.norm(Jinv[:, :, :3], axis=2) * TRUTH_POSITION_MM
        + np.linalg.norm(Jinv[:, :, 3:], axis=2) * TRUTH_ROTATION_RAD
        + LIMIT_MARGIN_RAD
    )
    inside = np.all((q_seat >= lo + seat_margin) & (q_seat <= hi - seat_margin), axis=1)
    within = along & inside & reachable
    ok = within & clear & same_config
    return DescentCheck(ok, reachable, within, clear, same_config, q_seat, seat_margin)


def _gains(A: np.ndarray, Minv: np.ndarray) -> np.ndarray:
    """(K,) det(I + Aₖ M⁻¹ Aₖᵀ): the factor by which adding candidate k multiplies det M."""
    return np.linalg.det(np.eye(3) + (A @ Minv) @ A.swapaxes(1, 2))


def _more_points_than_candidates(n: int, candidates: int) -> DesignError:
    return DesignError(
        f"{n} points requested but only {candidates} candidates are reachable: ask for at most "
        f"{candidates} points"
    )


def d_optimal(A: np.ndarray, n: int, *, passes: int = 4) -> np.ndarray:
    """Indices of n of the K candidates maximising det(Σ AᵢᵀAᵢ); A is (K, 3, p).

    Greedy from the empty design (a small ridge keeps the first steps defined), then exchange
    passes: each chosen point is swapped for the candidate that raises the determinant most.
    Deterministic: ties go to the lowest index.
    """
    K, _, p = A.shape
    if n > K:
        raise _more_points_than_candidates(n, K)
    ridge = 1e-6 * np.einsum("kip,kip->", A, A) / K * np.eye(p)
    M = ridge.copy()
    chosen: list[int] = []
    taken = np.zeros(K, dtype=bool)

    for _ in range(n):
        g = _gains(A, np.linalg.inv(M))
        g[taken] = -np.inf
        k = int(np.argmax(g))
        chosen.append(k)
        taken[k] = True
        M += A[k].T @ A[k]
    for _ in range(passes):
        improved = False
        for slot in range(n):
            j = chosen[slot]
            Mj = M - A[j].T @ A[j]
            g = _gains(A, np.linalg.inv(Mj))
            g[taken] = -np.inf
            k = int(np.argmax(g))
            own = np.linalg.det(np.eye(3) + A[j] @ np.linalg.solve(Mj, A[j].T))
            if g[k] > own * (1 + 1e-9):
                taken[j], taken[k] = False, True
                chosen[slot] = k
                M = Mj + A[k].T @ A[k]
                improved = True
        if not improved:
            break
    return np.array(sorted(chosen))


def _validation_points(model: RobotModel, frames: np.ndarray):
    """Per mark: the validation pose (10 mm above the surface, the peg normal to the plate) and the
    configurations that reach it comfortably, the default first.

    The spin about the peg is free: the first of four quarter turns that the default configuration
    reaches is taken, else the first that any configuration reaches.
    """
    up = trans(0.0, 0.0, -(MARK_DEPTH_MM + VALIDATION_ABOVE_SURFACE_MM))
    order = (DEFAULT_CONFIG, *(c for c in CONFIGS if c != DEFAULT_CONFIG))
    spins = [frames @ up @ rotz(k * np.pi / 2) for k in range(4)]
    reach = np.zeros((4, len(order), len(frames)), dtype=bool)
    for s, T in enumerate(spins):
        for c, config in enumerate(order):
            q, ok = _ik_in_config(model, T, config)
            reach[s, c] = ok & _comfortable(model, q, ok)
    best = np.where(
        reach[:, 0].any(axis=0), reach[:, 0].argmax(axis=0), reach.any(axis=1).argmax(axis=0)
    )
    poses = np.array([spins[b][m] for m, b in enumerate(best)])
    configs = tuple(
        tuple(order[c] for c in np.flatnonzero(reach[b, :, m])) for m, b in enumerate(best)
    )
    return poses, configs


def validation_joints(model: RobotModel, design: Design) -> np.ndarray:
    """(V, n) nominal joints at each validation point, in its first (preferred) configuration."""
    q = np.zeros((len(design.validation_poses), model.n_joints))
    for config in dict.fromkeys(c[0] for c in design.validation_configs):
        rows = [k for k, c in enumerate(design.validation_configs) if c[0] == config]
        q[rows] = _ik_in_config(model, design.validation_poses[rows], config)[0]
    return q


def _comfortable(model: RobotModel, q: np.ndarray, ok: np.ndarray) -> np.ndarray:
    return singularity_margins(model, np.where(ok[:, None], q, 0.3)).clear_of(**COMFORT)


def plan_design(
    model: RobotModel,
    mark_frames: np.ndarray,
    mark_ids: np.ndarray,
    n: int = 50,
    *,
    sigma_mm: float = 0.1,
    min_validation: int = 20,
    seed: int = 0,
    max_tilt_rad: float = np.radians(30.0),
    configs: Sequence[str] = CONFIGS,
) -> Design:
    """Plan n touches for identification and choose the held-out validation marks.

    `mark_frames` (M, 4, 4): each mark's frame in the world (origin at the cone's apex, z into the
    plate); `mark_ids` (M, 2) their (i, j). Validation marks are those with i + j odd whose
    validation point some configuration reaches comfortably (a checkerboard, so the fit's marks
    surround every validation mark); the others are the fit's. `seed` turns the candidates'
    spins about the peg axis, so that seeds give different (equally good) designs. `configs` and
    `max_tilt_rad` restrict the candidates (one configuration and no tilt is the paper's setup).
    """
    frames = np.asarray(mark_frames, dtype=float)
    ids = np.asarray(mark_ids, dtype=int)
    if frames.shape != (len(ids), 4, 4) or ids.shape != (len(ids), 2):
        raise ValueError("mark_frames must be (M, 4, 4) and mark_ids (M, 2)")
    vpose, vconfigs = _validation_points(model, frames)
    val = np.array([bool(c) for c in vconfigs]) & (ids.sum(axis=1) % 2 == 1)
    if val.sum() < min_validation:
        raise DesignError(
            f"only {int(val.sum())} validation marks are reachable, {min_validation} needed"
        )
    fit_marks = np.flatnonzero(~val)
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2 * np.pi)
    cand = candidate_poses(
        model, frames[fit_marks] @ rotz(phase), max_tilt_rad=max_tilt_rad, configs=configs
    )
    if len(cand.q) < n:
        raise _more_points_than_candidates(n, len(cand.q))
    P = model.n_parameters
    _, J = tip_and_position_jacobian(model, np.zeros(P), cand.q)
    J = J / sigma_per_axis(sigma_mm, len(cand.q))[:, :, None]
    ana = analyse_identifiability(J.reshape(-1, P), model.parameter_names())
    A = J[:, :, ana.identifiable] / ana.column_norms[ana.identifiable]
    pick = d_optimal(A, n)
    chosen = analyse_identifiability(J[pick].reshape(-1, P), model.parameter_names())
    rest = np.setdiff1d(np.arange(len(cand.q)), pick)
    marks = ids[fit_marks][cand.mark_index]
    return Design(
        **_touches(cand, marks, A, pick),
        validation_marks=ids[val],
        validation_poses=vpose[val],
        validation_configs=tuple(c for c, v in zip(vconfigs, val, strict=True) if v),
        rank=chosen.rank,
        condition_number=chosen.condition_number,
        candidates=len(cand.q),
        spares=Spares(**_touches(cand, marks, A, rest)),
    )


def _touches(cand: Candidates, marks: np.ndarray, info: np.ndarray, index: np.ndarray) -> dict:
    """The touch fields `Design` and `Spares` share, for the candidates at `index` (K,): joints
    (K, n) rad, seat and hover poses (K, 4, 4) mm, configuration names, marks (K, 2), tilts (K,)
    rad and the whitened, column-scaled position H blocks `info` (K, 3, p)."""
    return dict(
        q=cand.q[index],
        seat=cand.seat[index],
        hover=cand.hover[index],
        config=tuple(CONFIGS[c] for c in cand.config[index]),
        marks=marks[index],
        tilt_rad=cand.tilt_rad[index],
        info=info[index],
    )
