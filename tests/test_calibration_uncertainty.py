"""Are the reported uncertainties honest? Coverage of the truth, noise levels, outliers, copies."""

import numpy as np
import pytest

from rclang.calibration import CalibrationRefused, identify
from rclang.calibration.synthetic import random_errors, random_joints, synthetic_measurements
from rclang.kinematics import Measurements, fk, puma560

NOMINAL = puma560()


def _z_scores(noise_mm: float, assumed_mm: float, truths: int = 12, n: int = 50) -> np.ndarray:
    """Estimate minus the truth in the reduced parameterization (the noise-free fit on the same
    poses), in reported standard deviations, pooled over the identifiable parameters of
    `truths` random robots."""
    z = []
    for seed in range(truths):
        rng = np.random.default_rng(500 + seed)
        true = NOMINAL.perturb(random_errors(NOMINAL, rng))
        q = random_joints(NOMINAL, n, rng)
        fit = identify(
            NOMINAL, synthetic_measurements(true, q, rng, sigma_mm=noise_mm), sigma_mm=assumed_mm
        )
        noise_free = Measurements(q, fk(true, q)[:, :3, 3])
        ref = identify(NOMINAL, noise_free, identifiable=fit.identifiable, sigma_mm=assumed_mm)
        k = fit.identifiable
        z.append((fit.estimate - ref.estimate)[k] / fit.std[k])
    return np.concatenate(z)


@pytest.mark.parametrize("noise_mm", [0.1, 0.03, 0.3])
def test_the_truth_lies_within_one_two_three_reported_sigmas_as_often_as_a_normal_says(noise_mm):
    # the noise assumed is 0.1 mm each time: the deviations must follow the noise the residuals
    # show; a factor 2 in sigma would put 95% (or 38%) within one sigma, and E[z²] at 1/4 (or 4)
    z = np.abs(_z_scores(noise_mm, assumed_mm=0.1))
    assert len(z) == 12 * 25
    assert np.mean(z <= 1) == pytest.approx(0.683, abs=0.08)
    assert np.mean(z <= 2) == pytest.approx(0.954, abs=0.04)
    assert np.mean(z <= 3) >= 0.98
    assert 0.7 < np.mean(z**2) < 1.4


def test_the_deviations_scale_with_the_noise_the_residuals_show():
    rng = np.random.default_rng(40)
    true = NOMINAL.perturb(random_errors(NOMINAL, rng))
    q = random_joints(NOMINAL, 60, rng)
    noise = rng.normal(size=(60, 3))
    clean = fk(true, q)[:, :3, 3]
    small = identify(NOMINAL, Measurements(q, clean + 0.02 * noise))
    large = identify(NOMINAL, Measurements(q, clean + 0.5 * noise))
    k = small.identifiable
    # the same noise pattern, 25 times larger: every deviation 25 times larger (the fit is linear
    # enough at these levels that the ratio holds to a percent)
    np.testing.assert_allclose(large.std[k] / small.std[k], 25.0, rtol=0.02)
    assert large.sigma_mm / small.sigma_mm == pytest.approx(25.0, rel=0.02)


def _noisy_case(seed: int, noise_mm: float, n: int = 50):
    rng = np.random.default_rng(seed)
    true = NOMINAL.perturb(random_errors(NOMINAL, rng))
    q = random_joints(NOMINAL, n, rng)
    return synthetic_measurements(true, q, rng, sigma_mm=noise_mm)


def test_a_noisier_cell_than_assumed_flags_no_point_as_an_outlier_and_rejects_none():
    meas = _noisy_case(41, noise_mm=0.3)
    fit = identify(NOMINAL, meas, robust=True)
    assert fit.rejected == () and fit.points_used == 50
    assert not any(w.startswith("point ") for w in fit.warnings)
    assert any("noisier than expected" in w for w in fit.warnings)
    assert not any(w.startswith("point ") for w in identify(NOMINAL, meas).warnings)


def test_a_gross_outlier_in_a_noisier_cell_is_still_found_and_named():
    meas = _noisy_case(42, noise_mm=0.3)
    tip = np.array(meas.tip_mm)
    tip[17] += [0.0, 0.0, 5.0]
    bad = Measurements(meas.q, tip)
    fit = identify(NOMINAL, bad, robust=True)
    assert [r.index for r in fit.rejected] == [17]
    assert fit.rejected[0].residual_mm == pytest.approx(5.0, abs=1.0)
    plain = identify(NOMINAL, bad)
    assert any(w.startswith("point 17 is ") for w in plain.warnings)


def test_an_exact_copy_of_a_point_is_left_out_so_the_deviations_do_not_shrink():
    meas = _noisy_case(43, noise_mm=0.1)
    once = identify(NOMINAL, meas)
    twice = identify(
        NOMINAL,
        Measurements(np.vstack([meas.q, meas.q]), np.vstack([meas.tip_mm, meas.tip_mm])),
    )
    assert twice.points_used == 50 and not np.any(twice.used[50:])
    k = once.identifiable
    np.testing.assert_allclose(twice.std[k], once.std[k], rtol=1e-9)
    np.testing.assert_allclose(twice.estimate, once.estimate, atol=1e-12)
    assert any("50 points repeat an earlier one exactly" in w for w in twice.warnings)


def _touches_of_one_row(row: int):
    """Touches of the marks of one plate row only: their apexes lie along one straight line."""
    from rclang.calibration.design import plan_design
    from rclang.calibration.synthetic import plate_mark_frames

    frames, ids = plate_mark_frames()
    design = plan_design(NOMINAL, frames, ids, 50, seed=0)
    on_row = design.spares.marks[:, 0] == row
    return design.spares.q[on_row][:50], design.spares.marks[on_row][:50]


def test_touches_along_one_row_are_refused_naming_the_unseen_direction_and_the_line():
    q, marks = _touches_of_one_row(3)
    rng = np.random.default_rng(44)
    true = NOMINAL.perturb(random_errors(NOMINAL, rng))
    meas = synthetic_measurements(true, q, rng, marks=marks)
    with pytest.raises(CalibrationRefused) as e:
        identify(NOMINAL, meas)
    reason = str(e.value)
    assert reason.startswith("degenerate pose set: it identifies 24 of 37 parameters")
    assert (
        "cannot tell base.r" in reason and "the measured tips lie along one straight line" in reason
    )


def test_a_constant_q6_is_refused_naming_the_tool_offsets_it_cannot_see():
    rng = np.random.default_rng(45)
    q = random_joints(NOMINAL, 50, rng)
    q[:, 5] = 0.3
    meas = synthetic_measurements(NOMINAL, q, rng)
    with pytest.raises(CalibrationRefused) as e:
        identify(NOMINAL, meas)
    assert "cannot tell tool.x from" in str(e.value) and "tool.y from" in str(e.value)
    assert "straight line" not in str(e.value)


def test_three_bad_touches_among_twenty_are_all_rejected_and_nothing_else():
    # 20 touches for 25 parameters: each bad touch's pull on the fit shows in every other
    # point's residual, which, judged with the bad touches in, looks like a noisier cell
    from rclang.calibration.design import plan_design
    from rclang.calibration.synthetic import plate_mark_frames

    frames, ids = plate_mark_frames()
    design = plan_design(NOMINAL, frames, ids, 20, seed=0)
    for seed in range(6):
        rng = np.random.default_rng(seed)
        true = NOMINAL.perturb(random_errors(NOMINAL, rng))
        meas = synthetic_measurements(true, design.q, rng, marks=design.marks)
        assert identify(NOMINAL, meas, robust=True).rejected == ()
        tip = np.array(meas.tip_mm)
        tip[[2, 9, 15]] += [[0.0, 0.0, 2.0], [1.5, -1.5, 0.0], [0.0, 2.0, 0.0]]
        fit = identify(NOMINAL, Measurements(design.q, tip, design.marks), robust=True)
        assert sorted(r.index for r in fit.rejected) == [2, 9, 15], seed
