"""Shared pieces for the API tests: a calibration store holding a known calibrated model, and
docs/embedding.md's custom controller."""

import numpy as np

from rclang.controller import Execution
from rclang.kinematics import CalibratedModel, puma560
from rclang.kinematics.puma import PUMA560_HOME_RAD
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


class IdealArm:
    """docs/embedding.md's custom controller: it follows every sample exactly."""

    identity = "ideal-puma-1"

    def __init__(self, model=None, joints_rad=PUMA560_HOME_RAD):
        self.model = puma560() if model is None else model
        self._q = np.array(joints_rad, dtype=float)
        self._t = 0.0

    def joints(self):
        return self._q.copy()

    def now(self):
        return self._t

    def execute(self, trajectory, *, until_t=None):
        k = len(trajectory)
        if until_t is not None:
            k = int(np.searchsorted(trajectory.t_s, until_t, side="right"))
        t, q = trajectory.t_s[:k], trajectory.q[:k]
        if k:
            self._q, self._t = np.array(q[-1]), float(t[-1])
        if until_t is not None:
            self._t = max(self._t, float(until_t))
        return Execution(t, q, complete=k == len(trajectory))

    def stop(self):
        pass
