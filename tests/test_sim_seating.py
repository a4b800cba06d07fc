"""Seating a peg in a mark: tilted pegs at every azimuth seat from misses in every direction."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_support import NOMINAL, TRUE

from rclang.kinematics import fk, ik_precise
from rclang.kinematics.transforms import roty, rotz
from rclang.sim.plate import MARK_RADIUS_MM, Seat, mark_world, plate_contact
from rclang.sim.seating import SEAT_MAX_ITERATIONS, SEAT_MAX_STEP_MM, seat_peg

CONFIGS = tuple(
    f"{arm},{elbow},{wrist}"
    for arm in ("righty", "lefty")
    for elbow in ("above", "below")
    for wrist in ("noflip", "flip")
)
#: The touch's joints keep this far from their limits, so a seating ends for its own reasons.
LIMIT_MARGIN_RAD = np.radians(5.0)
#: What the guarded descent leaves: the tip pressed this far into the wall (5 N at 20 N/mm).
TOUCH_DEPTH_MM = 0.25


def _touch(mark, tilt_rad, azimuth_rad, miss_mm, miss_rad):
    """The true robot's joints where a descent along the mark's axis, offset sideways by `miss_mm`
    toward `miss_rad` (measured from the direction the peg leans, in the plate's plane), meets the
    cone's wall: the peg tilted `tilt_rad` from the plate's normal, leaning toward `azimuth_rad`
    (in the mark's frame)."""
    F = mark_world(*mark)
    pose = F @ rotz(azimuth_rad) @ roty(tilt_rad) @ rotz(-azimuth_rad)
    lean = F[:3, :3] @ np.array([np.cos(azimuth_rad + miss_rad), np.sin(azimuth_rad + miss_rad), 0])
    heights = np.linspace(MARK_RADIUS_MM + 20.0, -5.0, 3001)
    tips = F[:3, 3] + miss_mm * lean + heights[:, None] * np.array([0.0, 0.0, 1.0])
    k = int(np.argmax(plate_contact(tips).depth_mm > TOUCH_DEPTH_MM))
    pose[:3, 3] = tips[k]
    lo, hi = TRUE.joint_limits.T
    for config in CONFIGS:
        ik = ik_precise(TRUE, pose, nominal=NOMINAL, config=config)
        if ik.ok and np.all(ik.q > lo + LIMIT_MARGIN_RAD) and np.all(ik.q < hi - LIMIT_MARGIN_RAD):
            return ik.q
    pytest.skip(f"no configuration reaches mark {mark} with a margin at this tilt")


def _check_seated(mark, q_touch, seating, iterations):
    assert seating.ok, seating.note
    assert seating.iterations <= iterations
    T = fk(TRUE, seating.q)
    np.testing.assert_allclose(T[-1, :3, 3], mark_world(*mark)[:3, 3], atol=1e-5)
    np.testing.assert_allclose(T[-1, :3, :3], fk(TRUE, q_touch)[:3, :3], atol=1e-6)
    start = fk(TRUE, q_touch)[None, :3, 3]
    steps = np.linalg.norm(np.diff(np.concatenate([start, T[:, :3, 3]]), axis=0), axis=1)
    assert steps.max() <= SEAT_MAX_STEP_MM * 1.01  # the joints follow the step to first order


@pytest.mark.parametrize("mark", [(0, 0), (0, 6), (6, 3), (5, 2)])
@pytest.mark.parametrize("azimuth_deg", [0, 90, 180, 270])
def test_a_peg_tilted_30_deg_seats_from_a_6_mm_miss_toward_the_wall_it_leans_on(mark, azimuth_deg):
    # the hardest wall: the preload presses nearly square into it, a quarter of it along the wall
    q = _touch(mark, np.radians(30.0), np.radians(azimuth_deg), 6.0, 0.0)
    _check_seated(mark, q, seat_peg(TRUE, q, Seat(mark, np.zeros(3))), iterations=25)


@pytest.mark.parametrize("miss_deg", [45, 90, 135, 180, 225, 270, 315])
def test_a_peg_tilted_30_deg_seats_from_a_6_mm_miss_in_any_direction(miss_deg):
    q = _touch((0, 0), np.radians(30.0), np.radians(90.0), 6.0, np.radians(miss_deg))
    _check_seated((0, 0), q, seat_peg(TRUE, q, Seat((0, 0), np.zeros(3))), iterations=25)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(
    tilt_deg=st.floats(0.0, 30.0),
    azimuth_deg=st.floats(0.0, 360.0),
    miss_mm=st.floats(0.5, 8.0),
    miss_deg=st.floats(0.0, 360.0),
)
def test_seating_comes_to_rest_at_the_apex_well_within_its_iterations(
    tilt_deg, azimuth_deg, miss_mm, miss_deg
):
    q = _touch((4, 4), np.radians(tilt_deg), np.radians(azimuth_deg), miss_mm, np.radians(miss_deg))
    seating = seat_peg(TRUE, q, Seat((4, 4), np.zeros(3)))
    _check_seated((4, 4), q, seating, iterations=SEAT_MAX_ITERATIONS // 2)


def test_the_tip_slides_a_full_step_along_the_wall_however_steeply_the_peg_presses_on_it():
    q = _touch((5, 2), np.radians(30.0), 0.0, 6.0, 0.0)
    tips = fk(TRUE, seat_peg(TRUE, q, Seat((5, 2), np.zeros(3))).q)[:, :3, 3]
    slide = np.linalg.norm(np.diff(tips[:6], axis=0), axis=1)
    np.testing.assert_allclose(slide, SEAT_MAX_STEP_MM, rtol=0.02)


def test_a_seat_offset_moves_the_rest_point_with_it():
    offset = np.array([0.15, -0.1, 0.05])
    q = _touch((5, 2), np.radians(30.0), np.radians(180.0), 4.0, np.radians(30.0))
    seating = seat_peg(TRUE, q, Seat((5, 2), offset))
    assert seating.ok
    tip = fk(TRUE, seating.q[-1])[:3, 3]
    np.testing.assert_allclose(tip, mark_world(5, 2)[:3, 3] + offset, atol=1e-5)
