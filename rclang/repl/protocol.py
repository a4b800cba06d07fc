"""What the REPL needs of a live session, and nothing more: `rclang.Session` provides it.

The REPL hands the session its cancel event and its output, warning and progress callbacks when
it builds it; after that it only uses what is declared here. `lookup.py` reads names, goals and
results through the session's interpreter.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from ..kinematics import RobotModel
from ..lang.ast import Program
from ..lang.host import MotionResult
from ..lang.interpreter import Interpreter

__all__ = ["ArmState", "ReplSession"]


class ArmState(Protocol):
    """Where the arm is: joints (6,) rad, the flange pose T6 (4, 4) and the tool tip (3,) mm in the
    world (through the calibrated model when one is current), the configuration's words and the
    current calibration's version (None: not calibrated)."""

    joints_rad: np.ndarray
    t6: np.ndarray
    tip_mm: np.ndarray
    config: str
    calibration_version: int | None


class _Identified(Protocol):
    identity: str


@runtime_checkable
class ReplSession(Protocol):
    """A persistent scope over a live arm."""

    #: The arm's nominal model, its tool included (for `:show`'s inverse kinematics).
    model: RobotModel
    #: The parameter store the session reads calibrations from (for `:params`).
    store: object
    #: The arm; its `identity` names the robot (`sim-hayati1988`, ...).
    controller: _Identified
    #: The interpreter whose global scope persists between inputs.
    interpreter: Interpreter

    def execute(
        self,
        text: str | Program,
        *,
        filename: str | None = None,
        wait: bool = False,
        check: bool = False,
    ) -> None:
        """Run statements (a text, or the program parsed from it) in the persistent scope (with
        `wait`, until their motions end; with `check`, through the static pass first, its
        warnings reported and an error refusing them); raise the language's located `RclError`
        on failure, the session staying usable."""
        ...

    def evaluate(
        self, text: str | Program, *, filename: str | None = None, check: bool = False
    ) -> object:
        """The value of one expression (a text, or the program parsed from it) in the persistent
        scope (with `check`, through the static pass first); raise the located `RclError`."""
        ...

    def wait(self) -> None:
        """Let the queued motions run to their end."""
        ...

    def motion_results(self) -> Sequence[MotionResult]:
        """The results of the most recent motions that have ended, in the order they were
        queued (a bounded history: the session keeps so many)."""
        ...

    def motion_count(self) -> int:
        """How many motions have ended with a result so far: a running count, so the results of
        what one input ran are the tail of `motion_results()`."""
        ...

    def motion_results_since(self, count: int) -> Sequence[MotionResult]:
        """The kept results of the motions that ended since `motion_count()` was `count`."""
        ...

    def names(self) -> Sequence[str]:
        """Every name a statement can use (for completion)."""
        ...

    def state(self) -> ArmState: ...

    def reset(self) -> None:
        """Forget the user's names, settings and queued motions (the arm stays where it is)."""
        ...
