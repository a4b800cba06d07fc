"""Typed motion errors, shared by the planner, any controller and the language (which catches them).

Each carries plain data (the goal, the joint, the margin) so that the language can locate and word
the message; none of them knows about source text.
"""

from __future__ import annotations

__all__ = [
    "Collision",
    "ConfigUnavailable",
    "ControllerFault",
    "GuardNotTriggered",
    "JointLimit",
    "MotionError",
    "NotConverged",
    "Singular",
    "Unreachable",
]


class MotionError(Exception):
    """A motion that cannot be planned or that ended abnormally.

    `kind` is the name the language uses in `except KIND`; `details` holds what the message needs.
    """

    kind = "MotionError"

    def __init__(self, message: str, **details) -> None:
        super().__init__(message)
        self.message = message
        self.details = details

    def __getattr__(self, name: str):
        try:
            return self.__dict__["details"][name]
        except KeyError:
            raise AttributeError(name) from None


class Unreachable(MotionError):
    """The goal lies outside the workspace (`reason`: too_far or too_close), or moves too fast for
    the motion to catch it (`reason`: too_fast)."""

    kind = "Unreachable"


class JointLimit(MotionError):
    """A joint would pass its limit (`joint`, 1-based, and `margin_rad`, negative beyond it)."""

    kind = "JointLimit"


class Singular(MotionError):
    """The path passes too close to a singularity (`which`: wrist, elbow or shoulder)."""

    kind = "Singular"


class ConfigUnavailable(MotionError):
    """The requested arm configuration cannot reach the goal, or the path would change it."""

    kind = "ConfigUnavailable"


class Collision(MotionError):
    """An unguarded motion touched something: a protective stop; the arm stays at first contact."""

    kind = "Collision"


class GuardNotTriggered(MotionError):
    """A guarded motion reached its goal with none of its conditions met."""

    kind = "GuardNotTriggered"


class NotConverged(MotionError):
    """The precise (calibrated) inverse kinematics did not converge to its tolerance."""

    kind = "NotConverged"


class ControllerFault(MotionError):
    """The controller itself failed: it raised, or answered what the protocol does not allow (an
    `execute` result that is not an `Execution` of the arm's joints, joints of the wrong count or
    not finite, a clock that is not finite, goes back or stands still). `controller` names it.

    Its language kind is `MotionError`'s: a program's `except MotionError` catches it.
    """
