"""The embedding API: run, check and incrementally execute rclang programs against an arm."""

from .host import ArmHost, CalibrationService
from .samples import TRACE_COLUMNS
from .session import (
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
