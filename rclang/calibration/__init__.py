"""Calibration: measurement records, pose planning, identification, validation, the probe routine.

Imports only `rclang.kinematics`; scipy is imported inside the functions that need it.
"""

from .identify import (
    CalibrationRefused,
    Identifiability,
    Identification,
    Rejected,
    Unidentifiable,
    identifiability,
    identify,
)

__all__ = [
    "CalibrationRefused",
    "Identifiability",
    "Identification",
    "Rejected",
    "Unidentifiable",
    "identifiability",
    "identify",
]
