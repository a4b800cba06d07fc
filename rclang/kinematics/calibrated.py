"""`CalibratedModel`: the one type calibration produces, the store keeps and `pmove` uses."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np

from .model import RobotModel

__all__ = ["CalibratedModel", "CalibrationSource", "CalibrationSourceError", "Measurements"]


def _frozen(a, dtype=float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Measurements:
    """Measured tip positions: joints q (M, n) in rad or mm, tips (M, 3) in world mm.

    `marks` (M, 2) are the plate index marks touched (-1 where none applies).
    """

    q: np.ndarray
    tip_mm: np.ndarray
    marks: np.ndarray | None = None

    def __post_init__(self) -> None:
        q = _frozen(self.q)
        tip = _frozen(self.tip_mm)
        if q.ndim != 2 or tip.shape != (len(q), 3):
            raise ValueError(
                f"measurements need q (M, n) and tip_mm (M, 3), got {q.shape}, {tip.shape}"
            )
        marks = np.full((len(q), 2), -1) if self.marks is None else self.marks
        marks = _frozen(marks, dtype=int)
        if marks.shape != (len(q), 2):
            raise ValueError(f"marks must be (M, 2), got {marks.shape}")
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "tip_mm", tip)
        object.__setattr__(self, "marks", marks)

    def __len__(self) -> int:
        return len(self.q)


@dataclass(frozen=True, eq=False)
class CalibratedModel:
    """A nominal model with identified errors (`parameter_names()` order, mm and rad).

    `std` is NaN and `identifiable` False where a parameter was held at nominal; `covariance` is
    (P, P) with zeros in held rows and columns. `tool` is the probe tool the calibration was made
    with (world-independent: frame n to the tip, in the nominal model's tool slot).
    `residuals_mm` (M, 3) are the fit's world-frame residuals (measured minus predicted tip), one
    row per measurement, when the calibration recorded them.
    """

    nominal: RobotModel
    errors: np.ndarray
    std: np.ndarray
    identifiable: np.ndarray
    covariance: np.ndarray
    robot: str
    version: int = 0
    tool: np.ndarray | None = None
    sigma_mm: float = float("nan")
    measurements: Measurements | None = None
    created: str = ""
    info: dict = field(default_factory=dict)
    residuals_mm: np.ndarray | None = None

    def __post_init__(self) -> None:
        P = self.nominal.n_parameters
        errors = _frozen(self.errors)
        std = _frozen(self.std)
        ident = _frozen(self.identifiable, dtype=bool)
        cov = _frozen(self.covariance)
        if errors.shape != (P,) or std.shape != (P,) or ident.shape != (P,) or cov.shape != (P, P):
            raise ValueError(f"a calibration of this model needs {P} parameters")
        object.__setattr__(self, "errors", errors)
        object.__setattr__(self, "std", std)
        object.__setattr__(self, "identifiable", ident)
        object.__setattr__(self, "covariance", cov)
        tool = self.nominal.tool if self.tool is None else self.tool
        object.__setattr__(self, "tool", _frozen(tool))
        if self.residuals_mm is not None:
            residuals = _frozen(self.residuals_mm)
            m = len(self.measurements) if self.measurements is not None else len(residuals)
            if residuals.shape != (m, 3):
                raise ValueError(f"residuals_mm must be ({m}, 3), got {residuals.shape}")
            object.__setattr__(self, "residuals_mm", residuals)

    @cached_property
    def model(self) -> RobotModel:
        """The calibrated robot: the nominal model with the identified errors applied."""
        return self.nominal.perturb(self.errors)

    def parameter(self, name: str) -> tuple[float, float]:
        """(estimate, std) of one parameter by name."""
        k = self.nominal.parameter_names().index(name)
        return float(self.errors[k]), float(self.std[k])


class CalibrationSourceError(Exception):
    """A calibration source could not give a usable answer; the message says why and where."""


@runtime_checkable
class CalibrationSource(Protocol):
    """Where `pmove` gets a robot's current calibration (the parameter store, or a test double).

    `current(identity)` returns the calibration made on that robot, or None when it has none; an
    implementation never returns another robot's calibration. When a calibration is recorded but
    cannot be used (a corrupt or foreign store file), it raises `CalibrationSourceError`, so a
    caller can report it without knowing the source's own error types.
    """

    def current(self, identity: str) -> CalibratedModel | None: ...
