"""Closed-form IK of the PUMA in Table 1's parameterization, configurations and singularities."""

import re

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from rclang.kinematics import (
    ALL_CONFIGS,
    IK_REASONS,
    Config,
    NoClosedForm,
    RobotModel,
    fk,
    fk_frames,
    ik_nominal,
    ik_solutions,
    puma560,
    singularity_margins,
    wrist_reach,
)
from rclang.kinematics.puma import PUMA560_ROWS
from rclang.kinematics.transforms import PoseError, rotx, roty, so3_log, trans

PUMA = puma560()
#: The same links with no joint limits in the way, so every branch is reachable.
FREE = RobotModel.from_table(
    [dict(r, limits=(-360.0, 360.0)) for r in PUMA560_ROWS], base=PUMA.base, tool=PUMA.tool
)


def away_from_singularities(model, q):
    """MATH.md section 8's numerical definition."""
    m = singularity_margins(model, q)
    return (m.wrist >= 0.1) & (m.elbow_rad >= np.radians(5.0)) & (m.shoulder_mm >= 50.0)


def random_reachable_joints(n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, size=(3 * n, 6))
    return q[away_from_singularities(FREE, q)][:n]


def pose_error(Ta, Tb):
    """Position (mm) and rotation (rad) differences; the angle through the log, which keeps
    precision for tiny rotations where an arccos of the trace would not."""
    Rd = np.swapaxes(Ta[..., :3, :3], -1, -2) @ Tb[..., :3, :3]
    return (
        np.linalg.norm(Ta[..., :3, 3] - Tb[..., :3, 3], axis=-1),
        np.linalg.norm(so3_log(Rd), axis=-1),
    )


# ----- Config -----------------------------------------------------------------------------------


def test_config_parse_accepts_any_order_and_whitespace():
    assert Config.parse(" flip , LEFTY below") == Config("lefty", "below", "flip")
    assert Config.parse("righty,above,noflip") == Config()
    assert str(Config("lefty", "above", "flip")) == "lefty,above,flip"


@pytest.mark.parametrize(
    ("text", "word"),
    [("righty,abov,noflip", "abov"), ("righty,above", "noflip"), ("righty,lefty,above", "lefty")],
)
def test_config_parse_names_the_bad_word(text, word):
    with pytest.raises(ValueError, match=word):
        Config.parse(text)


def test_all_configs_follow_the_documented_order():
    assert [c.index for c in ALL_CONFIGS] == list(range(8))
    assert ALL_CONFIGS[0] == Config("righty", "above", "noflip")
    assert ALL_CONFIGS[5] == Config("lefty", "above", "flip")


# ----- round trips ------------------------------------------------------------------------------


def test_fk_of_every_branch_reproduces_5000_poses_batched():
    q = random_reachable_joints(5000, seed=1)
    T = fk(FREE, q)
    sols = ik_solutions(FREE, T)
    assert [s.config[0] for s in sols] == list(ALL_CONFIGS)
    for b, sol in enumerate(sols):
        assert np.all(sol.ok), (b, np.unique(sol.reason))
        dp, dr = pose_error(fk(FREE, sol.q), T)
        assert dp.max() < 1e-9 and dr.max() < 1e-9
        assert np.all(Config.of(FREE, sol.q) == ALL_CONFIGS[b])
    # Exactly one branch gives back the joints the pose came from.
    found = np.zeros(len(q), dtype=int)
    for sol in sols:
        d = np.abs(np.angle(np.exp(1j * (sol.q - q)))).max(axis=1)
        found += d < 1e-7
    assert np.all(found == 1)


angles = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=150, derandomize=True, deadline=None)
@given(st.lists(angles, min_size=6, max_size=6))
def test_fk_of_ik_is_identity_for_all_eight_configurations(q):
    q = np.array(q)
    assume(away_from_singularities(FREE, q[None])[0])
    T = fk(FREE, q)
    for b, sol in enumerate(ik_solutions(FREE, T)):
        assert sol.ok and sol.reason == "ok"
        assert sol.config == ALL_CONFIGS[b] == Config.of(FREE, sol.q)
        dp, dr = pose_error(fk(FREE, sol.q), T)
        assert dp < 1e-9 and dr < 1e-9


def test_batched_ik_nominal_matches_single_calls():
    q = random_reachable_joints(50, seed=2)
    T = fk(PUMA, q)
    for cfg in ("righty,above,noflip", "lefty,below,flip"):
        batch = ik_nominal(PUMA, T, cfg)
        for k in range(0, 50, 7):
            one = ik_nominal(PUMA, T[k], cfg)
            assert one.reason == batch.reason[k] and one.ok == batch.ok[k]
            np.testing.assert_allclose(one.q, batch.q[k], atol=1e-12)
            assert one.config == batch.config[k] == Config.parse(cfg)


def test_near_picks_the_branch_the_joints_came_from_with_2pi_shifts():
    q = random_reachable_joints(200, seed=3)
    q = q[np.all((q >= PUMA.joint_limits[:, 0]) & (q <= PUMA.joint_limits[:, 1]), axis=1)]
    # Joint 6 spans more than a turn: its value and the value one turn away are both legal.
    q6_other = q[:, 5] + np.where(q[:, 5] > 0, -2 * np.pi, 2 * np.pi)
    in_limits = (q6_other >= PUMA.joint_limits[5, 0]) & (q6_other <= PUMA.joint_limits[5, 1])
    q[in_limits, 5] = q6_other[in_limits]
    res = ik_nominal(PUMA, fk(PUMA, q), near=q)
    assert np.all(res.ok)
    np.testing.assert_allclose(res.q, q, atol=1e-8)
    assert np.all(res.config == Config.of(PUMA, q))


def test_default_configuration_is_righty_above_noflip():
    T = fk(PUMA, np.radians([190.0, -40.0, 60.0, 10.0, -50.0, 30.0]))
    assert ik_nominal(PUMA, T).config == Config("righty", "above", "noflip")


# ----- reasons ----------------------------------------------------------------------------------


def _pose_at(p_world):
    return trans(*p_world) @ rotx(np.pi)


def test_a_point_beyond_reach_is_too_far_with_nan_joints():
    for sol in ik_solutions(PUMA, _pose_at((1500.0, 0.0, 660.0))):
        assert sol.reason == "too_far" and not sol.ok
        assert np.all(np.isnan(sol.q)) and sol.joint == 0


def test_a_point_inside_the_shoulder_cylinder_is_too_close():
    # The wrist centre can never come within |d2 + d3| = 149.09 mm of joint 1's axis.
    T = trans(50.0, 20.0, 900.0) @ trans(0, 0, 175.0)  # peg pointing up, wrist at (50, 20)
    for sol in ik_solutions(PUMA, T):
        assert sol.reason == "too_close" and not sol.ok


def test_a_point_beyond_reach_on_the_shoulder_axis_is_too_far_not_too_close():
    # Straight above joint 1's axis, inside the cylinder and out of reach: too far says what to do.
    for sol in ik_solutions(PUMA, _pose_at((0.0, 0.0, 3000.0))):
        assert sol.reason == "too_far" and not sol.ok


def test_joint_limit_names_the_joint_and_how_far_beyond():
    hi = PUMA.joint_limits[4, 1]
    q = np.array([np.pi, -1.2, 1.5, 0.3, hi + 0.05, 0.2])
    sol = ik_nominal(FREE, fk(FREE, q), near=q)
    np.testing.assert_allclose(sol.q, q, atol=1e-9)
    limited = ik_nominal(PUMA, fk(PUMA, q), sol.config)
    assert limited.reason == "joint_limit" and not limited.ok
    assert limited.joint == 5
    assert limited.margin == pytest.approx(-0.05, abs=1e-9)


def test_ok_results_report_the_tightest_joint_margin():
    q = np.radians([180.0, -90.0, 90.0, 0.0, 45.0, 0.0])
    sol = ik_nominal(PUMA, fk(PUMA, q), near=q)
    assert sol.ok
    margins = np.minimum(sol.q - PUMA.joint_limits[:, 0], PUMA.joint_limits[:, 1] - sol.q)
    assert sol.joint == np.argmin(margins) + 1 and sol.margin == pytest.approx(margins.min())


def test_wrist_singularity_returns_valid_joints_flagged_and_keeps_q4_from_near():
    q = np.array([np.pi, -1.0, 1.2, 0.4, 0.0, -0.3])
    T = fk(PUMA, q)
    same_arm = Config.of(PUMA, q)
    for sol in ik_solutions(PUMA, T):
        if (sol.config.shoulder, sol.config.elbow) == (same_arm.shoulder, same_arm.elbow):
            assert sol.reason == "wrist_singular" and not sol.ok
        dp, dr = pose_error(fk(PUMA, sol.q), T)
        assert dp < 1e-9 and dr < 1e-9
    res = ik_nominal(PUMA, T, same_arm, near=q)
    assert res.reason == "wrist_singular" and not res.ok
    np.testing.assert_allclose(res.q, q, atol=1e-9)
    assert ik_nominal(PUMA, T, same_arm).q[3] == 0.0


def test_elbow_singularity_is_flagged_at_the_stretched_arm():
    phi = np.arctan2(433.07, -20.32)  # θ3 of the stretched arm, about +92.7°
    assert np.degrees(phi) == pytest.approx(92.69, abs=0.01)
    q = np.array([np.pi, -1.0, phi, 0.4, 0.7, -0.3])
    res = ik_nominal(PUMA, fk(PUMA, q), near=q)
    assert res.reason == "elbow_singular"
    dp, dr = pose_error(fk(PUMA, res.q), fk(PUMA, q))
    assert dp < 1e-6 and dr < 1e-9


def test_reasons_come_from_the_one_vocabulary():
    q = random_reachable_joints(300, seed=4)
    res = ik_nominal(PUMA, fk(FREE, q))
    assert set(np.unique(res.reason)) <= set(IK_REASONS)


# ----- singularity margins ----------------------------------------------------------------------


def test_singularity_margins_measure_the_three_distances():
    q = random_reachable_joints(100, seed=5)
    m = singularity_margins(PUMA, q)
    np.testing.assert_allclose(m.wrist, np.abs(np.sin(q[:, 4])))
    phi = np.arctan2(433.07, -20.32)
    e = np.stack([q[:, 2] - phi, q[:, 2] - phi + np.pi], axis=1)
    np.testing.assert_allclose(m.elbow_rad, np.abs(np.angle(np.exp(1j * e))).min(axis=1))
    # ρ from the frames: the wrist centre's distance from joint 1's axis within the arm plane.
    F = fk_frames(PUMA, q)
    w = F[:, 4, :3, 3] - F[:, 1, :3, 3]
    r2 = np.sum(w[:, :2] ** 2, axis=1)  # joint 1's axis is the world's vertical through o1
    np.testing.assert_allclose(m.shoulder_mm, np.sqrt(r2 - 149.09**2), atol=1e-8)
    one = singularity_margins(PUMA, q[0])
    assert one.wrist == pytest.approx(m.wrist[0]) and isinstance(one.shoulder_mm, float)


def test_clear_of_needs_every_margin_at_least_the_given_one():
    m = singularity_margins(PUMA, random_reachable_joints(200, seed=6))
    thresholds = (np.median(m.wrist), np.median(m.elbow_rad), np.median(m.shoulder_mm))
    expected = (m.wrist >= thresholds[0]) & (m.elbow_rad >= thresholds[1])
    expected &= m.shoulder_mm >= thresholds[2]
    np.testing.assert_array_equal(m.clear_of(*thresholds), expected)
    assert 0 < expected.sum() < len(expected)


def test_folded_and_stretched_elbow_angles_have_zero_elbow_margin():
    for q3 in np.radians([92.6866, -87.3134]):
        m = singularity_margins(PUMA, np.array([0.0, 0.0, q3, 0.0, 1.0, 0.0]))
        assert m.elbow_rad < 1e-5


# ----- bad input and models without a closed form ----------------------------------------------


_NOT_ROTATION = "target pose has a rotation part that is not orthonormal and right-handed"


@pytest.mark.parametrize(
    ("T", "words"),
    [
        (np.full((4, 4), np.nan), "target pose contains NaN or infinity"),
        (np.eye(3), "target pose must have shape (4, 4) or (N, 4, 4), got (3, 3)"),
        (np.ones((2, 4, 3)), "target pose must have shape (4, 4) or (N, 4, 4), got (2, 4, 3)"),
        (np.diag([1.0, 1.0, 2.0, 1.0]), _NOT_ROTATION),
        (np.diag([1.0, 1.0, -1.0, 1.0]), _NOT_ROTATION),
        (np.where(np.eye(4) == 1, np.inf, 0.0), "target pose contains NaN or infinity"),
    ],
)
def test_a_bad_pose_is_a_pose_error_naming_what_is_wrong_with_it(T, words):
    with pytest.raises(PoseError, match=re.escape(words)):
        ik_nominal(PUMA, T)
    with pytest.raises(PoseError, match=re.escape(words)):
        ik_solutions(PUMA, T)


def test_bad_near_and_config_raise_value_error():
    T = fk(PUMA, np.radians([190.0, -40.0, 60.0, 10.0, -50.0, 30.0]))
    with pytest.raises(ValueError, match="near"):
        ik_nominal(PUMA, T, near=np.zeros(5))
    with pytest.raises(ValueError, match="uprigt"):
        ik_nominal(PUMA, T, "uprigt,above,flip")


@pytest.mark.parametrize(
    ("row", "key", "value", "word"),
    [(4, "a", 5.0, "a4"), (2, "alpha", 1.0, "alpha2"), (4, "d", 3.0, "d5"), (1, "a", 2.0, "a1")],
)
def test_a_model_without_the_puma_structure_has_no_closed_form(row, key, value, word):
    rows = [dict(r) for r in PUMA560_ROWS]
    rows[row][key] = value
    model = RobotModel.from_table(rows)
    with pytest.raises(NoClosedForm, match=word):
        ik_solutions(model, np.eye(4))
    # Near the structure (a calibrated arm), margins are still measured.
    assert singularity_margins(model, np.zeros(6)).shoulder_mm > 0.0


def test_margins_need_an_arm_near_the_puma_structure():
    rows = [dict(r) for r in PUMA560_ROWS]
    rows[2]["alpha"] = 30.0
    with pytest.raises(NoClosedForm, match="alpha2"):
        singularity_margins(RobotModel.from_table(rows), np.zeros(6))


def test_a_general_base_and_tool_are_stripped():
    base = trans(100.0, -50.0, 700.0) @ rotx(np.pi / 2) @ rotx(0.1)
    tool = trans(10.0, 5.0, 150.0) @ rotx(0.3)
    model = FREE.with_base_tool(base=base, tool=tool)
    q = random_reachable_joints(200, seed=6)
    T = fk(model, q)
    for sol in ik_solutions(model, T):
        dp, dr = pose_error(fk(model, sol.q), T)
        assert dp.max() < 1e-9 and dr.max() < 1e-9


def test_wrist_reach_measures_what_too_far_and_too_close_refuse():
    model = puma560()
    rng = np.random.default_rng(7)
    lower, upper = model.joint_limits[:, 0], model.joint_limits[:, 1]
    for q in rng.uniform(lower, upper, size=(20, 6)):
        r = wrist_reach(model, fk(model, q))
        assert r.least_mm - 1e-6 <= r.distance_mm <= r.most_mm + 1e-6
        assert r.from_axis_mm >= r.offset_mm - 1e-6
    far = wrist_reach(model, trans(2000.0, 0.0, 500.0))
    assert far.distance_mm > far.most_mm
    assert {str(s.reason) for s in ik_solutions(model, trans(2000.0, 0.0, 500.0))} == {"too_far"}
    inside = trans(0.0, 0.0, 900.0) @ roty(np.pi)
    assert wrist_reach(model, inside).from_axis_mm < wrist_reach(model, inside).offset_mm
    assert {str(s.reason) for s in ik_solutions(model, inside)} == {"too_close"}
