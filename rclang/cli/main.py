"""`rclang` entry point: argument parsing and dispatch to the subcommands.

Each subcommand lives in its own module of this package with `add_arguments(parser)` and
`run(args) -> int`; the modules are imported only when their command runs, so start-up stays light.
A command whose stdout reader goes away (a pipe into `head`) stops quietly with `EXIT_BROKEN_PIPE`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from .. import __version__

# rclang's matrices are small (tens of columns): BLAS worker threads give nothing and, on a busy
# machine, spin-wait for cores (an identification measured 0.3 s instead of 10 ms). One thread,
# unless the user says otherwise; this must happen before numpy is first imported.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

#: command name -> (module in rclang.cli, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("run_cmd", "check a program, then run it on the simulated cell"),
    "check": ("check_cmd", "check a program without running it"),
    "calibrate": (
        "calibrate_cmd",
        "probe the plate, identify the robot's geometry, validate and save a calibration",
    ),
    "demo": ("demo", "show the nominal positioning error on the plate, measured by the tracker"),
    "examples": ("examples_cmd", "list the example programs, print one or copy them all out"),
    "repl": ("repl_cmd", "statements line by line against a live simulated cell"),
    "params": ("params_cmd", "show, compare, restore or export a robot's stored calibrations"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rclang",
        description="rclang: a robot motion language with a calibrated precision move.",
    )
    parser.add_argument("--version", action="version", version=f"rclang {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        command_parser = sub.add_parser(name, help=help_text, description=help_text)
        command_parser.set_defaults(_module=module)
        _command_module(module).add_arguments(command_parser)
    return parser


def _command_module(module: str):
    return importlib.import_module(f"rclang.cli.{module}")


#: The exit status when the reader of stdout goes away (`rclang params history | head`): what the
#: shell reports for a program killed by SIGPIPE (128 + 13), as `cat` or `git log` give there.
EXIT_BROKEN_PIPE = 141

#: The exit status of a command stopped by Ctrl-C: what the shell reports for SIGINT (128 + 2).
EXIT_INTERRUPTED = 130


def main(argv: list[str] | None = None) -> int:
    """Run one command; its exit status. A closed stdout ends the command quietly; Ctrl-C ends it
    with one line on stderr."""
    parser = build_parser()
    try:
        try:
            return _dispatch(parser, argv)
        finally:
            # pipes are block-buffered: the write that finds the reader gone may be this one
            sys.stdout.flush()
    except BrokenPipeError:
        _discard_stdout()
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _innermost(parser: argparse.ArgumentParser, args) -> argparse.ArgumentParser:
    """The parser of the (sub)command that was given: `rclang params show` -> show's parser."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        chosen = getattr(args, subs[0].dest, None) if subs else None
        if chosen is None:
            return parser
        parser = subs[0].choices[chosen]


def _dispatch(parser: argparse.ArgumentParser, argv: list[str] | None) -> int:
    args, extra = parser.parse_known_args(argv)
    if extra:
        # argparse would report these with the top-level usage; the command's own is the one
        # that helps (and it exits 2)
        _innermost(parser, args).error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    return int(_command_module(args._module).run(args) or 0)


def _discard_stdout() -> None:
    """Point stdout's descriptor at the null device, so the interpreter's last flush of what is
    still buffered does not fail again and print a traceback."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # not a file (captured in-process)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
    finally:
        os.close(devnull)


if __name__ == "__main__":
    sys.exit(main())
