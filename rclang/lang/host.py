"""The seam between the language and whatever moves the arm: the `MotionHost` protocol and the data
that crosses it, plus the checker's hook for motion goals known before running.

The interpreter evaluates goals, settings and guards and hands a `MotionRequest` to the host; the
host (the embedding API, over the planner and a controller) plans, checks, queues and executes it
and answers with a `MotionHandle`, later a `MotionResult`. Motion failures are the controller's
`MotionError`s (raised from any host call); the interpreter locates them at the statement that met
them. A missing calibration for `pmove` is `errors.NotCalibrated`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..controller import GuardCondition
from .source import Figure, Span

__all__ = [
    "DEFAULT_CONFIG",
    "CalibrateRequest",
    "Finding",
    "Goal",
    "GoalCheck",
    "MotionCheck",
    "MotionHandle",
    "MotionHost",
    "MotionRequest",
    "MotionResult",
    "PreciseInfo",
    "Settings",
    "Wait",
    "motion_named",
]

#: The arm configuration used unless a program asks for another (CELL.md).
DEFAULT_CONFIG = ("righty", "above", "noflip")


@dataclass(frozen=True, eq=False)
class Settings:
    """The sticky motion settings in force for one motion (after per-statement overrides).

    `speed_mm_s` / `speed_rad_s` of None mean the planner's defaults. `tool` is the 4x4 transform
    from the flange to the tool point of `tool_name` (the host's `PEG` by default). `config_span`
    is where the configuration in force was last asked: a `config` statement, or the motion's own
    `config` option (None: the default). `config_asked` holds the configuration words the program
    asked for, one an axis at most (an axis it did not name keeps the default; `config auto` asks
    none).
    """

    mode: str = "joint"
    speed_mm_s: float | None = None
    speed_rad_s: float | None = None
    transition_s: float = 0.0
    config: tuple[str, ...] = DEFAULT_CONFIG
    tool_name: str = "PEG"
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))
    config_span: Span | None = None
    config_asked: tuple[str, ...] = ()

    @property
    def config_text(self) -> str:
        return ",".join(self.config)


@dataclass(frozen=True, eq=False)
class Goal:
    """Where a Cartesian motion goes: the flange pose T6 in the world as a function of time.

    `at(t_s)` takes absolute virtual times (M,) and returns (M, 4, 4): a position equation solved
    for T6 at every sample (`T6 = inv(L) * RHS * inv(TOOL)`), with `hold` terms as they were when the
    motion was queued, `var` terms as they are when evaluated, `func` terms evaluated at the
    samples. `tool` (4, 4) is the equation's tool: the frame that moves straight in Cartesian mode.
    `moving` says the goal depends on time; `reads` names the `var` terms it reads, so the host
    re-plans the remainder when `MotionHost.var_changed` names one of them.
    """

    at: Callable[[np.ndarray], np.ndarray]
    tool: np.ndarray
    tool_name: str
    moving: bool
    reads: frozenset[str]
    text: str
    span: Span | None = None

    def t6(self, t_s: float) -> np.ndarray:
        """The goal at one time, (4, 4)."""
        return self.at(np.array([t_s], dtype=float))[0]


@dataclass(frozen=True, eq=False)
class MotionRequest:
    """One motion statement, evaluated.

    verb: `move` (nominal IK), `pmove` (the calibrated model), `movej` (joint target), `depart`
    (back along the tool's z by `distance_mm` from where the previous motion ends, through the
    calibrated model when that motion's pose was defined through it) or `stop` (a dwell of
    `dwell_s`, an exact stop). `goal` is set for move/pmove, `joints_rad` for movej.
    `guard` is any-of; `tol_mm` is pmove's position tolerance (None: the solver's default).
    """

    verb: str
    settings: Settings
    goal: Goal | None = None
    joints_rad: np.ndarray | None = None
    distance_mm: float = 0.0
    dwell_s: float = 0.0
    guard: tuple[GuardCondition, ...] = ()
    tol_mm: float | None = None
    span: Span | None = None
    text: str = ""


@dataclass(frozen=True)
class MotionHandle:
    """The host's receipt for a queued motion."""

    id: int
    verb: str
    span: Span | None = None


@dataclass(frozen=True, eq=False)
class PreciseInfo:
    """What a precise motion (`pmove`, a `depart` that leaves one) adds to its result: the
    corrected IK's predicted residuals, iterations, the joint difference from the nominal solution
    and the calibration version it used."""

    residual_mm: float
    residual_rad: float
    iterations: int
    calibration_version: int | str
    dq_from_nominal: np.ndarray


@dataclass(frozen=True, eq=False)
class MotionResult:
    """How a motion ended.

    `reason`: `done` (reached its goal), or the guard quantity that ended it: `force`, `torque`,
    `travel`, `time`; `triggered` is that condition's text. `t6` and `q` are where the arm ended
    (T6 through the calibrated model when one is current; `t6_nominal` is the nominal model's view
    then). `config` is the configuration the motion ended in, `config_changed` whether it differs
    from the one before.
    """

    ok: bool
    reason: str
    t6: np.ndarray
    q: np.ndarray
    config: str
    config_changed: bool
    duration_s: float
    verb: str = "move"
    t6_nominal: np.ndarray | None = None
    triggered: str | None = None
    wrench: np.ndarray | None = None
    precise: PreciseInfo | None = None


@dataclass(frozen=True)
class Wait:
    """What `MotionHost.wait` waits for: `completed` (the queue is empty), `time` (let `duration_s`
    of virtual time run), `motion` (the running motion reaches `fraction` of its duration) or
    `handle` (that motion has ended)."""

    kind: str
    duration_s: float = 0.0
    fraction: float = 0.0
    handle: MotionHandle | None = None


@dataclass(frozen=True, eq=False)
class CalibrateRequest:
    """`calibrate using TOOL on PLATE points N [noise SIGMA] [robust] [accept] [dry]`, evaluated.
    `noise_mm`: the measurement noise per world axis the identification is to assume (None: the
    service's own). `robust`: reject mis-seated touches from the fit. `accept`: save the
    calibration even where the service would refuse it as evidently wrong."""

    tool_name: str
    tool: np.ndarray
    plate_name: str
    plate: np.ndarray
    points: int
    dry: bool
    span: Span | None = None
    noise_mm: float | None = None
    robust: bool = False
    accept: bool = False


@runtime_checkable
class MotionHost(Protocol):
    """What the interpreter needs of an arm. Times are the controller's virtual seconds.

    `submit` plans and checks a motion whole, queues it and returns at once (statements take no
    virtual time); it raises a `MotionError` for a motion that cannot be planned. A host whose
    queue is full may first let the arm run; an error of a queued motion met then carries that
    motion's `MotionRequest` as its `request` detail, and is located there. Execution-time
    failures (a `Collision`, `GuardNotTriggered`) surface from `wait` or `result`; when such an
    error belongs to a motion other than the one being waited for, pass its `MotionRequest` as the
    error's `request` detail so the message can name that statement.
    """

    def now(self) -> float: ...

    def joints(self) -> np.ndarray: ...

    def t6(self) -> np.ndarray: ...

    def submit(self, request: MotionRequest) -> MotionHandle: ...

    def wait(self, until: Wait) -> None: ...

    def result(self, handle: MotionHandle) -> MotionResult: ...

    def var_changed(self, name: str) -> None: ...

    def measure_tip(self) -> np.ndarray: ...

    def calibrate(self, request: CalibrateRequest) -> object: ...


def motion_named(verb: str, goal_text: str | None, text: str = "") -> str:
    """A motion as a message about it names it, the run's and the check's alike: its verb and its
    goal as written (`move` to `G`), else its statement's `text` (or its verb)."""
    if goal_text is not None:
        return f"`{verb}` to `{goal_text}`"
    return f"`{text or verb}`"


# ---- the checker's hook for goals known before running -------------------------------------------


@dataclass(frozen=True, eq=False)
class GoalCheck:
    """A motion whose goal the checker could compute before running.

    `t6` (4, 4) for move/pmove, `joints_rad` for movej; `previous` is the last known goal before it
    in program order (None when the motion before was not known), for configuration changes and
    straight-line segments. `certain`: the statement runs whenever the program does (not inside a
    branch, loop or handler). `caught`: error kinds an enclosing `try` catches. `calibrated_before`:
    a `calibrate` statement may run before it. `first`: no motion can have run before it, so it
    starts where the arm is when the program starts. `named`: the motion as a message names it
    (`motion_named`).
    """

    verb: str
    settings: Settings
    t6: np.ndarray | None
    joints_rad: np.ndarray | None
    previous: GoalCheck | None
    certain: bool
    caught: frozenset[str]
    calibrated_before: bool
    span: Span | None
    guarded: bool = False
    first: bool = False
    named: str = ""


@dataclass(frozen=True)
class Finding:
    """One problem a motion hook found: `kind` is the motion error it predicts (`Unreachable`,
    `JointLimit`, `NotCalibrated`, ...); `severity` "error" or "warning". The checker locates it and
    makes an error a warning when the statement might not run or a `try` catches the kind.
    `figure`: the measure a warning reports, when it has one."""

    severity: str
    message: str
    kind: str
    hint: str | None = None
    #: What the message's expression came to, where that explains it (a goal's position).
    notes: tuple[str, ...] = ()
    figure: Figure | None = None


#: The hook a host gives the checker: findings for one goal.
MotionCheck = Callable[[GoalCheck], Iterable[Finding]]
