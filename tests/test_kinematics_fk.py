"""Forward kinematics, Jacobians and H, against finite differences and independent computations."""

import re

import numpy as np
import pytest

from rclang.kinematics import (
    RobotModel,
    fk,
    fk_frames,
    jacobian,
    observation_matrix,
    perturb,
    puma560,
    tip_observation_matrix,
)
from rclang.kinematics.transforms import inv, rotx, rotz, small_motion, trans

PUMA = puma560()
RNG = np.random.default_rng(20261212)
Q = RNG.uniform(-2.5, 2.5, size=(40, 6))


def _fd_small_motion(model, errors_fn, q, h):
    T0 = fk(model, q)
    plus = fk(errors_fn(+h), q)
    minus = fk(errors_fn(-h), q)
    return (small_motion(inv(T0) @ plus) - small_motion(inv(T0) @ minus)) / (2 * h)


def test_puma_parameter_names_follow_table1_with_beta_on_link3():
    expected = [
        "base.x",
        "base.y",
        "base.z",
        "base.rx",
        "base.ry",
        "base.rz",
        "alpha0",
        "a0",
        "theta1",
        "d1",
        "alpha1",
        "a1",
        "theta2",
        "d2",
        "alpha2",
        "a2",
        "beta2",
        "theta3",
        "d3",
        "alpha3",
        "a3",
        "theta4",
        "d4",
        "alpha4",
        "a4",
        "theta5",
        "d5",
        "alpha5",
        "a5",
        "theta6",
        "d6",
        "tool.x",
        "tool.y",
        "tool.z",
        "tool.rx",
        "tool.ry",
        "tool.rz",
    ]
    assert PUMA.parameter_names() == expected
    assert PUMA.n_parameters == 37


def test_puma_at_zero_is_the_L_with_forearm_up():
    T = fk(PUMA, np.zeros(6))
    # upper arm 431.8 along world x, elbow offset -20.32, shoulder offset 149.09 along +y,
    # forearm 433.07 and peg 175 up from the 660 mm shoulder.
    np.testing.assert_allclose(T[:3, 3], [431.8 - 20.32, 149.09, 660 + 433.07 + 175], atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)


@pytest.mark.parametrize("j", range(37))
def test_observation_matrix_matches_central_differences(j):
    H = observation_matrix(PUMA, Q)

    def model_with(h):
        x = np.zeros(37)
        x[j] = h
        return perturb(PUMA, x)

    fd = _fd_small_motion(PUMA, model_with, Q, 1e-6)
    scale = max(np.abs(fd).max(), 1.0)
    assert np.abs(H[:, :, j] - fd).max() <= 1e-6 * scale


@pytest.mark.parametrize("frame", ["world", "tool"])
def test_jacobian_matches_central_differences(frame):
    J = jacobian(PUMA, Q, frame=frame)
    T0 = fk(PUMA, Q)
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = 1e-6
        Tp, Tm = fk(PUMA, Q + dq), fk(PUMA, Q - dq)
        if frame == "world":
            v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / 2e-6
            dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / 2e-6 @ T0[:, :3, :3].swapaxes(1, 2)
        else:
            tw = (small_motion(inv(T0) @ Tp) - small_motion(inv(T0) @ Tm)) / 2e-6
            v, dR = tw[:, :3], None
        np.testing.assert_allclose(J[:, :3, i], v, atol=1e-5)
        if dR is not None:
            w = np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], axis=-1)
            np.testing.assert_allclose(J[:, 3:, i], w, atol=1e-6)
        else:
            np.testing.assert_allclose(J[:, 3:, i], tw[:, 3:], atol=1e-6)


def _generic_arm() -> RobotModel:
    rows = [
        {"alpha": 0, "a": 0, "theta": 10, "d": 300, "type": "R"},
        {"alpha": -90, "a": 50, "theta": 0, "d": 100, "type": "P", "limits": [0, 400]},
        {"alpha": 0, "a": 250, "beta": 1.5, "theta": -20, "d": 12},
        {"alpha": 45, "a": 0, "theta": 0, "d": 80},
    ]
    return RobotModel.from_table(
        rows, base=trans(100, -50, 20) @ rotz(0.3), tool=trans(0, 10, 60) @ rotx(0.2)
    )


@pytest.mark.parametrize("arm", ["puma", "generic"])
def test_the_world_tip_observation_matrix_is_the_tool_frame_h_position_rows_rotated(arm):
    model = PUMA if arm == "puma" else _generic_arm()
    q = Q if arm == "puma" else RNG.uniform(-1, 1, size=(25, 4)) * [2, 150, 2, 2]
    tip, J = tip_observation_matrix(model, q)
    T = fk(model, q)
    np.testing.assert_array_equal(tip, T[:, :3, 3])
    expected = T[:, :3, :3] @ observation_matrix(model, q)[:, :3]
    np.testing.assert_allclose(J, expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    tip1, J1 = tip_observation_matrix(model, q[3])
    np.testing.assert_array_equal(tip1, tip[3])
    np.testing.assert_array_equal(J1, J[3])


def test_single_and_batched_calls_agree():
    Tb = fk(PUMA, Q)
    Jb = jacobian(PUMA, Q)
    Hb = observation_matrix(PUMA, Q)
    for k in (0, 17, 39):
        np.testing.assert_array_equal(fk(PUMA, Q[k]), Tb[k])
        np.testing.assert_array_equal(jacobian(PUMA, Q[k]), Jb[k])
        np.testing.assert_array_equal(observation_matrix(PUMA, Q[k]), Hb[k])


def test_frames_end_with_the_tool_pose():
    F = fk_frames(PUMA, Q)
    assert F.shape == (40, 8, 4, 4)
    np.testing.assert_array_equal(F[:, -1], fk(PUMA, Q))
    np.testing.assert_allclose(F[:, 0], np.broadcast_to(PUMA.base, (40, 4, 4)))


def _independent_mdh_fk(rows, types, base, tool, q):
    """Link by link with explicit elementary transforms, as the textbook writes it."""
    T = base.copy()
    for row, t, qi in zip(rows, types, q, strict=True):
        theta = np.radians(row["theta"]) + (qi if t == "R" else 0.0)
        d = row["d"] + (qi if t == "P" else 0.0)
        T = T @ rotx(np.radians(row["alpha"])) @ trans(row["a"], 0, 0)
        if "beta" in row:
            c, s = np.cos(np.radians(row["beta"])), np.sin(np.radians(row["beta"]))
            T = T @ np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])
        T = T @ rotz(theta) @ trans(0, 0, d)
    return T @ tool


def test_generic_arm_with_prismatic_joint_matches_independent_fk():
    rows = [
        {"alpha": 0, "a": 0, "theta": 10, "d": 300, "type": "R"},
        {"alpha": -90, "a": 50, "theta": 0, "d": 100, "type": "P", "limits": [0, 400]},
        {"alpha": 0, "a": 250, "beta": 1.5, "theta": -20, "d": 12},
        {"alpha": 45, "a": 0, "theta": 0, "d": 80},
    ]
    base = trans(100, -50, 20) @ rotz(0.3)
    tool = trans(0, 10, 60) @ rotx(0.2)
    arm = RobotModel.from_table(rows, base=base, tool=tool)
    assert arm.joint_types == ("R", "P", "R", "R")
    assert "beta2" in arm.parameter_names()
    qs = RNG.uniform(-1, 1, size=(25, 4)) * [2, 150, 2, 2]
    for q in qs:
        expected = _independent_mdh_fk(rows, arm.joint_types, base, tool, q)
        np.testing.assert_allclose(fk(arm, q), expected, atol=1e-9)
    # H of the generic arm against finite differences too, prismatic column included
    H = observation_matrix(arm, qs)
    for j in range(arm.n_parameters):

        def model_with(h, j=j):
            x = np.zeros(arm.n_parameters)
            x[j] = h
            return perturb(arm, x)

        fd = _fd_small_motion(arm, model_with, qs, 1e-6)
        assert np.abs(H[:, :, j] - fd).max() <= 1e-6 * max(np.abs(fd).max(), 1.0)


@pytest.mark.parametrize(
    ("bad", "words"),
    [
        (np.zeros(5), "q must have shape (6,) or (N, 6), got (5,)"),
        (np.full(6, np.nan), "q contains NaN or infinity"),
        (np.zeros((3, 7)), "q must have shape (6,) or (N, 6), got (3, 7)"),
        (np.array([0, 0, np.inf, 0, 0, 0]), "q contains NaN or infinity"),
    ],
)
def test_bad_joint_input_is_a_value_error_naming_the_shape_or_the_non_finite_value(bad, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        fk(PUMA, bad)


def test_perturb_rejects_wrong_length():
    with pytest.raises(ValueError, match="37"):
        perturb(PUMA, np.zeros(36))


@pytest.mark.parametrize(
    ("row", "words"),
    [
        ({"alpha": "x", "a": 0, "theta": 0, "d": 0}, "row 1: alpha must be a number, got 'x'"),
        ({"alpha": 0, "a": None, "theta": 0, "d": 0}, "row 1: a must be a number, got None"),
        ({"alpha": 0, "a": 0, "theta": float("nan"), "d": 0}, "row 1: theta must be finite"),
        (7, "row 1: expected alpha, a, theta and d by name, got 7"),
    ],
)
def test_a_table_row_that_is_not_numbers_by_name_is_refused_naming_the_row_and_key(row, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        RobotModel.from_table([row])


def test_a_table_of_numpy_numbers_is_accepted():
    row = {"alpha": np.float64(90.0), "a": np.int64(0), "theta": 0, "d": np.float32(10.0)}
    assert RobotModel.from_table([row]).links[0].d_mm == 10.0


def test_a_batch_larger_than_one_pass_gives_each_configuration_its_own_pose_and_jacobian():
    # Long batches go down the chain in blocks; every block boundary must be seamless.
    rng = np.random.default_rng(5)
    q = rng.uniform(-np.pi, np.pi, size=(2600, 6))
    T, J = fk(PUMA, q), jacobian(PUMA, q, frame="tool")
    for k in (0, 1023, 1024, 2047, 2048, 2599):
        np.testing.assert_allclose(fk(PUMA, q[k]), T[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(jacobian(PUMA, q[k], frame="tool"), J[k], rtol=0, atol=1e-9)
