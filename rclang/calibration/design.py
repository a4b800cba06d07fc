"""Pose planning for observability: which touches of the plate's marks to measure.

Candidates: every fit mark, in each of the 8 arm configurations where the nominal closed form
reaches it, with the peg normal to the plate or tilted (at most `max_tilt_rad`, 30° by default,
inside the mark's 45° cone) about several azimuths, and rotated about its own axis so that q6
varies. Each candidate is checked before it is offered: the seat pose and the hover pose 30 mm
above the surface are reachable in the same configuration, within the joint limits, and clear of
the singularities by comfortable margins (|sin q5| >= 0.1, the elbow 5° from stretched/folded,
ρ >= 50 mm: the planner's warning thresholds, not its refusal ones).

Selection: D-optimal (maximum det of the information matrix Σ AᵢᵀAᵢ, Aᵢ the whitened, column-scaled
world position H of the identifiable parameters at candidate i), by a greedy build followed by
Fedorov exchange passes; the determinant lemma makes every trial a 3x3 determinant.

Validation marks are chosen first and never touched in the fit (at least 20).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product

import numpy as np

from ..kinematics import RobotModel, singularity_margins
from ..kinematics.transforms import roty, rotz, trans
from .identify import analyse_identifiability, tip_and_position_jacobian

__all__ = [
    "CONFIGS",
    "DEFAULT_CONFIG",
    "Design",
    "DesignError",
    "candidate_poses",
    "d_optimal",
    "plan_design",
    "validation_joints",
]

#: The 8 arm configurations, in `ik_solutions`' order.
CONFIGS = tuple(
    ",".join(c) for c in product(("righty", "lefty"), ("above", "below"), ("noflip", "flip"))
)
DEFAULT_CONFIG = "righty,above,noflip"
#: Comfortable margins from the singularities for a planned touch (CELL.md warning thresholds).
COMFORT = {"wrist": 0.1, "elbow_rad": np.radians(5.0), "shoulder_mm": 50.0}
HOVER_ABOVE_SURFACE_MM = 30.0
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
class Design:
    """A measurement plan and its held-out validation marks.

    Touches (N): `q` nominal joints at the seat, `seat` and `hover` tool poses (world), `config`
    names, `marks` (N, 2) ids, `tilt_rad`. Validation (V): `validation_marks` (V, 2) ids,
    `validation_poses` (V, 4, 4), the validation points (10 mm above the surface, peg normal), and
    `validation_configs`, per mark the configurations that reach it (the default first if it does).
    `condition_number` and `rank` are those of the identification on the planned joints.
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
    ok: bool = True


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
    azimuths: int = 4,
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
        parts.append((q[k], k, np.full(len(k), c)))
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


def d_optimal(A: np.ndarray, n: int, *, passes: int = 4) -> np.ndarray:
    """Indices of n of the K candidates maximising det(Σ AᵢᵀAᵢ); A is (K, 3, p).

    Greedy from the empty design (a small ridge keeps the first steps defined), then exchange
    passes: each chosen point is swapped for the candidate that raises the determinant most.
    Deterministic: ties go to the lowest index.
    """
    K, _, p = A.shape
    if n > K:
        raise DesignError(f"{n} points requested but only {K} candidates are reachable")
    ridge = 1e-6 * np.einsum("kip,kip->", A, A) / K * np.eye(p)
    M = ridge.copy()
    chosen: list[int] = []
    taken = np.zeros(K, dtype=bool)

    At = A.swapaxes(1, 2)

    def gains(Minv):
        return np.linalg.det(np.eye(3) + (A @ Minv) @ At)

    for _ in range(n):
        g = gains(np.linalg.inv(M))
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
            g = gains(np.linalg.inv(Mj))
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
        raise DesignError(f"{n} points requested but only {len(cand.q)} candidates are reachable")
    P = model.n_parameters
    _, J = tip_and_position_jacobian(model, np.zeros(P), cand.q)
    J = J / sigma_mm
    ana = analyse_identifiability(J.reshape(-1, P), model.parameter_names())
    A = J[:, :, ana.identifiable] / ana.column_norms[ana.identifiable]
    pick = d_optimal(A, n)
    chosen = analyse_identifiability(J[pick].reshape(-1, P), model.parameter_names())
    return Design(
        q=cand.q[pick],
        seat=cand.seat[pick],
        hover=cand.hover[pick],
        config=tuple(CONFIGS[c] for c in cand.config[pick]),
        marks=ids[fit_marks][cand.mark_index[pick]],
        tilt_rad=cand.tilt_rad[pick],
        validation_marks=ids[val],
        validation_poses=vpose[val],
        validation_configs=tuple(c for c, v in zip(vconfigs, val, strict=True) if v),
        rank=chosen.rank,
        condition_number=chosen.condition_number,
        candidates=len(cand.q),
    )
