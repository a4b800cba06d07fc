"""`rclang repl`: statements line by line against a live simulated cell (see docs/repl.md).

Motions are paced in real time by default (`--pace 1.0`), so a person sees them happen and can stop
them with Ctrl-C; `--pace 0` runs them as fast as possible. Exit 0 when the user leaves, 2 on a
usage error; reading from a pipe or file, 1 when any input failed.
"""

from __future__ import annotations

import argparse

from .robot_args import UsageError, add_cell_arguments, check_cell_arguments, given_name

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_cell_arguments(parser)
    parser.add_argument(
        "--pace",
        type=float,
        default=1.0,
        metavar="F",
        help="wall-clock seconds per virtual second (default 1: real time; 0: as fast as possible)",
    )
    parser.add_argument(
        "--history-file",
        type=given_name,
        metavar="PATH",
        help="where the input history is kept (default: $XDG_DATA_HOME/rclang/history)",
    )


def run(args: argparse.Namespace) -> int:
    from .common import fail_usage

    try:
        check_cell_arguments(args)
    except UsageError as e:
        return fail_usage("repl", e)
    from ..repl.start import start

    return start(
        store_dir=args.store,
        truth=args.truth,
        truth_seed=args.truth_seed,
        seed=args.seed,
        pace=args.pace,
        history_file=args.history_file,
    )
