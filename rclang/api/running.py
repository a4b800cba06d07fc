"""The running of the queue on the controller: only here does the controller's clock run.

RCCL's semantics: statements take no virtual time, so the queue runs only when the program waits
(`waitfor`, reading a result) or queues a motion while the queue is full: a real controller's
queue is finite, and so is this one (`limit` motions), so that a program queueing motions in a
long loop keeps a bounded number of trajectories. Such a motion is planned first (blended into
the last queued one, as any other), then the arm runs until the oldest queued motion has ended
(the same running as a wait's), then the motion joins the queue. It runs in chunks (pacing, a
trace and a cancel check want the samples as they go), each segment to its end and no further. A motion ends with a result, the
arm's pose through the calibrated model when one is current, or with an error; an error stops
the arm and drops the queue, and every motion dropped reports why when it is read. A guarded
motion that stops early leaves the rest of the queue to be planned again from where the arm
stopped, keeping the queue's invariant (each plan starts where the one before it ends).
"""

from __future__ import annotations

import weakref
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..controller import GUARD_QUANTITIES, Execution, GuardCondition, GuardNotTriggered, MotionError
from ..controller import planner as pl
from ..kinematics import Config, fk
from ..kinematics.precise import ik_precise
from ..lang.errors import Cancelled
from ..lang.host import MotionHandle, MotionRequest, MotionResult, PreciseInfo
from ..lang.motions import GUARD_QUANTITY
from .faults import executed, fault
from .planning import EPS_S, Entry, Held, QueuePlanner, about, what
from .samples import HostCallbackError

__all__ = ["QueueRunner", "config_text"]


def config_text(model, q) -> str:
    """The arm's configuration as words (`righty,above,noflip`), empty for an arm without one."""
    config = Config.of(model, q)
    return "" if config is None else str(config)


@dataclass(frozen=True, eq=False)
class _Ended:
    """What is kept of a motion once it has ended, while its handle lives: its outcome, not its
    plan or samples (a program of many motions would otherwise hold every trajectory it ran)."""

    result: MotionResult | None
    error: MotionError | None


class QueueRunner:
    """The queue of `host` (an `ArmHost`), at most `limit` motions, and its running on the host's
    controller: re-planned by `planner` after a guarded stop, the outcome of each motion kept
    while its handle lives, the latest `history` results kept for everyone.

    `ran_until_s` is the time of the last sample run and `held` what the arm holds while it
    stands still; the samples run go to the host's sink. `waiting` is the motion planned to join
    a full queue while the arm runs to make room for it: a re-planning plans it too."""

    def __init__(self, host, planner: QueuePlanner, history: int, limit: int) -> None:
        self.host = host
        self.planner = planner
        self.limit = limit
        self.queue: list[Entry] = []
        self.waiting: Entry | None = None
        # Keyed by the handle itself, weakly: an ended motion's outcome goes with its last handle.
        # A queued entry holds its handle, so it stays until it ends.
        self.outcomes: weakref.WeakKeyDictionary[MotionHandle, Entry | _Ended] = (
            weakref.WeakKeyDictionary()
        )
        self.recent: deque[MotionResult] = deque(maxlen=history)
        self.results_count = 0
        self.ran_until_s = host.now()
        self.held = Held(host.model)
        self._config: tuple[np.ndarray | None, str] = (None, "")

    def add(self, request: MotionRequest, handle: MotionHandle) -> None:
        """Plan `request` after the last queued motion (or from where the arm rests) and queue
        it, once the queue has room: while it is full, the arm runs until its oldest motion has
        ended. A failure is a located MotionError (the oldest motion's own when it fails as it
        runs), and nothing is queued."""
        previous = self.queue[-1] if self.queue else None
        start = previous.plan.end_state if previous else self.rest_state()
        entry = self.planner.plan(request, handle, start, previous, self.held, self.ran_until_s)
        self.waiting = entry
        try:
            while len(self.queue) >= self.limit:
                self.run(through=self.queue[0])
        finally:
            self.waiting = None
        self.queue.append(entry)
        self.outcomes[handle] = entry

    def entry(self, handle: MotionHandle) -> Entry | _Ended:
        try:
            return self.outcomes[handle]
        except KeyError:
            raise ValueError(f"unknown motion handle {handle.id}") from None

    def rest_state(self) -> pl.MotionState:
        return pl.MotionState.at_rest(self.host.joints(), self.host.now())

    def replan(self, k: int, start: pl.MotionState) -> None:
        """Plan queue entries k, k+1, ... again, the first from `start`, and the motion waiting
        to join the queue after them."""
        entries = self.queue if self.waiting is None else [*self.queue, self.waiting]
        self.planner.replan(entries, k, start, self.held, self.ran_until_s)

    def run(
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

    def abort(self, why: str = "a motion before it failed") -> None:
        """Stop the arm and drop the queue; the motions dropped report `why` when read."""
        for e in self.queue:
            if e.result is None and e.error is None:
                how = "did not run" if e.t_begin is None else "was stopped part-way"
                e.error = MotionError(f"{what(e.request)} {how}: {why}", request=e.request)
            self._ended(e)
        self.queue.clear()
        self.host.controller.stop()

    def _stop_where_it_is(self, why: str) -> None:
        self.abort(why)
        self.ran_until_s = max(self.ran_until_s, self.host.now())

    def _run_queue(self, until_t: float | None, through: Entry | _Ended | None, within) -> None:
        now = self.host.now
        while self.queue:
            e = self.queue[0]
            if through is not None and (through.result or through.error):
                return
            if within is not None and e is not within:
                return
            if until_t is not None and now() >= until_t - EPS_S:
                return
            self._step(e, until_t)
        if through is not None and through.error is not None:
            raise through.error
        if until_t is not None and within is None and now() < until_t - EPS_S:
            self._idle(until_t)

    def _step(self, e: Entry, until_t: float | None) -> None:
        """Run one chunk of the first queued entry."""
        host = self.host
        if e.t_begin is None:
            e.t_begin = e.plan.start.t_s
            e.config_before = self._config_text(e.plan.start.q)
        remaining = e.plan.trajectory.after(self.ran_until_s)
        stop_t = host.sink.chunk_end(host.now(), until_t)
        if stop_t is not None and len(remaining) and stop_t >= remaining.end_t:
            # Run to the segment's end, no further: the controller's clock would otherwise move
            # past the start of the segment queued after it.
            stop_t = None
        before_s = host.now()
        guard = (e.request.guard,) if e.request.guard else ()
        try:
            ex = executed(host.controller, host.model.n_joints, remaining, *guard, until_t=stop_t)
            self._ran(e, ex)
            ran_nothing = len(remaining) and not (len(ex.t_s) or ex.complete or ex.triggered)
            if ran_nothing and host.now() <= before_s:
                raise fault(host.controller, _STALLED)
        except MotionError as err:
            ran = err.details.get("execution")
            if isinstance(ran, Execution):
                self._ran(e, ran)
            self._fail(e, about(err, e.request))
            raise e.error from None
        if ex.triggered is not None:
            words = _guard_text(ex.triggered)
            self._finish(e, reason=words.split()[0], triggered=words)
            if self.queue or self.waiting is not None:
                try:
                    self.replan(0, self.rest_state())
                except MotionError as err:
                    failed = err.details.get("request")
                    self.abort()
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
            host.sink.check_cancel(host)
        except Cancelled as c:
            c.motion_span = e.request.span
            raise

    def _ran(self, e: Entry, ex: Execution) -> None:
        e.last = ex
        if len(ex.t_s):
            self.ran_until_s = float(ex.t_s[-1])
            self.held = Held(e.report_model, e.precision)
            self.host.sink.samples(self.host, ex.t_s, ex.q, e.report_model)

    def _idle(self, until_t: float) -> None:
        """Let time run with nothing queued: the arm holds still (a dwell, run in chunks)."""
        host = self.host
        while (before_s := host.now()) < until_t - EPS_S:
            stop_t = host.sink.chunk_end(before_s, until_t)
            hold = pl.dwell(host.model, self.rest_state(), stop_t - before_s, label="idle")
            try:
                ex = executed(host.controller, host.model.n_joints, hold.trajectory, until_t=stop_t)
                if host.now() <= before_s:
                    raise fault(host.controller, _STALLED)
            except MotionError:
                self.abort("the controller failed")
                raise
            if len(ex.t_s):
                self.ran_until_s = float(ex.t_s[-1])
                host.sink.samples(host, ex.t_s, ex.q, self.held.report)
            host.sink.check_cancel(host)

    def _finish(self, e: Entry, *, reason: str, triggered: str | None) -> None:
        host = self.host
        q = host.joints()
        cal = host.current_calibration()
        t6_nominal = host.t6_through(None, q)
        t6 = t6_nominal if cal is None else host.t6_through(cal, q)
        config = self._config_text(q)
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
            duration_s=host.now() - e.t_begin if reason != "done" else e.plan.end_t - e.t_begin,
            verb=e.request.verb,
            t6_nominal=None if cal is None else t6_nominal,
            triggered=triggered,
            wrench=wrench,
            precise=_precise_info(e, host.model),
        )
        self.queue.remove(e)
        self.recent.append(e.result)
        self.results_count += 1
        self._ended(e)

    def _config_text(self, q: np.ndarray) -> str:
        """`config_text` of joints `q`, kept for the last joints asked: a motion begins where
        the one before it ended, whose configuration its result has just given."""
        last_q, text = self._config
        if last_q is None or not np.array_equal(q, last_q):
            text = config_text(self.host.model, q)
            self._config = (np.array(q), text)
        return text

    def _fail(self, e: Entry, error: MotionError) -> None:
        e.error = error
        self._ended(e)
        self.abort()

    def _ended(self, e: Entry) -> None:
        self.outcomes[e.handle] = _Ended(e.result, e.error)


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
