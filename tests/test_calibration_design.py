"""Pose design: D-optimal selection on the scaled position H."""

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
    with pytest.raises(DesignError, match="only 10 candidates"):
        d_optimal(A, 11)
