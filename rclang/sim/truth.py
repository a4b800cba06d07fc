"""The simulated robot's true geometry: the nominal PUMA 560 plus hidden errors.

Three truths (`TRUTHS`):

- ``"hayati1988"`` (the default): Table 1's *estimated* column of Hayati, Tso & Roston (1988) taken
  as the true link errors, plus the base and tool errors below (Table 1 reports no base or tool
  errors; these are of the size the paper's cell would have had);
- ``"random"``: every one of the 37 parameters drawn from N(0, 0.5 mm) or N(0, 0.1°) with
  `truth_seed`, the directions a position-only calibration cannot see included;
- ``"nominal"``: no errors.

Only the simulator sees the result; calibration learns it through measurements. `true_model` is
the one entry point that hands the truth out, and it exists for tests only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import RobotModel, puma560

__all__ = [
    "HAYATI1988_BASE_ERRORS",
    "HAYATI1988_LINK_ERRORS",
    "HAYATI1988_TOOL_ERRORS",
    "RANDOM_ANGLE_SIGMA_RAD",
    "RANDOM_LENGTH_SIGMA_MM",
    "TRUTHS",
    "Truth",
    "resolve_truth",
    "true_errors",
    "true_model",
]

TRUTHS = ("hayati1988", "random", "nominal")

#: Table 1 of Hayati, Tso & Roston, "Robot Geometry Calibration" (JPL, 1988), estimated column
#: (degrees and mm; the caption's "rad" is a misprint, see MATH.md section 7), one row per link
#: in the order alpha_{i-1}, a_{i-1}, [beta_{i-1}], theta_i, d_i; link 3 is Hayati's parallel link.
HAYATI1988_LINK_ERRORS: tuple[dict[str, float], ...] = (
    {"alpha": 0.011, "a": -0.67, "theta": 0.180, "d": 2.10},
    {"alpha": -0.079, "a": 0.05, "theta": -0.137, "d": 0.42},
    {"alpha": -0.100, "a": 0.66, "beta": -0.072, "theta": 0.204, "d": 0.42},
    {"alpha": 0.066, "a": 0.31, "theta": -0.109, "d": 0.52},
    {"alpha": 0.124, "a": -0.25, "theta": -0.393, "d": -0.03},
    {"alpha": 0.018, "a": -0.72, "theta": 0.000, "d": -0.08},
)

#: The true base error (x, y, z mm; rx, ry, rz degrees): how far the robot's pedestal sits from
#: where the cell drawing puts it, about 1-2 mm and 0.1°.
HAYATI1988_BASE_ERRORS = (1.2, -1.5, 2.0, 0.10, -0.08, 0.05)

#: The true tool error (x, y, z mm; rx, ry, rz degrees): the peg's tip about 0.5 mm from its
#: drawing. A pointed tip has no orientation of its own, so the rotations are zero.
HAYATI1988_TOOL_ERRORS = (0.4, -0.3, 0.5, 0.0, 0.0, 0.0)

RANDOM_LENGTH_SIGMA_MM = 0.5
RANDOM_ANGLE_SIGMA_RAD = np.radians(0.1)


@dataclass(frozen=True)
class Truth:
    """A resolved truth: its name, the seed (random only) and the identity it gives the robot."""

    name: str
    seed: int | None

    @property
    def identity(self) -> str:
        return f"sim-random-{self.seed}" if self.name == "random" else f"sim-{self.name}"


def resolve_truth(truth: str, truth_seed: int | None = None) -> Truth:
    """Check a truth name and seed: `truth_seed` belongs to ``"random"`` only (default 0)."""
    if truth not in TRUTHS:
        raise ValueError(f"unknown truth {truth!r}; choose one of {', '.join(TRUTHS)}")
    if truth != "random":
        if truth_seed is not None:
            raise ValueError(f"a truth seed only applies to truth 'random', not {truth!r}")
        return Truth(truth, None)
    seed = 0 if truth_seed is None else truth_seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"truth seed must be a non-negative integer, got {truth_seed!r}")
    return Truth("random", int(seed))


def _hayati1988_errors(model: RobotModel) -> np.ndarray:
    link_part = [
        np.radians(value) if key in ("alpha", "beta", "theta") else value
        for row in HAYATI1988_LINK_ERRORS
        for key, value in row.items()
    ]
    base, tool = (
        np.concatenate([e[:3], np.radians(e[3:])])
        for e in (np.array(HAYATI1988_BASE_ERRORS), np.array(HAYATI1988_TOOL_ERRORS))
    )
    return np.concatenate([base, link_part, tool])


def true_errors(truth: Truth, model: RobotModel) -> np.ndarray:
    """The hidden error vector (parameter_names() order, mm and rad) of a truth."""
    if truth.name == "nominal":
        return np.zeros(model.n_parameters)
    if truth.name == "hayati1988":
        return _hayati1988_errors(model)
    sigma = np.where(model.parameter_is_angle(), RANDOM_ANGLE_SIGMA_RAD, RANDOM_LENGTH_SIGMA_MM)
    return np.random.default_rng(truth.seed).normal(size=model.n_parameters) * sigma


def build_true_model(truth: Truth, nominal: RobotModel) -> RobotModel:
    return nominal.perturb(true_errors(truth, nominal))


def true_model(truth: str = "hayati1988", truth_seed: int | None = None) -> RobotModel:
    """TEST-ONLY access to the simulated robot's true geometry (the nominal PUMA plus its errors).

    Nothing outside the tests may call this: everything else learns the truth by measuring.
    """
    return build_true_model(resolve_truth(truth, truth_seed), puma560())
