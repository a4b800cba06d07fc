"""The PUMA 560's joint convention against roboticstoolbox-python's, its limits and HOME."""

import numpy as np
import pytest

from rclang.kinematics import Config, fk, fk_frames, puma560, singularity_margins
from rclang.kinematics.puma import (
    PUMA560_HOME_RAD,
    PUMA560_JOINT_ACCEL_LIMITS_RAD_S2,
    PUMA560_JOINT_SPEED_LIMITS_RAD_S,
    PUMA560_LIMITS_DEG,
    RTB_PUMA560_QLIM_DEG,
    RTB_TO_TABLE_OFFSET_DEG,
    RTB_TO_TABLE_SIGN,
)

PUMA = puma560()
RNG = np.random.default_rng(560)

#: rtb's standard-DH structure (twists 90, 0, -90, 90, -90, 0°), its lengths replaced by Table 1's:
#: the shoulder 660 mm above the floor, a2, the whole shoulder offset d2 + d3 as rtb's d3, the elbow
#: offset -a3 as rtb's a3, d4.
RTB_ALPHA = np.radians([90.0, 0.0, -90.0, 90.0, -90.0, 0.0])
RTB_A_TABLE1 = np.array([0.0, 431.80, 20.32, 0.0, 0.0, 0.0])
RTB_D_TABLE1 = np.array([660.0, 0.0, 149.09, 433.07, 0.0, 0.0])


def standard_dh_frames(q, d, a, alpha):
    """Frames 0..6 of a standard-DH chain, Rz(θ)·Tz(d)·Tx(a)·Rx(α) per link, for q (6,)."""
    T = np.eye(4)
    frames = [T]
    for th, di, ai, al in zip(q, d, a, alpha, strict=True):
        c, s, ca, sa = np.cos(th), np.sin(th), np.cos(al), np.sin(al)
        A = np.array(
            [
                [c, -s * ca, s * sa, ai * c],
                [s, c * ca, -c * sa, ai * s],
                [0, sa, ca, di],
                [0, 0, 0, 1],
            ]
        )
        T = T @ A
        frames.append(T)
    return np.array(frames)


def to_table(q_rtb):
    return RTB_TO_TABLE_SIGN * q_rtb + np.radians(RTB_TO_TABLE_OFFSET_DEG)


def test_mapped_joints_give_the_same_axes_wrist_centre_and_flange():
    flange = PUMA.with_base_tool(tool=np.eye(4))
    for q_rtb in RNG.uniform(-np.pi, np.pi, size=(200, 6)):
        G = standard_dh_frames(q_rtb, RTB_D_TABLE1, RTB_A_TABLE1, RTB_ALPHA)
        F = fk_frames(flange, to_table(q_rtb))
        # rtb's joint i turns about z of its frame i-1; Table 1's about z of frame i.
        axes_rtb = G[0:6, :3, 2] * RTB_TO_TABLE_SIGN[:, None]
        np.testing.assert_allclose(F[1:7, :3, 2], axes_rtb, atol=1e-9)
        np.testing.assert_allclose(F[4, :3, 3], G[4, :3, 3], atol=1e-9)  # the wrist centre
        np.testing.assert_allclose(F[7], G[6], atol=1e-9)  # frame 6, the flange


def test_limits_are_rtb_qlim_through_the_mapping():
    mapped = np.sort(
        RTB_TO_TABLE_SIGN[:, None] * RTB_PUMA560_QLIM_DEG + RTB_TO_TABLE_OFFSET_DEG[:, None], axis=1
    )
    np.testing.assert_allclose(PUMA560_LIMITS_DEG, mapped)
    np.testing.assert_allclose(PUMA.joint_limits, np.radians(mapped))
    # A joint value within rtb's limits maps within ours, joint by joint.
    q_rtb = RNG.uniform(*np.radians(RTB_PUMA560_QLIM_DEG).T, size=(500, 6))
    q = to_table(q_rtb)
    assert np.all((q >= PUMA.joint_limits[:, 0] - 1e-12) & (q <= PUMA.joint_limits[:, 1] + 1e-12))


def test_home_is_clear_of_the_plate_inside_limits_and_away_from_singularities():
    T = fk(PUMA, PUMA560_HOME_RAD)
    plate_top_mm = 200.0
    assert T[2, 3] > plate_top_mm + 400.0
    assert T[2, 2] == pytest.approx(-1.0)  # the peg points down
    margins = np.minimum(
        PUMA560_HOME_RAD - PUMA.joint_limits[:, 0], PUMA.joint_limits[:, 1] - PUMA560_HOME_RAD
    )
    assert margins.min() >= np.radians(35.0) - 1e-12
    m = singularity_margins(PUMA, PUMA560_HOME_RAD)
    assert m.wrist > 0.5 and m.elbow_rad > np.radians(30.0) and m.shoulder_mm > 300.0
    assert Config.of(PUMA, PUMA560_HOME_RAD) == Config()


def test_speed_and_acceleration_limits_follow_the_cell_defaults():
    np.testing.assert_allclose(np.degrees(PUMA560_JOINT_SPEED_LIMITS_RAD_S), [100] * 3 + [200] * 3)
    assert np.all(PUMA560_JOINT_ACCEL_LIMITS_RAD_S2 > PUMA560_JOINT_SPEED_LIMITS_RAD_S)


def test_joint_axes_and_configurations_agree_with_roboticstoolbox_s_own_puma():
    rtb = pytest.importorskip("roboticstoolbox")
    robot = rtb.models.DH.Puma560()
    np.testing.assert_allclose(np.degrees(robot.qlim.T), RTB_PUMA560_QLIM_DEG, atol=1e-9)
    np.testing.assert_allclose([link.alpha for link in robot.links], RTB_ALPHA, atol=1e-12)
    flange = PUMA.with_base_tool(tool=np.eye(4))
    letters = {"r": "righty", "l": "lefty", "u": "above", "d": "below", "n": "noflip", "f": "flip"}
    for q_rtb in RNG.uniform(-2.5, 2.5, size=(20, 6)):
        # Axis directions do not depend on the lengths, so rtb's own model must agree exactly.
        A = robot.fkine_all(q_rtb).A
        F = fk_frames(flange, to_table(q_rtb))
        np.testing.assert_allclose(F[1:7, :3, 2], np.array(A[0:6])[:, :3, 2], atol=1e-9)
        T = robot.fkine(q_rtb)
        for code in ("run", "ruf", "rdn", "rdf", "lun", "luf", "ldn", "ldf"):
            sol = robot.ikine_a(T, code)
            if sol.success:
                want = Config(*(letters[c] for c in code))
                assert Config.of(PUMA, to_table(sol.q)) == want
