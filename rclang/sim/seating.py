"""Seating the peg in a mark: a quasi-static contact equilibrium iterated from the touch.

After a guarded descent stops on force with the tip on a cone wall, the wrist's compliance lets the
tip slide: the controller presses along the peg with `SEAT_PRELOAD_N` and yields to the contact's
force. The equilibrium sought is the minimum of the potential ½·k·depth² − preload·(axis·tip) (k the
contact stiffness), and each iteration is a Newton step on it: the net force (contact plus preload)
through the contact's stiffness matrix K = −∂F/∂tip, kept within a trust region of
`SEAT_MAX_STEP_MM` (how far the wrist yields in one iteration). On a frictionless wall K has
stiffness only along the wall's normal, so the step lands on the equilibrium penetration across the
wall and slides the full millimetre along it, however small the preload's component along the wall
(a peg tilted 30° toward the wall it presses on keeps only a quarter of its preload along it: a
plain force-times-compliance step would creep there at a quarter of a millimetre per iteration).
Past the apex the contact pulls the tip toward the apex point with K = k·I, and one step lands on
the equilibrium just beyond it (preload / k along the peg). The preload is then released tenfold
per iteration, each step again landing on the equilibrium, and the tip comes to rest at the apex
with no force. The joints follow each step through the true robot's Jacobian with the orientation
held. Each iteration stands for `SEAT_STEP_S` of virtual time.

The cone admits the peg only if the peg's axis is within the cone's half-angle of the plate's
normal; a peg tilted further would press its side against the rim, and does not seat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import RobotModel, fk, fk_and_jacobian
from ..kinematics.transforms import so3_log
from .contact import contact_force_world
from .plate import MARK_CONE_HALF_ANGLE_RAD, Seat, plate_contact, plate_frame

__all__ = [
    "SEAT_MAX_ITERATIONS",
    "SEAT_MAX_STEP_MM",
    "SEAT_PRELOAD_N",
    "SEAT_RELEASE_FACTOR",
    "SEAT_STEP_S",
    "SEAT_TOLERANCE_MM",
    "Seating",
    "peg_tilt_rad",
    "seat_peg",
]

SEAT_PRELOAD_N = 20.0
SEAT_MAX_STEP_MM = 1.0
SEAT_STEP_S = 0.02
SEAT_MAX_ITERATIONS = 50
SEAT_TOLERANCE_MM = 1e-6
#: Once settled the preload is released by this factor per iteration, the tip rising to the apex.
SEAT_RELEASE_FACTOR = 0.1
#: The slide has settled in the apex once a step is this small (on a wall it is ~1 mm).
_SETTLED_MM = 0.01
#: Finite-difference step for the contact's stiffness matrix, mm.
_PROBE_MM = 1e-5
#: Damping of the joint step (rad-scale units): it only acts near a singularity.
_DAMPING = 1e-3


@dataclass(frozen=True, eq=False)
class Seating:
    """The outcome of a seating: `q` (K, n) the joints after each iteration (K = iterations),
    `ok` the peg seated, `reason` one of ``seated``, ``tilted``, ``left_dimple``, ``joint_limit``,
    ``not_converged``, and a `note` for people."""

    q: np.ndarray
    ok: bool
    iterations: int
    reason: str
    note: str

    @property
    def duration_s(self) -> float:
        return self.iterations * SEAT_STEP_S


def peg_tilt_rad(tool_pose) -> float:
    """The angle between the peg's axis (tool z) and the plate's inward normal, radians."""
    inward = -plate_frame()[:3, 2]
    return float(np.arccos(np.clip(np.asarray(tool_pose)[:3, 2] @ inward, -1.0, 1.0)))


def seat_peg(
    model: RobotModel,
    q_touch,
    seat: Seat,
    *,
    preload_n: float = SEAT_PRELOAD_N,
    max_iterations: int = SEAT_MAX_ITERATIONS,
) -> Seating:
    """Iterate the peg from the touch `q_touch` (n,) to its seat in `seat.mark`, on the true `model`."""
    q = np.array(q_touch, dtype=float)
    n = model.n_joints
    start = fk(model, q)
    tilt = peg_tilt_rad(start)
    if tilt > MARK_CONE_HALF_ANGLE_RAD:
        return Seating(
            np.empty((0, n)),
            False,
            0,
            "tilted",
            f"the peg is tilted {np.degrees(tilt):.1f} deg from the plate's normal; the cone admits "
            f"at most {np.degrees(MARK_CONE_HALF_ANGLE_RAD):.0f} deg",
        )
    R_hold = start[:3, :3]
    axis = R_hold[:, 2]
    lo, hi = model.joint_limits.T
    preload = preload_n
    releasing = False
    path = []
    for _ in range(max_iterations):
        T, J = fk_and_jacobian(model, q, frame="world")
        tip = T[:3, 3]
        contact = plate_contact(tip[None], seat)
        if not contact.in_dimple[0]:
            return _failed(path, n, "left_dimple", "the tip slid out of the dimple")
        force, stiffness = _force_and_stiffness(tip, seat)
        step = _trust_region_step(force + preload * axis, stiffness, SEAT_MAX_STEP_MM)
        size = np.linalg.norm(step)
        if releasing and size < SEAT_TOLERANCE_MM:
            return Seating(np.array(path).reshape(-1, n), True, len(path), "seated", "seated")
        twist = np.concatenate([step, so3_log(R_hold @ T[:3, :3].T)])
        q = q + _damped_solve(J, twist)
        if np.any(q < lo) or np.any(q > hi):
            return _failed(path, n, "joint_limit", "a joint reached its limit while seating")
        path.append(q)
        releasing = releasing or size < _SETTLED_MM
        if releasing:
            preload *= SEAT_RELEASE_FACTOR
    return _failed(
        path, n, "not_converged", f"the peg did not come to rest in {max_iterations} iterations"
    )


def _force_and_stiffness(tip: np.ndarray, seat: Seat) -> tuple[np.ndarray, np.ndarray]:
    """The contact force on the tip (3,) N and its stiffness matrix K = −∂F/∂tip (3, 3) N/mm,
    symmetric, by central differences over the contact model (so it holds for any of its surfaces:
    a wall, the apex, the plate's top)."""
    probes = tip + np.concatenate([np.zeros((1, 3)), np.eye(3) * _PROBE_MM, -np.eye(3) * _PROBE_MM])
    F = contact_force_world(plate_contact(probes, seat))
    K = -(F[1:4] - F[4:7]).T / (2 * _PROBE_MM)
    return F[0], (K + K.T) / 2


def _trust_region_step(force: np.ndarray, stiffness: np.ndarray, radius_mm: float) -> np.ndarray:
    """The step s (3,) mm minimising the local potential −force·s + ½ sᵀKs within |s| <= radius.

    The Newton step K⁻¹·force where K is stiff enough to keep it inside; else the boundary solution
    (K + λI)⁻¹·force with λ > 0 found by Newton's method on 1/|s(λ)| − 1/radius (which is nearly
    linear in λ, so a few iterations suffice).
    """
    mu, V = np.linalg.eigh(stiffness)
    mu = np.maximum(mu, 0.0)  # the contact's potential is convex; rounding may leave -0
    c = V.T @ force
    floor = 1e-9 * max(float(mu[-1]), 1.0)
    lam = 0.0 if mu[0] > floor else floor
    norm = float(np.linalg.norm(c / (mu + lam)))
    for _ in range(30):
        if norm <= radius_mm * (1 + 1e-9):
            break
        d = mu + lam
        dnorm = -float(np.sum(c**2 / d**3)) / norm
        lam += (1.0 / radius_mm - 1.0 / norm) * norm**2 / -dnorm
        norm = float(np.linalg.norm(c / (mu + lam)))
    return V @ (c / (mu + lam))


def _damped_solve(J: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Damped least squares: near the wrist singularity a plain inverse would spin joints 4 and 6."""
    JJt = J @ J.T
    return J.T @ np.linalg.solve(JJt + _DAMPING**2 * np.eye(len(JJt)), twist)


def _failed(path, n, reason, note) -> Seating:
    q = np.array(path).reshape(-1, n)
    return Seating(q, False, len(q), reason, note)
