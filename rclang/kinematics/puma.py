"""The PUMA 560 of Hayati, Tso & Roston (1988), Table 1, in its nominal geometry.

Link parameters are Table 1's nominal column exactly (modified DH, link 3 in Hayati's parallel form).
The base puts the world's z up with the shoulder at a realistic height, and the tool is the
calibration probe: a pointed peg whose tip lies on the joint-6 axis (see docs/kinematics.md).
"""

from __future__ import annotations

import numpy as np

from .model import RobotModel
from .transforms import rotx, trans

__all__ = [
    "PUMA560_BASE",
    "PUMA560_HOME_RAD",
    "PUMA560_JOINT_ACCEL_LIMITS_RAD_S2",
    "PUMA560_JOINT_SPEED_LIMITS_RAD_S",
    "PUMA560_PEG",
    "PUMA560_ROWS",
    "puma560",
]

#: Table 1's nominal column (degrees and mm); link 3 carries Hayati's β.
PUMA560_ROWS: tuple[dict, ...] = (
    {"alpha": -90.0, "a": 0.0, "theta": 0.0, "d": 0.0},
    {"alpha": -90.0, "a": 0.0, "theta": 0.0, "d": 149.09},
    {"alpha": 0.0, "a": 431.80, "beta": 0.0, "theta": 0.0, "d": 0.0},
    {"alpha": 90.0, "a": -20.32, "theta": 0.0, "d": 433.07},
    {"alpha": -90.0, "a": 0.0, "theta": 0.0, "d": 0.0},
    {"alpha": 90.0, "a": 0.0, "theta": 0.0, "d": 0.0},
)

#: World to frame 0: frame 0's y (joint 1's axis) is the world's up; frame 0 is 660 mm above the
#: floor, the height of a PUMA 560's shoulder on its standard pedestal.
PUMA560_BASE = trans(0.0, 0.0, 660.0) @ rotx(np.pi / 2)

#: The calibration probe: a pointed peg, its tip on the joint-6 axis 175 mm beyond the wrist centre.
PUMA560_PEG = trans(0.0, 0.0, 175.0)

#: Joint limits in Table 1's convention, degrees (see docs/kinematics.md for the source and mapping).
PUMA560_LIMITS_DEG = np.array(
    [
        [-160.0, 160.0],
        [-225.0, 45.0],
        [-45.0, 225.0],
        [-110.0, 170.0],
        [-100.0, 100.0],
        [-266.0, 266.0],
    ]
)

#: Joint speed and acceleration limits (rad/s, rad/s²).
PUMA560_JOINT_SPEED_LIMITS_RAD_S = np.radians([100.0, 100.0, 100.0, 200.0, 200.0, 200.0])
PUMA560_JOINT_ACCEL_LIMITS_RAD_S2 = np.radians([300.0, 300.0, 300.0, 600.0, 600.0, 600.0])

#: A safe joint position clear of the plate (Table 1's convention, radians).
PUMA560_HOME_RAD = np.radians([0.0, -90.0, 90.0, 0.0, 45.0, 0.0])


def puma560(*, tool=None) -> RobotModel:
    """The nominal PUMA 560 of Table 1, with the cell's base and the probe peg as tool."""
    rows = [
        dict(r, limits=tuple(lim)) for r, lim in zip(PUMA560_ROWS, PUMA560_LIMITS_DEG, strict=True)
    ]
    return RobotModel.from_table(
        rows,
        base=PUMA560_BASE,
        tool=PUMA560_PEG if tool is None else tool,
        name="puma560",
        provenance="Hayati, Tso & Roston (1988), Table 1, nominal column",
    )
