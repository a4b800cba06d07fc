"""Seating the peg in a mark: a quasi-static contact equilibrium iterated from the touch.

After a guarded descent stops on force with the tip on a cone wall, the wrist's compliance lets the
tip slide: the controller presses along the peg with `SEAT_PRELOAD_N` and yields to the contact's
lateral force. Each iteration moves the tip by the net force (contact plus preload) times the
compliance 1/k (k the contact stiffness: a step that lands on the local equilibrium of the
penetration), at most `SEAT_MAX_STEP_MM`, and the joints follow through the true robot's Jacobian
with the orientation held. On a 45° wall the tip slides down the generator by about 0.7 mm per
iteration until it settles just beyond the apex (by preload / k); the preload is then released
tenfold per iteration and the tip comes to rest at the apex with no force. Each iteration stands for `SEAT_STEP_S` of virtual time.

The cone admits the peg only if the peg's axis is within the cone's half-angle of the plate's
normal; a peg tilted further would press its side against the rim, and does not seat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import RobotModel, fk, fk_and_jacobian
from ..kinematics.transforms import so3_log
from .contact import CONTACT_STIFFNESS_N_PER_MM, contact_force_world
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
#: The slide has settled in the apex once a step is this small (on a wall it is ~0.7 mm).
_SETTLED_MM = 0.01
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
        contact = plate_contact(T[None, :3, 3], seat)
        if not contact.in_dimple[0]:
            return _failed(path, n, "left_dimple", "the tip slid out of the dimple")
        step = (contact_force_world(contact)[0] + preload * axis) / CONTACT_STIFFNESS_N_PER_MM
        size = np.linalg.norm(step)
        if releasing and size < SEAT_TOLERANCE_MM:
            return Seating(np.array(path).reshape(-1, n), True, len(path), "seated", "seated")
        if size > SEAT_MAX_STEP_MM:
            step *= SEAT_MAX_STEP_MM / size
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


def _damped_solve(J: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Damped least squares: near the wrist singularity a plain inverse would spin joints 4 and 6."""
    JJt = J @ J.T
    return J.T @ np.linalg.solve(JJt + _DAMPING**2 * np.eye(len(JJt)), twist)


def _failed(path, n, reason, note) -> Seating:
    q = np.array(path).reshape(-1, n)
    return Seating(q, False, len(q), reason, note)
