"""`rclang demo`: the nominal positioning error on the plate, as the simulated tracker measures it.

For 20 validation points (10 mm above the surface over plate marks, the peg normal to the plate)
the arm moves with the nominal model's inverse kinematics: a joint move to a clearance pose 100 mm
above the mark, then a guarded joint move down to the point (|force| > 2 N stops it, as CELL.md's
validation moves). The tracker then reads the true tip; the table lists the errors, max and RMS.
"""

from __future__ import annotations

import argparse
import sys

from .robot_args import UsageError, add_cell_arguments, check_cell_arguments

#: Validation marks: rows 3-6 (away from the wrist singularity that a vertical peg meets over
#: rows 1-2 and from joint 3's limit near row 0), columns 0, 1, 2, 4, 6.
VALIDATION_MARKS = tuple((i, j) for i in (3, 4, 5, 6) for j in (0, 1, 2, 4, 6))
VALIDATION_HEIGHT_MM = 10.0
CLEARANCE_HEIGHT_MM = 100.0
CONTACT_GUARD_N = 2.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_cell_arguments(
        parser, store=False, seed_help="seeds the tracker's measurement noise (default 0)"
    )


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..controller import GuardCondition, MotionError
    from ..controller.planner import MotionState, plan_joint
    from ..kinematics import ik_nominal
    from ..kinematics.transforms import trans
    from ..sim import SimulatedCell, mark_world
    from ..sim.plate import MARK_DEPTH_MM
    from .common import fail_usage

    try:
        check_cell_arguments(args)
    except UsageError as e:
        return fail_usage("demo", e)
    cell = SimulatedCell(truth=args.truth, truth_seed=args.truth_seed, seed=args.seed)
    guard = [GuardCondition("force_norm", ">", CONTACT_GUARD_N)]

    def above(i: int, j: int, height_mm: float) -> np.ndarray:
        return mark_world(i, j) @ trans(0.0, 0.0, -(MARK_DEPTH_MM + height_mm))

    def move(q_goal, guarded: bool):
        start = MotionState.at_rest(cell.joints(), cell.now())
        trajectory = plan_joint(cell.model, start, q_goal).trajectory
        return cell.execute(trajectory, guard) if guarded else cell.execute(trajectory)

    print(
        f"robot {cell.identity}: nominal moves to {len(VALIDATION_MARKS)} validation points "
        f"{VALIDATION_HEIGHT_MM:g} mm above plate marks, measured by the tracker"
    )
    print(f"{'mark':>7}  {'target x, y, z (mm)':>24}  {'error (mm)':>10}")
    errors = []
    for i, j in VALIDATION_MARKS:
        target = above(i, j, VALIDATION_HEIGHT_MM)
        clear = ik_nominal(cell.model, above(i, j, CLEARANCE_HEIGHT_MM), near=cell.joints())
        goal = ik_nominal(cell.model, target, near=clear.q)
        if not (clear.ok and goal.ok):
            print(f"{(i, j)!s:>7}  unreachable ({goal.reason})")
            continue
        try:
            move(clear.q, guarded=False)
            ex = move(goal.q, guarded=True)
        except MotionError as exc:
            print(f"rclang demo: {exc.message}", file=sys.stderr)
            return 1
        p = target[:3, 3]
        if ex.triggered is not None:
            print(f"{(i, j)!s:>7}  {p[0]:8.1f}{p[1]:8.1f}{p[2]:8.1f}  contact before the point")
            continue
        error = float(np.linalg.norm(cell.measure_tip() - p))
        errors.append(error)
        print(f"{(i, j)!s:>7}  {p[0]:8.1f}{p[1]:8.1f}{p[2]:8.1f}  {error:10.3f}")
    if errors:
        e = np.array(errors)
        print(
            f"nominal positioning error over {len(e)} points: max {e.max():.3f} mm, "
            f"RMS {np.sqrt(np.mean(e**2)):.3f} mm"
        )
    return 0
