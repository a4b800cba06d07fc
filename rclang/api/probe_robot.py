"""The probe routine's motions over any controller: `CellProbe` implements `calibration.probe`'s
`ProbeRobot` with the planner, a guarded controller and an instrument.

Every motion is planned whole from the arm's present state and executed on the controller's
virtual clock. Moving between two points near the plate goes up, across and down: the tip rises
straight to `clear_mm` above the plate's surface, crosses (checked: the nominal tip stays at least
`margin_mm` above the surface wherever it is over the plate), and comes down onto the goal. A
crossing that would dip toward the plate goes, in the same arm configuration, along a straight
line at the clear height, else (a change of arm configuration swings the arm) by `home`, the
controller's position clear of the plate. The short vertical legs are not checked: they
run along the marks' axes, inside the dimples' cones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..calibration.design import CLEAR_ABOVE_SURFACE_MM
from ..controller import (
    Collision,
    GuardCondition,
    JointLimit,
    MotionError,
    Singular,
    Unreachable,
    capabilities,
)
from ..controller.planner import MotionState, plan_joint, plan_line, plan_to_pose
from ..kinematics import Config, RobotModel, fk, ik_nominal
from ..kinematics.transforms import so3_log

__all__ = ["CellProbe", "PlateZone", "Reached"]

#: Rise to this height above the plate's surface before crossing to another point (the pose
#: design checks the way up to it).
CLEAR_MM = CLEAR_ABOVE_SURFACE_MM
#: A crossing keeps the nominal tip at least this far above the surface over the plate.
MARGIN_MM = 20.0
#: ... with the tool turned by less than this ...
TURN_RAD = np.radians(1.0)
#: ... and not more than this lower (a correction of a few mm at the same point).
LOWER_MM = 1.0
#: Fractions of the way to a guarded motion's goal tried when the goal is beyond a joint limit.
SHORTEN = (1.0, 0.95, 0.9, 0.85)
#: A goal this close sideways to the tip (in the same configuration) is reached directly: backing
#: off a mark along its axis, or correcting the tip at the same point.
VERTICAL_XY_MM = 15.0


@dataclass(frozen=True)
class PlateZone:
    """Where the plate is: its world frame (z up out of the surface) and its half sizes (mm)."""

    frame: np.ndarray
    half_x_mm: float
    half_y_mm: float

    def height_mm(self, points: np.ndarray) -> np.ndarray:
        """Height above the surface (N,) of world points (N, 3); +inf beside the plate."""
        local = (points - self.frame[:3, 3]) @ self.frame[:3, :3]
        over = (np.abs(local[:, 0]) <= self.half_x_mm + MARGIN_MM) & (
            np.abs(local[:, 1]) <= self.half_y_mm + MARGIN_MM
        )
        return np.where(over, local[:, 2], np.inf)


@dataclass(frozen=True, eq=False)
class Reached:
    """How a motion to a goal ended: `triggered` (a guard stopped it, the tip in `contact` or
    not), `seated` (the controller seated the tool in a mark after a force stop), the `wrench`
    samples (K, 6) of the last leg and the controller's `note`."""

    triggered: bool
    seated: bool
    contact: bool
    wrench: np.ndarray
    note: str = ""


class CellProbe:
    """`ProbeRobot` over a controller with guarded execution and an instrument.

    `model` is the nominal model with the probe tool (default: the controller's); `plate` where
    the plate lies; `home` joints clear of the plate.
    """

    def __init__(self, controller, plate: PlateZone, home, *, model: RobotModel | None = None):
        missing = {"guard", "instrument"} - capabilities(controller)
        if missing:
            raise TypeError(
                f"calibration needs a controller with guarded execution and an instrument; "
                f"this one lacks {', '.join(sorted(missing))}"
            )
        self.controller = controller
        self.model = controller.model if model is None else model
        self.plate = plate
        self.home = np.array(home, dtype=float)

    # ----- the ProbeRobot protocol ------------------------------------------------------------

    def move_to(self, T: np.ndarray, config: str) -> None:
        """Nominal move of the tool to the world pose T in `config` (up, across, down)."""
        self.reach(T, config)

    def guarded_move(self, T: np.ndarray, guard) -> Reached:
        """A straight line from where the arm is toward T, stopping on the guard.

        Where the line's end needs a joint beyond its limits it aims at a point short of T on the
        same line (down to `SHORTEN[-1]` of the way): the guard normally stops it before.
        """
        conditions = tuple(GuardCondition(*g) for g in guard)
        here = fk(self.model, self.joints())
        for f in SHORTEN:
            goal = np.array(T, dtype=float)
            goal[:3, 3] = here[:3, 3] + f * (goal[:3, 3] - here[:3, 3])
            try:
                plan = plan_line(self.model, self._state(), goal, label="probe")
            except JointLimit:
                if f == SHORTEN[-1]:
                    raise
                continue
            return self._execute(plan.trajectory, conditions)
        raise AssertionError("unreachable")  # the loop returns or raises

    def joints(self) -> np.ndarray:
        return np.asarray(self.controller.joints(), dtype=float)

    def measure_tip(self) -> np.ndarray:
        return np.asarray(self.controller.measure_tip(), dtype=float)

    # ----- motions ----------------------------------------------------------------------------

    def reach(
        self, T: np.ndarray, config: str, *, calibrated: RobotModel | None = None, guard=()
    ) -> Reached:
        """Move the tool to the world pose T in `config`: up, across, and down a straight line
        onto T. With `calibrated` (the calibrated robot) that line uses the precise inverse
        kinematics. `guard` (any-of `GuardCondition`s) watches the last leg."""
        here = fk(self.model, self.joints())
        same = self._config_now() == Config.coerce(config)
        up_close = (
            np.linalg.norm(T[:2, 3] - here[:2, 3]) < VERTICAL_XY_MM
            and T[2, 3] >= here[2, 3] - LOWER_MM
            and np.linalg.norm(so3_log(here[:3, :3].T @ T[:3, :3])) < TURN_RAD
        )
        if not (same and up_close):
            self._lift()
            self._cross(self._raised(T, config))
        plan = plan_line(self.model, self._state(), T, calibrated=calibrated, label="calibrate")
        return self._execute(plan.trajectory, tuple(guard))

    def park(self) -> str:
        """Rise clear of the plate and go to `home`; "" once there, else why not (the arm is
        then left where the failed leg left it)."""
        try:
            self._lift()
            self._cross(plan_joint(self.model, self._state(), self.home, label="calibrate"))
        except MotionError as e:
            return f"the arm could not return to its home position: {e.kind}: {e}"
        return ""

    # ----- the legs ---------------------------------------------------------------------------

    def _lift(self) -> None:
        """Straight up along the world z to `CLEAR_MM` above the surface, where that is out of
        reach to `MARGIN_MM`, else as far up as the limits let the line go (nine tenths of the
        way to where it would fail); nothing if the tip is that high already."""
        here = fk(self.model, self.joints())
        height = self.plate.height_mm(here[None, :3, 3])[0]
        rises = [CLEAR_MM - height, MARGIN_MM - height]
        shortened = False
        while rises and rises[0] > 0.0:
            up = here.copy()
            up[2, 3] += rises.pop(0)
            try:
                plan = plan_line(self.model, self._state(), up, label="calibrate")
            except (JointLimit, Unreachable, Singular) as e:
                fraction = e.details.get("fraction")
                if not (rises or shortened) and fraction is not None and fraction > 0.1:
                    rises.append(0.9 * fraction * (up[2, 3] - here[2, 3]))
                    shortened = True
                continue
            self._execute(plan.trajectory, ())
            return

    def _raised(self, T: np.ndarray, config):
        """A joint motion to T raised to `CLEAR_MM` above the surface (or `MARGIN_MM`, or T
        itself when it is higher) in `config`, the wrist joints placed (by turns of 2π) nearest
        the middle of their ranges, so the legs that follow keep away from their limits."""
        surface = self.plate.frame[2, 3]
        middle = self.joints()
        middle[3:] = self.model.joint_limits[3:].mean(axis=1)
        for height in (CLEAR_MM, MARGIN_MM):
            up = np.array(T, dtype=float)
            up[2, 3] = max(up[2, 3], surface + height)
            solved = ik_nominal(self.model, up, config=config, near=middle)
            if solved.ok:
                return plan_joint(self.model, self._state(), solved.q, label="calibrate")
            if height == MARGIN_MM:
                # the planner's own inverse kinematics names the failure
                return plan_to_pose(self.model, self._state(), up, config=config)
        raise AssertionError("unreachable")  # the loop returns or raises

    def _cross(self, plan) -> None:
        """Run a joint motion across the plate if it keeps clear of it; else, in the same arm
        configuration, a straight line to where it ends (level, at the height the legs rise
        to: it cannot dip) if the line arrives at the same joints; else go by `home`."""
        if self._clear(plan.trajectory.q):
            self._execute(plan.trajectory, ())
            return
        goal = plan.end_q
        if Config.of(self.model, goal) == self._config_now():
            try:
                line = plan_line(self.model, self._state(), fk(self.model, goal), label="calibrate")
            except MotionError:
                line = None
            # ... ending on the joint plan's joints: the wrist placed as the pose design expects
            same_end = line is not None and np.allclose(line.end_q, goal, atol=1e-6)
            if same_end and self._clear(line.trajectory.q):
                self._execute(line.trajectory, ())
                return
        for q in (self.home, goal):
            leg = plan_joint(self.model, self._state(), q, label="calibrate")
            if not self._clear(leg.trajectory.q):
                raise Collision(
                    "no clear way across the plate: even by the home position the tip would "
                    f"come within {MARGIN_MM:g} mm of the surface",
                    goal=goal,
                )
            self._execute(leg.trajectory, ())

    def _clear(self, q: np.ndarray) -> bool:
        """The nominal tip never comes nearer the plate than `MARGIN_MM`, or than the crossing's
        own ends (less a millimetre) where one of them is nearer."""
        h = self.plate.height_mm(fk(self.model, q)[:, :3, 3])
        return bool(np.all(h >= min(MARGIN_MM, h[0] - 1.0, h[-1] - 1.0)))

    def _config_now(self) -> Config:
        return Config.of(self.model, self.joints())

    def _state(self) -> MotionState:
        return MotionState.at_rest(self.joints(), self.controller.now())

    def _execute(self, trajectory, guard: tuple[GuardCondition, ...]) -> Reached:
        if guard:
            done = self.controller.execute(trajectory, guard)
        else:
            done = self.controller.execute(trajectory)
        wrench = np.zeros((0, 6)) if done.wrench is None else np.asarray(done.wrench)
        return Reached(
            triggered=done.triggered is not None,
            seated=bool(done.seated),
            contact=bool(done.contact),
            wrench=wrench,
            note=done.note,
        )
