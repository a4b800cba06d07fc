"""Jacobian-corrected IK on a model perturbed by Table 1's estimated errors."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from rclang.kinematics import (
    Config,
    fk,
    ik_nominal,
    ik_precise,
    puma560,
    singularity_margins,
)
from rclang.kinematics.transforms import rotx, trans

TABLE1 = Path(__file__).resolve().parent / "data" / "table1-puma560.json"
PUMA = puma560()


def table1_errors(model):
    """Table 1's estimated link errors (deg, mm) in `parameter_names()` order, mm and rad, plus
    base errors of 1-2 mm / 0.1° and a tool-tip error of about 0.5 mm."""
    names = model.parameter_names()
    x = np.zeros(model.n_parameters)
    key = {"alpha": "alpha{}", "a": "a{}", "beta": "beta{}", "theta": "theta{}", "d": "d{}"}
    for row in _table1()["links"]:
        i = row["link"]
        for k, v in row["estimated"].items():
            name = key[k].format(i - 1 if k in ("alpha", "a", "beta") else i)
            x[names.index(name)] = np.radians(v) if k in ("alpha", "beta", "theta") else v
    x[:6] = [1.5, -1.0, 2.0, *np.radians([0.1, -0.08, 0.05])]
    x[-6:] = [0.4, -0.3, 0.2, *np.radians([0.05, 0.02, 0.0])]
    return x


def _table1():
    return json.loads(TABLE1.read_text())


def away(model, q):
    m = singularity_margins(model, q)
    return (m.wrist >= 0.1) & (m.elbow_rad >= np.radians(5.0)) & (m.shoulder_mm >= 50.0)


def random_joints_within_limits(model, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = model.joint_limits.T
    q = rng.uniform(lo + 0.05, hi - 0.05, size=(3 * n, 6))
    return q[away(model, q)][:n]


CAL = PUMA.perturb(table1_errors(PUMA))


def test_table1_errors_are_in_parameter_order():
    x = table1_errors(PUMA)
    names = PUMA.parameter_names()
    assert x[names.index("d1")] == 2.10 and x[names.index("a5")] == -0.72
    assert x[names.index("theta5")] == pytest.approx(np.radians(-0.393))
    assert x[names.index("beta2")] == pytest.approx(np.radians(-0.072))


def test_precise_ik_reaches_1e6_mm_within_five_iterations_for_999_per_mille():
    q = random_joints_within_limits(CAL, 4000, seed=11)
    T = fk(CAL, q)
    res = ik_precise(CAL, T, nominal=PUMA, config=None, near=q, max_iter=5)
    hit = res.position_residual_mm < 1e-6
    assert hit.mean() >= 0.999
    assert np.all(res.iterations[res.ok] <= 5)
    # The pose's own joints come back (the branch and the turn chosen by `near`).
    close = np.abs(res.q - q).max(axis=1) < 1e-6
    assert close[res.ok].mean() >= 0.999
    assert np.all(res.config[res.ok] == Config.of(CAL, res.q[res.ok]))


def test_precise_ik_by_configuration_keeps_it():
    q = random_joints_within_limits(CAL, 600, seed=12)
    want = Config.of(CAL, q)
    for cfg in (Config("righty", "above", "noflip"), Config("lefty", "below", "flip")):
        rows = want == cfg
        res = ik_precise(CAL, fk(CAL, q[rows]), nominal=PUMA, config=cfg)
        assert res.ok.mean() > 0.99
        assert np.all(Config.of(CAL, res.q[res.ok]) == cfg)
        turns = np.angle(np.exp(1j * (res.q[res.ok] - q[rows][res.ok])))
        assert np.abs(turns).max() < 1e-6


def test_batched_precise_ik_agrees_with_single_calls():
    q = random_joints_within_limits(CAL, 40, seed=13)
    T = fk(CAL, q)
    batch = ik_precise(CAL, T, nominal=PUMA, near=q)
    for k in range(0, 40, 6):
        one = ik_precise(CAL, T[k], nominal=PUMA, near=q[k])
        assert one.ok == batch.ok[k] and one.reason == batch.reason[k]
        assert one.iterations == batch.iterations[k] and one.config == batch.config[k]
        np.testing.assert_allclose(one.q, batch.q[k], atol=1e-12)
        np.testing.assert_allclose(one.dq_from_nominal, batch.dq_from_nominal[k], atol=1e-12)


def test_dq_from_nominal_is_the_correction_to_the_nominal_solution():
    q = random_joints_within_limits(CAL, 20, seed=14)
    T = fk(CAL, q)
    res = ik_precise(CAL, T, nominal=PUMA, near=q)
    nominal = ik_nominal(PUMA, T, near=q)
    same = res.config == nominal.config
    np.testing.assert_allclose(res.dq_from_nominal[same], (res.q - nominal.q)[same], atol=1e-12)
    # Table 1's errors move the joints by milliradians, not by a branch.
    assert np.abs(res.dq_from_nominal[same]).max() < 0.1


def test_a_calibrated_tool_other_than_the_nominal_one_is_honoured():
    cal = CAL.with_base_tool(tool=trans(3.0, -2.0, 190.0) @ rotx(0.02))
    q = random_joints_within_limits(cal, 50, seed=15)
    res = ik_precise(cal, fk(cal, q), nominal=PUMA, near=q)
    assert np.all(res.ok)
    np.testing.assert_allclose(fk(cal, res.q)[:, :3, 3], fk(cal, q)[:, :3, 3], atol=1e-6)


def test_a_single_pose_gives_scalar_figures_and_six_joint_vectors():
    q = np.radians([190.0, -60.0, 40.0, 20.0, -50.0, 30.0])
    res = ik_precise(CAL, fk(CAL, q), nominal=PUMA, near=q)
    assert res.ok and res.reason == "ok" and isinstance(res.iterations, int)
    assert res.position_residual_mm < 1e-6 and res.orientation_residual_rad < 1e-9
    assert res.q.shape == (6,) and res.dq_from_nominal.shape == (6,)


def test_near_a_wrist_singularity_damping_keeps_the_configuration():
    base = np.radians([190.0, -60.0, 40.0, 20.0, 0.0, 30.0])
    cfg = Config("righty", "above", "noflip")
    for q5 in np.radians([-1.0, -0.3, -0.05, -0.01]):
        q = base.copy()
        q[4] = q5
        T = fk(CAL, q)
        res = ik_precise(CAL, T, nominal=PUMA, config=cfg)
        assert res.config == cfg
        if res.ok:
            assert Config.of(CAL, res.q) == cfg
        else:
            assert res.reason in ("wrist_singular", "not_converged")
        # Never a leap to another branch: the joints stay near the nominal answer.
        assert np.all(np.abs(res.dq_from_nominal) < 0.5 + 1e-9)


def test_unreachable_targets_keep_the_closed_form_reason():
    res = ik_precise(CAL, trans(2000.0, 0.0, 700.0) @ rotx(np.pi), nominal=PUMA)
    assert not res.ok and res.reason == "too_far" and res.iterations == 0
    assert np.all(np.isnan(res.q))


def test_too_few_iterations_is_not_converged():
    q = np.radians([190.0, -60.0, 40.0, 20.0, -50.0, 30.0])
    res = ik_precise(CAL, fk(CAL, q), nominal=PUMA, near=q, max_iter=1)
    assert not res.ok and res.reason == "not_converged" and res.iterations == 1


_TOLERANCES = "tol_mm and tol_rad must be positive and max_iter a whole number >= 0"


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"tol_mm": 0.0}, _TOLERANCES),
        ({"tol_rad": -1.0}, _TOLERANCES),
        ({"max_iter": 2.5}, _TOLERANCES),
        ({"near": np.zeros(3)}, "near must be 6 finite joint values or (1, 6), got shape (3,)"),
    ],
)
def test_a_bad_argument_is_a_value_error_naming_it(kwargs, words):
    T = fk(CAL, np.radians([190.0, -60.0, 40.0, 20.0, -50.0, 30.0]))
    with pytest.raises(ValueError, match=re.escape(words)):
        ik_precise(CAL, T, nominal=PUMA, **kwargs)
    with pytest.raises(ValueError, match="target pose contains NaN or infinity"):
        ik_precise(CAL, np.full((4, 4), np.nan), nominal=PUMA)
