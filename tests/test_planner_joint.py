"""Joint-space planning: synchronised smooth moves, dwell, state_at, re-planning and Paul's blend."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rclang.controller import SERVO_DT_S, JointLimit
from rclang.controller.planner import (
    DEFAULT_LIMITS,
    MotionLimits,
    MotionState,
    blend,
    dwell,
    plan_joint,
    state_at,
)
from rclang.kinematics import fk, puma560
from rclang.kinematics.puma import PUMA560_HOME_RAD

PUMA = puma560()
LO, HI = PUMA.joint_limits[:, 0], PUMA.joint_limits[:, 1]
V, A = DEFAULT_LIMITS.joint_speed_rad_s, DEFAULT_LIMITS.joint_accel_rad_s2


def _at(*fractions):
    """Joint values at these fractions of each joint's range."""
    return LO + np.array(fractions) * (HI - LO)


GOAL = _at(0.7, 0.35, 0.6, 0.65, 0.3, 0.6)


def _series(plan):
    """The plan's samples preceded by its start state's position."""
    return np.vstack([plan.start.q, plan.trajectory.q])


def _max_ratios(q):
    """Largest |finite-difference velocity| / limit and |second difference| / limit of samples."""
    v = np.diff(q, axis=0) / SERVO_DT_S
    a = np.diff(q, 2, axis=0) / SERVO_DT_S**2
    return np.max(np.abs(v) / V, initial=0.0), np.max(np.abs(a) / A, initial=0.0)


def _within_limits(q, slack=1e-9):
    rv, ra = _max_ratios(q)
    return rv <= 1 + slack and ra <= 1 + slack


joint_goals = st.lists(st.floats(0.02, 0.98), min_size=6, max_size=6).map(
    lambda u: LO + np.array(u) * (HI - LO)
)


@settings(max_examples=30, derandomize=True, deadline=None)
@given(joint_goals, joint_goals)
@example(_at(*[0.02] * 5, 0.5), _at(*[0.02] * 5, 0.5) + np.r_[0, 0, 0, 0, 1e-7, 0])
def test_joint_move_ends_exactly_at_the_goal_within_every_limit(q0, q1):
    plan = plan_joint(PUMA, MotionState.at_rest(q0, 2.0), q1)
    traj = plan.trajectory
    assert np.array_equal(traj.q[-1], q1) and np.array_equal(plan.end_q, q1)
    np.testing.assert_allclose(traj.t_s, 2.0 + SERVO_DT_S * np.arange(1, len(traj) + 1))
    assert _within_limits(_series(plan))
    # It starts and ends at rest: the speed of the first step is reached from rest, and that of
    # the last brought to rest, within the acceleration limit. (Measured against the peak speed
    # instead, a move of a hair, one sample long, would fail: its one step is its peak.)
    series = _series(plan)
    reach = A * SERVO_DT_S**2 * (1 + 1e-9)
    assert np.all(np.abs(series[1] - series[0]) <= reach)
    assert np.all(np.abs(series[-1] - series[-2]) <= reach)


@settings(max_examples=30, derandomize=True, deadline=None)
@given(joint_goals, joint_goals)
def test_joints_move_in_step_along_the_straight_joint_line(q0, q1):
    plan = plan_joint(PUMA, MotionState.at_rest(q0), q1)
    moving = np.abs(q1 - q0) > 1e-3
    u = (plan.trajectory.q - q0)[:, moving] / (q1 - q0)[moving]
    np.testing.assert_allclose(u, np.repeat(u[:, :1], moving.sum(), axis=1), atol=1e-9)


def test_the_slowest_joint_reaches_its_speed_limit_on_a_long_move():
    q0 = _at(0.05, 0.5, 0.5, 0.5, 0.5, 0.5)
    q1 = _at(0.95, 0.5, 0.5, 0.5, 0.5, 0.5)
    plan = plan_joint(PUMA, MotionState.at_rest(q0), q1)
    rv, _ = _max_ratios(_series(plan))
    assert rv == pytest.approx(1.0, abs=1e-3)
    assert plan.duration_s == pytest.approx(
        (q1[0] - q0[0]) / V[0] + 2 * V[0] / A[0], abs=SERVO_DT_S
    )


def test_joint_speed_cap_slows_every_joint_to_it():
    limits = DEFAULT_LIMITS.with_speed(joint_rad_s=math.radians(30))
    plan = plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), GOAL, limits=limits)
    v = np.abs(np.diff(_series(plan), axis=0)) / SERVO_DT_S
    assert v.max() <= math.radians(30) * (1 + 1e-9)
    assert v.max() == pytest.approx(math.radians(30), rel=1e-3)


def test_goal_beyond_a_joint_limit_is_refused_with_joint_and_margin():
    goal = GOAL.copy()
    goal[4] = HI[4] + math.radians(5.0)
    with pytest.raises(JointLimit) as err:
        plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), goal)
    assert err.value.joint == 5
    assert err.value.margin_rad == pytest.approx(math.radians(-5.0))
    assert err.value.fraction == 1.0 and err.value.side == "upper"
    assert "joint 5" in str(err.value)


def test_limits_for_another_number_of_joints_are_refused():
    limits = MotionLimits(np.ones(3), np.ones(3))
    with pytest.raises(ValueError, match="3 joints"):
        plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), GOAL, limits=limits)


def test_a_move_to_where_the_arm_is_takes_one_servo_period():
    plan = plan_joint(PUMA, MotionState.at_rest(GOAL, 1.0), GOAL)
    assert len(plan.trajectory) == 1 and np.array_equal(plan.trajectory.q[0], GOAL)


def test_dwell_holds_the_joints_for_whole_servo_periods():
    plan = dwell(PUMA, MotionState.at_rest(GOAL, 1.0), 0.3)
    assert plan.kind == "dwell" and len(plan.trajectory) == 75
    assert plan.end_t == pytest.approx(1.3)
    assert np.all(plan.trajectory.q == GOAL)
    np.testing.assert_allclose(plan.end_pose, fk(PUMA, GOAL))


def test_dwell_refuses_a_moving_start():
    moving = MotionState(0.0, GOAL, np.full(6, 0.1), np.zeros(6))
    with pytest.raises(ValueError, match="rest"):
        dwell(PUMA, moving, 0.3)


def test_state_at_recovers_position_velocity_and_acceleration_of_the_profile():
    plan = plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), GOAL)
    traj = plan.trajectory
    k = len(traj) // 3
    s = state_at(traj, traj.t_s[k])
    q = _series(plan)
    np.testing.assert_array_equal(s.q, traj.q[k])
    np.testing.assert_allclose(s.qd, (q[k + 2] - q[k]) / (2 * SERVO_DT_S), rtol=1e-12)
    end = state_at(traj, traj.end_t)
    assert np.array_equal(end.q, GOAL)
    assert np.abs(end.qd).max() < 1e-4 and np.abs(end.qdd).max() < 1e-1
    assert not plan.end_state.moving and plan.end_state.t_s == traj.end_t
    with pytest.raises(ValueError, match="outside"):
        state_at(traj, traj.end_t + 1.0)


def test_state_between_samples_is_interpolated():
    plan = plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), GOAL)
    traj = plan.trajectory
    s = state_at(traj, (traj.t_s[10] + traj.t_s[11]) / 2)
    np.testing.assert_allclose(s.q, (traj.q[10] + traj.q[11]) / 2)


@pytest.mark.parametrize("fraction", [0.1, 0.3, 0.5, 0.8])
def test_replanning_from_mid_segment_is_continuous_and_reaches_the_new_goal(fraction):
    first = plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), GOAL)
    traj = first.trajectory
    k = int(fraction * len(traj))
    state = state_at(traj, traj.t_s[k], start=first.start)
    new_goal = _at(0.3, 0.6, 0.4, 0.35, 0.7, 0.3)
    again = plan_joint(PUMA, state, new_goal)
    assert np.array_equal(again.trajectory.q[-1], new_goal)
    assert again.trajectory.t_s[0] == pytest.approx(traj.t_s[k] + SERVO_DT_S)
    # Executed samples up to k, then the new remainder: velocity and acceleration stay bounded
    # across the junction, i.e. position and velocity are continuous there.
    ran = np.vstack([first.start.q, traj.q[: k + 1], again.trajectory.q])
    assert _within_limits(ran, slack=2e-3)


def test_replanning_to_the_same_goal_reproduces_the_running_motion_closely():
    first = plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), GOAL)
    traj = first.trajectory
    k = len(traj) // 2
    again = plan_joint(PUMA, state_at(traj, traj.t_s[k], start=first.start), GOAL)
    ran = np.vstack([traj.q[: k + 1], again.trajectory.q])
    assert _within_limits(ran, slack=2e-3)
    assert np.array_equal(ran[-1], GOAL)


VIA = _at(0.45, 0.55, 0.45, 0.5, 0.6, 0.5)


def _two_segments(t0=0.0):
    a = plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD, t0), VIA)
    b = plan_joint(PUMA, a.end_state, GOAL)
    return a, b


def test_transition_zero_is_an_exact_stop():
    a, b = _two_segments()
    a2, b2 = blend(a, b, 0.0, model=PUMA)
    assert a2 is a and b2 is b
    assert np.array_equal(a.trajectory.q[-1], VIA)
    assert not a.end_state.moving and not b.start.moving


def test_blend_is_continuous_keeps_the_limits_and_does_not_stop_at_the_via():
    a, b = _two_segments()
    a2, b2 = blend(a, b, 0.2, model=PUMA)
    joined = np.vstack([a.start.q, a2.trajectory.q, b2.trajectory.q])
    times = np.concatenate([a2.trajectory.t_s, b2.trajectory.t_s])
    assert np.allclose(np.diff(times), SERVO_DT_S)
    assert _within_limits(joined, slack=2e-3)
    assert np.array_equal(b2.trajectory.q[-1], GOAL)
    assert b2.start is a2.end_state and a2.end_state.t_s == a2.end_t
    speed = np.linalg.norm(np.diff(joined, axis=0), axis=1) / SERVO_DT_S
    k = len(a2.trajectory)
    assert speed[k - 50 : k + 50].min() > 0.2
    # It cuts the corner (the via itself is never reached) and arrives sooner than two stops.
    assert np.linalg.norm(joined - VIA, axis=1).min() > 1e-3
    assert b2.end_t < b.end_t - 0.2 and b2.end_state.t_s == b2.end_t


def test_blend_of_collinear_segments_passes_the_via_at_full_speed():
    mid = (PUMA560_HOME_RAD + GOAL) / 2
    a = plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), mid)
    b = plan_joint(PUMA, a.end_state, GOAL)
    a2, b2 = blend(a, b, 0.1, model=PUMA)
    direct = plan_joint(PUMA, MotionState.at_rest(PUMA560_HOME_RAD), GOAL)
    assert b2.end_t == pytest.approx(direct.end_t, abs=0.05)
    joined = np.vstack([a.start.q, a2.trajectory.q, b2.trajectory.q])
    assert _within_limits(joined, slack=2e-3)


def test_blend_longer_than_the_segments_is_shortened_with_a_warning():
    a = plan_joint(PUMA, MotionState.at_rest(VIA), VIA + 0.01)
    b = plan_joint(PUMA, a.end_state, VIA)
    a2, b2 = blend(a, b, 5.0, model=PUMA)
    assert [w.kind for w in b2.warnings] == ["transition_shortened"]
    assert len(a2.trajectory) + len(b2.trajectory) == len(a.trajectory) + len(b.trajectory)


def test_blend_refuses_segments_that_do_not_join():
    a, _ = _two_segments()
    c = plan_joint(PUMA, MotionState.at_rest(GOAL, a.end_t), VIA)
    with pytest.raises(ValueError, match="planned from where"):
        blend(a, c, 0.2, model=PUMA)


def test_a_segment_of_hours_is_refused_not_sampled():
    """A speed set by mistake must not make the planner allocate hours of servo samples."""
    from rclang.controller import MotionError
    from rclang.controller.planner import MotionLimits, MotionState, dwell, plan_joint
    from rclang.kinematics import puma560
    from rclang.kinematics.puma import PUMA560_HOME_RAD

    model = puma560()
    start = MotionState.at_rest(PUMA560_HOME_RAD)
    crawl = MotionLimits().with_speed(scale=1e-9)
    with pytest.raises(MotionError, match="longer than the 3600 s"):
        plan_joint(model, start, PUMA560_HOME_RAD + 0.5, limits=crawl)
    with pytest.raises(MotionError, match="the dwell would last"):
        dwell(model, start, 1e7)


def test_a_dwell_of_hours_hints_shorter_waits_not_a_higher_speed():
    from rclang.controller import MotionError
    from rclang.controller.planner import MotionState, dwell
    from rclang.kinematics import puma560
    from rclang.kinematics.puma import PUMA560_HOME_RAD

    with pytest.raises(MotionError) as e:
        dwell(puma560(), MotionState.at_rest(PUMA560_HOME_RAD), 7200.0)
    assert "speed" not in e.value.details["hint"] and "3600 s" in e.value.details["hint"]
