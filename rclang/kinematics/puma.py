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
    "PUMA560_LIMITS_DEG",
    "PUMA560_PEG",
    "PUMA560_ROWS",
    "RTB_PUMA560_QLIM_DEG",
    "RTB_TO_TABLE_OFFSET_DEG",
    "RTB_TO_TABLE_SIGN",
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

#: roboticstoolbox-python's `Puma560` (models/DH/Puma560.py, standard DH, after Corke &
#: Armstrong-Hélouvry 1994; joint limits after Wang & Chen 1991): `qlim`, degrees, in its convention.
RTB_PUMA560_QLIM_DEG = np.array(
    [
        [-160.0, 160.0],
        [-45.0, 225.0],
        [-225.0, 45.0],
        [-110.0, 170.0],
        [-100.0, 100.0],
        [-266.0, 266.0],
    ]
)

#: The joint mapping q_table = RTB_TO_TABLE_SIGN * q_rtb + RTB_TO_TABLE_OFFSET_DEG (degrees): with
#: it, rtb's standard-DH structure (d1, a2, d3 > 0, a3 > 0, d4; twists 90, 0, -90, 90, -90, 0°) and
#: Table 1's frames have the same world joint axes, oriented alike, the same wrist centre (with
#: matched lengths: rtb's d3 = d2 + d3 of Table 1, its a3 = -a3) and the same frame 6. Table 1's zero
#: is the arm turned half a turn about joint 1 and folded over (the lefty mirror of rtb's "L");
#: joint 2's offset is written -180° (the same rotation as +180°) so that its range contains 0.
#: tests/test_kinematics_puma.py checks the mapping to 1e-9.
RTB_TO_TABLE_SIGN = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
RTB_TO_TABLE_OFFSET_DEG = np.array([180.0, -180.0, 180.0, 0.0, 0.0, 180.0])

#: Joint limits in Table 1's convention, degrees: rtb's `qlim` through the mapping. Joint 1 cannot
#: reach its Table-1 zero (rtb's ±180°); joint 6 spans more than a turn (-86° to 446°).
PUMA560_LIMITS_DEG = np.sort(
    RTB_TO_TABLE_SIGN[:, None] * RTB_PUMA560_QLIM_DEG + RTB_TO_TABLE_OFFSET_DEG[:, None], axis=1
)

#: Joint speed limits (rad/s): CELL.md's defaults, 100°/s for joints 1-3 and 200°/s for 4-6, set
#: below the PUMA 560's own maxima so that planned motions stay well within what the arm can do.
PUMA560_JOINT_SPEED_LIMITS_RAD_S = np.radians([100.0, 100.0, 100.0, 200.0, 200.0, 200.0])
#: Joint acceleration limits (rad/s²): full speed in one third of a second (this project's choice).
PUMA560_JOINT_ACCEL_LIMITS_RAD_S2 = 3.0 * PUMA560_JOINT_SPEED_LIMITS_RAD_S

#: HOME (Table 1's convention, radians): righty, above, noflip, the peg pointing straight down with
#: its tip 457 mm above the plate's top, over the plate (world (533.7, -11.3, 656.6) mm), every
#: joint at least 35° inside its limits and far from the singularities (|sin q5| = 0.87, elbow 77°
#: from stretched, ρ = 513 mm). In rtb's convention it is (15, 70, -190, 0, -60, -165)°.
PUMA560_HOME_RAD = np.radians([195.0, -110.0, -10.0, 0.0, -60.0, 15.0])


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
