"""`ArmHost`: the language's `MotionHost` over the planner and any `Controller`.

RCCL's semantics: `submit` plans and checks a motion whole and queues it, returning at once
(statements take no virtual time); only `wait` (and reading a result, which waits for it) lets the
controller's clock run. The queue is kept consistent at all times: each queued plan starts where
the one before it ends, blended over the transition time when asked. When something changes a
plan (a `var` term the running goal reads, a guarded motion that stopped early), the rest of the
queue is planned again from there and re-checked; a failure stops the arm with an error.

Poses reported to the program (`T6`, `update`, results) use the calibrated model when the
calibration source has a current calibration for this robot; results then also carry the nominal
view. A `depart` leaving a motion whose pose was defined through the calibrated model (a `pmove`,
or a dwell or `depart` after one) is planned through it too, with the calibration current then.
Samples run are handed to a `SampleSink` (pacing, the per-sample callback, a trace).
"""

from __future__ import annotations

import itertools
import weakref
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..controller import (
    GUARD_QUANTITIES,
    Controller,
    Execution,
    GuardCondition,
    GuardNotTriggered,
    MotionError,
    capabilities,
)
from ..controller import planner as pl
from ..kinematics import CalibratedModel, CalibrationSource, Config, fk
from ..kinematics.precise import ik_precise
from ..lang.errors import Cancelled, RclRuntimeError
from ..lang.host import (
    CalibrateRequest,
    MotionHandle,
    MotionRequest,
    MotionResult,
    PreciseInfo,
    Wait,
)
from ..lang.motions import GUARD_QUANTITY
from ..lang.source import Span
from .calibrations import calibrated_tool, calibration_for_pmove, current_calibration
from .faults import checked_clock, checked_joints, executed, fault
from .planning import EPS_S, Entry, Held, QueuePlanner, about, what
from .samples import HostCallbackError, SampleSink

__all__ = ["DEFAULT_HISTORY", "ArmHost", "CalibrationService"]


def config_text(model, q) -> str:
    """The arm's configuration as words (`righty,above,noflip`), empty for an arm without one."""
    config = Config.of(model, q)
    return "" if config is None else str(config)


#: How many results of the most recent motions a host keeps for `results()` (and a session its
#: most recent printed lines and warnings): a controller that runs for weeks must not keep every
#: motion it ran. A program's own handles keep their motions' outcomes however old.
DEFAULT_HISTORY = 1000

#: A `calibrate` statement's service: it runs the probe routine through the host (its controller,
#: planner and store) and returns the report the program receives.
CalibrationService = Callable[[CalibrateRequest, "ArmHost"], object]


@dataclass(frozen=True, eq=False)
class _Ended:
    """What is kept of a motion once it has ended, while its handle lives: its outcome, not its
    plan or samples (a program of many motions would otherwise hold every trajectory it ran)."""

    result: MotionResult | None
    error: MotionError | None


class ArmHost:
    """The `MotionHost` of a session: plans with `controller.planner`, executes on `controller`.

    `model` is the nominal model used for planning (default: the controller's). `calibration` is
    the `CalibrationSource` `pmove` asks; `calibrate` goes to the `calibration_service`.
    `limits` are the planner's motion limits; `warn(message, span)` receives warnings (planner
    warnings, a calibration made with another tool); `sink` receives every executed chunk.
    `seed` and `on_progress(i, n, status)` are for the calibration service (pose selection and
    its progress display). `history` is how many of the latest results `results()` keeps.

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
        warn: Callable[[str, Span | None], None] = lambda message, span: None,
        sink: SampleSink | None = None,
        seed: int = 0,
        on_progress: Callable[[int, int, str], None] | None = None,
        history: int = DEFAULT_HISTORY,
    ) -> None:
        self.controller = controller
        self.model = controller.model if model is None else model
        self.store = calibration
        self.calibration_service = calibration_service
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
        self._planner = QueuePlanner(self.model, self.limits, warn, self.calibration_for_pmove)
        self._ids = itertools.count(1)
        self._queue: list[Entry] = []
        # Keyed by the handle itself, weakly: an ended motion's outcome goes with its last handle.
        # A queued entry holds its handle, so it stays until it ends.
        self._entries: weakref.WeakKeyDictionary[MotionHandle, Entry | _Ended] = (
            weakref.WeakKeyDictionary()
        )
        self._recent: deque[MotionResult] = deque(maxlen=history)
        self._results_count = 0
        self._clock_s: float | None = None
        self._last_sample_t = self.now()
        self._held = Held(self.model)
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

    def t6_through(self, cal: CalibratedModel | None) -> np.ndarray:
        """The flange in the world through `cal` (None: the nominal model): for a caller that
        reports the calibration version beside the pose, from one reading of the store."""
        model = self._flange if cal is None else cal.model.with_base_tool(tool=np.eye(4))
        return fk(model, self.joints())

    def t6_nominal(self) -> np.ndarray:
        return fk(self._flange, self.joints())

    def tool(self) -> np.ndarray:
        """`PEG`, flange to tip: the model's tool, the calibrated one while a calibration made
        with it is current."""
        return calibrated_tool(self.model, self.current_calibration())

    def results(self) -> tuple[MotionResult, ...]:
        """Results of the most recent motions that have ended with one (`history` of them at
        most), in the order they were queued."""
        return tuple(self._recent)

    def results_count(self) -> int:
        """How many motions have ended with a result since this host began (a running count:
        the results of the latest `results_count() - before` of them, up to `history`, are the
        tail of `results()`)."""
        return self._results_count

    def queued(self) -> int:
        """Motions queued or running."""
        return len(self._queue)

    def current_calibration(self) -> CalibratedModel | None:
        """This robot's current calibration, or None (also when the source cannot give one: the
        reported poses then stay nominal; `pmove` says why)."""
        return current_calibration(self.store, self.identity)

    def calibration_for_pmove(self, span: Span | None) -> CalibratedModel:
        """The calibration `pmove` uses; `NotCalibrated` (saying how to get one) when there is none
        or the source's is unusable."""
        return calibration_for_pmove(self.store, self.identity, span)

    # ---- the MotionHost protocol -----------------------------------------------------------------

    def submit(self, request: MotionRequest) -> MotionHandle:
        handle = MotionHandle(next(self._ids), request.verb, request.span)
        if request.guard and "guard" not in self.capabilities:
            raise MotionError(
                f"`{request.verb} ... until` needs force sensing, which this controller lacks",
                request=request,
            )
        previous = self._queue[-1] if self._queue else None
        start = previous.plan.end_state if previous else self._rest_state()
        entry = self._planner.plan(
            request, handle, start, previous, self._held, self._last_sample_t
        )
        self._queue.append(entry)
        self._entries[handle] = entry
        return handle

    def wait(self, until: Wait) -> None:
        if until.kind == "completed":
            self._run()
        elif until.kind == "time":
            self._run(until_t=self.now() + max(0.0, until.duration_s))
        elif until.kind == "motion":
            if self._queue:
                e = self._queue[0]
                begin = e.plan.start.t_s if e.t_begin is None else e.t_begin
                self._run(until_t=begin + until.fraction * (e.plan.end_t - begin), within=e)
        elif until.kind == "handle":
            self._run(through=self._entry(until.handle))
        else:
            raise ValueError(f"unknown wait {until.kind!r}")

    def result(self, handle: MotionHandle) -> MotionResult:
        entry = self._entry(handle)
        if entry.result is None and entry.error is None:
            self._run(through=entry)
        if entry.error is not None:
            raise entry.error
        return entry.result

    def var_changed(self, name: str) -> None:
        """Re-plan from the first queued motion whose goal reads `name` (the running one from its
        present state); a remainder that fails the checks stops the arm."""
        k = next(
            (
                i
                for i, e in enumerate(self._queue)
                if e.request.goal and name in e.request.goal.reads
            ),
            None,
        )
        if k is None:
            return
        e = self._queue[k]
        if e.t_begin is not None:
            start = pl.state_at(e.plan.trajectory, self._last_sample_t, start=e.plan.start)
        else:
            start = e.plan.start
        try:
            self._planner.replan(self._queue, k, start, self._held, self._last_sample_t)
        except MotionError as err:
            self._abort()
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
        self._run()
        if np.allclose(request.tool, self.tool(), atol=1e-9):
            # A calibration identifies the probe tool's errors from its nominal geometry.
            request = replace(request, tool=np.asarray(self.model.tool))
        try:
            return self.calibration_service(request, self)
        finally:
            if not request.dry:
                # The probe routine's nominal motions are the last the arm ran, not ours.
                self._held = Held(self.model)

    # ---- for a calibration service and other hosts ------------------------------------------------

    def run_motion(self, request: MotionRequest) -> MotionResult:
        """Submit a motion and wait for it: what a synchronous caller (the probe routine) needs."""
        return self.result(self.submit(request))

    def stop(self, why: str = "the arm was stopped") -> None:
        """Drop the queue and stop the arm; the motions dropped report `why` when read."""
        self._abort(why)

    # ---- planning --------------------------------------------------------------------------------

    def _rest_state(self) -> pl.MotionState:
        return pl.MotionState.at_rest(self.joints(), self.now())

    # ---- execution -------------------------------------------------------------------------------

    def _entry(self, handle: MotionHandle) -> Entry | _Ended:
        try:
            return self._entries[handle]
        except KeyError:
            raise ValueError(f"unknown motion handle {handle.id}") from None

    def _run(
        self, *, until_t: float | None = None, through: Entry | _Ended | None = None, within=None
    ):
        """Run the queue: to its end, to time `until_t`, or until `through` has ended; `within`:
        only while that entry runs. A KeyboardInterrupt met on the way (inside the controller or
        between its chunks), or an error of the host's own callbacks, stops the arm and drops the
        queue before it goes on up, and the host takes up the controller's clock: the next motion
        plans from where the arm really is, at rest, instead of resuming a motion mid-flight."""
        try:
            self._run_queue(until_t, through, within)
        except KeyboardInterrupt:
            self._stop_where_it_is("the program was interrupted")
            raise
        except HostCallbackError as e:
            self._stop_where_it_is(e.why)
            raise

    def _stop_where_it_is(self, why: str) -> None:
        self._abort(why)
        self._last_sample_t = max(self._last_sample_t, self.now())

    def _run_queue(self, until_t: float | None, through: Entry | _Ended | None, within) -> None:
        while self._queue:
            e = self._queue[0]
            if through is not None and (through.result or through.error):
                return
            if within is not None and e is not within:
                return
            if until_t is not None and self.now() >= until_t - EPS_S:
                return
            self._step(e, until_t)
        if through is not None and through.error is not None:
            raise through.error
        if until_t is not None and within is None and self.now() < until_t - EPS_S:
            self._idle(until_t)

    def _step(self, e: Entry, until_t: float | None) -> None:
        """Run one chunk of the first queued entry."""
        if e.t_begin is None:
            e.t_begin = e.plan.start.t_s
            e.config_before = config_text(self.model, e.plan.start.q)
        remaining = e.plan.trajectory.after(self._last_sample_t)
        stop_t = self.sink.chunk_end(self.now(), until_t)
        if stop_t is not None and len(remaining) and stop_t >= remaining.end_t:
            # Run to the segment's end, no further: the controller's clock would otherwise move
            # past the start of the segment queued after it.
            stop_t = None
        before_s = self.now()
        guard = (e.request.guard,) if e.request.guard else ()
        try:
            ex = executed(self.controller, self.model.n_joints, remaining, *guard, until_t=stop_t)
            self._ran(e, ex)
            ran_nothing = len(remaining) and not (len(ex.t_s) or ex.complete or ex.triggered)
            if ran_nothing and self.now() <= before_s:
                raise fault(self.controller, _STALLED)
        except MotionError as err:
            ran = err.details.get("execution")
            if isinstance(ran, Execution):
                self._ran(e, ran)
            self._fail(e, about(err, e.request))
            raise e.error from None
        if ex.triggered is not None:
            words = _guard_text(ex.triggered)
            self._finish(e, reason=words.split()[0], triggered=words)
            if self._queue:
                try:
                    self._planner.replan(
                        self._queue, 0, self._rest_state(), self._held, self._last_sample_t
                    )
                except MotionError as err:
                    failed = err.details.get("request")
                    self._abort()
                    raise type(err)(err.message, **dict(err.details, request=failed)) from None
        elif ex.complete or len(remaining) == 0:
            if e.request.guard:
                conditions = ", ".join(_guard_text(c) for c in e.request.guard)
                error = GuardNotTriggered(
                    f"{what(e.request)}: reached the goal with none of its conditions met "
                    f"({conditions})",
                    request=e.request,
                    guard=conditions,
                )
                self._fail(e, error)
                raise error
            self._finish(e, reason="done", triggered=None)
        try:
            self.sink.check_cancel(self)
        except Cancelled as c:
            c.motion_span = e.request.span
            raise

    def _ran(self, e: Entry, ex: Execution) -> None:
        e.last = ex
        if len(ex.t_s):
            self._last_sample_t = float(ex.t_s[-1])
            self._held = Held(e.report_model, e.precision)
            self.sink.samples(self, ex.t_s, ex.q, e.report_model)

    def _idle(self, until_t: float) -> None:
        """Let time run with nothing queued: the arm holds still (a dwell, run in chunks)."""
        while (before_s := self.now()) < until_t - EPS_S:
            stop_t = self.sink.chunk_end(before_s, until_t)
            hold = pl.dwell(self.model, self._rest_state(), stop_t - before_s, label="idle")
            try:
                ex = executed(self.controller, self.model.n_joints, hold.trajectory, until_t=stop_t)
                if self.now() <= before_s:
                    raise fault(self.controller, _STALLED)
            except MotionError:
                self._abort("the controller failed")
                raise
            if len(ex.t_s):
                self._last_sample_t = float(ex.t_s[-1])
                self.sink.samples(self, ex.t_s, ex.q, self._held.report)
            self.sink.check_cancel(self)

    def _finish(self, e: Entry, *, reason: str, triggered: str | None) -> None:
        q = self.joints()
        cal = self.current_calibration()
        t6_nominal = fk(self._flange, q)
        t6 = t6_nominal if cal is None else fk(cal.model.with_base_tool(tool=np.eye(4)), q)
        config = config_text(self.model, q)
        wrench = None
        if e.last is not None and e.last.wrench is not None and len(e.last.wrench):
            wrench = np.array(e.last.wrench[-1])
        e.result = MotionResult(
            ok=True,
            reason=reason,
            t6=t6,
            q=q,
            config=config,
            config_changed=config != e.config_before,
            duration_s=self.now() - e.t_begin if reason != "done" else e.plan.end_t - e.t_begin,
            verb=e.request.verb,
            t6_nominal=None if cal is None else t6_nominal,
            triggered=triggered,
            wrench=wrench,
            precise=_precise_info(e, self.model),
        )
        self._queue.remove(e)
        self._recent.append(e.result)
        self._results_count += 1
        self._ended(e)

    def _fail(self, e: Entry, error: MotionError) -> None:
        e.error = error
        self._ended(e)
        self._abort()

    def _ended(self, e: Entry) -> None:
        self._entries[e.handle] = _Ended(e.result, e.error)

    def _abort(self, why: str = "a motion before it failed") -> None:
        """Stop the arm and drop the queue; the motions dropped report `why` when read."""
        for e in self._queue:
            if e.result is None and e.error is None:
                how = "did not run" if e.t_begin is None else "was stopped part-way"
                e.error = MotionError(f"{what(e.request)} {how}: {why}", request=e.request)
            self._ended(e)
        self._queue.clear()
        self.controller.stop()


_STALLED = (
    "ran no sample of the trajectory and its clock stood still: execute() must run the samples "
    "up to until_t (all of them when it is None)"
)


def _precise_info(e: Entry, model) -> PreciseInfo | None:
    """For a precise motion (`pmove`, a `depart` from one): the plan's worst predicted residual
    and iterations over its samples, and at the goal the orientation residual and the joints'
    difference from the nominal IK."""
    if e.calibration is None:
        return None
    goal = fk(e.report_model, e.plan.end_q)
    nominal = model.with_base_tool(tool=e.tool)
    at_goal = ik_precise(e.report_model, goal, nominal=nominal, near=e.plan.end_q)
    return PreciseInfo(
        residual_mm=float(np.nanmax([e.plan.residual_mm_max, at_goal.position_residual_mm])),
        residual_rad=float(at_goal.orientation_residual_rad),
        iterations=int(e.plan.iterations_max),
        calibration_version=e.calibration.version,
        dq_from_nominal=np.asarray(at_goal.dq_from_nominal),
    )


#: Each guard quantity as a program writes it (`until force z < -5 N`), the language's table
#: read backwards; its first word is the motion result's `reason`.
_GUARD_WORDS = {
    quantity: " ".join(w for w in words if w) for words, (quantity, _) in GUARD_QUANTITY.items()
}


def _guard_text(c: GuardCondition) -> str:
    """A guard condition in the program's words: `force z < -2 N`, `travel > 25 mm`."""
    return f"{_GUARD_WORDS[c.quantity]} {c.op} {c.threshold:g} {GUARD_QUANTITIES[c.quantity]}"
