"""Contact and the wrist force/torque sensor.

Contact is a penalty model at the peg's tip (a point): the plate pushes back along the contact
normal with `CONTACT_STIFFNESS_N_PER_MM` times the penetration, frictionless. The stiffness is the
effective one of plate, peg, wrist sensor and arm in series, so a penetration of a fraction of a
millimetre stands for their combined deflection.

The sensor reports the environment's force on the tool, and its moment about the flange (frame 6's
origin, where the sensor sits), both in *tool axes*: [fx, fy, fz] N and [tx, ty, tz] Nm. With the
peg pointing down (tool z towards the plate) the plate pushes the tip up, against tool z, so
pressing the peg down reads negative fz and a guarded descent `until force z < -5 N` stops at
0.25 mm of penetration. Each reading carries independent Gaussian noise.
"""

from __future__ import annotations

import numpy as np

from .plate import PlateContact

__all__ = [
    "CONTACT_STIFFNESS_N_PER_MM",
    "FORCE_NOISE_N",
    "TORQUE_NOISE_NM",
    "contact_force_world",
    "sensor_wrench",
    "with_sensor_noise",
]

CONTACT_STIFFNESS_N_PER_MM = 20.0
FORCE_NOISE_N = 0.05
TORQUE_NOISE_NM = 0.002

_NMM_PER_NM = 1000.0


def contact_force_world(contact: PlateContact) -> np.ndarray:
    """The plate's force on the tip (N, 3), world axes, N: stiffness x penetration along the normal."""
    push = CONTACT_STIFFNESS_N_PER_MM * np.maximum(contact.depth_mm, 0.0)
    return push[:, None] * contact.normal


def sensor_wrench(force_world, tip_world_mm, tool_poses, flange_world_mm) -> np.ndarray:
    """The noise-free sensor reading (N, 6) for a force applied at the tip.

    force_world (N, 3) N; tip_world_mm, flange_world_mm (N, 3); tool_poses (N, 4, 4) world poses of
    the tool, whose rotation gives the tool axes. Force in N, moment about the flange in Nm.
    """
    R = np.asarray(tool_poses)[:, :3, :3]
    lever = np.asarray(tip_world_mm) - np.asarray(flange_world_mm)
    moment_world = np.cross(lever, force_world) / _NMM_PER_NM
    to_tool = R.swapaxes(1, 2)
    return np.concatenate(
        [
            np.einsum("nij,nj->ni", to_tool, force_world),
            np.einsum("nij,nj->ni", to_tool, moment_world),
        ],
        axis=1,
    )


def with_sensor_noise(wrench: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Readings of a wrench (N, 6): N(0, FORCE_NOISE_N) per force axis, N(0, TORQUE_NOISE_NM) per
    moment axis, independent per sample."""
    sigma = np.repeat([FORCE_NOISE_N, TORQUE_NOISE_NM], 3)
    return wrench + rng.normal(size=np.shape(wrench)) * sigma
