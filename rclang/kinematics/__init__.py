"""Kinematics of serial arms: pure numpy, mm and radians, nothing of the language above it."""

from .calibrated import CalibratedModel, CalibrationSource, CalibrationSourceError, Measurements
from .fk import fk, fk_and_jacobian, fk_frames, jacobian, link_transforms, observation_matrix
from .model import Link, RobotModel
from .puma import puma560

__all__ = [
    "CalibratedModel",
    "CalibrationSource",
    "CalibrationSourceError",
    "Link",
    "Measurements",
    "RobotModel",
    "fk",
    "fk_and_jacobian",
    "fk_frames",
    "jacobian",
    "link_transforms",
    "observation_matrix",
    "perturb",
    "puma560",
]


def perturb(model: RobotModel, errors) -> RobotModel:
    """`model.perturb(errors)`: errors in `parameter_names()` order, mm and radians."""
    return model.perturb(errors)
