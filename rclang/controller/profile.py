"""Time scalings for the planner: a smooth rest-to-rest profile and a quintic bridge.

The rest-to-rest profile moves a scalar from 0 to `length` (any unit u) in three phases: the
acceleration rises and falls as A·sin²(πt/Ta), the speed cruises at V = A·Ta/2, then the mirror image
decelerates to rest. Acceleration is continuous (zero at both ends and at the cruise junctions), so
position is C², the jerk bounded. Short moves never cruise (a "triangular" profile with lower peak).
Its duration is length/V + 2V/A against length/V + V/A for a plain trapezoid: the smoothness costs
V/A, the time the plain trapezoid takes to reach V.

The quintic bridge joins two joint-space states (position, velocity, acceleration) over a given
duration; the planner uses it for Paul's blend between queued segments and to start a re-planned
remainder from a moving state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Profile", "quintic_bridge", "smooth_profile"]


@dataclass(frozen=True)
class Profile:
    """A rest-to-rest smooth profile: `length` (u), `accel_time_s` (each of the two ramps),
    `cruise_time_s`, `peak_accel` (u/s²). `peak_speed` and `duration_s` follow from them."""

    length: float
    accel_time_s: float
    cruise_time_s: float
    peak_accel: float

    @property
    def peak_speed(self) -> float:
        return self.peak_accel * self.accel_time_s / 2.0

    @property
    def duration_s(self) -> float:
        return 2.0 * self.accel_time_s + self.cruise_time_s

    def scaled_to(self, duration_s: float) -> Profile:
        """The same path in `duration_s` (>= this duration): time stretched uniformly, so speed
        scales by 1/c and acceleration by 1/c² with c the stretch."""
        if self.duration_s == 0.0:
            return self
        c = duration_s / self.duration_s
        return Profile(
            self.length, self.accel_time_s * c, self.cruise_time_s * c, self.peak_accel / c**2
        )

    def evaluate(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, ds/dt, d²s/dt²) at times t_s (clamped to [0, duration]), vectorised."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.duration_s)
        if self.duration_s == 0.0:
            z = np.zeros_like(t)
            return z + self.length, z, z
        Ta, A, T = self.accel_time_s, self.peak_accel, self.duration_s
        V = self.peak_speed

        def ramp(u):
            w = 2.0 * np.pi / Ta
            s = A * (u**2 / 4.0 + (np.cos(w * u) - 1.0) / (2.0 * w**2))
            v = A * (u / 2.0 - np.sin(w * u) / (2.0 * w))
            a = A * np.sin(np.pi * u / Ta) ** 2
            return s, v, a

        rising = t < Ta
        falling = t > T - Ta
        s1, v1, a1 = ramp(np.where(rising, t, 0.0))
        s3, v3, a3 = ramp(np.where(falling, T - t, 0.0))
        s_ramp = A * Ta**2 / 4.0
        s = np.where(rising, s1, np.where(falling, self.length - s3, s_ramp + V * (t - Ta)))
        v = np.where(rising, v1, np.where(falling, v3, V))
        a = np.where(rising, a1, np.where(falling, -a3, 0.0))
        return s, v, a


def smooth_profile(length: float, speed: float, accel: float) -> Profile:
    """The fastest smooth profile over `length` (>= 0) with peak speed <= `speed` and peak
    acceleration <= `accel` (both > 0, in the length's unit per s and s²)."""
    if not (length >= 0.0 and np.isfinite(length)):
        raise ValueError(f"a profile needs a finite length >= 0, got {length}")
    if not (speed > 0.0 and accel > 0.0):
        raise ValueError(f"a profile needs speed and acceleration > 0, got {speed}, {accel}")
    if length == 0.0:
        return Profile(0.0, 0.0, 0.0, accel)
    # Both ramps together cover A·Ta²/2 with Ta = 2V/A, i.e. 2V²/A, so V is reached when it is at
    # most sqrt(A·length/2); compared so, a speed far above any reachable one (1e300 mm/s) does not
    # overflow its square.
    if speed <= np.sqrt(0.5 * accel * length):
        Ta = 2.0 * speed / accel
        return Profile(float(length), Ta, (length - 2.0 * speed**2 / accel) / speed, float(accel))
    Ta = np.sqrt(2.0 * length / accel)
    return Profile(float(length), float(Ta), 0.0, float(accel))


def quintic_bridge(x0, v0, a0, x1, v1, a1, duration_s: float, t_s):
    """The quintic from state (x0, v0, a0) at t = 0 to (x1, v1, a1) at t = duration_s.

    States are arrays (n,); returns (x, v, a), each (m, n), at the times t_s (m,).
    """
    D = float(duration_s)
    x0, v0, a0, x1, v1, a1 = (np.asarray(z, dtype=float) for z in (x0, v0, a0, x1, v1, a1))
    dx = x1 - x0
    c3 = 10.0 * dx - (6.0 * v0 + 4.0 * v1) * D - (3.0 * a0 - a1) * D**2 / 2.0
    c4 = -15.0 * dx + (8.0 * v0 + 7.0 * v1) * D + (3.0 * a0 - 2.0 * a1) * D**2 / 2.0
    c5 = 6.0 * dx - 3.0 * (v0 + v1) * D - (a0 - a1) * D**2 / 2.0
    u = (np.asarray(t_s, dtype=float) / D)[:, None]
    x = x0 + v0 * D * u + a0 * D**2 / 2.0 * u**2 + c3 * u**3 + c4 * u**4 + c5 * u**5
    v = v0 + a0 * D * u + (3.0 * c3 * u**2 + 4.0 * c4 * u**3 + 5.0 * c5 * u**4) / D
    a = a0 + (6.0 * c3 * u + 12.0 * c4 * u**2 + 20.0 * c5 * u**3) / D**2
    return x, v, a
