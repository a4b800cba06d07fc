"""validate_pose: what it refuses, and which check a refusal names for a caller's own words."""

import re

import numpy as np
import pytest

from rclang.kinematics.transforms import PoseError, rotz, trans, validate_pose

_REFLECTION = np.diag([-1.0, 1.0, 1.0, 1.0])


def _skewed() -> np.ndarray:
    T = rotz(0.3)
    T[0, 1] += 1e-3
    return T


def _last_row(row) -> np.ndarray:
    T = trans(1.0, 2.0, 3.0)
    T[3] = row
    return T


@pytest.mark.parametrize(
    ("pose", "check", "message"),
    [
        (np.eye(3), "shape", "goal must have shape (4, 4) or (N, 4, 4), got (3, 3)"),
        (trans(np.nan), "finite", "goal contains NaN or infinity"),
        (_last_row([0, 0, 1, 1]), "homogeneous", "goal is not homogeneous: its last row must be"),
        (_skewed(), "orthonormal", "goal has a rotation part that is not orthonormal"),
        (_REFLECTION, "right-handed", "goal has a rotation part that is not orthonormal"),
    ],
)
def test_a_refused_pose_names_the_first_check_it_fails(pose, check, message):
    with pytest.raises(PoseError, match=re.escape(message)) as refused:
        validate_pose(pose, name="goal")
    assert refused.value.check == check
    assert isinstance(refused.value, ValueError)


def test_a_rotation_refusal_says_how_far_the_columns_are_from_orthonormal():
    with pytest.raises(PoseError) as refused:
        validate_pose(np.stack([np.eye(4), _skewed()]))
    assert refused.value.off == pytest.approx(1e-3, rel=0.2)
    with pytest.raises(PoseError) as reflected:
        validate_pose(_REFLECTION)
    assert reflected.value.off == 0.0


def test_a_rigid_pose_and_a_stack_within_tolerance_pass_unchanged():
    T = rotz(0.3) @ trans(1.0, 2.0, 3.0)
    near = T.copy()
    near[3, 3] += 1e-9
    np.testing.assert_array_equal(validate_pose(T), T)
    np.testing.assert_array_equal(validate_pose(np.stack([T, near])), np.stack([T, near]))
