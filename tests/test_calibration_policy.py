"""A calibration that is evidently wrong is refused, not made current: the rule, its remedies."""

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rclang.api.calibrate import (
    REFUSE_NOISE_RATIO,
    CalibrationReport,
    ValidationReport,
    calibrate_cell,
    calibrate_measurements,
    judge,
)
from rclang.calibration import identify
from rclang.calibration.identify import MIN_DOF
from rclang.calibration.measurements import measurements_csv
from rclang.calibration.synthetic import random_errors, random_joints, synthetic_measurements
from rclang.kinematics import Measurements, puma560
from rclang.kinematics.transforms import trans
from rclang.params import InMemoryStore, ParameterStore
from rclang.sim import SimulatedCell, plate_frame
from tests.cli_support import rclang

ROBOT = "arm-1"


def _measurements(seed: int, sigma_mm: float, points: int = 20) -> Measurements:
    rng = np.random.default_rng(seed)
    nominal = puma560()
    true = nominal.perturb(random_errors(nominal, rng))
    return synthetic_measurements(true, random_joints(nominal, points, rng), rng, sigma_mm=sigma_mm)


def _damaged(meas: Measurements, off_mm: float = 4.0) -> Measurements:
    """Three touches recorded 4 mm off in z, as a file with three bad rows has them."""
    tip = np.array(meas.tip_mm)
    tip[[3, 9, 15], 2] -= off_mm
    return Measurements(meas.q, tip)


def test_the_refusal_threshold_is_one_a_correct_fit_passes_with_negligible_probability():
    from scipy.special import chdtrc

    # sigma_hat^2 / sigma^2 of a correct fit is chi2(dof) / dof; the fewest dof a fit accepts
    assert chdtrc(MIN_DOF, REFUSE_NOISE_RATIO**2 * MIN_DOF) < 1e-14


@settings(max_examples=30, derandomize=True, deadline=None)
@given(seed=st.integers(0, 10_000), sigma_mm=st.sampled_from([0.01, 0.1, 0.5]))
def test_a_good_fit_at_the_assumed_noise_is_never_refused(seed, sigma_mm):
    meas = _measurements(seed, sigma_mm)
    fit = identify(puma560(), meas, sigma_mm=sigma_mm)
    assert judge(fit, meas).ok


@pytest.mark.parametrize("seed", range(4))
def test_a_noise_mis_stated_by_a_factor_of_two_is_warned_of_not_refused(seed):
    meas = _measurements(seed, 0.2)
    run = calibrate_measurements(puma560(), meas, InMemoryStore(), robot=ROBOT, sigma_mm=0.1)
    assert run.report.ok and run.report.store_version == 1
    assert any("noisier than expected" in w for w in run.report.warnings)


def test_a_damaged_set_is_refused_and_the_current_calibration_stays():
    store = InMemoryStore()
    good = _measurements(1, 0.1, 30)
    assert calibrate_measurements(puma560(), good, store, robot=ROBOT).report.ok
    before = store.raw(ROBOT)
    report = calibrate_measurements(puma560(), _damaged(good), store, robot=ROBOT).report
    assert not report.ok and report.refused == "misfit" and report.store_version is None
    assert store.raw(ROBOT) == before and store.current(ROBOT).version == 1
    assert report.sigma_mm > REFUSE_NOISE_RATIO * report.sigma_expected_mm
    for said in ("times the 0.1 mm assumed", "version 1 stays current", "robust=True",
                 "sigma_mm=SIGMA", "To save it anyway: accept=True"):  # fmt: skip
        assert said in report.error, said


def test_accept_saves_a_refused_calibration_and_records_that_it_was_refused():
    store = InMemoryStore()
    run = calibrate_measurements(
        puma560(), _damaged(_measurements(1, 0.1, 30)), store, robot=ROBOT, accept=True
    )
    assert run.report.ok and run.report.store_version == 1 and run.report.refused is None
    said = "accepted although it would have been refused: the fit's residuals show"
    assert any(w.startswith(said) for w in run.report.warnings)
    assert any(w.startswith(said) for w in store.current(ROBOT).info["warnings"])


def test_the_robust_fit_of_a_damaged_set_is_not_refused():
    run = calibrate_measurements(
        puma560(), _damaged(_measurements(1, 0.1, 30)), InMemoryStore(), robot=ROBOT, robust=True
    )
    assert run.report.ok and [r.index for r in run.report.rejected] == [3, 9, 15]


def test_three_bad_touches_of_twenty_that_hide_each_other_are_all_rejected_and_it_is_saved():
    # among so few points their pull on the least-squares fit hides them; the robust start does not
    report = calibrate_measurements(
        puma560(), _damaged(_measurements(1, 0.1, 20)), InMemoryStore(), robot=ROBOT, robust=True
    ).report
    assert report.ok and report.store_version == 1
    assert sorted(r.index for r in report.rejected) == [3, 9, 15]
    assert all(r.residual_mm == pytest.approx(4.0, abs=0.5) for r in report.rejected)
    assert all(r.reason.endswith("sigma from the fit without it, beyond 4 sigma")
               for r in report.rejected)  # fmt: skip
    assert report.points_used == 17 and report.sigma_mm < 0.15


def test_several_mis_seated_touches_among_twenty_random_poses_are_all_found_and_only_they():
    nominal = puma560()
    for bad, seed in itertools.product((2, 3, 4), range(10)):
        meas = _measurements(100 + seed, 0.1)
        rng = np.random.default_rng(seed)
        which = rng.choice(len(meas), size=bad, replace=False)
        way = rng.normal(size=(bad, 3))
        tip = np.array(meas.tip_mm)
        tip[which] += way / np.linalg.norm(way, axis=1, keepdims=True) * rng.uniform(1, 5, (bad, 1))
        fit = identify(nominal, Measurements(meas.q, tip), robust=True)
        assert sorted(r.index for r in fit.rejected) == sorted(which), (bad, seed)


def _validation(nominal, precise, predicted) -> ValidationReport:
    return ValidationReport((), nominal, nominal, precise, precise, predicted, 0.3, 0, ())


@pytest.mark.parametrize(
    ("nominal", "precise", "predicted", "instrument", "refused"),
    [
        (2.0, 0.05, 0.06, None, False),  # the calibration helps
        (0.017, 0.04, 0.06, None, False),  # an arm already accurate: nominal moves as good as any
        (2.0, 2.1, 0.06, 0.01, True),  # no better than nominal, far beyond its own prediction
        (2.0, 2.1, 0.06, None, True),  # the same, the instrument's noise not reported
        (2.0, 0.5, 0.06, None, False),  # worse than predicted, but pmove beats move by far
        # a program's PLATE 2 mm from the cell's: the fit absorbs the shift, pmove carries it
        (2.116, 2.008, 0.080, 0.01, True),
        (math.nan, math.nan, math.nan, None, False),  # every visit stopped: nothing to compare
        # an accurate arm, touches finer than the tracker: its 0.017 mm is in every reading
        (0.0157, 0.0175, 0.004, 0.01, False),
        (0.0157, 0.0175, 0.004, 0.0, True),  # an instrument that says it adds nothing
        (0.0157, 0.0175, 0.004, None, False),  # one that does not say: it may be its own noise
        (0.0157, 1.99, 0.09, None, True),  # an accurate arm the calibration made far worse
    ],
)
def test_the_validation_refuses_precise_moves_no_better_than_nominal_and_far_off_expected(
    nominal, precise, predicted, instrument, refused
):
    meas = _measurements(2, 0.1)
    fit = identify(puma560(), meas)
    validation = _validation(nominal, precise, predicted)
    verdict = judge(fit, meas, validation, instrument_noise_mm=instrument)
    assert verdict.ok is not refused
    assert verdict.rule == ("validation" if refused else "")
    # saved only because the nominal error may be all the instrument's: said so
    could_not_judge = not refused and instrument is None and nominal <= 2 * precise > 6 * predicted
    assert (verdict.warning != "") is could_not_judge


class UnstatedInstrument(SimulatedCell):
    """A cell whose controller does not report its instrument's noise."""

    @property
    def instrument_noise_mm(self):
        raise AttributeError("instrument_noise_mm")


def test_a_good_calibration_of_an_accurate_arm_is_saved_where_the_instrument_s_noise_is_unknown():
    # touches of 5 um: the calibration predicts 4 um, the tracker's 17 um is in every reading
    cell = UnstatedInstrument(truth="nominal", noise_mm=0.005)
    store = InMemoryStore()
    report = calibrate_cell(cell, store, points=15, sigma_mm=0.005).report
    assert report.ok and report.store_version == 1 and report.refused is None
    said = [w for w in report.warnings if w.startswith("the validation could not judge")]
    assert len(said) == 1 and "does not report" in said[0]
    assert said[0] in store.current(cell.identity).info["warnings"]


def test_a_wrong_calibration_of_an_accurate_arm_is_still_refused_where_its_noise_is_unknown():
    # the program's PLATE 2 mm from the cell's: the fit takes the shift into the base, and the
    # precise moves carry it, 2 mm off where the nominal ones are 0.016 mm
    cell = UnstatedInstrument(truth="nominal")
    store = InMemoryStore()
    run = calibrate_cell(cell, store, points=15, plate=plate_frame() @ trans(2.0, 0.0, 0.0))
    assert not run.report.ok and run.report.refused == "validation"
    assert store.identities() == ()


def test_a_refused_report_s_json_carries_the_fit_and_the_rule():
    report = calibrate_measurements(
        puma560(), _damaged(_measurements(1, 0.1, 30)), InMemoryStore(), robot=ROBOT
    ).report
    doc = report.to_json()
    assert doc["ok"] is False and doc["refused"] == "misfit" and doc["store_version"] is None
    assert doc["sigma_mm"] == report.sigma_mm and len(doc["parameters"]) == 37
    assert CalibrationReport(ok=False, robot=ROBOT, error="x").to_json() == {
        "ok": False,
        "error": "x",
        "robot": ROBOT,
    }


def _file(tmp_path, meas: Measurements, name: str):
    path = tmp_path / name
    path.write_text(measurements_csv(meas, robot=ROBOT))
    return path


def test_the_command_refuses_a_damaged_file_exit_1_located_and_keeps_the_current(tmp_path):
    good = _measurements(1, 0.1, 30)
    store = tmp_path / "store"
    code, _, _ = rclang("calibrate", "--measurements", str(_file(tmp_path, good, "good.csv")),
                        "--store", str(store))  # fmt: skip
    assert code == 0
    before = (store / f"{ROBOT}.json").read_bytes()
    bad = _file(tmp_path, _damaged(good), "bad.csv")
    code, out, err = rclang("calibrate", "--measurements", str(bad), "--store", str(store))
    assert code == 1 and out.rstrip().endswith("s)") and "not saved: refused" in out
    assert f"the largest residual: point 3 ({bad}:6), " in err
    for said in ("--robust", "--noise-mm SIGMA", "To save it anyway: --accept",
                 f"{ROBOT}'s version 1 stays current"):  # fmt: skip
        assert said in err, said
    assert (store / f"{ROBOT}.json").read_bytes() == before

    code, out, _ = rclang("calibrate", "--measurements", str(bad), "--store", str(store), "--json")
    doc = json.loads(out)
    assert code == 1 and doc["ok"] is False and doc["refused"] == "misfit"
    assert (store / f"{ROBOT}.json").read_bytes() == before

    code, out, _ = rclang("calibrate", "--measurements", str(bad), "--store", str(store),
                          "--accept")  # fmt: skip
    assert code == 0 and "saved as version 2" in out
    assert ParameterStore(store).current(ROBOT).version == 2


def test_the_calibrate_statement_refuses_accepts_and_stops_located_as_the_command_does():
    from rclang.lang.errors import RclRuntimeError
    from rclang.sim import SimulatedCell
    from tests.test_api_calibrate import CalibratingHost, run_program

    # the cell's 0.1 mm of noise stated as 0.02 mm: the fit shows five times the noise assumed
    store = InMemoryStore()
    host = CalibratingHost(SimulatedCell(), store)
    statement = "calibrate using PEG on PLATE points 15 noise 0.02 mm"
    out = run_program(f"cal = {statement}\nprint cal.ok, cal.refused, cal.store_version\n", host)
    assert out == ["false misfit nothing"] and store.identities() == ()
    out = run_program(f"cal = {statement} accept\nprint cal.ok, cal.store_version\n", host)
    assert out == ["true 1"]
    before = store.raw(store.identities()[0])
    with pytest.raises(RclRuntimeError, match="the statement's `accept`") as e:
        run_program(f"print 1\n{statement}\n", host)
    assert (e.value.span.line, e.value.span.text()) == (2, statement)
    assert "the statement's `robust` rejects them" in e.value.message
    assert store.raw(store.identities()[0]) == before
