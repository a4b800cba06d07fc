"""`ArmHost`: the language's `MotionHost` over the planner and any `Controller`.

RCCL's semantics: `submit` plans and checks a motion whole and queues it, returning at once
(statements take no virtual time) unless the queue is full; only `wait` (and reading a result,
which waits for it) and a `submit` to a full queue (which first waits for the oldest queued motion
to end) let the controller's clock run. The queue is kept consistent at all times: each queued plan starts where
the one before it ends, blended over the transition time when asked. When something changes a
plan (a `var` term the running goal reads, a guarded motion that stopped early), the rest of the
queue is planned again from there and re-checked; a failure stops the arm with an error.

Poses reported to the program (`T6`, `update`, results) use the calibrated model when the
calibration source has a current calibration for this robot; results then also carry the nominal
view. A `depart` leaving a motion whose pose was defined through the calibrated model (a `pmove`,
or a dwell or `depart` after one) is planned through it too, with the calibration current then.
Samples run are handed to a `SampleSink` (pacing, the per-sample callback, a trace).

The host reads the arm's state and answers the `MotionHost` protocol; it composes the parts
that keep the queue: a `QueuePlanner` (`planning`) turns each request into a queue entry and
plans the rest of the queue again, and a `QueueRunner` (`running`) holds the queue and runs it
on the controller, ending each motion with its result or its error.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..controller import Controller, MotionError, capabilities
from ..controller import planner as pl
from ..kinematics import CalibratedModel, CalibrationSource, fk
from ..lang.errors import RclRuntimeError
from ..lang.host import CalibrateRequest, MotionHandle, MotionRequest, MotionResult, Wait
from ..lang.source import Diagnostic, Span
from .arguments import whole_number
from .calibrations import (
    HowToCalibrate,
    calibrated_tool,
    calibration_for_pmove,
    current_calibration,
    host_calibration,
    refused_calibration_hint,
)
from .faults import checked_clock, checked_joints
from .planning import Held, QueuePlanner
from .running import QueueRunner
from .samples import SampleSink

__all__ = ["DEFAULT_HISTORY", "DEFAULT_QUEUE_LIMIT", "ArmHost", "CalibrationService"]


#: How many results of the most recent motions a host keeps for `results()` (and a session its
#: most recent printed lines and warnings): a controller that runs for weeks must not keep every
#: motion it ran. A program's own handles keep their motions' outcomes however old.
DEFAULT_HISTORY = 1000

#: How many motions a host's queue holds (queued or running); queueing one more first lets the
#: arm run until the oldest has ended, as a real controller's finite queue blocks the program.
#: Each queued motion keeps its planned trajectory (about 22 kB for a move across the plate).
DEFAULT_QUEUE_LIMIT = 64

#: A `calibrate` statement's service: it runs the probe routine through the host (its controller,
#: planner and store) and returns the report the program receives.
CalibrationService = Callable[[CalibrateRequest, "ArmHost"], object]


class ArmHost:
    """The `MotionHost` of a session: plans with `controller.planner`, executes on `controller`.

    `model` is the nominal model used for planning (default: the controller's). `calibration` is
    the `CalibrationSource` `pmove` asks; `calibrate` goes to the `calibration_service`.
    `limits` are the planner's motion limits; `warn(diagnostic)` receives warnings (planner
    warnings, a calibration made with another tool); `sink` receives every executed chunk.
    `seed` and `on_progress(i, n, status)` are for the calibration service (pose selection and
    its progress display). `history` is how many of the latest results `results()` keeps.
    `queue_limit` is how many motions the queue holds (a whole number >= 1): `submit` to a full
    queue first lets the arm run, as a wait does, until the oldest queued motion has ended.
    `calibrating` is how a program gets a calibration on this host, which `pmove`'s refusal
    without one says (None: from the controller and whether a service is given, with a plate on
    the simulated cell only).

    A motion's outcome is kept while its `MotionHandle` lives (a program's binding, `last`, a
    caller's variable hold it) and, once the motion has ended, for no one else: a program that
    drops its handles keeps no more than the `history` of recent results, however long it runs.
    """

    def __init__(
        self,
        controller: Controller,
        *,
        model=None,
        calibration: CalibrationSource,
        calibration_service: CalibrationService | None = None,
        limits: pl.MotionLimits = pl.DEFAULT_LIMITS,
        warn: Callable[[Diagnostic], None] = lambda diagnostic: None,
        sink: SampleSink | None = None,
        seed: int = 0,
        on_progress: Callable[[int, int, str], None] | None = None,
        history: int = DEFAULT_HISTORY,
        queue_limit: int = DEFAULT_QUEUE_LIMIT,
        calibrating: HowToCalibrate | None = None,
    ) -> None:
        queue_limit = whole_number(queue_limit, "queue_limit", 1)
        self.controller = controller
        self.model = controller.model if model is None else model
        self.store = calibration
        self.calibration_service = calibration_service
        self.calibrating = calibrating or host_calibration(
            controller, plate=None, service=calibration_service is not None
        )
        try:
            self.limits = limits.for_model(self.model)
        except ValueError as e:
            n = self.model.n_joints
            raise ValueError(
                f"{e} (the default limits are the PUMA 560's): give the arm's own, "
                "limits=rclang.Limits(motion=rclang.controller.planner.MotionLimits("
                f"joint_speed_rad_s=..., joint_accel_rad_s2=...)) with {n} values each"
            ) from None
        self.warn = warn
        self.sink = sink or SampleSink()
        self.seed = seed
        self.on_progress = on_progress
        self.capabilities = capabilities(controller)
        # Why the last `calibrate` that measured gave no calibration (None: it gave one, or none
        # ran), which `pmove` says instead of how to calibrate.
        self._refused: str | None = None
        planner = QueuePlanner(self.model, self.limits, warn, self.calibration_for_pmove)
        self._ids = itertools.count(1)
        self._clock_s: float | None = None
        self._runner = QueueRunner(self, planner, history, queue_limit)
        self._flange = self.model.with_base_tool(tool=np.eye(4))

    # ---- state -----------------------------------------------------------------------------------

    @property
    def identity(self) -> str:
        return self.controller.identity

    def now(self) -> float:
        self._clock_s = checked_clock(self.controller, self._clock_s)
        return self._clock_s

    def joints(self) -> np.ndarray:
        return checked_joints(self.controller, self.model.n_joints, self.model.joint_limits)

    def t6(self) -> np.ndarray:
        """The flange in the world, through the calibrated model when one is current."""
        return self.t6_through(self.current_calibration())

    def t6_through(self, cal: CalibratedModel | None, q: np.ndarray | None = None) -> np.ndarray:
        """The flange in the world through `cal` (None: the nominal model) at joints `q` (None:
        the arm's now): for a caller that reports the calibration version beside the pose, from
        one reading of the store, or that has read the joints already."""
        model = self._flange if cal is None else cal.model.with_base_tool(tool=np.eye(4))
        return fk(model, self.joints() if q is None else q)

    def t6_nominal(self) -> np.ndarray:
        return self.t6_through(None)

    def tool(self) -> np.ndarray:
        """`PEG`, flange to tip: the model's tool, the calibrated one while a calibration made
        with it is current."""
        return calibrated_tool(self.model, self.current_calibration())

    def results(self) -> tuple[MotionResult, ...]:
        """Results of the most recent motions that have ended with one (`history` of them at
        most), in the order they were queued."""
        return tuple(self._runner.recent)

    def results_count(self) -> int:
        """How many motions have ended with a result since this host began (a running count:
        the results of the latest `results_count() - before` of them, up to `history`, are the
        tail of `results()`)."""
        return self._runner.results_count

    def queued(self) -> int:
        """Motions queued or running."""
        return len(self._runner.queue)

    def current_calibration(self) -> CalibratedModel | None:
        """This robot's current calibration, or None (also when the source cannot give one: the
        reported poses then stay nominal; `pmove` says why)."""
        return current_calibration(self.store, self.identity)

    def calibration_for_pmove(self, span: Span | None) -> CalibratedModel:
        """The calibration `pmove` uses; `NotCalibrated` (saying how to get one) when there is none
        or the source's is unusable."""
        return calibration_for_pmove(
            self.store, self.identity, span, self.calibrating, self._refused
        )

    # ---- the MotionHost protocol -----------------------------------------------------------------

    def submit(self, request: MotionRequest) -> MotionHandle:
        handle = MotionHandle(next(self._ids), request.verb, request.span)
        if request.guard and "guard" not in self.capabilities:
            raise MotionError(
                f"`{request.verb} ... until` needs force sensing, which this controller lacks",
                request=request,
            )
        self._runner.add(request, handle)
        return handle

    def wait(self, until: Wait) -> None:
        runner = self._runner
        if until.kind == "completed":
            runner.run()
        elif until.kind == "time":
            runner.run(until_t=self.now() + max(0.0, until.duration_s))
        elif until.kind == "motion":
            if runner.queue:
                e = runner.queue[0]
                begin = e.plan.start.t_s if e.t_begin is None else e.t_begin
                runner.run(until_t=begin + until.fraction * (e.plan.end_t - begin), within=e)
        elif until.kind == "handle":
            runner.run(through=runner.entry(until.handle))
        else:
            raise ValueError(f"unknown wait {until.kind!r}")

    def result(self, handle: MotionHandle) -> MotionResult:
        entry = self._runner.entry(handle)
        if entry.result is None and entry.error is None:
            self._runner.run(through=entry)
        if entry.error is not None:
            raise entry.error
        return entry.result

    def var_changed(self, name: str) -> None:
        """Re-plan from the first queued motion whose goal reads `name` (the running one from its
        present state); a remainder that fails the checks stops the arm."""
        runner = self._runner
        queue = runner.queue
        k = next(
            (i for i, e in enumerate(queue) if e.request.goal and name in e.request.goal.reads),
            None,
        )
        if k is None:
            return
        e = queue[k]
        if e.t_begin is not None:
            start = pl.state_at(e.plan.trajectory, runner.ran_until_s, start=e.plan.start)
        else:
            start = e.plan.start
        try:
            runner.replan(k, start)
        except MotionError as err:
            runner.abort()
            details = dict(err.details, request=e.request)
            raise type(err)(
                f"after `{name}` changed, the rest of the motion fails: {err.message}", **details
            ) from None

    def measure_tip(self) -> np.ndarray:
        if "instrument" not in self.capabilities:
            raise MotionError(
                "`measure tip` needs an external instrument; this controller has none"
            )
        return np.asarray(self.controller.measure_tip(), dtype=float)

    def calibrate(self, request: CalibrateRequest) -> object:
        if self.calibration_service is None:
            raise RclRuntimeError("this session has no calibration service", request.span)
        self._runner.run()
        if np.allclose(request.tool, self.tool(), atol=1e-9):
            # A calibration identifies the probe tool's errors from its nominal geometry.
            request = replace(request, tool=np.asarray(self.model.tool))
        try:
            report = self.calibration_service(request, self)
        finally:
            if not request.dry:
                # The probe routine's nominal motions are the last the arm ran, not ours.
                self._runner.held = Held(self.model)
        if not request.dry:
            self._refused = refused_calibration_hint(report, request.span)
        return report

    # ---- for a calibration service and other hosts ------------------------------------------------

    def run_motion(self, request: MotionRequest) -> MotionResult:
        """Submit a motion and wait for it: what a synchronous caller (the probe routine) needs."""
        return self.result(self.submit(request))

    def stop(self, why: str = "the arm was stopped") -> None:
        """Drop the queue and stop the arm; the motions dropped report `why` when read."""
        self._runner.abort(why)
