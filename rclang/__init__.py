"""rclang: a robot motion language in the tradition of RCCL, with a calibrated precision move.

Nothing heavy is imported here: the embedding API (`run`, `check`, `Session`, ...) and the error
types load on first use, through the module's `__getattr__`.
"""

from importlib import import_module

__version__ = "0.1.0"

#: Each lazily exported name and the module (relative to the package) that defines it.
_LAZY = {
    **dict.fromkeys(
        ("ArmHost", "ArmState", "CheckFailed", "Limits", "RunResult", "Session", "check", "run"),
        ".api",
    ),
    **dict.fromkeys(("RclError", "NotCalibrated", "Cancelled", "StepLimit"), ".lang.errors"),
    **dict.fromkeys(
        (
            "MotionError",
            "Unreachable",
            "JointLimit",
            "Singular",
            "ConfigUnavailable",
            "ControllerFault",
            "Collision",
            "GuardNotTriggered",
            "NotConverged",
        ),
        ".controller.errors",
    ),
}

__all__ = ["__version__", *_LAZY]

# Type checkers read these imports (they take any name TYPE_CHECKING as typing's); at run time
# they never happen, and `typing` itself is not imported, so `import rclang` stays light.
TYPE_CHECKING = False
if TYPE_CHECKING:
    from .api import ArmHost, ArmState, CheckFailed, Limits, RunResult, Session, check, run
    from .controller.errors import (
        Collision,
        ConfigUnavailable,
        ControllerFault,
        GuardNotTriggered,
        JointLimit,
        MotionError,
        NotConverged,
        Singular,
        Unreachable,
    )
    from .lang.errors import Cancelled, NotCalibrated, RclError, StepLimit


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'rclang' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
