"""The motion planner: goals in, checked joint trajectories out, for any controller.

Every plan is sampled at the servo rate (`SERVO_DT_S`) at absolute virtual times: a plan from the
state at time t0 has its samples at t0 + k·dt, k = 1 … K, the last one exactly at the goal. A plan is
checked whole before it is returned; a failed check raises a typed `MotionError` (controller.errors)
whose details locate the failure (`index`, `t_s`, `fraction` along the segment, `goal`), never a
half-planned trajectory.

Segments start from a `MotionState` (q, qdot, qddot at a time). From rest the segment follows its
smooth profile; from a moving state (re-planning the remainder of a running motion) the first part
of the segment is replaced by a quintic bridge in joint space, continuous in position, velocity and
acceleration with the state. Queued segments blend by Paul's scheme (`blend`).

The package, one module per seam (each imports only those above it):

- `state`: `MotionLimits`, `MotionState`, `state_at`;
- `results`: `PlannedMotion`, `PlanWarning`;
- `checks`: joint limits, limit ratios, CELL.md's singularity thresholds, `singularity_check`;
- `sampling`: servo-rate sampling, the bridge from a moving start, finishing a segment;
- `joint`: `plan_joint`, `dwell`;
- `blending`: `blend`;
- `solving`: `Precision`, inverse kinematics over samples, the checked pass of a pose goal;
- `moving`: goals as functions of time, the chase of a moving goal;
- `poses`: `plan_line`, `plan_to_pose`, `approach`, `depart`.
"""

from .blending import blend
from .checks import (
    REFUSE_ELBOW_RAD,
    REFUSE_SHOULDER_MM,
    REFUSE_WRIST_SIN,
    WARN_ELBOW_RAD,
    WARN_SHOULDER_MM,
    WARN_WRIST_SIN,
    singularity_check,
)
from .joint import dwell, plan_joint
from .poses import approach, depart, plan_line, plan_to_pose
from .results import PlannedMotion, PlanWarning
from .solving import DEFAULT_PRECISION, Precision
from .state import DEFAULT_LIMITS, MotionLimits, MotionState, state_at

__all__ = [
    "DEFAULT_LIMITS",
    "DEFAULT_PRECISION",
    "REFUSE_ELBOW_RAD",
    "REFUSE_SHOULDER_MM",
    "REFUSE_WRIST_SIN",
    "WARN_ELBOW_RAD",
    "WARN_SHOULDER_MM",
    "WARN_WRIST_SIN",
    "MotionLimits",
    "MotionState",
    "PlanWarning",
    "PlannedMotion",
    "Precision",
    "approach",
    "blend",
    "depart",
    "dwell",
    "plan_joint",
    "plan_line",
    "plan_to_pose",
    "singularity_check",
    "state_at",
]
