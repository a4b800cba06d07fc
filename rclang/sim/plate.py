"""The calibration plate (CELL.md): a horizontal slab with a 7 x 7 grid of conical index marks.

Frames:

- `PLATE` (`plate_frame()`): origin at the grid centre on the top surface, world (500, 0, 200) mm,
  axes parallel to the world's (z up, out of the plate).
- `mark(i, j)` (`mark_frame(i, j)`, relative to `PLATE`), 0-based, i along the plate's x: origin
  at the cone's apex (the seat point), 12 mm below the surface, z *into* the plate (the frame is
  `PLATE`'s turned 180° about x), so the surface is the plane z = -12 mm of the mark frame and
  `PLATE · mark(i, j)` is a pose with the tool's z pointing down onto the mark.

The plate is 600 x 600 mm (the grid spans ±225 mm) and 25 mm thick. The geometry functions take
points (N, 3) in world mm and are vectorised: `plate_contact` gives every point's signed
penetration into the solid plate (positive inside) and the unit normal that pushes it out.
Only the plate is solid in this cell; the robot's links are not checked against it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.transforms import rotx, trans

__all__ = [
    "GRID_SIZE",
    "MARK_CONE_HALF_ANGLE_RAD",
    "MARK_DEPTH_MM",
    "MARK_PITCH_MM",
    "MARK_RADIUS_MM",
    "PLATE_CENTRE_WORLD_MM",
    "PLATE_HALF_SIZE_MM",
    "PLATE_THICKNESS_MM",
    "PlateContact",
    "Seat",
    "mark_apex_world",
    "mark_frame",
    "mark_world",
    "plate_contact",
    "plate_frame",
    "plate_top_corners_world",
]

PLATE_CENTRE_WORLD_MM = (500.0, 0.0, 200.0)
GRID_SIZE = 7
MARK_PITCH_MM = 75.0
MARK_RADIUS_MM = 12.0
MARK_CONE_HALF_ANGLE_RAD = np.radians(45.0)
MARK_DEPTH_MM = MARK_RADIUS_MM / np.tan(MARK_CONE_HALF_ANGLE_RAD)
PLATE_HALF_SIZE_MM = 300.0
PLATE_THICKNESS_MM = 25.0

_CENTRE_INDEX = (GRID_SIZE - 1) / 2


def plate_frame() -> np.ndarray:
    """`PLATE` in the world: (4, 4), origin at the grid centre on the top surface, z up."""
    return trans(*PLATE_CENTRE_WORLD_MM)


def plate_top_corners_world() -> np.ndarray:
    """The corners (4, 3) of the plate's top surface in the world, mm, in order around it."""
    h = PLATE_HALF_SIZE_MM
    around = np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    return around + np.asarray(PLATE_CENTRE_WORLD_MM)


def mark_index_problem(i: int, j: int) -> str | None:
    """Why whole numbers i, j name no mark (one outside 0..6), or None."""
    for name, k in (("i", i), ("j", j)):
        if not 0 <= k < GRID_SIZE:
            return f"mark index {name}={k} is outside 0..{GRID_SIZE - 1}"
    return None


def _check_index(i, j) -> tuple[int, int]:
    for name, k in (("i", i), ("j", j)):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
            raise ValueError(f"mark index {name} must be an integer, got {k!r}")
    problem = mark_index_problem(i, j)
    if problem is not None:
        raise ValueError(problem)
    return int(i), int(j)


def _mark_xy_plate(i, j) -> np.ndarray:
    """Mark centres in plate coordinates (mm), broadcasting over integer arrays i, j."""
    return np.stack(
        [
            (np.asarray(i) - _CENTRE_INDEX) * MARK_PITCH_MM,
            (np.asarray(j) - _CENTRE_INDEX) * MARK_PITCH_MM,
        ],
        axis=-1,
    )


def mark_frame(i: int, j: int) -> np.ndarray:
    """`mark(i, j)` relative to `PLATE`: origin at the apex, z into the plate. (4, 4), mm."""
    i, j = _check_index(i, j)
    x, y = _mark_xy_plate(i, j)
    return trans(x, y, -MARK_DEPTH_MM) @ rotx(np.pi)


def mark_world(i: int, j: int) -> np.ndarray:
    """The world pose of mark (i, j): `PLATE · mark(i, j)`."""
    return plate_frame() @ mark_frame(i, j)


def mark_apex_world(i: int, j: int) -> np.ndarray:
    """The world position (3,) of mark (i, j)'s seat point (the cone's apex), mm."""
    return mark_world(i, j)[:3, 3]


@dataclass(frozen=True)
class Seat:
    """A peg seated in mark (i, j) whose effective apex sits `offset_mm` (world, (3,)) from the
    drawn one: the seat's imperfection for this seating, which is the measurement noise.
    It stays in force until the tip leaves the dimple."""

    mark: tuple[int, int]
    offset_mm: np.ndarray


@dataclass(frozen=True, eq=False)
class PlateContact:
    """Contact geometry of N points against the plate, in world axes.

    `depth_mm` (N,): signed penetration, positive inside the solid. `normal` (N, 3): unit vector
    pushing the point out of the solid along the nearest surface. `mark` (N, 2): the nearest mark.
    `radial_mm` (N,): distance from that mark's axis. `height_mm` (N,): height above the top
    surface. `on_cone` (N,): the nearest surface is the mark's cone wall (or its apex) rather than
    a face of the slab.
    """

    depth_mm: np.ndarray
    normal: np.ndarray
    mark: np.ndarray
    radial_mm: np.ndarray
    height_mm: np.ndarray
    on_cone: np.ndarray

    @property
    def in_dimple(self) -> np.ndarray:
        """(N,) bool: below the surface, inside a mark's rim."""
        return (self.height_mm < 0.0) & (self.radial_mm < MARK_RADIUS_MM)


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 1e-12, v / np.where(n > 1e-12, n, 1.0), fallback)


def plate_contact(points_mm, seat: Seat | None = None) -> PlateContact:
    """Penetration of world points (N, 3) into the plate: the slab less the nearest mark's cone.

    The slab is the intersection of its six faces' half-spaces and a cone's void is removed from
    it, so the penetration is the smallest of the face depths and the cone-wall depth (positive
    inside all of them), and the normal is that surface's.
    """
    P = np.atleast_2d(np.asarray(points_mm, dtype=float))
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {np.shape(points_mm)}")
    F = plate_frame()
    R = F[:3, :3]
    local = (P - F[:3, 3]) @ R  # plate coordinates
    x, y, z = local.T

    mark = np.clip(np.rint(local[:, :2] / MARK_PITCH_MM + _CENTRE_INDEX), 0, GRID_SIZE - 1).astype(
        int
    )
    centre = _mark_xy_plate(mark[:, 0], mark[:, 1])
    apex_z = np.full(len(P), -MARK_DEPTH_MM)
    if seat is not None:
        seated = np.all(mark == seat.mark, axis=1)
        shift = np.asarray(seat.offset_mm, dtype=float) @ R
        centre = centre + np.where(seated[:, None], shift[:2], 0.0)
        apex_z = apex_z + np.where(seated, shift[2], 0.0)

    d_xy = local[:, :2] - centre
    r = np.hypot(d_xy[:, 0], d_xy[:, 1])
    h = z - apex_z
    r_hat = _unit(np.column_stack([d_xy, np.zeros(len(P))]), np.array([1.0, 0.0, 0.0]))
    s_phi, c_phi = np.sin(MARK_CONE_HALF_ANGLE_RAD), np.cos(MARK_CONE_HALF_ANGLE_RAD)
    # (r, h) against the cone's generator: beyond the apex along it, the apex is the nearest point.
    below_apex = r * s_phi + h * c_phi < 0.0
    wall_depth = r * c_phi - h * s_phi
    wall_normal = -c_phi * r_hat + np.array([0.0, 0.0, s_phi])
    to_apex = np.column_stack([-d_xy, -h])
    apex_depth = np.hypot(r, h)
    cone_depth = np.where(below_apex, apex_depth, wall_depth)
    cone_normal = np.where(
        below_apex[:, None], _unit(to_apex, np.array([0.0, 0.0, 1.0])), wall_normal
    )

    depths = np.column_stack(
        [
            -z,
            z + PLATE_THICKNESS_MM,
            PLATE_HALF_SIZE_MM - np.abs(x),
            PLATE_HALF_SIZE_MM - np.abs(y),
            cone_depth,
        ]
    )
    one = np.ones(len(P))
    zero = np.zeros(len(P))
    normals = np.stack(
        [
            np.column_stack([zero, zero, one]),
            np.column_stack([zero, zero, -one]),
            np.column_stack([np.where(x >= 0, 1.0, -1.0), zero, zero]),
            np.column_stack([zero, np.where(y >= 0, 1.0, -1.0), zero]),
            cone_normal,
        ],
        axis=1,
    )
    active = np.argmin(depths, axis=1)
    rows = np.arange(len(P))
    return PlateContact(
        depth_mm=depths[rows, active],
        normal=normals[rows, active] @ R.T,
        mark=mark,
        radial_mm=r,
        height_mm=z,
        on_cone=active == 4,
    )
