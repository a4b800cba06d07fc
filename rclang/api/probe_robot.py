"""The probe routine's motions over any controller: `CellProbe` implements `calibration.probe`'s
`ProbeRobot` with the planner, a guarded controller and an instrument.

Every motion is planned whole from the arm's present state and executed on the controller's
virtual clock. Moving between two points near the plate goes up, across and down: the tip rises
straight to `clear_mm` above the plate's surface, crosses (checked: the nominal tip stays at least
`margin_mm` above the surface wherever it is over the plate), and comes down onto the goal. A
crossing that would dip toward the plate (a change of arm configuration swings the arm) goes by
`home`, the controller's position clear of the plate. The short vertical legs are not checked: they
run along the marks' axes, inside the dimples' cones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..controller import (
    Collision,
    GuardCondition,
    JointLimit,
    NotConverged,
    Singular,
    Unreachable,
    capabilities,
)
from ..controller.planner import MotionState, plan_joint
from ..kinematics import Config, RobotModel, fk, ik_nominal, ik_precise

__all__ = ["CellProbe", "PlateZone", "Reached"]

#: Rise to this height above the plate's surface before crossing to another point.
CLEAR_MM = 60.0
#: A crossing keeps the nominal tip at least this far above the surface over the plate.
MARGIN_MM = 20.0
#: ... and not more than this lower (a correction of a few mm at the same point).
LOWER_MM = 1.0
#: Fractions of the way to a guarded motion's goal tried when the goal is beyond a joint limit.
SHORTEN = (1.0, 0.95, 0.9, 0.85)
#: A goal this close sideways to the tip (and in the same configuration, higher) is reached
#: directly: backing off a mark along its axis.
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


def _ik_error(reason: str, T: np.ndarray, config: str, residual_mm: float = np.nan):
    where = f"the goal at ({T[0, 3]:.1f}, {T[1, 3]:.1f}, {T[2, 3]:.1f}) mm in {config}"
    if reason in ("too_far", "too_close"):
        return Unreachable(f"{where} is out of reach ({reason.replace('_', ' ')})", reason=reason)
    if reason == "joint_limit":
        return JointLimit(f"{where} needs a joint beyond its limits", goal=T)
    if reason.endswith("_singular"):
        which = reason.removesuffix("_singular")
        return Singular(f"{where} is at the {which} singularity", which=which, goal=T)
    return NotConverged(
        f"the precise inverse kinematics did not converge for {where} "
        f"(residual {residual_mm:.3g} mm)",
        residual_mm=residual_mm,
        goal=T,
    )


class CellProbe:
    """`ProbeRobot` over a controller with guarded execution and an instrument.

    `model` is the nominal model with the probe tool (default: the controller's); `plate` where
    the plate lies; `home` joints clear of the plate (default: where the arm is now).
    """

    def __init__(self, controller, plate: PlateZone, *, model: RobotModel | None = None, home=None):
        missing = {"guard", "instrument"} - capabilities(controller)
        if missing:
            raise TypeError(
                f"calibration needs a controller with guarded execution and an instrument; "
                f"this one lacks {', '.join(sorted(missing))}"
            )
        self.controller = controller
        self.model = controller.model if model is None else model
        self.plate = plate
        self.home = np.array(controller.joints() if home is None else home, dtype=float)

    # ----- the ProbeRobot protocol ------------------------------------------------------------

    def move_to(self, T: np.ndarray, config: str) -> None:
        """Nominal move of the tool to the world pose T in `config` (up, across, down)."""
        self.reach(T, config)

    def guarded_move(self, T: np.ndarray, guard) -> Reached:
        """From where the arm is toward T in its present configuration, stopping on the guard.

        Where T itself needs a joint beyond its limits the motion aims at a point short of it on
        the way there (down to `SHORTEN[-1]` of the way): the guard normally stops it before.
        """
        conditions = tuple(GuardCondition(*g) for g in guard)
        here = fk(self.model, self.joints())
        for f in SHORTEN:
            goal = np.array(T, dtype=float)
            goal[:3, 3] = here[:3, 3] + f * (goal[:3, 3] - here[:3, 3])
            try:
                q = self._solve(goal, self._config_now(), None)
            except JointLimit:
                if f == SHORTEN[-1]:
                    raise
                continue
            return self._run(q, conditions)
        raise AssertionError("unreachable")  # the loop returns or raises

    def joints(self) -> np.ndarray:
        return np.asarray(self.controller.joints(), dtype=float)

    def measure_tip(self) -> np.ndarray:
        return np.asarray(self.controller.measure_tip(), dtype=float)

    # ----- motions ----------------------------------------------------------------------------

    def reach(
        self, T: np.ndarray, config: str, *, calibrated: RobotModel | None = None, guard=()
    ) -> Reached:
        """Move the tool to the world pose T in `config`; with `calibrated` (the calibrated
        robot) the goal's joints come from the precise inverse kinematics. `guard` (any-of
        `GuardCondition`s) watches the last leg, the one that comes down onto the goal."""
        here = fk(self.model, self.joints())
        q_goal = self._solve(T, config, calibrated)
        same = str(self._config_now()) == str(Config.coerce(config))
        up_close = (
            np.linalg.norm(T[:2, 3] - here[:2, 3]) < VERTICAL_XY_MM
            and T[2, 3] >= here[2, 3] - LOWER_MM
        )
        if not (same and up_close):
            lifted_here = self._lift(here, self._config_now(), self.joints())
            if lifted_here is not None:
                self._run(lifted_here)
            lifted_goal = self._lift(T, config, q_goal)
            self._cross(q_goal if lifted_goal is None else lifted_goal)
        return self._run(q_goal, tuple(guard))

    def _lift(self, T: np.ndarray, config, near: np.ndarray) -> np.ndarray | None:
        """Joints with the tool as T but raised along the world z to `CLEAR_MM` above the
        surface, or, where that is out of reach, to `MARGIN_MM`; None if T is that high already."""
        surface = self.plate.frame[2, 3]
        for height in (CLEAR_MM, MARGIN_MM):
            if T[2, 3] >= surface + height:
                return None
            up = np.array(T, dtype=float)
            up[2, 3] = surface + height
            try:
                return self._solve(up, config, None, near=near)
            except (JointLimit, Unreachable, Singular):
                if height == MARGIN_MM:
                    raise
        raise AssertionError("unreachable")  # the loop returns or raises

    def park(self) -> None:
        """Rise clear of the plate and go to `home`."""
        lifted = self._lift(fk(self.model, self.joints()), self._config_now(), self.joints())
        if lifted is not None:
            self._run(lifted)
        self._cross(self.home)

    def _cross(self, q_goal: np.ndarray) -> None:
        plan = self._plan(q_goal)
        if self._clear(plan.trajectory.q):
            self._execute(plan.trajectory, ())
            return
        for q in (self.home, q_goal):
            plan = self._plan(q)
            if not self._clear(plan.trajectory.q):
                raise Collision(
                    "no clear way across the plate: the crossing by the home position would "
                    "bring the tip within "
                    f"{MARGIN_MM:g} mm of the surface",
                    goal=q_goal,
                )
            self._execute(plan.trajectory, ())

    def _clear(self, q: np.ndarray) -> bool:
        return bool(np.all(self.plate.height_mm(fk(self.model, q)[:, :3, 3]) >= MARGIN_MM))

    def _config_now(self) -> Config:
        return Config.of(self.model, self.joints())

    def _solve(self, T, config, calibrated: RobotModel | None, *, near=None) -> np.ndarray:
        near = self.joints() if near is None else near
        if calibrated is None:
            r = ik_nominal(self.model, T, config=config, near=near)
            if not r.ok:
                raise _ik_error(str(r.reason), T, str(config))
            return np.asarray(r.q)
        p = ik_precise(calibrated, T, nominal=self.model, config=config, near=near)
        if not p.ok:
            raise _ik_error(str(p.reason), T, str(config), float(p.position_residual_mm))
        return np.asarray(p.q)

    def _plan(self, q_goal: np.ndarray):
        start = MotionState.at_rest(self.joints(), self.controller.now())
        return plan_joint(self.model, start, q_goal, label="calibrate")

    def _run(self, q_goal: np.ndarray, guard: tuple[GuardCondition, ...] = ()) -> Reached:
        return self._execute(self._plan(q_goal).trajectory, guard)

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
