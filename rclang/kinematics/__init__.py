"""Kinematics of serial arms: pure numpy, mm and radians, nothing of the language above it."""

from .calibrated import CalibratedModel, CalibrationSource, CalibrationSourceError, Measurements
from .config import ALL_CONFIGS, Config
from .fk import (
    fk,
    fk_and_jacobian,
    fk_frames,
    jacobian,
    link_transforms,
    observation_matrix,
    tip_observation_matrix,
)
from .ik import (
    IK_REASONS,
    IKResult,
    NoClosedForm,
    SingularityMargins,
    WristReach,
    ik_nominal,
    ik_solutions,
    singularity_margins,
    wrist_reach,
)
from .model import Link, RobotModel, TableRowError
from .precise import PreciseResult, ik_precise
from .puma import puma560

__all__ = [
    "ALL_CONFIGS",
    "IK_REASONS",
    "CalibratedModel",
    "CalibrationSource",
    "CalibrationSourceError",
    "Config",
    "IKResult",
    "Link",
    "Measurements",
    "NoClosedForm",
    "PreciseResult",
    "RobotModel",
    "SingularityMargins",
    "TableRowError",
    "WristReach",
    "fk",
    "fk_and_jacobian",
    "fk_frames",
    "ik_nominal",
    "ik_precise",
    "ik_solutions",
    "jacobian",
    "link_transforms",
    "observation_matrix",
    "perturb",
    "puma560",
    "singularity_margins",
    "tip_observation_matrix",
    "wrist_reach",
]


def perturb(model: RobotModel, errors) -> RobotModel:
    """`model.perturb(errors)`: errors in `parameter_names()` order, mm and radians."""
    return model.perturb(errors)
