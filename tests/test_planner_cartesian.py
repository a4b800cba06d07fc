"""Cartesian straight lines, joint motions to poses, moving goals and precise plans, all checked
whole before anything moves."""

import math
import re
import tracemalloc
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rclang.controller import (
    SERVO_DT_S,
    ConfigUnavailable,
    JointLimit,
    MotionError,
    NotConverged,
    Singular,
    Unreachable,
)
from rclang.controller.planner import (
    DEFAULT_LIMITS,
    REFUSE_WRIST_SIN,
    WARN_WRIST_SIN,
    MotionState,
    Precision,
    approach,
    blend,
    depart,
    plan_line,
    plan_to_pose,
    singularity_check,
    state_at,
)
from rclang.kinematics import Config, fk, puma560, singularity_margins
from rclang.kinematics.puma import PUMA560_HOME_RAD
from rclang.kinematics.transforms import rotz, slerp_rotation, so3_log, trans

PUMA = puma560()
#: A comfortable start: far from every singularity and limit, in front of the robot.
Q0 = PUMA560_HOME_RAD + np.radians([-20.0, 15.0, -20.0, 10.0, 15.0, 10.0])
T0 = fk(PUMA, Q0)
START = MotionState.at_rest(Q0, 1.0)
GOAL = trans(0.0, 250.0, -200.0) @ T0 @ rotz(0.5)
V, A = DEFAULT_LIMITS.joint_speed_rad_s, DEFAULT_LIMITS.joint_accel_rad_s2


def _calibrated(seed=7):
    rng = np.random.default_rng(seed)
    sigma = np.where(PUMA.parameter_is_angle(), math.radians(0.1), 0.5)
    return PUMA.perturb(rng.normal(0.0, sigma))


def _off_line_mm(F, p0, p1):
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    d = F[:, :3, 3] - p0
    return np.linalg.norm(d - (d @ u)[:, None] * u, axis=1)


def _joint_series(plan):
    return np.vstack([plan.start.q, plan.trajectory.q])


def _within_joint_limits(q, slack=1e-6):
    v = np.abs(np.diff(q, axis=0)) / SERVO_DT_S / V
    a = np.abs(np.diff(q, 2, axis=0)) / SERVO_DT_S**2 / A
    return v.max(initial=0) <= 1 + slack and a.max(initial=0) <= 1 + slack


def _angle(Ra, Rb):
    """Rotation angle between rotations, accurate for tiny angles (unlike an arccos)."""
    Ra, Rb = np.asarray(Ra)[..., :3, :3], np.asarray(Rb)[..., :3, :3]
    return np.linalg.norm(so3_log(np.swapaxes(Ra, -1, -2) @ Rb), axis=-1)


def test_nominal_line_is_straight_follows_slerp_and_ends_at_the_goal():
    plan = plan_line(PUMA, START, GOAL)
    F = fk(PUMA, plan.trajectory.q)
    assert _off_line_mm(F, T0[:3, 3], GOAL[:3, 3]).max() < 1e-6
    np.testing.assert_allclose(F[-1], GOAL, atol=1e-9)
    # The orientation at each sample is the slerp at that sample's fraction along the line.
    s = (F[:, :3, 3] - T0[:3, 3]) @ (GOAL[:3, 3] - T0[:3, 3]) / np.sum((GOAL - T0)[:3, 3] ** 2)
    assert np.all(np.diff(s) >= -1e-12) and s[-1] == pytest.approx(1.0)
    assert _angle(F, slerp_rotation(T0, GOAL, s)).max() < 1e-9
    assert plan.kind == "cartesian" and plan.ik == "nominal"
    assert plan.config == Config.of(PUMA, Q0) and not plan.config_changed
    np.testing.assert_allclose(plan.end_pose, GOAL, atol=1e-9)
    assert plan.warnings == () and not plan.end_state.moving
    assert _within_joint_limits(_joint_series(plan))


@pytest.mark.parametrize(
    ("linear", "angular", "governs"),
    [(50.0, math.radians(90.0), "linear"), (1000.0, math.radians(10.0), "angular")],
)
def test_the_slower_of_linear_and_angular_speed_governs(linear, angular, governs):
    limits = DEFAULT_LIMITS.with_speed(linear_mm_s=linear, angular_rad_s=angular)
    plan = plan_line(PUMA, START, GOAL, limits=limits)
    F = fk(PUMA, np.vstack([Q0, plan.trajectory.q]))
    v = np.linalg.norm(np.diff(F[:, :3, 3], axis=0), axis=1) / SERVO_DT_S
    w = _angle(F[:-1], F[1:]) / SERVO_DT_S
    assert v.max() <= linear * (1 + 1e-6) and w.max() <= angular * (1 + 1e-6)
    peak = v.max() / linear if governs == "linear" else w.max() / angular
    assert peak == pytest.approx(1.0, abs=0.01)


def test_fast_line_is_slowed_so_no_joint_exceeds_its_limits():
    limits = replace(
        DEFAULT_LIMITS.with_speed(linear_mm_s=3000.0, angular_rad_s=10.0),
        linear_accel_mm_s2=20000.0,
        angular_accel_rad_s2=100.0,
    )
    plan = plan_line(PUMA, START, GOAL, limits=limits)
    assert [w.kind for w in plan.warnings] == ["slowed"] and plan.warnings[0].value > 1
    assert _within_joint_limits(_joint_series(plan), slack=2e-3)
    assert _off_line_mm(fk(PUMA, plan.trajectory.q), T0[:3, 3], GOAL[:3, 3]).max() < 1e-6


def test_joint_six_turns_continuously_through_half_a_turn():
    q = Q0.copy()
    q[5] = math.radians(150.0)
    plan = plan_line(PUMA, MotionState.at_rest(q), fk(PUMA, q) @ rotz(math.radians(60.0)))
    assert plan.end_q[5] == pytest.approx(math.radians(210.0), abs=1e-9)
    assert np.abs(np.diff(_joint_series(plan)[:, 5])).max() < 0.01


@pytest.mark.parametrize(
    ("q_from_deg", "q_to_deg", "reason"),
    [
        # Both ends reachable in one configuration; the line between them is not.
        ([98, -11, 4, 62, 28, 71], [210, -34, 7, -66, 50, 197], "too_close"),
        ([141, -99, 127, 101, -19, 269], [236, -83, 114, 131, -41, 335], "too_far"),
    ],
)
def test_unreachable_point_in_the_middle_of_a_line_is_refused_with_its_fraction(
    q_from_deg, q_to_deg, reason
):
    q_from, q_to = np.radians(q_from_deg), np.radians(q_to_deg)
    assert Config.of(PUMA, q_from) == Config.of(PUMA, q_to)
    goal = fk(PUMA, q_to)
    with pytest.raises(Unreachable) as err:
        plan_line(PUMA, MotionState.at_rest(q_from, 3.0), goal)
    e = err.value
    assert e.reason == reason and e.kind == "Unreachable"
    assert 0.2 < e.fraction < 0.8 and e.index >= 0
    assert e.t_s == pytest.approx(3.0 + (e.index + 1) * SERVO_DT_S)
    np.testing.assert_allclose(e.goal, goal)
    assert e.pose.shape == (4, 4) and f"{100 * e.fraction:.0f}%" in str(e)


def test_joint_limit_on_the_way_is_refused_with_the_joint_and_its_margin():
    q = Q0.copy()
    q[5] = PUMA.joint_limits[5, 1] - math.radians(66.0)
    goal = fk(PUMA, q) @ rotz(math.radians(100.0))
    with pytest.raises(JointLimit) as err:
        plan_line(PUMA, MotionState.at_rest(q), goal)
    e = err.value
    assert e.joint == 6 and e.side == "upper"
    assert e.margin_rad == pytest.approx(math.radians(-34.0), abs=1e-6)
    assert e.fraction == pytest.approx(0.66, abs=0.02)


def test_line_through_the_wrist_singularity_is_refused():
    q_end = Q0.copy()
    q_end[4] = -Q0[4]  # the tool's z sweeps through the forearm's axis half-way
    with pytest.raises(Singular) as err:
        plan_line(PUMA, START, fk(PUMA, q_end))
    e = err.value
    assert e.which == "wrist" and e.margin < REFUSE_WRIST_SIN and e.threshold == REFUSE_WRIST_SIN
    assert 0.3 < e.fraction < 0.7


def test_line_near_the_wrist_singularity_is_planned_with_a_warning():
    q_end = Q0.copy()
    q_end[4] = math.copysign(math.radians(4.0), Q0[4])
    plan = plan_line(PUMA, START, fk(PUMA, q_end))
    (w,) = [w for w in plan.warnings if w.kind == "near_singular"]
    assert w.which == "wrist" and w.value == pytest.approx(math.sin(math.radians(4.0)), abs=1e-6)
    assert w.threshold == WARN_WRIST_SIN and w.fraction == pytest.approx(1.0)
    assert w.index == len(plan.trajectory) - 1 and w.t_s == plan.end_t
    assert "wrist" in w.message and "the goal" in w.message


@pytest.mark.parametrize(("offset_deg", "refused"), [(0.5, True), (3.0, False)])
def test_stretched_elbow_is_refused_within_one_degree_and_warned_within_five(offset_deg, refused):
    stretched = math.pi / 2 + math.atan2(20.32, 433.07)  # MATH.md section 8: +92.7 deg
    q_end, q_start = Q0.copy(), Q0.copy()
    q_end[2] = stretched - math.radians(offset_deg)
    q_start[2] = stretched - math.radians(20.0)
    start, goal = MotionState.at_rest(q_start), fk(PUMA, q_end)
    if refused:
        with pytest.raises(Singular) as err:
            plan_line(PUMA, start, goal)
        assert err.value.which == "elbow" and err.value.fraction > 0.9
    else:
        plan = plan_line(PUMA, start, goal)
        assert [w.which for w in plan.warnings if w.kind == "near_singular"] == ["elbow"]


def test_singularity_check_names_the_shoulder_and_the_sample():
    margins_q = np.vstack([Q0, Q0, Q0])
    assert singularity_check(PUMA, margins_q) == ()
    # Fold the arm until the wrist centre nears joint 1's axis: find q2 where rho vanishes.
    q2 = np.linspace(-math.pi, math.pi, 20001)
    q = np.repeat(Q0[None], len(q2), axis=0)
    q[:, 1] = q2
    rho = singularity_margins(PUMA, q).shoulder_mm
    k = int(np.argmin(rho))
    path = q[k - 400 : k + 1 : 100]
    with pytest.raises(Singular) as err:
        singularity_check(PUMA, path, fraction=np.linspace(0, 1, len(path)))
    assert err.value.which == "shoulder" and err.value.index == len(path) - 1


def test_a_line_that_asks_another_configuration_is_refused():
    present = Config.of(PUMA, Q0)
    other = Config(
        "lefty" if present.shoulder == "righty" else "righty", present.elbow, present.wrist
    )
    with pytest.raises(ConfigUnavailable) as err:
        plan_line(PUMA, START, GOAL, config=other)
    assert err.value.present == str(Config.of(PUMA, Q0)) and err.value.fraction == 0.0
    assert plan_line(PUMA, START, GOAL, config=str(Config.of(PUMA, Q0))).config == Config.of(
        PUMA, Q0
    )


def test_moving_goal_is_tracked_and_the_segment_ends_on_it_moving_with_it():
    belt_mm_s = 80.0

    def on_belt(t_s):
        return trans(0.0, belt_mm_s * np.asarray(t_s), 0.0) @ GOAL

    plan = plan_line(PUMA, START, on_belt)
    traj = plan.trajectory
    F = fk(PUMA, traj.q)
    np.testing.assert_allclose(F[-1], on_belt(traj.end_t), atol=1e-9)
    # Every sample lies between the start and where the goal is at that sample's time.
    G = on_belt(traj.t_s)
    s = np.linalg.norm(F[:, :3, 3] - T0[:3, 3], axis=1) / np.linalg.norm(
        G[:, :3, 3] - T0[:3, 3], axis=1
    )
    assert np.abs(_off_line_mm_each(F, T0[:3, 3], G[:, :3, 3])).max() < 1e-6
    assert s[-1] == pytest.approx(1.0)
    assert plan.end_state.moving
    tip_v = (fk(PUMA, traj.q[-1]) - fk(PUMA, traj.q[-2]))[:3, 3] / SERVO_DT_S
    np.testing.assert_allclose(tip_v, [0.0, belt_mm_s, 0.0], atol=0.5)


@pytest.mark.parametrize("belt_mm_s", [230.0, 1000.0, -1000.0, 1e6])
def test_line_toward_a_goal_as_fast_as_the_line_is_refused_before_sampling(belt_mm_s):
    calls = []

    def on_belt(t_s):
        calls.append(np.shape(t_s))
        return trans(0.0, belt_mm_s * np.asarray(t_s), 0.0) @ GOAL

    tracemalloc.start()
    try:
        with pytest.raises(Unreachable) as err:
            plan_line(PUMA, START, on_belt)
        peak_bytes = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    e = err.value
    assert e.reason == "too_fast" and e.line_speed_mm_s == DEFAULT_LIMITS.linear_speed_mm_s
    assert e.goal_speed_mm_s == pytest.approx(abs(belt_mm_s))
    assert e.message == (
        f"the goal moves at {abs(belt_mm_s):.0f} mm/s, faster than the line's 250 mm/s can catch"
    )
    # Only single goal poses were asked, never a batch of samples.
    assert set(calls) == {(1,)} and len(calls) < 5
    assert peak_bytes < 1_000_000


def test_line_toward_a_goal_turning_faster_than_the_line_is_refused():
    with pytest.raises(Unreachable) as err:
        plan_line(PUMA, START, lambda t: GOAL @ rotz(2.0 * np.asarray(t)))
    e = err.value
    assert e.reason == "too_fast" and e.goal_speed_rad_s == pytest.approx(2.0)
    assert "turns at 115 deg/s, faster than the line's 90 deg/s" in e.message


def test_line_toward_a_goal_near_the_line_speed_settles_where_it_catches_it():
    belt_mm_s, line_mm_s, gap_mm = 42.0, 50.0, 20.0

    def on_belt(t_s):
        return trans(0.0, gap_mm + belt_mm_s * (np.asarray(t_s) - START.t_s), 0.0) @ T0

    limits = DEFAULT_LIMITS.with_speed(linear_mm_s=line_mm_s)
    plan = plan_line(PUMA, START, on_belt, limits=limits)
    # The line to where the goal is at the end takes length/V + 2V/A: the end time solves
    # d = (gap + belt·d)/V + 2V/A.
    ramps_s = 2.0 * line_mm_s / limits.linear_accel_mm_s2
    caught_s = (gap_mm / line_mm_s + ramps_s) / (1.0 - belt_mm_s / line_mm_s)
    assert plan.duration_s == pytest.approx(caught_s, abs=1.5 * SERVO_DT_S)
    np.testing.assert_allclose(fk(PUMA, plan.trajectory.q[-1]), on_belt(plan.end_t), atol=1e-9)


def test_joint_move_toward_a_goal_faster_than_a_joint_can_follow_is_refused():
    slow = DEFAULT_LIMITS.with_speed(joint_rad_s=math.radians(3.0))
    with pytest.raises(Unreachable) as err:
        plan_to_pose(
            PUMA, START, lambda t: trans(0.0, 80.0 * np.asarray(t), 0.0) @ GOAL, limits=slow
        )
    e = err.value
    assert e.reason == "too_fast" and e.joint_speed_rad_s == pytest.approx(math.radians(3.0))
    assert e.goal_speed_rad_s >= 0.9 * math.radians(3.0)
    assert f"joint {e.joint} at" in e.message and "faster than its 3 deg/s can catch" in e.message


def test_joint_move_toward_a_goal_that_jumps_out_of_reach_mid_chase_is_refused():
    def jumping(t_s):
        away = (np.asarray(t_s) >= START.t_s + 0.5)[:, None, None]
        return np.where(away, trans(0.0, 1500.0, 0.0) @ GOAL, GOAL)

    with pytest.raises(Unreachable) as err:
        plan_to_pose(PUMA, START, jumping)
    assert err.value.reason == "too_fast" and "does not settle" in err.value.message


def _off_line_mm_each(F, p0, p1):
    u = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1, keepdims=True)
    d = F[:, :3, 3] - p0
    return np.linalg.norm(d - np.sum(d * u, axis=1, keepdims=True) * u, axis=1)


def test_moving_goal_function_is_called_with_all_sample_times_at_once():
    calls = []

    def goal(t_s):
        calls.append(np.shape(t_s))
        return trans(0.0, 50.0 * np.asarray(t_s), 0.0) @ GOAL

    plan = plan_line(PUMA, START, goal)
    assert (len(plan.trajectory),) in calls and len(calls) < 20


def test_precise_line_reaches_the_calibrated_pose_to_a_micrometre_thousandth():
    calibrated = _calibrated()
    plan = plan_line(PUMA, START, GOAL, calibrated=calibrated)
    T_start = fk(calibrated, Q0)
    F = fk(calibrated, plan.trajectory.q)
    assert plan.ik == "precise" and plan.residual_mm_max < 1e-6
    assert 1 <= plan.iterations_max <= 5 and plan.dq_from_nominal_max_rad > 1e-5
    np.testing.assert_allclose(F[-1][:3, 3], GOAL[:3, 3], atol=1e-6)
    assert _off_line_mm(F, T_start[:3, 3], GOAL[:3, 3]).max() < 1e-6
    nominal = plan_line(PUMA, START, GOAL)
    assert np.isnan(nominal.residual_mm_max) and nominal.iterations_max == 0


def test_precise_line_that_cannot_converge_is_refused_with_its_residual():
    with pytest.raises(NotConverged) as err:
        plan_line(PUMA, START, GOAL, calibrated=_calibrated(), precision=Precision(max_iter=0))
    assert err.value.residual_mm > 1e-6 and err.value.iterations == 0


def test_joint_move_to_a_pose_ends_on_it_and_reports_a_configuration_change():
    q = Q0.copy()
    q[3] = math.radians(-60.0)  # so that the flipped wrist (q4 + 180 deg) stays within limits
    start, goal = MotionState.at_rest(q), trans(0.0, 100.0, 0.0) @ fk(PUMA, q)
    present = Config.of(PUMA, q)
    flipped = Config(
        present.shoulder, present.elbow, "noflip" if present.wrist == "flip" else "flip"
    )
    plan = plan_to_pose(PUMA, start, goal, config=flipped)
    np.testing.assert_allclose(fk(PUMA, plan.trajectory.q[-1]), goal, atol=1e-9)
    assert plan.kind == "joint" and plan.ik == "nominal"
    assert plan.config == flipped and plan.config_changed
    same = plan_to_pose(PUMA, start, goal)
    assert same.config == present and not same.config_changed


def test_joint_move_to_an_unreachable_pose_is_refused_at_the_goal():
    with pytest.raises(Unreachable) as err:
        plan_to_pose(PUMA, START, trans(2000.0, 0.0, 0.0) @ GOAL)
    assert err.value.reason == "too_far" and err.value.fraction == 1.0


def test_precise_joint_move_to_a_moving_goal_follows_it():
    calibrated = _calibrated()

    def goal(t_s):
        return trans(0.0, 60.0 * np.asarray(t_s), 0.0) @ GOAL

    plan = plan_to_pose(PUMA, START, goal, calibrated=calibrated)
    end = fk(calibrated, plan.trajectory.q[-1])
    np.testing.assert_allclose(end[:3, 3], goal(plan.end_t)[:3, 3], atol=1e-6)
    assert plan.residual_mm_max < 1e-6


def test_replanned_line_starts_continuous_from_mid_segment_and_reaches_the_new_goal():
    first = plan_line(PUMA, START, GOAL)
    traj = first.trajectory
    k = int(0.4 * len(traj))
    state = state_at(traj, traj.t_s[k], start=first.start)
    new_goal = trans(80.0, -40.0, 30.0) @ GOAL
    again = plan_line(PUMA, state, new_goal)
    np.testing.assert_allclose(fk(PUMA, again.trajectory.q[-1]), new_goal, atol=1e-9)
    ran = np.vstack([Q0, traj.q[: k + 1], again.trajectory.q])
    assert _within_joint_limits(ran, slack=5e-3)
    # After the bridge that takes over the arm's motion, the remainder is straight again.
    F = fk(PUMA, again.trajectory.q)
    w = round(again.ramp_in_s / SERVO_DT_S)
    assert _off_line_mm(F[w:], fk(PUMA, state.q)[:3, 3], new_goal[:3, 3]).max() < 1e-6


def test_blended_lines_are_continuous_through_the_via():
    via = trans(0.0, 150.0, 0.0) @ T0
    a = plan_line(PUMA, START, via)
    b = plan_line(PUMA, a.end_state, GOAL)
    a2, b2 = blend(a, b, 0.2, model=PUMA)
    joined = np.vstack([Q0, a2.trajectory.q, b2.trajectory.q])
    assert _within_joint_limits(joined, slack=5e-3)
    assert b2.end_t < b.end_t
    np.testing.assert_allclose(fk(PUMA, b2.trajectory.q[-1]), GOAL, atol=1e-9)


def _tool_speed_mm_s(q):
    p = fk(PUMA, q)[:, :3, 3]
    return np.linalg.norm(np.diff(p, axis=0), axis=1) / SERVO_DT_S


def _blended_lines(vias, transition_s, speed_mm_s):
    limits = DEFAULT_LIMITS.with_speed(linear_mm_s=speed_mm_s)
    plans = [plan_line(PUMA, START, vias[0], limits=limits)]
    for via in vias[1:]:
        plans.append(plan_line(PUMA, plans[-1].end_state, via, limits=limits))
        plans[-2], plans[-1] = blend(plans[-2], plans[-1], transition_s, model=PUMA)
    return np.vstack([Q0] + [p.trajectory.q for p in plans])


def test_blended_collinear_lines_keep_the_line_speed_through_the_vias():
    # Three 100 mm pieces of one straight line at 100 mm/s: blending may not surge at the joins.
    vias = [trans(0.0, 100.0 * k, 0.0) @ T0 for k in (1, 2, 3)]
    q = _blended_lines(vias, 0.1, 100.0)
    speed = _tool_speed_mm_s(q)
    assert speed.max() < 100.0 * 1.01
    cruise = speed[int(1.0 / SERVO_DT_S) : -int(1.0 / SERVO_DT_S)]
    assert cruise.min() > 100.0 * 0.95


def test_a_blended_corner_is_no_faster_than_its_lines():
    vias = [trans(0.0, 150.0, 0.0) @ T0, trans(0.0, 150.0, -150.0) @ T0]
    q = _blended_lines(vias, 0.15, 200.0)
    assert _tool_speed_mm_s(q).max() < 200.0 * 1.01


def test_depart_backs_off_along_the_tool_z():
    plan = depart(PUMA, START, 50.0)
    F = fk(PUMA, plan.trajectory.q)
    np.testing.assert_allclose(F[-1], T0 @ trans(0.0, 0.0, -50.0), atol=1e-9)
    assert _off_line_mm(F, T0[:3, 3], F[-1][:3, 3]).max() < 1e-6
    assert _angle(F, T0).max() < 1e-9


def test_approach_offsets_a_fixed_or_moving_goal_back_along_its_tool_z():
    np.testing.assert_allclose(approach(GOAL, 30.0), GOAL @ trans(0.0, 0.0, -30.0))
    moving = approach(lambda t: trans(0.0, 10.0 * np.asarray(t), 0.0) @ GOAL, 30.0)
    np.testing.assert_allclose(
        moving(np.array([2.0]))[0], trans(0.0, 20.0, 0.0) @ GOAL @ trans(0.0, 0.0, -30.0)
    )


def test_a_goal_that_is_not_a_pose_or_a_function_of_poses_is_a_value_error_saying_why():
    with pytest.raises(ValueError, match="goal contains NaN or infinity"):
        plan_line(PUMA, START, np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match=re.escape("must give (1, 4, 4) poses, got (3, 3)")):
        plan_line(PUMA, START, lambda t: np.eye(3))


displacements = st.tuples(
    st.floats(-400, 400), st.floats(-400, 400), st.floats(-400, 400), st.floats(-1.5, 1.5)
)


@settings(max_examples=25, derandomize=True, deadline=None)
@given(displacements)
def test_any_line_is_either_straight_and_within_limits_or_refused_with_a_motion_error(d):
    goal = trans(d[0], d[1], d[2]) @ T0 @ rotz(d[3])
    try:
        plan = plan_line(PUMA, START, goal)
    except MotionError as e:
        assert e.kind in ("Unreachable", "JointLimit", "Singular", "ConfigUnavailable")
        assert 0.0 <= e.fraction <= 1.0
        return
    F = fk(PUMA, plan.trajectory.q)
    if np.linalg.norm(goal[:3, 3] - T0[:3, 3]) > 1e-3:
        assert _off_line_mm(F, T0[:3, 3], goal[:3, 3]).max() < 1e-6
    assert np.all(so3_log(F[-1][:3, :3].T @ goal[:3, :3]) < 1e-9)
    assert _within_joint_limits(_joint_series(plan), slack=2e-3)


@pytest.mark.parametrize("distance_mm", [1e300, -1e160])
def test_a_line_to_a_goal_whose_distance_overflows_is_unreachable_at_the_goal(distance_mm):
    with pytest.raises(Unreachable) as e:
        depart(PUMA, START, distance_mm)
    assert (e.value.details["reason"], e.value.details["fraction"]) == ("too_far", 1.0)
    with pytest.raises(Unreachable, match="too far"):
        plan_line(PUMA, START, trans(distance_mm, 0.0, 0.0))
