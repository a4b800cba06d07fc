"""The options that choose the cell and the robot, for every command that has them.

`add_cell_arguments` gives `--store DIR`, the simulated cell's `--truth NAME [--truth-seed N]`,
its noise `--seed N` and, for commands that name a robot, `--robot ID` (a simulated robot's
identity is the shorthand `--truth NAME [--truth-seed N]`). The truths and their identities
(`sim-hayati1988`, `sim-random-<truth seed>`, `sim-nominal`) are the simulator's
(`rclang.sim.truth`, docs/calibration.md); a real arm's driver reports its own. Building the parser
imports nothing heavy: the truth is checked when a command runs.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

__all__ = [
    "DEFAULT_TRUTH",
    "UsageError",
    "add_cell_arguments",
    "check_cell_arguments",
    "given_name",
    "resolve_robot",
    "simulated_identity",
]

DEFAULT_TRUTH = "hayati1988"

STORE_HELP = (
    "parameter store (default: $RCLANG_STORE, else $XDG_DATA_HOME/rclang/store, else "
    "~/.local/share/rclang/store)"
)


class UsageError(Exception):
    """Options that do not fit together: the command prints the message and exits 2."""


def add_cell_arguments(
    parser: argparse.ArgumentParser,
    *,
    robot: bool = False,
    seed: bool = True,
    store: bool = True,
    seed_help: str = "",
) -> None:
    """`--store`, `--truth`, `--truth-seed` and `--seed` (without `seed`, none), and with
    `robot` also `--robot ID`; then `--truth` and `--seed` have no default (None: not given),
    since `--robot` may name the robot instead. `seed_help`: what `--seed` does for this command,
    where that is not the usual."""
    if store:
        parser.add_argument("--store", metavar="DIR", type=given_name, help=STORE_HELP)
    group = parser.add_argument_group("robot")
    if robot:
        group.add_argument(
            "--robot",
            metavar="ID",
            help=f"robot identity (default: the only robot in the store, else the simulated "
            f"{DEFAULT_TRUTH} one)",
        )
    group.add_argument(
        "--truth",
        metavar="NAME",
        default=None if robot else DEFAULT_TRUTH,
        help=f"the simulated arm's true geometry: {DEFAULT_TRUTH} (default), random or nominal"
        + (" (a shorthand for its identity: sim-hayati1988, sim-random-N, ...)" if robot else ""),
    )
    group.add_argument(
        "--truth-seed", type=int, metavar="N", help="with --truth random: which random robot"
    )
    if seed:
        group.add_argument(
            "--seed",
            type=int,
            default=None if robot else 0,
            metavar="N",
            help=seed_help
            or "seeds the randomness: measurement noise, the instrument, a calibration's pose "
            "selection (default 0)",
        )


def given_name(text: str) -> str:
    """The `type=` of every option or argument that names a file or directory: an empty name (an
    unset variable, say) is refused, never taken for this directory, a default or the simulated
    cell unasked."""
    if not text:
        raise argparse.ArgumentTypeError("the name is empty")
    return text


def simulated_identity(truth: str | None, truth_seed: int | None = None) -> str:
    """The identity of the simulated robot with that truth (None: the default one), by the
    simulator's rules; a truth or seed it refuses is a usage error."""
    from ..sim.truth import resolve_truth

    try:
        return resolve_truth(DEFAULT_TRUTH if truth is None else truth, truth_seed).identity
    except ValueError as e:
        raise UsageError(f"--truth/--truth-seed: {e}") from None


def check_cell_arguments(args: argparse.Namespace) -> None:
    """The simulated cell's options as given: a truth the simulator knows, a seed >= 0, and where
    the command has one, a finite `--pace` >= 0 (wall-clock seconds per virtual second)."""
    simulated_identity(args.truth, args.truth_seed)
    if getattr(args, "seed", None) is not None and args.seed < 0:
        raise UsageError("--seed must be a whole number >= 0")
    if hasattr(args, "pace") and not 0.0 <= args.pace < float("inf"):
        raise UsageError("--pace must be a number >= 0")


def resolve_robot(args: argparse.Namespace, present: Sequence[str] = ()) -> str:
    """The robot the options name (a `--robot` that cannot name a store file is a usage error);
    else the only one `present`, else the default simulated one."""
    if args.robot is not None and (args.truth is not None or args.truth_seed is not None):
        raise UsageError("give either --robot or --truth/--truth-seed, not both")
    if args.robot is not None:
        from ..params import StoreError
        from ..params.store import check_identity

        try:
            return check_identity(args.robot)
        except StoreError as e:  # it could never name a store file
            raise UsageError(str(e)) from None
    if args.truth is not None or args.truth_seed is not None:
        return simulated_identity(args.truth, args.truth_seed)
    if len(present) == 1:
        return present[0]
    default = simulated_identity(None)
    if len(present) > 1 and default not in present:
        raise UsageError(
            f"the store holds several robots ({', '.join(present)}): choose one with --robot"
        )
    return default
