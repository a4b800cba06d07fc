"""The host's calls to a controller, checked: an exception a controller raises, and any answer
the protocol does not allow, becomes a `ControllerFault` that names the controller and what it
did, instead of a failure deep inside the planner or the interpreter.

A controller must report its model's number of joints, finite, in rad; a finite clock that never
goes back; and from `execute` an `Execution` of the samples it ran of the trajectory it was given
(and any it added after a guarded stop), the times increasing, the joints (K, n) and finite.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..controller import ControllerFault, Execution, MotionError, Trajectory

__all__ = ["checked_clock", "checked_joints", "executed", "fault"]

# A clock read twice may differ by rounding; a controller's own time step is far larger.
_CLOCK_SLACK_S = 1e-9
# An arm held at a limit reads it to within its encoders' noise; the planner keeps off the limits.
_LIMIT_SLACK_RAD = 1e-6


def fault(controller, what: str) -> ControllerFault:
    """`ControllerFault`: "the controller NAME `what`"."""
    name = type(controller).__name__
    return ControllerFault(f"the controller {name} {what}", controller=name)


def _failed(controller, call: str, e: Exception) -> ControllerFault:
    return fault(controller, f"failed in {call}: {type(e).__name__}: {e}")


def _answer(controller, call: str):
    """`controller.<call>()`: a `MotionError` it raises passes as it is, any other exception is
    its fault."""
    try:
        return getattr(controller, call)()
    except MotionError:
        raise
    except Exception as e:
        raise _failed(controller, f"{call}()", e) from e


def checked_joints(controller, n_joints: int, limits: np.ndarray | None = None) -> np.ndarray:
    """`controller.joints()` as (n,) float, rad, within `limits` (n, 2) rad when given; a
    `ControllerFault` for anything else."""
    raw = _answer(controller, "joints")
    try:
        q = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise fault(controller, f"reported joints that are not numbers: {raw!r:.80}") from None
    if q.shape != (n_joints,):
        raise fault(
            controller,
            f"reported joints of shape {q.shape}; its model has {n_joints} joints",
        )
    if not np.all(np.isfinite(q)):
        raise fault(controller, f"reported joints that are not finite: {_degrees(q)} deg")
    if limits is not None:
        beyond = (q < limits[:, 0] - _LIMIT_SLACK_RAD) | (q > limits[:, 1] + _LIMIT_SLACK_RAD)
        if beyond.any():
            k = int(np.argmax(beyond))
            lo, hi = np.degrees(limits[k])
            raise fault(
                controller,
                f"reported joint {k + 1} at {np.degrees(q[k]):.2f} deg, beyond its model's limits "
                f"({lo:.2f} to {hi:.2f} deg): {_degrees(q)} deg",
            )
    return q


def _degrees(q: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in np.degrees(q)) + ")"


def checked_clock(controller, last_s: float | None) -> float:
    """`controller.now()` as a float, s: finite and not before `last_s` (the last reading)."""
    raw = _answer(controller, "now")
    try:
        t = float(raw)
    except (TypeError, ValueError):
        raise fault(controller, f"reported a time that is not a number: {raw!r:.80}") from None
    if not np.isfinite(t):
        raise fault(controller, f"reported a time that is not finite: {t}")
    if last_s is not None and t < last_s - _CLOCK_SLACK_S:
        raise fault(
            controller, f"reported the time {t:.6f} s after {last_s:.6f} s: its clock went back"
        )
    return t


def executed(controller, n_joints: int, trajectory: Trajectory, *guard, until_t=None) -> Execution:
    """`controller.execute(trajectory[, guard], until_t=...)`, its answer checked. A `MotionError`
    the controller raises passes as it is; a `ValueError` is its refusal of the motion; any other
    exception, or an answer that is not an `Execution` of the trajectory's samples, is a fault."""
    try:
        ex = controller.execute(trajectory, *guard, until_t=until_t)
    except MotionError:
        raise
    except ValueError as e:
        raise fault(controller, f"refused the motion: {e}") from None
    except Exception as e:
        raise _failed(controller, "execute()", e) from e
    if not isinstance(ex, Execution):
        raise fault(controller, f"returned {type(ex).__name__} from execute(), not an Execution")
    try:
        t = np.asarray(ex.t_s, dtype=float).reshape(-1)
        q = np.asarray(ex.q, dtype=float)
    except (TypeError, ValueError):
        raise fault(controller, "returned an Execution whose t_s or q are not numbers") from None
    if len(t) == 0:
        q = q.reshape(0, n_joints) if q.size == 0 else q
    if q.shape != (len(t), n_joints):
        raise fault(
            controller,
            f"returned an Execution with q of shape {q.shape} for {len(t)} samples; expected "
            f"({len(t)}, {n_joints})",
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise fault(controller, "returned an Execution with times or joints that are not finite")
    if len(t) and not _within(t, np.asarray(trajectory.t_s, dtype=float)):
        raise fault(
            controller,
            "returned samples out of order or from before the trajectory's start (they must be "
            "its own, in order)",
        )
    wrench = ex.wrench
    if wrench is not None and np.shape(wrench) != (len(t), 6):
        raise fault(
            controller,
            f"returned a wrench of shape {np.shape(wrench)} for {len(t)} samples; expected "
            f"({len(t)}, 6)",
        )
    return replace(ex, t_s=t, q=q, complete=bool(ex.complete))


def _within(t: np.ndarray, planned: np.ndarray) -> bool:
    """Whether the times `t` increase from the planned start on (a controller may add samples
    after a guarded stop, such as a compliant seating of the tool)."""
    if len(planned) == 0:
        return False
    return bool(np.all(np.diff(t) > 0) and t[0] >= planned[0] - _CLOCK_SLACK_S)
