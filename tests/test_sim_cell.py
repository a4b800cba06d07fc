"""The simulated cell behind the Controller protocol: execution, guards, contact, seating, noise."""

import numpy as np
import pytest
from sim_support import (
    TRUE,
    above_mark,
    go_to,
    joint_line,
    move_time_s,
    nominal_ik,
    true_ik,
)

from rclang.controller import (
    Collision,
    Controller,
    GuardCondition,
    JointLimit,
    Trajectory,
    capabilities,
)
from rclang.kinematics import fk
from rclang.kinematics.puma import PUMA560_HOME_RAD
from rclang.kinematics.transforms import rotx, trans
from rclang.sim import SimulatedCell, mark_world
from rclang.sim.plate import mark_apex_world, plate_contact

#: Twenty marks away from the wrist singularity that a vertical peg meets over rows 1 and 2 and
#: from joint 3's limit, which row 0 approaches.
VALIDATION_MARKS = [(i, j) for i in (3, 4, 5, 6) for j in (0, 1, 2, 4, 6)]
FORCE_DOWN = GuardCondition("force_z", "<", -5.0)


def _hover(cell, ik, pose):
    q = ik(pose)
    go_to(cell, q)
    return q


def _descend(cell, ik, q_from, pose_below, guard=(FORCE_DOWN,)):
    q_to = ik(pose_below)
    traj = joint_line(q_from, q_to, cell.now(), move_time_s(q_from, q_to, np.radians(5)), "descend")
    return cell.execute(traj, guard) if guard else cell.execute(traj)


def test_the_cell_is_a_controller_with_guards_and_an_instrument():
    cell = SimulatedCell()
    assert isinstance(cell, Controller)
    assert capabilities(cell) == {"guard", "instrument"}
    assert cell.now() == 0.0
    np.testing.assert_array_equal(cell.joints(), PUMA560_HOME_RAD)


def test_a_controller_that_forwards_its_members_keeps_the_cell_s_capabilities():
    # a host's wrapper (a logger, a watchdog) forwards what it does not define; Python 3.12's
    # isinstance against a protocol sees only what a class defines itself
    class Forwarding:
        def __init__(self, inner):
            self._inner = inner

        def __getattr__(self, name):
            return getattr(self._inner, name)

        def execute(self, trajectory, guard=(), *, until_t=None):
            return self._inner.execute(trajectory, guard, until_t=until_t)

    assert capabilities(Forwarding(SimulatedCell())) == {"guard", "instrument"}


def test_nominal_moves_to_the_validation_points_miss_by_millimetres():
    cell = SimulatedCell(instrument_noise_mm=0.0)
    errors = []
    for i, j in VALIDATION_MARKS:
        target = above_mark(i, j, 10.0)
        q_clear = nominal_ik(above_mark(i, j, 100.0))
        go_to(cell, q_clear)
        ex = go_to(cell, nominal_ik(target))
        assert ex.complete and not ex.contact
        errors.append(np.linalg.norm(cell.measure_tip() - target[:3, 3]))
    errors = np.array(errors)
    assert 1.0 < errors.max() < 8.0  # the paper saw up to 6 mm
    assert np.sqrt(np.mean(errors**2)) > 0.5


def test_ik_on_the_true_model_hits_the_validation_points_exactly():
    cell = SimulatedCell(instrument_noise_mm=0.0)
    for i, j in VALIDATION_MARKS[::5]:
        target = above_mark(i, j, 10.0)
        q_clear = true_ik(above_mark(i, j, 100.0))
        go_to(cell, q_clear)
        go_to(cell, true_ik(target))
        assert np.linalg.norm(cell.measure_tip() - target[:3, 3]) < 1e-6


def _seat_from_miss(cell, mark, miss_xy_mm, tilt_rad=0.0):
    apex = mark_world(*mark)
    offset = trans(miss_xy_mm[0], miss_xy_mm[1], 0.0)
    hover = offset @ above_mark(*mark, 20.0) @ rotx(tilt_rad)
    below = offset @ above_mark(*mark, -20.0) @ rotx(tilt_rad)
    q = _hover(cell, true_ik, hover)
    ex = _descend(cell, true_ik, q, below)
    return ex, apex[:3, 3]


def test_seating_from_a_6_mm_miss_converges_to_the_apex():
    cell = SimulatedCell(noise_mm=0.0, instrument_noise_mm=0.0)
    ex, apex = _seat_from_miss(cell, (5, 2), (6.0 / np.sqrt(2), -6.0 / np.sqrt(2)))
    assert ex.triggered == FORCE_DOWN and ex.contact and ex.seated is True
    assert 0.0 < ex.seat_duration_s <= 50 * 0.02
    assert cell.now() == pytest.approx(ex.t_s[-1])
    np.testing.assert_allclose(cell.measure_tip(), apex, atol=1e-5)
    # the tip slid there: successive seating samples move it by at most a millimetre
    tips = fk(TRUE, ex.q[-20:])[:, :3, 3]
    assert np.max(np.linalg.norm(np.diff(tips, axis=0), axis=1)) <= 1.0 + 1e-6
    # orientation held while seating
    np.testing.assert_allclose(fk(TRUE, ex.q[-1])[:3, :3], fk(TRUE, ex.q[-21])[:3, :3], atol=1e-6)


def test_seated_tips_scatter_about_the_apex_with_the_measurement_noise():
    cell = SimulatedCell(seed=4, instrument_noise_mm=0.0)
    apex = mark_apex_world(4, 4)
    q_hover = true_ik(above_mark(4, 4, 5.0))
    q_below = true_ik(above_mark(4, 4, -14.0))
    go_to(cell, q_hover)
    offsets = []
    for _ in range(40):
        ex = cell.execute(
            joint_line(cell.joints(), q_below, cell.now(), 0.5, "descend"), [FORCE_DOWN]
        )
        assert ex.seated
        offsets.append(cell.measure_tip() - apex)
        go_to(cell, q_hover, "depart")
    offsets = np.array(offsets)
    assert np.abs(offsets.mean(axis=0)).max() < 0.06
    np.testing.assert_allclose(offsets.std(axis=0), 0.1, rtol=0.35)


def test_seat_offsets_are_reproducible_from_the_seed():
    def offset(seed):
        cell = SimulatedCell(seed=seed, instrument_noise_mm=0.0)
        _seat_from_miss(cell, (4, 4), (1.0, 0.0))
        return cell.measure_tip()

    assert np.array_equal(offset(1), offset(1))
    assert not np.array_equal(offset(1), offset(2))


def test_a_peg_tilted_beyond_the_cone_does_not_seat():
    cell = SimulatedCell(instrument_noise_mm=0.0)
    ex, apex = _seat_from_miss(cell, (5, 3), (0.0, 4.0), tilt_rad=np.radians(50.0))
    assert ex.triggered is not None and ex.contact
    assert ex.seated is False and "tilted" in ex.note
    assert np.linalg.norm(cell.measure_tip() - apex) > 3.0


def test_a_force_stop_on_the_surface_is_not_a_seating():
    cell = SimulatedCell()
    between = trans(37.5, 37.5, 0.0)
    q = _hover(cell, true_ik, between @ above_mark(4, 2, 10.0))
    ex = _descend(cell, true_ik, q, between @ above_mark(4, 2, -5.0))
    assert ex.triggered == FORCE_DOWN and ex.seated is False and "outside a mark" in ex.note
    assert ex.wrench[-1, 2] < -5.0  # pressing the peg down reads negative z in tool axes


def test_an_unguarded_move_into_the_plate_is_a_protective_stop_at_first_contact():
    cell = SimulatedCell()
    between = trans(37.5, 37.5, 0.0)
    q = _hover(cell, true_ik, between @ above_mark(4, 2, 10.0))
    with pytest.raises(Collision) as caught:
        _descend(cell, true_ik, q, between @ above_mark(4, 2, -5.0), guard=None)
    err = caught.value
    ex = err.details["execution"]
    assert err.kind == "Collision" and not ex.complete and ex.contact
    np.testing.assert_array_equal(cell.joints(), ex.q[-1])
    np.testing.assert_array_equal(err.q, ex.q[-1])
    assert cell.now() == err.t_s == ex.t_s[-1]
    depths = plate_contact(fk(TRUE, ex.q[-2:])[:, :3, 3]).depth_mm
    assert depths[0] <= 0.0 < depths[1]
    # the arm may back out of the contact without another stop
    assert go_to(cell, q, "depart").complete


def test_guarded_stops_by_travel_and_by_time_report_their_condition():
    cell = SimulatedCell()
    q_hover = _hover(cell, nominal_ik, above_mark(3, 3, 40.0))
    q_low = nominal_ik(above_mark(3, 3, 20.0))
    start = fk(TRUE, cell.joints())[:3, 3]
    travel = GuardCondition("travel_mm", ">", 10.0)
    ex = cell.execute(joint_line(q_hover, q_low, cell.now(), 2.0), [FORCE_DOWN, travel])
    assert ex.triggered == travel and not ex.complete and not ex.contact and ex.seated is None
    moved = np.linalg.norm(fk(TRUE, ex.q[:, :])[:, :3, 3] - start, axis=1)
    assert moved[-1] > 10.0 and moved[-2] <= 10.0

    t0 = cell.now()
    timer = GuardCondition("time_s", ">", 0.1)
    ex = cell.execute(joint_line(cell.joints(), q_hover, t0, 2.0), [timer])
    assert ex.triggered == timer
    assert ex.t_s[-1] - t0 > 0.1 and ex.t_s[-2] - t0 <= 0.1


def test_a_guarded_motion_that_meets_none_of_its_conditions_completes():
    cell = SimulatedCell()
    ex = go_to(cell, cell.joints() + 0.05, guard=[FORCE_DOWN])
    assert ex.complete and ex.triggered is None and ex.seated is None


def _two_cells_and_a_motion():
    cells = SimulatedCell(seed=3), SimulatedCell(seed=3)
    q_goal = nominal_ik(above_mark(5, 5, 15.0))
    traj = joint_line(cells[0].joints(), q_goal, 0.0, move_time_s(cells[0].joints(), q_goal))
    return cells, traj


def test_running_in_parts_ends_where_running_whole_does():
    (whole, parts), traj = _two_cells_and_a_motion()
    whole.execute(traj)
    t_mid = traj.t_s[len(traj) // 3] + 0.001
    first = parts.execute(traj, until_t=t_mid)
    assert not first.complete and parts.now() == t_mid and first.t_s[-1] <= t_mid
    rest = parts.execute(traj.after(t_mid))
    assert rest.complete
    np.testing.assert_array_equal(parts.joints(), whole.joints())
    assert parts.now() == whole.now()
    np.testing.assert_array_equal(parts.sample_log().q, whole.sample_log().q)


def test_a_guarded_motion_in_parts_counts_travel_from_its_start():
    (whole, parts), traj = _two_cells_and_a_motion()
    guard = [GuardCondition("travel_mm", ">", 200.0)]
    a = whole.execute(traj, guard)
    assert a.triggered == guard[0]
    t_mid = a.t_s[len(a.t_s) // 2]
    parts.execute(traj, guard, until_t=t_mid)
    b = parts.execute(traj.after(t_mid), guard)
    assert a.triggered == b.triggered == guard[0]
    np.testing.assert_array_equal(a.q[-1], b.q[-1])


def test_until_t_before_the_first_sample_only_lets_time_pass():
    cell = SimulatedCell()
    traj = joint_line(cell.joints(), cell.joints() + 0.01, 1.0, 0.1)
    ex = cell.execute(traj, until_t=0.5)
    assert len(ex.t_s) == 0 and not ex.complete and cell.now() == 0.5


def test_a_trajectory_beyond_a_joint_limit_is_refused_before_moving():
    cell = SimulatedCell()
    q_goal = cell.joints().copy()
    q_goal[4] = np.radians(101.0)
    with pytest.raises(JointLimit) as caught:
        go_to(cell, q_goal)
    assert caught.value.joint == 5 and caught.value.margin_rad < 0
    assert cell.now() == 0.0 and len(cell.sample_log().t_s) == 0


def test_jumps_and_trajectories_from_the_past_are_refused():
    cell = SimulatedCell()
    with pytest.raises(ValueError, match="starts away"):
        cell.execute(Trajectory([0.004], [cell.joints() + 0.1]))
    go_to(cell, cell.joints() + 0.01)
    with pytest.raises(ValueError, match="not after the controller's clock"):
        cell.execute(Trajectory([0.004], [cell.joints()]))


def test_the_tracker_reads_the_true_tip_with_its_noise():
    cell = SimulatedCell(instrument_noise_mm=0.01)
    tip = fk(TRUE, cell.joints())[:3, 3]
    readings = np.array([cell.measure_tip() for _ in range(400)])
    np.testing.assert_allclose(readings.mean(axis=0), tip, atol=0.003)
    np.testing.assert_allclose(readings.std(axis=0), 0.01, rtol=0.2)


def test_the_sample_log_is_bounded():
    cell = SimulatedCell(log_capacity=400)
    first = go_to(cell, cell.joints() + 0.5)
    assert cell.sample_log().dropped == 0
    for sign in (-1, 1, -1):
        go_to(cell, cell.joints() + sign * 0.5)
    log = cell.sample_log()
    assert log.dropped == len(first.t_s) and len(log.t_s) == 3 * len(first.t_s) >= 400
    assert np.all(np.diff(log.t_s) > 0)
    assert log.t_s[-1] == cell.now()
