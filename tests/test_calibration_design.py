"""Pose design: D-optimal selection on the scaled position H, and the checks of each touch."""

import dataclasses

import numpy as np
import pytest

from rclang.calibration.design import DesignError, d_optimal
from rclang.calibration.identify import analyse_identifiability, tip_and_position_jacobian
from rclang.calibration.synthetic import random_joints
from rclang.kinematics import puma560

NOMINAL = puma560()
NAMES = NOMINAL.parameter_names()


def _blocks(q):
    _, J = tip_and_position_jacobian(NOMINAL, np.zeros(37), q)
    J = J / 0.1
    ana = analyse_identifiability(J.reshape(-1, 37), NAMES)
    return J, ana.identifiable, J[:, :, ana.identifiable] / ana.column_norms[ana.identifiable]


def _logdet(A):
    return np.linalg.slogdet(np.einsum("kip,kiq->pq", A, A))[1]


def test_d_optimal_beats_random_subsets_in_determinant_and_condition():
    q = random_joints(NOMINAL, 600, np.random.default_rng(0))
    J, _, A = _blocks(q)
    pick = d_optimal(A, 40)
    assert len(set(pick.tolist())) == 40
    rng = np.random.default_rng(1)
    randoms = [rng.choice(600, 40, replace=False) for _ in range(20)]
    assert _logdet(A[pick]) > max(_logdet(A[r]) for r in randoms)
    cond = analyse_identifiability(J[pick].reshape(-1, 37), NAMES).condition_number
    assert cond < min(
        analyse_identifiability(J[r].reshape(-1, 37), NAMES).condition_number for r in randoms
    )


def test_d_optimal_is_deterministic_and_at_least_as_good_as_its_greedy_start():
    q = random_joints(NOMINAL, 300, np.random.default_rng(2))
    _, _, A = _blocks(q)
    pick = d_optimal(A, 30)
    np.testing.assert_array_equal(pick, d_optimal(A, 30))
    assert _logdet(A[pick]) >= _logdet(A[d_optimal(A, 30, passes=0)])


def test_more_points_than_candidates_is_refused():
    _, _, A = _blocks(random_joints(NOMINAL, 10, np.random.default_rng(3)))
    with pytest.raises(DesignError, match="only 10 candidates are reachable: ask for at most 10"):
        d_optimal(A, 11)


# ----- plate designs ------------------------------------------------------------------------------

from rclang.calibration import CalibrationRefused, identify  # noqa: E402
from rclang.calibration.design import descent_check, plan_design  # noqa: E402
from rclang.calibration.synthetic import (  # noqa: E402
    calibration_trial,
    plate_mark_frames,
    random_errors,
    synthetic_measurements,
)
from rclang.calibration.validate import workspace_joints  # noqa: E402
from rclang.kinematics import fk, ik_nominal, singularity_margins  # noqa: E402
from rclang.kinematics.transforms import rotx, trans  # noqa: E402

FRAMES, IDS = plate_mark_frames()


def test_plate_design_is_reachable_varied_observable_and_holds_out_validation_marks():
    d = plan_design(NOMINAL, FRAMES, IDS, 50)
    assert len(d.q) == 50 and d.rank == 25 and d.condition_number < 100
    lim = NOMINAL.joint_limits
    assert np.all((d.q >= lim[:, 0]) & (d.q <= lim[:, 1]))
    assert np.all(singularity_margins(NOMINAL, d.q).clear_of(0.1, np.radians(5.0), 50.0))
    np.testing.assert_allclose(fk(NOMINAL, d.q), d.seat, atol=1e-6)
    assert np.all(d.tilt_rad <= np.radians(30.0) + 1e-9) and np.any(d.tilt_rad > 0)
    # both shoulders and both wrists; the elbow-below configurations reach the plate only near
    # joint 2's limit and join where the seed's spins leave them the margin a touch needs
    assert {c.split(",")[0] for c in d.config} == {"righty", "lefty"}
    assert {c.split(",")[2] for c in d.config} == {"noflip", "flip"}
    assert len(set(d.config)) >= 4 and np.ptp(d.q[:, 5]) > np.radians(90)
    assert len(d.validation_marks) >= 20
    fit_marks = {tuple(m) for m in d.marks}
    assert fit_marks.isdisjoint({tuple(m) for m in d.validation_marks})
    assert all(c for c in d.validation_configs)
    np.testing.assert_allclose(d.validation_poses[:, 2, 3], 210.0)  # 10 mm above the surface


def test_one_configuration_with_the_peg_normal_is_refused_as_degenerate():
    d = plan_design(NOMINAL, FRAMES, IDS, 15, configs=["righty,above,flip"], max_tilt_rad=0.0)
    true = NOMINAL.perturb(random_errors(NOMINAL, np.random.default_rng(0)))
    with pytest.raises(CalibrationRefused, match="degenerate"):
        identify(NOMINAL, synthetic_measurements(true, d.q, np.random.default_rng(1)))


def test_monte_carlo_over_seeds_meets_the_accuracy_and_prediction_claims():
    W = workspace_joints(NOMINAL)
    trials = []
    for seed in range(10):
        d = plan_design(NOMINAL, FRAMES, IDS, 50, seed=seed)
        true = NOMINAL.perturb(random_errors(NOMINAL, np.random.default_rng(seed)))
        trials.append(calibration_trial(NOMINAL, true, d, W, np.random.default_rng(100 + seed)))
    ratio = [t.heldout_rms_mm / t.heldout_predicted_rms_mm for t in trials]
    ws = np.array([t.workspace_rms_mm for t in trials])
    assert 0.8 <= np.median(ratio) <= 1.25 and max(ratio) <= 2.0
    assert np.median(ws) <= 0.5 and np.mean(ws <= 0.8) >= 0.95
    assert all(t.heldout_rms_mm <= 0.10 and t.heldout_max_mm <= 0.30 for t in trials)
    assert all(t.nominal_heldout_max_mm > 1.0 for t in trials)


# ----- the descent check ------------------------------------------------------------------------

DOWN = rotx(np.pi)
CONFIG = "righty,above,noflip"


def _narrowed(joint: int, lower_deg: float | None = None, upper_deg: float | None = None):
    lim = NOMINAL.joint_limits.copy()
    if lower_deg is not None:
        lim[joint, 0] = np.radians(lower_deg)
    if upper_deg is not None:
        lim[joint, 1] = np.radians(upper_deg)
    return dataclasses.replace(NOMINAL, joint_limits=lim)


def test_the_descent_check_refuses_a_line_that_leaves_the_joint_limits_between_its_ends():
    # a line past the shoulder folds the elbow most at its middle: joint 3 from -0.5 deg at
    # both ends to -20 deg half way
    hover, seat = trans(450, -350, 260) @ DOWN, trans(450, 350, 260) @ DOWN
    assert descent_check(NOMINAL, hover[None], seat[None], CONFIG).ok[0]
    narrow = _narrowed(2, lower_deg=-12.0)
    for T in (hover, seat):  # what the design checked before: both ends reachable in limits
        assert ik_nominal(narrow, T, config=CONFIG).ok
    check = descent_check(narrow, hover[None], seat[None], CONFIG)
    assert not check.ok[0] and not check.within_limits[0]
    assert check.reachable[0] and check.clear[0] and check.same_config[0]
    lo = narrow.joint_limits[:, 0]
    assert np.all(check.q_seat[0] - lo >= check.seat_margin_rad[0])  # not the seat's margin


def test_the_descent_check_leaves_the_true_robot_room_at_the_seat():
    hover, seat = trans(450, 0, 300) @ DOWN, trans(450, 0, 250) @ DOWN
    check = descent_check(NOMINAL, hover[None], seat[None], CONFIG)
    assert check.ok[0]
    q6, need = check.q_seat[0, 5], check.seat_margin_rad[0, 5]
    assert need > np.radians(1.5)  # 10 mm and 1 deg of the truth through J⁻¹, and 1 deg more
    # the seat within the limits, but closer to one than the true robot may need
    tight = _narrowed(5, upper_deg=np.degrees(q6 + need / 2))
    assert ik_nominal(tight, seat, config=CONFIG).ok
    refused = descent_check(tight, hover[None], seat[None], CONFIG)
    assert not refused.ok[0] and not refused.within_limits[0]


def test_the_descent_check_refuses_a_line_that_passes_a_singularity_between_its_ends():
    # |sin q5| is 0.17 and 0.20 at the ends, 0.03 half way: inside twice the refusal threshold
    hover, seat = trans(85, -420, 310) @ DOWN, trans(175, -440, -145) @ DOWN
    ends = [ik_nominal(NOMINAL, T, config=CONFIG) for T in (hover, seat)]
    assert all(e.ok for e in ends)
    assert np.all(singularity_margins(NOMINAL, np.array([e.q for e in ends])).wrist > 0.15)
    check = descent_check(NOMINAL, hover[None], seat[None], CONFIG)
    assert not check.ok[0] and not check.clear[0]
    assert check.within_limits[0] and check.same_config[0]


def test_every_planned_and_spare_touch_has_a_checked_descent():
    d = plan_design(NOMINAL, FRAMES, IDS, 50)
    for hover, seat, configs in (
        (d.hover, d.seat, d.config),
        (d.spares.hover, d.spares.seat, d.spares.config),
    ):
        for c in set(configs):
            rows = [k for k, x in enumerate(configs) if x == c]
            assert descent_check(NOMINAL, hover[rows], seat[rows], c).ok.all()
    assert len(d.q) + len(d.spares.q) == d.candidates
    assert d.info.shape == (50, 3, d.rank) and d.spares.info.shape[1:] == (3, d.rank)
