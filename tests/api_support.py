"""Shared pieces for the API tests: a calibration store holding a known calibrated model."""

import numpy as np

from rclang.kinematics import CalibratedModel, puma560
from rclang.params import InMemoryStore
from rclang.sim.truth import resolve_truth, true_errors


def calibrated(errors, robot: str = "sim-hayati1988") -> CalibratedModel:
    """A calibration of the nominal PUMA with the given errors (`perturb` order, mm and rad)."""
    nominal = puma560()
    P = nominal.n_parameters
    return CalibratedModel(
        nominal=nominal,
        errors=np.asarray(errors, dtype=float),
        std=np.zeros(P),
        identifiable=np.ones(P, dtype=bool),
        covariance=np.zeros((P, P)),
        robot=robot,
    )


def perfect_store(truth: str = "hayati1988") -> InMemoryStore:
    """A store whose current calibration is the simulated robot's exact truth."""
    store = InMemoryStore()
    store.save(calibrated(true_errors(resolve_truth(truth), puma560())))
    return store


def errors_with(**values) -> np.ndarray:
    """A zero error vector with the named parameters set."""
    names = puma560().parameter_names()
    e = np.zeros(len(names))
    for name, v in values.items():
        e[names.index(name)] = v
    return e
