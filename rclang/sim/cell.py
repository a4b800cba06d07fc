"""The simulated cell behind the `Controller` protocol: a PUMA 560 with hidden true geometry, the
calibration plate, a wrist force/torque sensor, peg seating and a laser tracker.

Execution runs a planned trajectory's samples in virtual time, one segment at a time and
vectorised: the true forward kinematics, the plate contact and the sensor readings of all samples
are computed at once, and the first guard crossing or protective stop is found by a vector search.
The simulator only executes: it refuses a trajectory that leaves the joint limits, exceeds the
joint speeds or starts away from the arm (a jump), and it does not plan.

Contact: an unguarded motion may not press into the plate deeper than where it started (a motion
that starts clear of it: no contact at all); the first sample that does is a protective stop,
`Collision`, with the arm left at that sample. A guarded motion may press harder, up to
`PROTECTIVE_FORCE_N` beyond its starting force, before the same protective stop; it normally ends
on one of its own conditions first.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..controller import Collision, Execution, GuardCondition, JointLimit, Trajectory
from ..controller.protocol import SERVO_DT_S
from ..kinematics import RobotModel, fk, puma560
from ..kinematics.puma import PUMA560_HOME_RAD, PUMA560_JOINT_SPEED_LIMITS_RAD_S
from ..kinematics.transforms import inv
from .contact import (
    CONTACT_STIFFNESS_N_PER_MM,
    contact_force_world,
    sensor_wrench,
    with_sensor_noise,
)
from .plate import PlateContact, Seat, plate_contact
from .seating import SEAT_STEP_S, seat_peg
from .truth import build_true_model, resolve_truth

__all__ = [
    "CONTACT_TOLERANCE_MM",
    "LOG_CAPACITY_SAMPLES",
    "PROTECTIVE_FORCE_N",
    "SPEED_TOLERANCE",
    "SampleLog",
    "SimulatedCell",
]

#: Penetration below this counts as no contact (rounding in the seating's last step).
CONTACT_TOLERANCE_MM = 1e-6
#: How much harder than at its start a guarded motion may press before the protective stop.
PROTECTIVE_FORCE_N = 50.0
#: A trajectory may exceed the joint speed limits by this factor (the planner's rounding), no more.
SPEED_TOLERANCE = 1.5
#: The sample log keeps at least this many of the most recent samples (1000 s at the servo rate).
LOG_CAPACITY_SAMPLES = 250_000

_FORCE_QUANTITIES = ("force_x", "force_y", "force_z", "force_norm", "torque_norm")


@dataclass(frozen=True, eq=False)
class SampleLog:
    """The executed samples, oldest first: `t_s` (K,) and `q` (K, n); `dropped` older samples
    fell off the bounded log, which keeps at least its capacity, one execution's chunk at a time."""

    t_s: np.ndarray
    q: np.ndarray
    dropped: int


class _Log:
    """A bounded log of executed samples, kept as the chunks the executions produced."""

    def __init__(self, capacity: int, n: int) -> None:
        self._chunks: deque[tuple[np.ndarray, np.ndarray]] = deque()
        self._size = 0
        self._dropped = 0
        self._capacity = capacity
        self._n = n

    def append(self, t: np.ndarray, q: np.ndarray) -> None:
        if len(t) == 0:
            return
        self._chunks.append((np.array(t), np.array(q)))
        self._size += len(t)
        while self._size - len(self._chunks[0][0]) >= self._capacity:
            dropped = len(self._chunks.popleft()[0])
            self._size -= dropped
            self._dropped += dropped

    def snapshot(self) -> SampleLog:
        if not self._chunks:
            return SampleLog(np.empty(0), np.empty((0, self._n)), self._dropped)
        t = np.concatenate([c[0] for c in self._chunks])
        q = np.concatenate([c[1] for c in self._chunks])
        return SampleLog(t, q, self._dropped)


@dataclass(frozen=True, eq=False)
class _Sensed:
    """What the cell sees at N joint samples: tip positions (N, 3), contact, sensor readings (N, 6)."""

    tip_mm: np.ndarray
    contact: PlateContact
    wrench: np.ndarray


@dataclass(frozen=True)
class _GuardedMotion:
    """Where a guarded motion began, kept while it runs in parts (execute with until_t)."""

    guard: tuple[GuardCondition, ...]
    label: str
    t0_s: float
    tip0_mm: np.ndarray


class SimulatedCell:
    """A simulated PUMA 560 cell implementing the `Controller` protocol, with guarded execution
    (`execute(trajectory, guard)`) and an instrument (`measure_tip()`).

    `truth` and `truth_seed` choose the hidden true geometry (see `rclang.sim.truth`); `seed` seeds
    the measurement noise (`noise_mm`: the seated tip's offset from a mark's apex, per world axis),
    the force sensor and the instrument (`instrument_noise_mm` per axis), each from its own stream.
    The arm starts at `home` (default: the PUMA module's HOME) at virtual time 0.
    """

    def __init__(
        self,
        truth: str = "hayati1988",
        truth_seed: int | None = None,
        seed: int = 0,
        noise_mm: float = 0.1,
        instrument_noise_mm: float = 0.01,
        *,
        home=None,
        log_capacity: int = LOG_CAPACITY_SAMPLES,
    ) -> None:
        self._truth = resolve_truth(truth, truth_seed)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        for name, value in (("noise_mm", noise_mm), ("instrument_noise_mm", instrument_noise_mm)):
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite, non-negative number, got {value!r}")
        self._nominal = puma560()
        self._true = build_true_model(self._truth, self._nominal)
        self._noise_mm = float(noise_mm)
        self._instrument_noise_mm = float(instrument_noise_mm)
        seat_seq, sensor_seq, instrument_seq = np.random.SeedSequence(int(seed)).spawn(3)
        self._seat_rng = np.random.default_rng(seat_seq)
        self._sensor_rng = np.random.default_rng(sensor_seq)
        self._instrument_rng = np.random.default_rng(instrument_seq)
        self._q = np.array(PUMA560_HOME_RAD if home is None else home, dtype=float)
        self._check_samples(np.array([0.0]), self._q[None, :])
        self._t = 0.0
        self._seat: Seat | None = None
        self._motion: _GuardedMotion | None = None
        self._log = _Log(int(log_capacity), self._nominal.n_joints)
        if self._depth_at(self._tip_now()) > CONTACT_TOLERANCE_MM:
            raise ValueError("the start position puts the peg inside the plate")

    # ----- the protocol ---------------------------------------------------------------------------

    @property
    def identity(self) -> str:
        """`sim-hayati1988`, `sim-random-<truth seed>` or `sim-nominal`."""
        return self._truth.identity

    @property
    def model(self) -> RobotModel:
        """The NOMINAL model: what the arm's documentation says. The truth stays hidden."""
        return self._nominal

    @property
    def instrument_noise_mm(self) -> float:
        """The instrument's noise per world axis, mm, as its data sheet would give it."""
        return self._instrument_noise_mm

    def joints(self) -> np.ndarray:
        """The present joint values (n,), radians, Table 1's convention."""
        return self._q.copy()

    def now(self) -> float:
        """The virtual clock, seconds."""
        return self._t

    def stop(self) -> None:
        """Stop: the arm holds its present joints; a guarded motion run in parts is forgotten."""
        self._motion = None

    def execute(
        self, trajectory: Trajectory, guard=None, *, until_t: float | None = None
    ) -> Execution:
        """Run the samples of `trajectory` with t <= `until_t` (all if None).

        `guard`: an any-of sequence of `GuardCondition`s; the motion stops at the first sample where
        one holds (`travel_mm` and `time_s` count from where the motion began, across parts run
        with `until_t` as long as the same guard and label continue it). A stop on a force or torque
        condition with the tip in a mark's cone seats the peg. Raises `JointLimit` before moving
        for samples outside the limits, `Collision` on a protective stop.
        """
        conditions = _conditions(guard)
        self._check_trajectory(trajectory)
        tip_now = self._tip_now()
        motion = self._motion_for(trajectory, conditions, tip_now)
        self._motion = None
        k_run = len(trajectory)
        if until_t is not None:
            k_run = int(np.searchsorted(trajectory.t_s, float(until_t), side="right"))
        t, q = trajectory.t_s[:k_run], trajectory.q[:k_run]
        if k_run == 0:
            self._advance_clock(until_t)
            return Execution(
                np.empty(0), np.empty((0, len(self._q))), len(trajectory) == 0, np.empty((0, 6))
            )

        sensed = self._sense(q)
        depth = sensed.contact.depth_mm
        allowed = max(self._depth_at(tip_now), CONTACT_TOLERANCE_MM)
        if conditions:
            allowed += PROTECTIVE_FORCE_N / CONTACT_STIFFNESS_N_PER_MM
        k_hit = _first(depth > allowed)
        holds = _guard_holds(conditions, t, sensed, motion)
        k_guard = _first(np.any(holds, axis=0))
        if k_hit is not None and (k_guard is None or k_hit < k_guard):
            self._collide(t, q, sensed, k_hit)
        if k_guard is not None:
            triggered = conditions[int(np.argmax(holds[:, k_guard]))]
            return self._guard_stop(t, q, sensed, k_guard, triggered)

        self._record(t, q, sensed.contact)
        self._advance_clock(until_t)
        complete = k_run == len(trajectory)
        if conditions and not complete:
            self._motion = motion
        return Execution(
            t,
            q,
            complete,
            sensed.wrench,
            contact=bool(np.any(depth > CONTACT_TOLERANCE_MM)),
        )

    # ----- sensing and instruments ----------------------------------------------------------------

    def measure_tip(self) -> np.ndarray:
        """The simulated laser tracker: the true tip's world position (3,) mm, with N(0, σ) per axis."""
        tip = fk(self._true, self._q)[:3, 3]
        return tip + self._instrument_rng.normal(size=3) * self._instrument_noise_mm

    def wrench(self) -> np.ndarray:
        """A reading of the wrist sensor now (6,): force N and moment Nm, in tool axes."""
        return self._sense(self._q[None, :]).wrench[0]

    def sample_log(self) -> SampleLog:
        """The executed samples (bounded to the most recent `log_capacity`)."""
        return self._log.snapshot()

    # ----- internals ------------------------------------------------------------------------------

    def _sense(self, q: np.ndarray) -> _Sensed:
        T = fk(self._true, q)
        tip = T[:, :3, 3]
        flange = (T @ inv(self._true.tool))[:, :3, 3]
        contact = plate_contact(tip, self._seat)
        clean = sensor_wrench(contact_force_world(contact), tip, T, flange)
        return _Sensed(tip, contact, with_sensor_noise(clean, self._sensor_rng))

    def _tip_now(self) -> np.ndarray:
        """The true tip's world position (3,) mm at the present joints."""
        return fk(self._true, self._q)[:3, 3]

    def _depth_at(self, tip_mm: np.ndarray) -> float:
        return float(plate_contact(tip_mm[None], self._seat).depth_mm[0])

    def _motion_for(
        self, trajectory: Trajectory, conditions, tip_now: np.ndarray
    ) -> _GuardedMotion:
        m = self._motion
        if m is not None and m.guard == conditions and m.label == trajectory.label:
            return m
        return _GuardedMotion(conditions, trajectory.label, self._t, tip_now)

    def _record(self, t: np.ndarray, q: np.ndarray, contact: PlateContact) -> None:
        """Move the arm along executed samples: log them, set the joints and the clock."""
        self._log.append(t, q)
        self._q = np.array(q[-1])
        self._t = float(t[-1])
        if self._seat is not None:
            last = contact.in_dimple[-1] and tuple(contact.mark[-1]) == self._seat.mark
            if not last:
                self._seat = None

    def _advance_clock(self, until_t: float | None) -> None:
        if until_t is not None and until_t > self._t:
            self._t = float(until_t)

    def _collide(self, t, q, sensed: _Sensed, k: int) -> None:
        self._record(t[: k + 1], q[: k + 1], sensed.contact)
        execution = Execution(
            t[: k + 1],
            q[: k + 1],
            False,
            sensed.wrench[: k + 1],
            contact=True,
            note="protective stop: contact with the plate",
        )
        tip = sensed.tip_mm[k]
        raise Collision(
            f"protective stop at t = {t[k]:.3f} s: the peg touched the plate at "
            f"({tip[0]:.1f}, {tip[1]:.1f}, {tip[2]:.1f}) mm",
            t_s=float(t[k]),
            q=np.array(q[k]),
            tip_mm=np.array(tip),
            force_n=float(np.linalg.norm(sensed.wrench[k, :3])),
            execution=execution,
        )

    def _guard_stop(self, t, q, sensed: _Sensed, k: int, triggered: GuardCondition) -> Execution:
        """Stop at sample k on `triggered`; after a force stop in a mark's cone, seat the peg."""
        self._record(t[: k + 1], q[: k + 1], sensed.contact)
        touched = bool(np.any(sensed.contact.depth_mm[: k + 1] > CONTACT_TOLERANCE_MM))
        common = dict(triggered=triggered, contact=touched)
        ts, qs, ws = t[: k + 1], q[: k + 1], sensed.wrench[: k + 1]
        if triggered.quantity not in _FORCE_QUANTITIES:
            return Execution(ts, qs, False, ws, **common)
        seated, duration, note = False, 0.0, ""
        at = sensed.contact
        if at.depth_mm[k] <= CONTACT_TOLERANCE_MM:
            note = "not seated: the force condition held without contact (sensor noise)"
        elif not (at.on_cone[k] and at.in_dimple[k]):
            note = "not seated: the peg touched the plate's surface outside a mark"
        else:
            mark = (int(at.mark[k, 0]), int(at.mark[k, 1]))
            seat = Seat(mark, self._seat_rng.normal(size=3) * self._noise_mm)
            result = seat_peg(self._true, q[k], seat)
            if result.iterations:
                self._seat = seat
                t_seat = t[k] + SEAT_STEP_S * np.arange(1, result.iterations + 1)
                seat_sensed = self._sense(result.q)
                self._record(t_seat, result.q, seat_sensed.contact)
                ts = np.concatenate([ts, t_seat])
                qs = np.concatenate([qs, result.q])
                ws = np.concatenate([ws, seat_sensed.wrench])
            seated, duration = result.ok, result.duration_s
            note = f"seated in mark {mark}" if result.ok else f"not seated: {result.note}"
        return Execution(
            ts, qs, False, ws, seated=seated, seat_duration_s=duration, note=note, **common
        )

    def _check_trajectory(self, trajectory: Trajectory) -> None:
        if not isinstance(trajectory, Trajectory):
            raise TypeError(f"execute needs a Trajectory, got {type(trajectory).__name__}")
        if len(trajectory) == 0:
            return
        if trajectory.q.shape[1] != len(self._q):
            raise ValueError(
                f"trajectory has {trajectory.q.shape[1]} joints, the arm {len(self._q)}"
            )
        if trajectory.t_s[0] <= self._t:
            raise ValueError(
                f"the trajectory starts at t = {trajectory.t_s[0]:.4f} s, not after the controller's "
                f"clock ({self._t:.4f} s)"
            )
        self._check_samples(trajectory.t_s, trajectory.q)
        dq = np.abs(np.diff(np.vstack([self._q, trajectory.q]), axis=0))
        dt = np.concatenate([[SERVO_DT_S], np.diff(trajectory.t_s)])
        too_fast = dq > PUMA560_JOINT_SPEED_LIMITS_RAD_S * SPEED_TOLERANCE * dt[:, None] + 1e-12
        k = _first(np.any(too_fast, axis=1))
        if k is not None:
            j = int(np.argmax(too_fast[k]))
            what = "starts away from the arm's joints" if k == 0 else "moves too fast"
            raise ValueError(
                f"the trajectory {what}: joint {j + 1} moves {np.degrees(dq[k, j]):.3g} deg in "
                f"{dt[k] * 1e3:.3g} ms at t = {trajectory.t_s[k]:.4f} s, beyond its "
                f"{np.degrees(PUMA560_JOINT_SPEED_LIMITS_RAD_S[j]):.0f} deg/s"
            )

    def _check_samples(self, t: np.ndarray, q: np.ndarray) -> None:
        if not np.all(np.isfinite(q)):
            raise ValueError("joint values contain NaN or infinity")
        lo, hi = self._nominal.joint_limits.T
        margin = np.minimum(q - lo, hi - q)
        k = _first(np.any(margin < 0.0, axis=1))
        if k is not None:
            j = int(np.argmin(margin[k]))
            raise JointLimit(
                f"joint {j + 1} would pass its limit by {np.degrees(-margin[k, j]):.3g} deg at "
                f"t = {t[k]:.3f} s",
                joint=j + 1,
                margin_rad=float(margin[k, j]),
                t_s=float(t[k]),
                q=np.array(q[k]),
            )


def _conditions(guard) -> tuple[GuardCondition, ...]:
    if guard is None:
        return ()
    conditions = (guard,) if isinstance(guard, GuardCondition) else tuple(guard)
    for c in conditions:
        if not isinstance(c, GuardCondition):
            raise TypeError(f"a guard is a sequence of GuardCondition, got {type(c).__name__}")
    return conditions


def _guard_holds(conditions, t: np.ndarray, sensed: _Sensed, motion: _GuardedMotion) -> np.ndarray:
    """(C, N) bool: which condition holds at which sample."""
    holds = np.zeros((len(conditions), len(t)), dtype=bool)
    for c, condition in enumerate(conditions):
        holds[c] = condition.holds(_guard_value(condition.quantity, t, sensed, motion))
    return holds


def _guard_value(quantity: str, t: np.ndarray, sensed: _Sensed, motion: _GuardedMotion):
    """One guard quantity over the samples (N,): N, Nm, mm or s."""
    w = sensed.wrench
    match quantity:
        case "force_x" | "force_y" | "force_z":
            return w[:, "xyz".index(quantity[-1])]
        case "force_norm":
            return np.linalg.norm(w[:, :3], axis=1)
        case "torque_norm":
            return np.linalg.norm(w[:, 3:], axis=1)
        case "travel_mm":
            return np.linalg.norm(sensed.tip_mm - motion.tip0_mm, axis=1)
        case "time_s":
            return t - motion.t0_s
        case _:
            raise ValueError(f"unknown guard quantity {quantity!r}")


def _first(mask: np.ndarray) -> int | None:
    """The index of the first True in a boolean vector, or None."""
    k = int(np.argmax(mask)) if len(mask) else 0
    return k if len(mask) and mask[k] else None
