"""rclang: a robot motion language in the tradition of RCCL, with a calibrated precision move.

Nothing heavy is imported here: the embedding API (`run`, `check`, `Session`, ...) loads on first
use, through the module's `__getattr__`.
"""

__version__ = "0.1.0"

_API = (
    "ArmHost",
    "ArmState",
    "CheckFailed",
    "Limits",
    "RunResult",
    "Session",
    "check",
    "run",
)

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'rclang' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
