"""What the REPL needs of a live session, and nothing more: `rclang.Session` provides it.

The REPL hands the session its cancel event, output and progress callbacks when it builds it; after
that it only calls what is declared here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np

from ..kinematics import RobotModel
from ..lang.host import MotionResult

__all__ = ["ArmState", "ReplSession"]


class ArmState(Protocol):
    """Where the arm is: joints (6,) rad, the flange pose T6 (4, 4) and the tool tip (3,) mm in the
    world (through the calibrated model when one is current), the configuration's words and the
    current calibration's version (None: not calibrated)."""

    joints_rad: np.ndarray
    t6: np.ndarray
    tool_tip_mm: np.ndarray
    config: str
    calibration_version: int | None


@runtime_checkable
class ReplSession(Protocol):
    """A persistent scope over a live arm."""

    #: The arm's nominal model, its tool included (for `:show`'s inverse kinematics).
    model: RobotModel
    #: The robot's identity (`sim-hayati1988`, ...).
    identity: str
    #: The parameter store the session reads calibrations from (for `:params`).
    store: object

    def execute(self, text: str, *, filename: str = "<repl>") -> object:
        """Run statements in the persistent scope, waiting for their motions; raise the language's
        located `RclError` on failure. The outcome's `results` are the motions it ran, in order;
        its `value` is the value of a final expression statement, if any."""
        ...

    def names(self) -> Mapping[str, object]:
        """The names in scope (predeclared, builtins, the user's) and their values."""
        ...

    def state(self) -> ArmState: ...

    def goal_t6(self, name: str) -> np.ndarray:
        """The flange pose (4, 4) that `move NAME` would aim for now: a position equation solved
        for T6, or a pose for the current tool. Raises `RclError` for a name that is no goal."""
        ...

    def last_result(self) -> MotionResult | None:
        """How the last motion ended (None before the first)."""
        ...

    def reset(self) -> None:
        """Forget the user's names and bring the arm back to its start."""
        ...
