"""The simulated robot's hidden truth: names, identities, reproducibility, and Table 1's numbers."""

import re

import numpy as np
import pytest

from rclang.kinematics import fk, puma560
from rclang.kinematics.transforms import inv, small_motion
from rclang.sim import TRUTHS, SimulatedCell, true_model
from rclang.sim.truth import (
    HAYATI1988_BASE_ERRORS,
    HAYATI1988_TOOL_ERRORS,
    RANDOM_ANGLE_SIGMA_RAD,
    RANDOM_LENGTH_SIGMA_MM,
    resolve_truth,
    true_errors,
)

Q = np.radians([10.0, -30.0, 150.0, 20.0, 40.0, 60.0])


@pytest.mark.parametrize(
    ("truth", "seed", "identity"),
    [
        ("hayati1988", None, "sim-hayati1988"),
        ("random", 3, "sim-random-3"),
        ("random", None, "sim-random-0"),
        ("nominal", None, "sim-nominal"),
    ],
)
def test_identity_is_derived_from_the_truth(truth, seed, identity):
    assert SimulatedCell(truth=truth, truth_seed=seed).identity == identity


def test_the_default_truth_is_hayati1988():
    assert SimulatedCell().identity == "sim-hayati1988"
    assert TRUTHS == ("hayati1988", "random", "nominal")


@pytest.mark.parametrize("truth", ["hayati1988", "nominal"])
def test_a_truth_seed_with_a_non_random_truth_is_a_usage_error(truth):
    with pytest.raises(ValueError, match="truth seed"):
        SimulatedCell(truth=truth, truth_seed=1)
    with pytest.raises(ValueError, match="truth seed"):
        true_model(truth, 0)


@pytest.mark.parametrize(
    ("bad", "words"),
    [
        (("perfect", None), "unknown truth 'perfect'; choose one of hayati1988, random, nominal"),
        (("random", -1), "truth seed must be a non-negative integer, got -1"),
        (("random", 1.5), "truth seed must be a non-negative integer, got 1.5"),
    ],
)
def test_unknown_truths_and_bad_seeds_are_refused(bad, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        resolve_truth(*bad)


def test_hayati1988_puts_table1_estimates_on_the_right_parameters():
    nominal, true = puma560(), true_model("hayati1988")
    dl = [
        {
            k: getattr(t, k) - getattr(n, k)
            for k in ("alpha_rad", "a_mm", "beta_rad", "theta_rad", "d_mm")
        }
        for t, n in zip(true.links, nominal.links, strict=True)
    ]
    assert dl[0]["d_mm"] == pytest.approx(2.10)
    assert dl[0]["theta_rad"] == pytest.approx(np.radians(0.180))
    assert dl[1]["alpha_rad"] == pytest.approx(np.radians(-0.079))
    assert dl[2]["beta_rad"] == pytest.approx(np.radians(-0.072))
    assert dl[2]["a_mm"] == pytest.approx(0.66)
    assert dl[3]["d_mm"] == pytest.approx(0.52)
    assert dl[4]["theta_rad"] == pytest.approx(np.radians(-0.393))
    assert dl[5]["a_mm"] == pytest.approx(-0.72)
    assert dl[5]["theta_rad"] == 0.0


def test_hayati1988_base_and_tool_errors_act_on_the_right():
    nominal, true = puma560(), true_model("hayati1988")
    base = small_motion(inv(nominal.base) @ true.base)
    tool = small_motion(inv(nominal.tool) @ true.tool)
    expected_base = np.r_[HAYATI1988_BASE_ERRORS[:3], np.radians(HAYATI1988_BASE_ERRORS[3:])]
    np.testing.assert_allclose(base, expected_base, atol=1e-12)
    np.testing.assert_allclose(tool[:3], HAYATI1988_TOOL_ERRORS[:3], atol=1e-12)
    assert 1.0 <= np.linalg.norm(base[:3]) <= 3.0
    assert np.linalg.norm(tool[:3]) == pytest.approx(0.5, abs=0.25)


def test_random_truth_is_reproducible_and_seed_dependent():
    a, b, c = (fk(true_model("random", s), Q) for s in (7, 7, 8))
    np.testing.assert_array_equal(a, b)
    assert np.linalg.norm(a[:3, 3] - c[:3, 3]) > 1e-3


def test_random_truth_draws_every_parameter_with_its_sigma():
    model = puma560()
    angle = model.parameter_is_angle()
    sigma = np.where(angle, RANDOM_ANGLE_SIGMA_RAD, RANDOM_LENGTH_SIGMA_MM)
    z = np.array([true_errors(resolve_truth("random", s), model) / sigma for s in range(60)])
    assert np.all(z != 0.0)  # unidentifiable directions included
    assert np.std(z[:, angle]) == pytest.approx(1.0, abs=0.1)
    assert np.std(z[:, ~angle]) == pytest.approx(1.0, abs=0.1)


def test_nominal_truth_is_the_nominal_robot():
    np.testing.assert_array_equal(fk(true_model("nominal"), Q), fk(puma560(), Q))


def test_the_cell_reports_the_nominal_model_and_keeps_the_truth_hidden():
    cell = SimulatedCell()
    np.testing.assert_array_equal(fk(cell.model, Q), fk(puma560(), Q))
    assert np.linalg.norm(fk(cell.model, Q)[:3, 3] - fk(true_model(), Q)[:3, 3]) > 1.0
    public = {name for name in dir(cell) if not name.startswith("_")}
    assert public == {
        "identity",
        "model",
        "instrument_noise_mm",  # the instrument's data sheet, not the arm's geometry
        "joints",
        "now",
        "execute",
        "stop",
        "measure_tip",
        "wrench",
        "sample_log",
    }
