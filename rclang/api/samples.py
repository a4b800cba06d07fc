"""What happens to the samples a controller ran: pacing to wall-clock time, the per-sample
callback, the trace file, and the cancel check between chunks.

The host runs motions in chunks of `chunk_s` virtual seconds whenever someone is watching (pacing,
a cancel hook, a trace, a per-sample callback), so a person sees the arm move, another thread or
the callback can stop it and the trace gets instrument readings; otherwise a whole segment runs in
one call. Poses are computed for a whole chunk at once.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

import numpy as np

from ..controller import capabilities
from ..kinematics import fk
from ..kinematics.transforms import rpy_from_rotation
from ..lang.errors import Cancelled

__all__ = [
    "TRACE_COLUMNS",
    "HostCallbackError",
    "SampleSink",
    "Trace",
    "cancel_check",
    "hosts_own",
    "watched",
]

#: How far behind wall-clock time pacing may fall before it stops trying to catch up (s).
_PACE_SLACK_S = 0.25

#: The longest single sleep while pacing (s): a pace as slow as asked (`--pace 1e300`) waits in
#: steps of this, since one sleep of that length overflows the clock.
_LONGEST_SLEEP_S = 86_400.0


class HostCallbackError(BaseException):
    """An exception the host's own callback or stream raised while a program ran (`on_sample`,
    `output`, `on_warning`, `on_progress`, the trace). A BaseException, so it goes through the
    program untouched: no `try` of the program catches it and it is not reported as an internal
    error of rclang's; the arm is stopped and the session raises the host's `error` itself."""

    def __init__(self, callback: str, error: Exception) -> None:
        super().__init__(f"{callback} raised {type(error).__name__}: {error}")
        self.callback = callback
        self.error = error

    @property
    def why(self) -> str:
        """What the motions it stopped or dropped report."""
        return f"the host's {self.callback} raised {type(self.error).__name__}"


def hosts_own(callback: str, fn: Callable | None, *, passes: tuple[type, ...] = ()):
    """`fn` with its exceptions carried as `HostCallbackError`s naming `callback` (but those of
    the types `passes`, which are the program's to see); None stays None."""
    if fn is None:
        return None

    def call(*args):
        try:
            return fn(*args)
        except passes:
            raise
        except Exception as e:
            raise HostCallbackError(callback, e) from None

    return call


def cancel_check(cancel) -> Callable[[], bool]:
    """A `threading.Event` (or anything with `is_set`), a callable returning True, or None."""
    if cancel is None:
        return lambda: False
    if hasattr(cancel, "is_set"):
        return cancel.is_set
    if callable(cancel):
        return cancel
    raise TypeError("cancel must be a threading.Event, a callable or None")


class SampleSink:
    """Receives each executed chunk: `on_sample(t_s, q, pose)` per sample (pose: the commanded
    tool pose, 4x4, mm), pacing (`pace` wall seconds per virtual second, 0: as fast as possible),
    an optional `Trace`, and the cancel check."""

    def __init__(
        self,
        *,
        on_sample: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
        pace: float = 0.0,
        cancel=None,
        trace: Trace | None = None,
        chunk_s: float = 0.05,
    ) -> None:
        if not (pace >= 0.0 and np.isfinite(pace)):
            raise ValueError(f"pace must be a finite number >= 0, got {pace!r}")
        self.on_sample = hosts_own("on_sample", on_sample)
        self.pace = float(pace)
        self.cancelled = cancel_check(cancel)
        self.trace = trace
        # An on_sample that raises must stop the arm near the sample it saw, not at the end
        # of a segment already run.
        self.chunked = (
            pace > 0.0 or cancel is not None or trace is not None or on_sample is not None
        )
        self.chunk_s = float(chunk_s) if trace is None else max(float(chunk_s), Trace.PERIOD_S)
        self._origin: tuple[float, float] | None = None

    def chunk_end(self, now_s: float, until_t: float | None) -> float | None:
        """Where the next execution should stop: `until_t`, or sooner when running in chunks."""
        if not self.chunked:
            return until_t
        end = now_s + self.chunk_s
        return end if until_t is None else min(end, until_t)

    def samples(self, host, t_s: np.ndarray, q: np.ndarray, model) -> None:
        if self.on_sample is not None or self.trace is not None:
            poses = fk(model, q)
            if self.on_sample is not None:
                for k in range(len(t_s)):
                    self.on_sample(float(t_s[k]), q[k], poses[k])
            if self.trace is not None:
                tip = host.measure_tip() if "instrument" in host.capabilities else None
                self.trace.write(t_s, q, poses, tip)
        if self.pace > 0.0:
            self._pace(float(t_s[-1]))

    def _pace(self, t_end_s: float) -> None:
        wall = time.perf_counter()
        if self._origin is None:
            self._origin = (wall, t_end_s)
            return
        target = self._origin[0] + self.pace * (t_end_s - self._origin[1])
        if wall > target + _PACE_SLACK_S:
            self._origin = (wall, t_end_s)  # the program paused (a REPL prompt): start afresh
        else:
            while (left := target - time.perf_counter()) > 0.0:
                time.sleep(min(left, _LONGEST_SLEEP_S))

    def check_cancel(self, host) -> None:
        if self.cancelled():
            host.stop("the program was cancelled")
            self._origin = None
            raise Cancelled("the program was cancelled while the arm was moving")


class _CancelCarried(BaseException):
    """A cancel met inside a routine that drives the controller itself (a calibration's probe
    routine), carried past its handlers of motion failures, which would skip a touch for it."""

    def __init__(self, error: Cancelled) -> None:
        super().__init__(str(error))
        self.error = error


class _Watched:
    """The host's controller as a routine of its own drives it: what each execution ran goes to
    the host's sink (the per-sample callback, the trace, pacing) and the cancel check follows it,
    as between a motion's chunks."""

    def __init__(self, host) -> None:
        self._host = host
        self._inner = host.controller

    def __getattr__(self, name: str):
        return getattr(self._inner, name)

    def execute(self, trajectory, *guard, until_t=None):
        ex = self._inner.execute(trajectory, *guard, until_t=until_t)
        host = self._host
        if len(ex.t_s):
            host.sink.samples(host, np.asarray(ex.t_s), np.asarray(ex.q), host.model)
        try:
            host.sink.check_cancel(host)
        except Cancelled as c:
            raise _CancelCarried(c) from None
        return ex


@contextmanager
def watched(host) -> Iterator:
    """The controller for a routine that runs the arm without the host's queue (a `calibrate`
    statement's probing): watched by the host's sink when someone watches, a cancel raised as
    `Cancelled` once the routine has let go. A controller without guarded execution and an
    instrument is given as it is, for the routine to refuse it in its own words, and so is the
    controller of a host with no sink (one driving the calibration service itself)."""
    inner = host.controller
    sink = getattr(host, "sink", None)
    if sink is None or not sink.chunked or not {"guard", "instrument"} <= capabilities(inner):
        yield inner
        return
    try:
        yield _Watched(host)
    except _CancelCarried as c:
        raise c.error from None


#: The trace's columns: virtual time; the joints (Table 1's convention); the commanded tool
#: pose (world position and roll-pitch-yaw about fixed x, y, z); the instrument's reading of the
#: tip, taken at the last sample of each chunk (empty in the other rows, or always without one).
TRACE_COLUMNS = (
    "t_s",
    *(f"q{j}_deg" for j in range(1, 7)),
    "x_mm",
    "y_mm",
    "z_mm",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "tip_x_mm",
    "tip_y_mm",
    "tip_z_mm",
)


class Trace:
    """A per-sample CSV trace (`TRACE_COLUMNS`); the instrument is read every `PERIOD_S`."""

    PERIOD_S = 0.1

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        stream.write(",".join(TRACE_COLUMNS) + "\n")
        self._write = hosts_own("the trace stream", stream.write)

    def write(self, t_s, q, poses, tip_mm) -> None:
        K = len(t_s)
        rpy = np.degrees(rpy_from_rotation(poses[:, :3, :3]))
        rows = np.column_stack([t_s, np.degrees(q), poses[:, :3, 3], rpy])
        lines = [",".join(f"{v:.6f}" for v in row) for row in rows]
        empty = ",,"
        for k in range(K):
            lines[k] += "," + empty
        if tip_mm is not None:
            lines[-1] = lines[-1][: -len(empty) - 1] + "," + ",".join(f"{v:.4f}" for v in tip_mm)
        self._write("\n".join(lines) + "\n")
