"""The calibration plate: frames as CELL.md gives them and the vectorised contact geometry."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rclang.kinematics.transforms import trans
from rclang.sim import mark_frame, mark_world, plate_frame
from rclang.sim.plate import MARK_DEPTH_MM, MARK_RADIUS_MM, Seat, mark_apex_world, plate_contact


def test_plate_frame_sits_at_the_grid_centre_on_the_top_surface_with_world_axes():
    np.testing.assert_allclose(plate_frame(), trans(500.0, 0.0, 200.0))


@pytest.mark.parametrize(("i", "j"), [(0, 0), (3, 3), (6, 1), (2, 5)])
def test_mark_frames_have_the_apex_as_origin_and_z_into_the_plate(i, j):
    M = mark_world(i, j)
    np.testing.assert_allclose(M, plate_frame() @ mark_frame(i, j))
    np.testing.assert_allclose(M[:3, 3], [500 + 75.0 * (i - 3), 75.0 * (j - 3), 200.0 - 12.0])
    np.testing.assert_allclose(M[:3, 2], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(M[:3, 0], [1, 0, 0], atol=1e-15)
    surface = (M @ [0.0, 0.0, -MARK_DEPTH_MM, 1.0])[:3]
    assert surface[2] == pytest.approx(200.0)
    assert pytest.approx(12.0) == MARK_DEPTH_MM and MARK_RADIUS_MM == 12.0


@pytest.mark.parametrize(
    ("bad", "words"),
    [
        ((7, 0), "mark index i=7 is outside 0..6"),
        ((-1, 2), "mark index i=-1 is outside 0..6"),
        ((1.5, 2), "mark index i must be an integer, got 1.5"),
        ((True, 1), "mark index i must be an integer, got True"),
    ],
)
def test_mark_indices_outside_the_grid_or_not_whole_numbers_are_refused(bad, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        mark_frame(*bad)


def test_plate_contact_gives_the_depth_and_normal_at_known_points():
    apex = mark_apex_world(4, 2)
    r = np.array([1.0, 0.0, 0.0])
    points = np.array(
        [
            [537.5, 37.5, 205.0],  # above the surface between marks
            [537.5, 37.5, 199.0],  # 1 mm into the surface
            apex + np.array([0.0, 0.0, 5.0]),  # in the cone's void
            apex + 6.0 * r + np.array([0.0, 0.0, 6.0 - np.sqrt(2) * 0.5]),  # 0.5 mm into the wall
            apex - np.array([0.0, 0.0, 0.3]),  # 0.3 mm beyond the apex
        ]
    )
    c = plate_contact(points)
    np.testing.assert_allclose(c.depth_mm, [-5.0, 1.0, -5.0 / np.sqrt(2), 0.5, 0.3], atol=1e-12)
    np.testing.assert_allclose(c.normal[1], [0, 0, 1])
    np.testing.assert_allclose(c.normal[3], [-1 / np.sqrt(2), 0, 1 / np.sqrt(2)])
    np.testing.assert_allclose(c.normal[4], [0, 0, 1])
    assert list(c.in_dimple) == [False, False, True, True, True]
    assert c.mark[3].tolist() == [4, 2]


def test_a_seat_shifts_only_its_own_mark():
    offset = np.array([0.1, -0.05, 0.02])
    seat = Seat((4, 2), offset)
    here, there = mark_apex_world(4, 2), mark_apex_world(1, 1)
    c = plate_contact(np.array([here + offset, there]), seat)
    np.testing.assert_allclose(c.depth_mm, [0.0, 0.0], atol=1e-12)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    x=st.floats(-20, 20),
    y=st.floats(-20, 20),
    z=st.floats(-14, 3),
    i=st.integers(0, 6),
    j=st.integers(0, 6),
)
def test_moving_a_point_along_its_normal_reduces_its_penetration_by_as_much(x, y, z, i, j):
    p = mark_world(i, j)[:3, 3] + [x, y, MARK_DEPTH_MM + z]
    c = plate_contact(p[None])
    eps = 1e-4
    moved = plate_contact(p[None] + eps * c.normal)
    if c.depth_mm[0] > 1e-3:  # inside the solid, where forces act
        assert moved.depth_mm[0] == pytest.approx(c.depth_mm[0] - eps, abs=1e-8)


def test_contact_geometry_is_vectorised_as_it_is_pointwise():
    rng = np.random.default_rng(0)
    P = mark_apex_world(3, 3) + rng.uniform(-30, 30, size=(200, 3))
    batch = plate_contact(P)
    single = [plate_contact(p[None]) for p in P[:20]]
    np.testing.assert_allclose(batch.depth_mm[:20], [s.depth_mm[0] for s in single])
    np.testing.assert_allclose(batch.normal[:20], [s.normal[0] for s in single])
