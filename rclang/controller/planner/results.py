"""What the planner returns: the checked segment (`PlannedMotion`) and its warnings."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...kinematics import Config
from ..protocol import Trajectory, _frozen
from .state import MotionState


@dataclass(frozen=True)
class PlanWarning:
    """Something the planner accepted but the user should hear about.

    `kind`: `near_singular` (`which`: wrist, elbow or shoulder; `value` and `threshold` in the
    margin's unit: |sin q5|, rad, mm), `slowed` (a line slowed so no joint exceeds its limits;
    `value` is the slow-down factor), `transition_shortened` (`value`, `threshold`: the transition
    used and asked, s), `limit_exceeded` (a bridge could not keep every limit; `value` the worst
    ratio to the limit). `index`, `t_s`, `fraction` locate it where it has one place.
    """

    kind: str
    message: str
    which: str = ""
    index: int = -1
    t_s: float = float("nan")
    fraction: float = float("nan")
    value: float = float("nan")
    threshold: float = float("nan")


@dataclass(frozen=True, eq=False)
class PlannedMotion:
    """A checked segment, ready for any controller.

    `kind`: joint, cartesian or dwell; `ik`: none (joint targets), nominal or precise. `end_state`
    is the state at the trajectory's last sample, where the next queued segment starts (at rest
    unless the goal moves or the segment was blended into the next). `end_q` and
    `end_pose` are the segment's goal (joints; the tool pose by the model the IK used, the nominal
    one without IK); after `blend` the trajectory hands over to the next segment before reaching
    them. `config` is the arm configuration at the goal, `config_changed` whether it differs from
    the start's. For precise plans: `iterations_max`, `residual_mm_max` (the calibrated model's
    predicted position residual) and `dq_from_nominal_max_rad` over all samples; otherwise 0, NaN
    and NaN. `ramp_in_s` and `ramp_out_s`: how long the segment accelerates at its start and
    decelerates at its end (what a blend may replace).
    """

    trajectory: Trajectory
    kind: str
    ik: str
    start: MotionState
    end_state: MotionState
    end_q: np.ndarray
    end_pose: np.ndarray
    config: Config
    config_changed: bool
    warnings: tuple[PlanWarning, ...] = ()
    ramp_in_s: float = 0.0
    ramp_out_s: float = 0.0
    iterations_max: int = 0
    residual_mm_max: float = float("nan")
    dq_from_nominal_max_rad: float = float("nan")

    def __post_init__(self) -> None:
        object.__setattr__(self, "end_q", _frozen(self.end_q))
        object.__setattr__(self, "end_pose", _frozen(self.end_pose))

    @property
    def end_t(self) -> float:
        return self.trajectory.end_t

    @property
    def duration_s(self) -> float:
        return self.trajectory.end_t - self.start.t_s
