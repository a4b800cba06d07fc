"""docs/sim.md's reach over the plate, in the default configuration with the peg normal to it."""

import numpy as np

from rclang.api.advice import reaching_configurations
from rclang.controller import planner as pl
from rclang.kinematics import Config, ik_nominal, puma560
from rclang.kinematics.transforms import trans
from rclang.sim import mark_world
from rclang.sim.plate import MARK_DEPTH_MM

VALIDATION_HEIGHT_MM = 10.0
MARKS = [(i, j) for i in range(7) for j in range(7)]


def over_marks(height_mm: float):
    """The default configuration's solutions over all 49 marks, `height_mm` above the surface."""
    up = trans(0.0, 0.0, -(MARK_DEPTH_MM + height_mm))
    poses = np.array([mark_world(i, j) @ up for i, j in MARKS])
    return poses, ik_nominal(puma560(), poses, config="righty,above,noflip")


def test_at_the_validation_height_rows_0_and_1_pass_joint_4s_limit_but_for_row_1s_corners():
    _, r = over_marks(VALIDATION_HEIGHT_MM)
    limited = {m for m, reason, joint in zip(MARKS, r.reason, r.joint, strict=True)
               if reason == "joint_limit" and joint == 4}  # fmt: skip
    assert limited == {(i, j) for i in (0, 1) for j in range(7)} - {(1, 0), (1, 6)}
    assert all(reason == "ok" for m, reason in zip(MARKS, r.reason, strict=True) if m[0] >= 2)


def test_at_the_validation_height_the_refused_wrist_singularity_is_at_row_1s_corners():
    _, r = over_marks(VALIDATION_HEIGHT_MM)
    wrist = np.abs(np.sin(np.asarray(r.q)[:, 4]))
    reached = np.asarray(r.reason) == "ok"
    refused = {
        m for m, w, ok in zip(MARKS, wrist, reached, strict=True) if ok and w < pl.REFUSE_WRIST_SIN
    }
    assert refused == {(1, 0), (1, 6)}


def test_row_1s_corners_at_the_validation_height_one_in_lefty_the_other_in_no_configuration():
    up = trans(0.0, 0.0, -(MARK_DEPTH_MM + VALIDATION_HEIGHT_MM))
    model = puma560()
    assert reaching_configurations(model, mark_world(1, 0) @ up) == (Config("lefty"),)
    assert reaching_configurations(model, mark_world(1, 6) @ up) == ()
