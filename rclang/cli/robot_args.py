"""`--robot ID` and its shorthand `--truth NAME [--truth-seed N]`, for commands that name a robot.

The simulated robots' identities are `sim-hayati1988`, `sim-random-<truth seed>` and `sim-nominal`
(docs/calibration.md); a real arm's driver reports its own.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

__all__ = [
    "DEFAULT_ROBOT",
    "TRUTHS",
    "UsageError",
    "add_robot_arguments",
    "resolve_robot",
    "simulated_identity",
]

TRUTHS = ("hayati1988", "random", "nominal")
DEFAULT_ROBOT = "sim-hayati1988"


class UsageError(Exception):
    """Options that do not fit together: the command prints the message and exits 2."""


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("robot")
    group.add_argument(
        "--robot",
        metavar="ID",
        help=f"robot identity (default: {DEFAULT_ROBOT}, or the only robot in the store)",
    )
    group.add_argument(
        "--truth",
        choices=TRUTHS,
        help="shorthand for a simulated robot's identity (sim-hayati1988, sim-random-N, ...)",
    )
    group.add_argument(
        "--truth-seed", type=int, metavar="N", help="with --truth random: which random robot"
    )


def simulated_identity(truth: str, truth_seed: int | None = None) -> str:
    """The identity of the simulated robot with that truth (`sim-random-<seed>`, seed 0 default)."""
    if truth not in TRUTHS:
        raise UsageError(f"--truth must be one of {', '.join(TRUTHS)}, not {truth!r}")
    if truth_seed is not None and truth != "random":
        raise UsageError("--truth-seed goes with --truth random only")
    if truth == "random":
        return f"sim-random-{0 if truth_seed is None else truth_seed}"
    return f"sim-{truth}"


def resolve_robot(args: argparse.Namespace, present: Sequence[str] = ()) -> str:
    """The robot the options name; else the only one `present`, else the default simulated one."""
    if args.robot is not None and (args.truth is not None or args.truth_seed is not None):
        raise UsageError("give either --robot or --truth/--truth-seed, not both")
    if args.robot is not None:
        return args.robot
    if args.truth is not None or args.truth_seed is not None:
        if args.truth is None:
            raise UsageError("--truth-seed goes with --truth random")
        return simulated_identity(args.truth, args.truth_seed)
    if len(present) == 1:
        return present[0]
    if len(present) > 1 and DEFAULT_ROBOT not in present:
        raise UsageError(
            f"the store holds several robots ({', '.join(present)}): choose one with --robot"
        )
    return DEFAULT_ROBOT
