"""The `Controller` protocol: what the language, the planner's callers and the REPL need of an arm.

Required: `identity`, `model`, `joints()`, `now()`, `execute(trajectory, *, until_t=None)`, `stop()`.
Optional capabilities, discovered with `capabilities(controller)`:
- guarded execution: `execute(trajectory, guard, *, until_t=None)`, `guard` an any-of tuple of
  `GuardCondition`s; the controller stops at the first sample where one holds;
- an external instrument: `measure_tip() -> (3,)` world mm.

A controller only executes: planning, blending and re-planning live in `controller.planner`, pacing
and per-sample callbacks in `api`. Times are virtual seconds on the controller's clock.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..kinematics import RobotModel

__all__ = [
    "GUARD_QUANTITIES",
    "SERVO_DT_S",
    "SERVO_RATE_HZ",
    "Controller",
    "Execution",
    "GuardCondition",
    "Instrument",
    "Trajectory",
    "capabilities",
]

SERVO_RATE_HZ = 250.0
SERVO_DT_S = 1.0 / SERVO_RATE_HZ

#: Guard quantities and their units: forces in N and torques in Nm on the tool, in tool axes;
#: travel is the tool point's distance from where the motion started; time since it started.
GUARD_QUANTITIES = {
    "force_x": "N",
    "force_y": "N",
    "force_z": "N",
    "force_norm": "N",
    "torque_norm": "Nm",
    "travel_mm": "mm",
    "time_s": "s",
}


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Joint samples at the servo rate: `t_s` (M,) absolute virtual times, `q` (M, n).

    The first sample follows the state the trajectory was planned from by one servo period.
    """

    t_s: np.ndarray
    q: np.ndarray
    label: str = ""

    def __post_init__(self) -> None:
        t, q = _frozen(self.t_s), _frozen(self.q)
        if t.ndim != 1 or q.ndim != 2 or len(t) != len(q):
            raise ValueError(f"a trajectory needs t_s (M,) and q (M, n), got {t.shape}, {q.shape}")
        if len(t) > 1 and np.any(np.diff(t) <= 0):
            raise ValueError("trajectory times must increase")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "q", q)

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def end_t(self) -> float:
        return float(self.t_s[-1]) if len(self.t_s) else float("nan")

    def after(self, t: float) -> Trajectory:
        """The samples strictly after time t (the part still to run)."""
        k = int(np.searchsorted(self.t_s, t, side="right"))
        return Trajectory(self.t_s[k:], self.q[k:], self.label)


@dataclass(frozen=True)
class GuardCondition:
    """One condition of a guarded motion: `quantity op threshold`, e.g. force_z < -5 (N)."""

    quantity: str
    op: str
    threshold: float

    def __post_init__(self) -> None:
        if self.quantity not in GUARD_QUANTITIES:
            raise ValueError(f"unknown guard quantity {self.quantity!r}")
        if self.op not in ("<", ">"):
            raise ValueError(f"guard comparison must be '<' or '>', got {self.op!r}")

    def holds(self, values: np.ndarray) -> np.ndarray:
        """Vectorised test over sampled values of this quantity."""
        return values < self.threshold if self.op == "<" else values > self.threshold

    def __str__(self) -> str:
        unit = GUARD_QUANTITIES[self.quantity]
        return f"{self.quantity} {self.op} {self.threshold:g} {unit}"


@dataclass(frozen=True, eq=False)
class Execution:
    """What a controller ran: samples `t_s` (K,), `q` (K, n) and, where sensed, `wrench` (K, 6):
    force (N) and torque (Nm) on the tool, in tool axes.

    `complete`: the whole trajectory ran. `triggered`: the guard condition that stopped it (None if
    none did). `contact`: the tool touched something. `seated`: the controller's compliance seated
    the tool in a mark after a force stop (simulator: see `sim`), with `seat_duration_s` and a note.
    """

    t_s: np.ndarray
    q: np.ndarray
    complete: bool
    wrench: np.ndarray | None = None
    triggered: GuardCondition | None = None
    contact: bool = False
    seated: bool | None = None
    seat_duration_s: float = 0.0
    note: str = ""


@runtime_checkable
class Controller(Protocol):
    """An arm: identity, nominal model, joint state, a clock and trajectory execution."""

    @property
    def identity(self) -> str: ...

    @property
    def model(self) -> RobotModel: ...

    def joints(self) -> np.ndarray: ...

    def now(self) -> float: ...

    def execute(self, trajectory: Trajectory, *, until_t: float | None = None) -> Execution: ...

    def stop(self) -> None: ...


@runtime_checkable
class Instrument(Protocol):
    """An external measuring instrument that reports the tool tip's world position (mm)."""

    def measure_tip(self) -> np.ndarray: ...


def capabilities(controller) -> frozenset[str]:
    """The optional capabilities a controller offers: "guard" and/or "instrument"."""
    caps = set()
    try:
        params = inspect.signature(controller.execute).parameters
    except (TypeError, ValueError):
        params = {}
    if "guard" in params:
        caps.add("guard")
    # asked of the object, not its class: a wrapper that forwards `measure_tip` through
    # `__getattr__` has it, which `isinstance` against the protocol denies on Python 3.12
    if callable(getattr(controller, "measure_tip", None)):
        caps.add("instrument")
    return frozenset(caps)
