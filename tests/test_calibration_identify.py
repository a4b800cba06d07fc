"""Identification: rank and null space (MATH.md section 5), recovery, robustness and refusals."""

import numpy as np
import pytest

from rclang.calibration import CalibrationRefused, identifiability, identify
from rclang.calibration.identify import reference_identifiability as reference_identifiability_of
from rclang.calibration.identify import tip_and_position_jacobian
from rclang.calibration.synthetic import random_errors, random_joints, synthetic_measurements
from rclang.kinematics import Measurements, fk, puma560

NOMINAL = puma560()
NAMES = NOMINAL.parameter_names()
L_MM = 175.0  # the peg: tip on the joint-6 axis, 175 mm beyond the wrist centre


def _e(**coefs) -> np.ndarray:
    v = np.zeros(NOMINAL.n_parameters)
    for name, c in coefs.items():
        v[NAMES.index(name.replace("__", "."))] = c
    return v


def _case(seed: int, n: int = 50, sigma_mm: float = 0.1):
    rng = np.random.default_rng(seed)
    x_true = random_errors(NOMINAL, rng)
    q = random_joints(NOMINAL, n, rng)
    true = NOMINAL.perturb(x_true)
    return true, synthetic_measurements(true, q, rng, sigma_mm=sigma_mm)


Q_RANDOM = random_joints(NOMINAL, 60, np.random.default_rng(7))


def test_tip_on_the_joint6_axis_with_q6_varied_identifies_25_of_37():
    assert identifiability(NOMINAL, Q_RANDOM).rank == 25
    assert NOMINAL.n_parameters == 37


def test_constant_q6_loses_the_tool_offsets_across_the_axis():
    q = Q_RANDOM.copy()
    q[:, 5] = 0.4
    ana = identifiability(NOMINAL, q)
    assert ana.rank == 23
    held = {u.name for u in ana.unidentifiable}
    assert {"tool.x", "tool.y"} <= held


# Each dependency of MATH.md section 5 as an error vector that should leave every tip unchanged.
DEPENDENCIES = {
    "base x vs a0": _e(a0=1.0, base__x=-1.0),
    "base y vs d1": _e(d1=1.0, base__y=-1.0),
    "base rx vs alpha0": _e(alpha0=1.0, base__rx=-1.0),
    "base ry vs theta1": _e(theta1=1.0, base__ry=-1.0),
    "d2 vs d3": _e(d2=1.0, d3=-1.0),
    "theta6": _e(theta6=1.0),
    "d6 vs tool.z": _e(d6=1.0, tool__z=-1.0),
    "theta5 vs a5/L": _e(theta5=1.0, a5=-L_MM),
    "alpha5 vs d5/L": _e(alpha5=1.0, d5=L_MM),
    "tool.rx": _e(tool__rx=1.0),
    "tool.ry": _e(tool__ry=1.0),
    "tool.rz": _e(tool__rz=1.0),
}


@pytest.mark.parametrize("label", list(DEPENDENCIES))
def test_each_listed_dependency_lies_in_the_numerical_null_space(label):
    v = DEPENDENCIES[label]
    ana = identifiability(NOMINAL, Q_RANDOM)
    coef, *_ = np.linalg.lstsq(ana.null_space, v, rcond=None)
    assert np.linalg.norm(ana.null_space @ coef - v) < 1e-8 * np.linalg.norm(v)
    _, J = tip_and_position_jacobian(NOMINAL, np.zeros(37), Q_RANDOM)
    assert np.abs(J @ v).max() < 1e-9 * np.linalg.norm(v)


def test_the_null_space_is_spanned_by_exactly_the_listed_dependencies():
    ana = identifiability(NOMINAL, Q_RANDOM)
    D = np.column_stack(list(DEPENDENCIES.values()))
    assert ana.null_space.shape[1] == D.shape[1] == 12
    assert np.linalg.matrix_rank(D) == 12


def test_a_column_that_is_zero_up_to_rounding_is_set_aside_not_scaled_up():
    ana = identifiability(NOMINAL, Q_RANDOM)
    k = NAMES.index("theta6")
    assert ana.column_norms[k] < 1e-9 * ana.column_norms.max()
    u = next(u for u in ana.unidentifiable if u.name == "theta6")
    assert u.dependent_on == () and "no effect" in u.reason


def test_held_members_follow_the_documented_preference_and_name_what_absorbs_them():
    ana = identifiability(NOMINAL, Q_RANDOM)
    held = {u.name: u.dependent_on for u in ana.unidentifiable}
    assert set(held) == {
        "alpha0",
        "a0",
        "theta1",
        "d1",
        "d3",
        "theta5",
        "alpha5",
        "theta6",
        "d6",
        "tool.rx",
        "tool.ry",
        "tool.rz",
    }
    assert "d2" in held["d3"] and "tool.z" in held["d6"]
    assert "a5" in held["theta5"] and "d5" in held["alpha5"]
    assert all(
        dep and all(d.startswith("base.") for d in held[n])
        for n, dep in held.items()
        if n in ("alpha0", "a0", "theta1", "d1")
    )


def test_position_jacobian_matches_finite_differences_away_from_nominal():
    rng = np.random.default_rng(3)
    x = random_errors(NOMINAL, rng, length_sd_mm=2.0, angle_sd_rad=np.radians(2.0))
    q = Q_RANDOM[:5]
    _, J = tip_and_position_jacobian(NOMINAL, x, q)
    h = 1e-6
    for k in range(37):
        dx = np.zeros(37)
        dx[k] = h
        fd = fk(NOMINAL.perturb(x + dx), q)[:, :3, 3] - fk(NOMINAL.perturb(x - dx), q)[:, :3, 3]
        np.testing.assert_allclose(
            J[:, :, k], fd / (2 * h), atol=1e-5 * max(1, np.abs(J[:, :, k]).max())
        )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_the_truth_in_the_same_reduced_parameterization(seed):
    true, meas = _case(seed)
    fit = identify(NOMINAL, meas)
    noise_free = Measurements(meas.q, fk(true, meas.q)[:, :3, 3])
    reference = identify(NOMINAL, noise_free, identifiable=fit.identifiable)
    k = fit.identifiable
    d = (fit.estimate - reference.estimate)[k]
    assert fit.rank == 25 and fit.iterations >= 2
    assert np.all(np.abs(d / fit.std[k]) <= 3.5)
    assert d @ np.linalg.solve(fit.covariance[np.ix_(k, k)], d) < 52.6
    assert np.all(np.isnan(fit.std[~k])) and np.all(fit.estimate[~k] == 0)


def test_a_quieter_instrument_than_assumed_is_warned_of_as_blinding_the_outlier_test():
    _, meas = _case(4, n=30, sigma_mm=0.01)
    (warning,) = identify(NOMINAL, meas).warnings
    assert (
        warning.startswith("the fit residual (sigma 0.0") and "well below the expected" in warning
    )
    assert "touches off by less than 0.4 mm pass the outlier test" in warning
    assert identify(NOMINAL, meas, sigma_mm=0.01).warnings == ()


def test_noise_estimate_matches_the_simulated_noise_without_warnings():
    _, meas = _case(4, n=80)
    fit = identify(NOMINAL, meas)
    assert 0.08 < fit.sigma_mm < 0.12 and fit.sigma_expected_mm == pytest.approx(0.1)
    assert fit.warnings == ()
    assert fit.dof == 3 * 80 - 25
    np.testing.assert_allclose(fit.fit_rms_mm, np.sqrt(np.mean(fit.fit_rms_xyz_mm**2)))


def test_a_residual_well_above_the_noise_is_reported_as_a_wrong_model():
    _, meas = _case(5, sigma_mm=0.4)
    fit = identify(NOMINAL, meas, sigma_mm=0.1)
    assert any("well above the expected measurement noise" in w for w in fit.warnings)


def _with_bad_touches(meas, offsets):
    tip = np.array(meas.tip_mm)
    for i, off in offsets.items():
        tip[i] += off
    marks = np.column_stack([np.arange(len(tip)) % 7, np.arange(len(tip)) // 7])
    return Measurements(meas.q, tip, marks)


def test_robust_option_rejects_the_mis_seated_touches_by_name_and_keeps_the_fit():
    _, meas = _case(6)
    clean = identify(NOMINAL, _with_bad_touches(meas, {}), robust=True)
    bad = _with_bad_touches(meas, {11: [0.0, 0.0, 2.0], 30: [1.2, -0.8, 0.0]})
    fit = identify(NOMINAL, bad, robust=True)
    assert sorted(r.index for r in fit.rejected) == [11, 30]
    r11 = next(r for r in fit.rejected if r.index == 11)
    assert r11.mark == (4, 1) and r11.residual_mm == pytest.approx(2.0, abs=0.4)
    assert fit.points_used == 48 and not fit.used[11]
    k = fit.identifiable
    assert np.all(np.abs(fit.estimate - clean.estimate)[k] < 1.5 * fit.std[k])
    assert clean.rejected == ()
    plain = identify(NOMINAL, bad)
    assert plain.rejected == () and any("point 11" in w or "point 30" in w for w in plain.warnings)


def test_too_few_points_are_refused():
    _, meas = _case(8, n=11)
    with pytest.raises(CalibrationRefused, match="too few points"):
        identify(NOMINAL, meas)


@pytest.mark.parametrize("n_parameters", [1, 6, 24, 25, 26, 27, 37])
def test_a_refusal_for_too_few_points_says_how_many_are_enough(n_parameters):
    import re

    from rclang.calibration.identify import too_few_points

    refusal = too_few_points(1, n_parameters)
    needed = int(re.search(r"at least (\d+) distinct points are needed", refusal)[1])
    assert too_few_points(needed, n_parameters) == ""
    assert too_few_points(needed - 1, n_parameters) != ""


def test_a_pose_set_with_constant_q6_is_refused_as_degenerate():
    true, meas = _case(9)
    q = np.array(meas.q)
    q[:, 5] = 0.0
    m = synthetic_measurements(true, q, np.random.default_rng(0))
    with pytest.raises(CalibrationRefused, match=r"degenerate.*23 of 37.*25"):
        identify(NOMINAL, m)


def test_a_pose_set_huddled_in_one_spot_is_refused_as_degenerate():
    rng = np.random.default_rng(10)
    q = np.radians([10, -60, 100, 20, 40, 30]) + rng.normal(0, np.radians(0.5), (60, 6))
    m = synthetic_measurements(NOMINAL, q, rng)
    with pytest.raises(CalibrationRefused, match="degenerate"):
        identify(NOMINAL, m)


def test_the_calibrated_model_carries_the_estimate_and_its_uncertainty():
    true, meas = _case(11)
    fit = identify(NOMINAL, meas)
    cal = fit.to_calibrated_model("sim-random-11", version=3, measurements=meas)
    assert cal.robot == "sim-random-11" and cal.version == 3 and cal.measurements is meas
    np.testing.assert_array_equal(cal.errors, fit.estimate)
    np.testing.assert_array_equal(cal.identifiable, fit.identifiable)
    np.testing.assert_array_equal(cal.tool, NOMINAL.tool)
    q = random_joints(NOMINAL, 200, np.random.default_rng(12))
    err = np.linalg.norm(fk(cal.model, q)[:, :3, 3] - fk(true, q)[:, :3, 3], axis=1)
    nominal_err = np.linalg.norm(fk(NOMINAL, q)[:, :3, 3] - fk(true, q)[:, :3, 3], axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.2 * np.sqrt(np.mean(nominal_err**2))


def test_fewer_coordinates_than_parameters_still_gives_a_consistent_analysis():
    ana = identifiability(NOMINAL, Q_RANDOM[:8])
    assert ana.rank == 24 and ana.identifiable.sum() == 24
    assert ana.null_space.shape == (37, 13)
    _, J = tip_and_position_jacobian(NOMINAL, np.zeros(37), Q_RANDOM[:8])
    assert np.abs(J.reshape(-1, 37) @ ana.null_space).max() < 1e-8


def test_a_robust_calibration_survives_the_store_codec():
    from rclang.params.codec import jsonable

    _, meas = _case(13)
    bad = _with_bad_touches(meas, {5: [0.0, 0.0, 3.0]})
    fit = identify(NOMINAL, bad, robust=True)
    cal = fit.to_calibrated_model("sim-random-13", measurements=bad)
    np.testing.assert_array_equal(cal.residuals_mm, fit.residuals_mm)
    info = jsonable(cal.info)
    assert info["rejected"][0]["index"] == 5 and info["rejected"][0]["mark"] == [5, 0]


@pytest.mark.parametrize("robust", [False, True])
def test_a_point_metres_from_the_nominal_tip_is_refused_by_name_not_as_a_fit_that_diverged(robust):
    _, meas = _case(6)
    bad = _with_bad_touches(meas, {9: [1e9, 0.0, 0.0], 20: [0.0, 300.0, 0.0]})
    with pytest.raises(CalibrationRefused) as e:
        identify(NOMINAL, bad, robust=robust)
    assert "2 points lie more than 100 mm" in str(e.value)
    assert "the worst point 9 (mark 2:1) at 1e+09 mm" in str(e.value)


def test_measurements_that_repeat_exactly_are_warned_about():
    _, meas = _case(6)
    assert not any("repeat" in w for w in identify(NOMINAL, meas).warnings)
    doubled = Measurements(
        np.vstack([meas.q, meas.q[:3]]), np.vstack([meas.tip_mm, meas.tip_mm[:3]])
    )
    fit = identify(NOMINAL, doubled)
    assert sum("3 points repeat an earlier one exactly" in w for w in fit.warnings) == 1


def test_the_reference_analysis_is_kept_per_geometry_and_equals_a_fresh_one():
    from rclang.calibration.identify import _reference_design

    kept = reference_identifiability_of(NOMINAL)
    assert reference_identifiability_of(puma560()) is kept  # the same numbers, another object
    fresh = identifiability(NOMINAL, _reference_design(NOMINAL))
    assert (kept.names, kept.rank, kept.unidentifiable) == (
        fresh.names,
        fresh.rank,
        fresh.unidentifiable,
    )
    assert kept.condition_number == fresh.condition_number
    for name in ("identifiable", "singular_values", "column_norms", "null_space"):
        np.testing.assert_array_equal(getattr(kept, name), getattr(fresh, name))
        assert not getattr(kept, name).flags.writeable


def test_another_tool_gets_its_own_reference_analysis_and_the_cache_stays_bounded():
    from rclang.calibration.identify import REFERENCE_CACHE_SIZE, _reference_cache
    from rclang.kinematics.transforms import trans

    peg = reference_identifiability_of(NOMINAL)
    off_axis = puma560(tool=trans(30.0, 0.0, 175.0))
    other = reference_identifiability_of(off_axis)
    assert other is not peg
    assert other.rank > peg.rank  # a tip off the joint-6 axis sees theta6
    for k in range(REFERENCE_CACHE_SIZE + 2):
        reference_identifiability_of(puma560(tool=trans(0.0, 0.0, 100.0 + k)))
    assert len(_reference_cache) == REFERENCE_CACHE_SIZE
    assert reference_identifiability_of(NOMINAL).rank == peg.rank


def test_a_tool_so_long_that_the_jacobian_columns_squared_overflow_is_still_fitted():
    from rclang.kinematics.transforms import trans

    # entries ~1e161 once whitened by 0.1 mm: their squares overflow, a column's norm need not
    far = puma560(tool=trans(0.0, 0.0, 1e160))
    q = random_joints(far, 60, np.random.default_rng(7))
    result = identify(far, Measurements(q, fk(far, q)[:, :3, 3]))
    assert result.ok and result.iterations == 1
    np.testing.assert_array_equal(result.estimate, 0.0)  # the nominal tips, exactly


def test_a_second_identification_with_the_same_model_and_tool_does_not_analyse_the_design_again(
    monkeypatch,
):
    import sys

    _, meas = _case(14)
    first = identify(NOMINAL, meas)

    def analysed_again(*args, **kwargs):
        raise AssertionError("the reference design was analysed again")

    monkeypatch.setattr(
        sys.modules["rclang.calibration.identify"], "identifiability", analysed_again
    )
    again = identify(puma560(), meas)
    np.testing.assert_array_equal(again.estimate, first.estimate)
    np.testing.assert_array_equal(again.covariance, first.covariance)


def test_the_noisier_than_expected_warning_shows_a_tiny_expected_noise_in_its_digits():
    _, meas = _case(5, sigma_mm=0.1)
    fit = identify(NOMINAL, meas, sigma_mm=1e-5)
    (warning,) = [w for w in fit.warnings if "well above the expected measurement noise" in w]
    assert "noise (1e-05 mm)" in warning


def test_the_kinematics_of_a_fit_with_exact_copies_runs_on_the_distinct_points_only(monkeypatch):
    import sys

    module = sys.modules["rclang.calibration.identify"]
    _, meas = _case(6)
    once = identify(NOMINAL, meas)
    order = np.arange(20 * len(meas)) % len(meas)
    copied = Measurements(meas.q[order], meas.tip_mm[order], meas.marks[order])
    rows_seen = []

    def counting(wrapped):
        def call(model, *args):
            rows_seen.append(len(args[-1]))
            return wrapped(model, *args)

        return call

    reference_identifiability_of(NOMINAL)  # its 200 poses are not the fit's
    monkeypatch.setattr(module, "fk", counting(module.fk))
    monkeypatch.setattr(
        module, "tip_and_position_jacobian", counting(module.tip_and_position_jacobian)
    )
    fit = identify(NOMINAL, copied)
    assert rows_seen and max(rows_seen) == len(meas)
    assert (
        fit.points_used == len(meas)
        and fit.used.tolist() == (order == np.arange(len(order))).tolist()
    )
    np.testing.assert_allclose(fit.estimate, once.estimate, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fit.std, once.std, rtol=1e-12)
    np.testing.assert_array_equal(fit.residuals_mm, once.residuals_mm[order])
    assert any(f"{len(copied) - len(meas)} points repeat an earlier one" in w for w in fit.warnings)


@pytest.mark.parametrize(
    "slip, said",
    [
        (
            "joints radians under degrees",
            "the joints look like radians: name the columns q1_rad ... q6_rad, or give them in "
            "degrees",
        ),
        (
            "joints degrees under radians",
            "the joints look like degrees: name the columns q1_deg ... q6_deg, or give them in "
            "radians",
        ),
        (
            "tips metres under mm",
            "the tips look like metres: name the columns x_m, y_m, z_m, or give them in mm",
        ),
        (
            "tips mm under metres",
            "the tips look like mm: name the columns x_mm, y_mm, z_mm, or give them in metres",
        ),
    ],
)
def test_every_point_far_from_the_model_in_one_unit_slip_is_refused_naming_the_columns_that_fit(
    slip, said
):
    _, meas = _case(6)
    q, tip = meas.q, meas.tip_mm
    read_as = {
        "joints radians under degrees": (q * np.pi / 180, tip),
        "joints degrees under radians": (q * 180 / np.pi, tip),
        "tips metres under mm": (q, tip / 1000),
        "tips mm under metres": (q, tip * 1000),
    }[slip]
    with pytest.raises(CalibrationRefused) as e:
        identify(NOMINAL, Measurements(*read_as))
    assert str(e.value).endswith(f"no geometry error explains that; {said}")


def test_points_far_from_the_model_in_no_known_slip_are_refused_asking_to_check_them():
    _, meas = _case(6)
    tip = meas.tip_mm + np.array([400.0, 0.0, 0.0])  # another world frame
    with pytest.raises(CalibrationRefused) as e:
        identify(NOMINAL, Measurements(meas.q, tip))
    assert str(e.value).endswith("check those rows' joints and positions, and the robot and model")


@pytest.mark.parametrize(
    ("joint", "sign", "offset_deg", "said"),
    [
        (1, 1, 90, "the joints fit with 90 deg taken from q2 (another zero for joint 2, as another "
         "maker's convention has): give q2 in the model's convention, or a --model MODEL.json "
         "with -90 deg on row 2's theta"),
        (0, 1, -180, "the joints fit with 180 deg taken from q1 ("),
        (2, -1, 0, "the joints fit with q3's sign flipped (it turns the other way in the file's "
         "convention): give q3 in the model's convention"),
        (4, -1, 90, "the joints fit with q5's sign flipped (it turns the other way in the file's "
         "convention) and 90 deg added to it: give q5 in the model's convention"),
        (3, 1, 180, "the joints fit with 180 deg taken from q4"),
    ],
)  # fmt: skip
def test_joints_read_in_another_convention_of_one_joint_are_refused_naming_it(
    joint, sign, offset_deg, said
):
    _, meas = _case(6)
    q = np.array(meas.q)
    q[:, joint] = sign * q[:, joint] + np.radians(offset_deg)  # as another convention writes them
    with pytest.raises(CalibrationRefused) as e:
        identify(NOMINAL, Measurements(q, meas.tip_mm))
    assert said in str(e.value)
    assert "check those rows" not in str(e.value)


def test_rows_far_off_that_no_one_joint_explains_are_not_taken_for_another_joint_convention():
    # a quarter of the rows 300 mm off: q6's zero, which leaves the tip on its axis alone, would
    # leave the others fitting, but it does not bring these back
    _, meas = _case(6)
    bad = _with_bad_touches(meas, {i: [0.0, 0.0, 300.0] for i in range(0, 50, 4)})
    with pytest.raises(CalibrationRefused) as e:
        identify(NOMINAL, bad)
    assert str(e.value).endswith("check those rows' joints and positions, and the robot and model")


def test_a_robust_fit_never_evaluates_the_kinematics_twice_at_one_estimate(monkeypatch):
    import sys

    module = sys.modules["rclang.calibration.identify"]
    _, meas = _case(6)
    bad = _with_bad_touches(meas, {11: [0.0, 0.0, 2.0], 30: [1.2, -0.8, 0.0], 40: [0, 1.5, 0]})
    reference_identifiability_of(NOMINAL)
    seen = []
    evaluate = module.tip_and_position_jacobian

    def recording(nominal, x, q):
        seen.append(np.array(x).tobytes())
        return evaluate(nominal, x, q)

    monkeypatch.setattr(module, "tip_and_position_jacobian", recording)
    fit = identify(NOMINAL, bad, robust=True)
    assert sorted(r.index for r in fit.rejected) == [11, 30, 40]
    assert len(seen) == len(set(seen))


def test_a_robust_fit_finds_the_planted_bad_touches_among_many_and_fits_the_rest_in_full():
    rng = np.random.default_rng(21)
    true = NOMINAL.perturb(random_errors(NOMINAL, rng))
    meas = synthetic_measurements(true, random_joints(NOMINAL, 600, rng), rng)
    planted = rng.choice(600, 24, replace=False)
    way = rng.normal(size=(24, 3))
    tip = np.array(meas.tip_mm)
    tip[planted] += way / np.linalg.norm(way, axis=1)[:, None] * rng.uniform(1.0, 5.0, (24, 1))
    bad = Measurements(meas.q, tip)
    fit = identify(NOMINAL, bad, robust=True)
    assert sorted(r.index for r in fit.rejected) == sorted(planted.tolist())
    kept = np.flatnonzero(fit.used)
    plain = identify(NOMINAL, Measurements(meas.q[kept], tip[kept]))
    np.testing.assert_allclose(fit.estimate, plain.estimate, atol=1e-9)
    np.testing.assert_allclose(fit.covariance, plain.covariance, rtol=1e-9, atol=1e-15)
    assert fit.sigma_mm == pytest.approx(plain.sigma_mm, rel=1e-9)
    assert plain.warnings == ()
