"""The controller protocol, motion errors and the motion planner."""

from .errors import (
    Collision,
    ConfigUnavailable,
    ControllerFault,
    GuardNotTriggered,
    JointLimit,
    MotionError,
    NotConverged,
    Singular,
    Unreachable,
)
from .protocol import (
    GUARD_QUANTITIES,
    SERVO_DT_S,
    SERVO_RATE_HZ,
    Controller,
    Execution,
    GuardCondition,
    Instrument,
    Trajectory,
    capabilities,
)

__all__ = [
    "GUARD_QUANTITIES",
    "SERVO_DT_S",
    "SERVO_RATE_HZ",
    "Collision",
    "ConfigUnavailable",
    "Controller",
    "ControllerFault",
    "Execution",
    "GuardCondition",
    "GuardNotTriggered",
    "Instrument",
    "JointLimit",
    "MotionError",
    "NotConverged",
    "Singular",
    "Trajectory",
    "Unreachable",
    "capabilities",
]
