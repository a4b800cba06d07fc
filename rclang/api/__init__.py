"""The embedding API: the one place that wires the language, the planner, a controller, the
simulated cell, calibration and the parameter store together. `run`, `check` and `Session` run
programs; `calibrate` (the probe routine) loads only when a program calibrates."""

from .host import ArmHost, CalibrationService
from .samples import TRACE_COLUMNS
from .session import (
    DEFAULT_HISTORY,
    DEFAULT_QUEUE_LIMIT,
    DEFAULT_ROBOT,
    ArmState,
    CheckFailed,
    Limits,
    RunResult,
    Session,
    cell_names,
    check,
    run,
)

__all__ = [
    "DEFAULT_HISTORY",
    "DEFAULT_QUEUE_LIMIT",
    "DEFAULT_ROBOT",
    "TRACE_COLUMNS",
    "ArmHost",
    "ArmState",
    "CalibrationService",
    "CheckFailed",
    "Limits",
    "RunResult",
    "Session",
    "cell_names",
    "check",
    "run",
]
