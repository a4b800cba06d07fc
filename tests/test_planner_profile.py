"""The planner's time scalings: the smooth rest-to-rest profile and the quintic bridge."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rclang.controller.profile import quintic_bridge, smooth_profile

lengths = st.floats(min_value=1e-4, max_value=5e3)
speeds = st.floats(min_value=1e-2, max_value=1e3)
accels = st.floats(min_value=1e-2, max_value=1e4)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(lengths, speeds, accels)
def test_profile_goes_rest_to_rest_within_its_speed_and_acceleration(length, speed, accel):
    p = smooth_profile(length, speed, accel)
    t = np.linspace(0.0, p.duration_s, 4001)
    s, v, a = p.evaluate(t)
    assert s[0] == 0.0 and s[-1] == pytest.approx(length, rel=1e-12)
    assert v[0] == v[-1] == 0.0 and abs(a[0]) < 1e-12 * accel and abs(a[-1]) < 1e-9 * accel
    assert np.all(v >= 0.0) and np.all(np.diff(s) >= -1e-12 * length)
    assert v.max() <= speed * (1 + 1e-12)
    assert np.abs(a).max() <= accel * (1 + 1e-12)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(lengths, speeds, accels)
def test_profile_derivatives_are_consistent_and_continuous(length, speed, accel):
    p = smooth_profile(length, speed, accel)
    t = np.linspace(0.0, p.duration_s, 20001)
    s, v, a = p.evaluate(t)
    dt = t[1] - t[0]
    # The difference quotient is the mean speed over the step: it must lie within the step's speeds.
    mean_v = np.diff(s) / dt
    assert np.all(mean_v <= np.maximum(v[:-1], v[1:]) + 1e-9 * speed + 1e-6 * accel * dt)
    assert np.all(mean_v >= np.minimum(v[:-1], v[1:]) - 1e-9 * speed - 1e-6 * accel * dt)
    # Continuous acceleration: no jump between neighbouring samples beyond the bounded jerk.
    jerk_bound = np.pi * accel / min(p.accel_time_s, p.duration_s)
    assert np.abs(np.diff(a)).max() <= jerk_bound * dt * 1.01


def test_long_profile_cruises_at_full_speed_and_takes_length_over_speed_plus_ramp():
    p = smooth_profile(1000.0, 100.0, 400.0)
    assert p.peak_speed == pytest.approx(100.0)
    assert p.duration_s == pytest.approx(1000.0 / 100.0 + 2 * 100.0 / 400.0)
    _, v, _ = p.evaluate(np.array([p.duration_s / 2]))
    assert v[0] == pytest.approx(100.0)


def test_short_profile_peaks_at_full_acceleration_below_full_speed():
    p = smooth_profile(1.0, 100.0, 400.0)
    t = np.linspace(0, p.duration_s, 10001)
    _, v, a = p.evaluate(t)
    assert p.cruise_time_s == 0.0
    assert np.abs(a).max() == pytest.approx(400.0, rel=1e-6)
    assert v.max() < 100.0


def test_scaled_profile_keeps_the_path_and_slows_by_the_stretch():
    p = smooth_profile(10.0, 2.0, 5.0)
    q = p.scaled_to(2 * p.duration_s)
    assert q.duration_s == pytest.approx(2 * p.duration_s)
    s_p, v_p, a_p = p.evaluate(np.array([0.3, 1.1]))
    s_q, v_q, a_q = q.evaluate(np.array([0.6, 2.2]))
    np.testing.assert_allclose(s_q, s_p, rtol=1e-12)
    np.testing.assert_allclose(v_q, v_p / 2, rtol=1e-12)
    np.testing.assert_allclose(a_q, a_p / 4, rtol=1e-12)


def test_zero_length_profile_is_instant():
    p = smooth_profile(0.0, 1.0, 1.0)
    assert p.duration_s == 0.0
    assert p.evaluate(np.array([0.0]))[0][0] == 0.0


@pytest.mark.parametrize(
    ("args", "words"),
    [
        ((-1.0, 1.0, 1.0), "a profile needs a finite length >= 0, got -1.0"),
        ((1.0, 0.0, 1.0), "a profile needs speed and acceleration > 0, got 0.0, 1.0"),
        ((1.0, 1.0, -2.0), "a profile needs speed and acceleration > 0, got 1.0, -2.0"),
    ],
)
def test_profile_refuses_negative_length_or_nonpositive_limits(args, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        smooth_profile(*args)


def test_quintic_bridge_matches_both_end_states():
    rng = np.random.default_rng(3)
    x0, v0, a0, x1, v1, a1 = rng.normal(size=(6, 4))
    D = 0.7
    x, v, a = quintic_bridge(x0, v0, a0, x1, v1, a1, D, np.array([0.0, D]))
    np.testing.assert_allclose([x[0], v[0], a[0]], [x0, v0, a0], atol=1e-12)
    np.testing.assert_allclose([x[1], v[1], a[1]], [x1, v1, a1], atol=1e-12)
    t = np.linspace(0, D, 2001)
    x, v, a = quintic_bridge(x0, v0, a0, x1, v1, a1, D, t)
    np.testing.assert_allclose(np.gradient(x, t, axis=0)[1:-1], v[1:-1], atol=1e-5)
    np.testing.assert_allclose(np.gradient(v, t, axis=0)[1:-1], a[1:-1], atol=1e-4)


def test_slerp_toward_a_stack_of_end_rotations_matches_one_at_a_time():
    from rclang.kinematics.transforms import rotx, rotz, slerp_rotation

    Ra = rotz(0.3) @ rotx(0.2)
    Rb = np.stack([rotx(0.1 * k) @ rotz(1.0) for k in range(5)])
    s = np.linspace(0.0, 1.0, 5)
    batched = slerp_rotation(Ra, Rb, s)
    one_by_one = np.stack([slerp_rotation(Ra, Rb[k], s[k : k + 1])[0] for k in range(5)])
    np.testing.assert_allclose(batched, one_by_one, atol=1e-14)
    np.testing.assert_allclose(batched[-1], Rb[-1][:3, :3], atol=1e-12)
