"""Validation figures: singularity margins, the workspace pose set, the covariance prediction."""

import numpy as np

from rclang.calibration import identify
from rclang.calibration.synthetic import random_errors, synthetic_measurements
from rclang.calibration.validate import predicted_error, workspace_joints
from rclang.kinematics import fk, puma560, singularity_margins

NOMINAL = puma560()


def test_workspace_set_is_fixed_within_limits_clear_of_singularities_and_above_the_plate():
    W = workspace_joints(NOMINAL)
    assert W.shape == (1000, 6)
    np.testing.assert_array_equal(W, workspace_joints(NOMINAL))
    lim = NOMINAL.joint_limits
    assert np.all((lim[:, 0] <= W) & (lim[:, 1] >= W))
    assert np.all(singularity_margins(NOMINAL, W).clear_of(0.1, np.radians(5.0), 50.0))
    assert np.all(fk(NOMINAL, W)[:, 2, 3] > 200.0)
    assert not np.array_equal(W[:50], workspace_joints(NOMINAL, 50, seed=1))


def test_predicted_error_matches_the_mean_squared_error_over_noise_seeds():
    rng = np.random.default_rng(1)
    true = NOMINAL.perturb(random_errors(NOMINAL, rng))
    q = workspace_joints(NOMINAL, 50, seed=5)
    W = workspace_joints(NOMINAL, 200, seed=6)
    mse, pred2 = [], []
    for seed in range(30):
        fit = identify(NOMINAL, synthetic_measurements(true, q, np.random.default_rng(seed)))
        err = fk(fit.model, W)[:, :3, 3] - fk(true, W)[:, :3, 3]
        mse.append(np.mean(np.sum(err**2, axis=1)))
        pred2.append(predicted_error(NOMINAL, fit.estimate, fit.covariance, W).rms_mm ** 2)
    assert 0.75 < np.mean(mse) / np.mean(pred2) < 1.33


def test_predicted_error_grows_with_the_noise_and_vanishes_without_covariance():
    q = workspace_joints(NOMINAL, 3, seed=2)
    P = NOMINAL.n_parameters
    zero = predicted_error(NOMINAL, np.zeros(P), np.zeros((P, P)), q)
    assert zero.rms_mm == 0.0 and zero.per_pose_mm.shape == (3,)
    C = np.zeros((P, P))
    k = NOMINAL.parameter_names().index("base.z")
    C[k, k] = 0.04
    one = predicted_error(NOMINAL, np.zeros(P), C, q)
    np.testing.assert_allclose(one.per_pose_mm, 0.2)  # a base z offset moves every tip equally
