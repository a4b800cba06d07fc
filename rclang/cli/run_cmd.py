"""`rclang run FILE`: check a program, then run it on the simulated cell.

Exit 0 on success, 1 on a runtime error, 2 on a syntax, check or usage error. Diagnostics and
warnings go to stderr as `FILE:LINE:COL: error: message`, the source line, a caret and a hint;
the program's printed lines go to stdout. A statement's warning that comes again (a loop's pass
after pass) is printed the first time, and once the run ends, however it ends, one note says how
many more came and the worst figure they reached.

`--trace FILE.csv` writes one row per servo sample (see `TRACE_COLUMNS` in rclang/api/samples.py):
`t_s`; `q1_deg` ... `q6_deg` (the joints, Table 1's convention); `x_mm y_mm z_mm roll_deg
pitch_deg yaw_deg` (the commanded tool pose in the world, roll-pitch-yaw about fixed x, y, z,
through the model the motion was planned with: calibrated for `pmove`); `tip_x_mm tip_y_mm
tip_z_mm` (the external instrument's reading of the tip, taken every 0.1 s at the chunk's last
sample, empty in the other rows). The hidden true geometry never appears in it. Reading the
instrument for the trace advances its noise stream, so `measure tip` values differ from a run
without `--trace`.

`--plot FILE.png` draws the joints over time and the tool path in 3D with the arm at a few
instants (rclang/cli/run_plot.py; matplotlib, the `plot` extra: without it the command says how to
install it and runs on). A program stopped by a runtime error is drawn up to where it stopped.
"""

from __future__ import annotations

import argparse
import sys

from .robot_args import UsageError, add_cell_arguments, check_cell_arguments, given_name

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file",
        type=given_name,
        metavar="FILE",
        help="the program (.rcl); - reads it from standard input",
    )
    add_cell_arguments(parser)
    parser.add_argument(
        "--trace", type=given_name, metavar="FILE.csv", help="write a per-sample CSV trace"
    )
    parser.add_argument(
        "--plot",
        type=given_name,
        metavar="FILE.png",
        help="draw the joints and the tool path (matplotlib)",
    )
    parser.add_argument(
        "--pace",
        type=float,
        default=0.0,
        metavar="F",
        help="wall-clock seconds per virtual second (default 0: as fast as possible)",
    )
    parser.add_argument(
        "--max-steps",
        type=int,
        default=None,
        metavar="N",
        help="statements and loop iterations before the program is stopped (default 1,000,000)",
    )


def run(args: argparse.Namespace) -> int:
    from .common import (
        PLOT_FORMATS,
        can_plot,
        check_output_path,
        fail_usage,
        read_program,
    )

    try:
        check_cell_arguments(args)
        if args.max_steps is not None and args.max_steps < 1:
            raise UsageError("--max-steps must be a whole number >= 1")
        if args.plot is not None:
            check_output_path("--plot", args.plot, PLOT_FORMATS)
        if args.trace is not None:
            check_output_path("--trace", args.trace)
        args.file, text = read_program(args.file)
    except UsageError as e:
        return fail_usage("run", e)
    recorder = None
    if args.plot is not None and can_plot("run"):
        from .run_plot import SampleRecorder

        recorder = SampleRecorder()
    if args.trace is None:
        return _run(args, text, None, recorder)
    from ..calibration.files import replacing  # it brings the calibration package: a trace only

    # The trace takes its name once the program has run (to the end or to its error): a program
    # refused before it runs leaves no header-only file, and an earlier trace of that name stands.
    try:
        with replacing(args.trace) as (trace, discard):
            code = _run(args, text, trace, recorder)
            if code == 2:
                discard()
    except BrokenPipeError:
        raise  # stdout's reader went away: the command's own exit
    except OSError as e:  # a full disk midway: the program stopped there, the earlier file stands
        print(f"rclang run: cannot write {args.trace}: {e.strerror}", file=sys.stderr)
        return 1
    if code != 2:
        print(f"trace written to {args.trace}", file=sys.stderr)
    return code


def _run(args, text: str, trace, recorder) -> int:
    from ..api import Limits, Session
    from ..api.repeats import WarningRepeats
    from ..params import ParameterStore
    from ..sim import SimulatedCell
    from .calibrate_cmd import Progress
    from .common import print_diagnostic

    cell = SimulatedCell(truth=args.truth, truth_seed=args.truth_seed, seed=args.seed)
    progress = Progress(sys.stderr)  # a `calibrate` statement's touches and validation visits
    warnings = WarningRepeats(print_diagnostic)
    session = Session(
        filename=args.file,
        controller=cell,
        store=ParameterStore(args.store),
        seed=args.seed,
        output=_print_line,
        pace=args.pace,
        on_warning=warnings,
        trace=trace,
        on_progress=progress,
        on_sample=recorder,
        limits=None if args.max_steps is None else Limits(steps=args.max_steps),
    )
    try:
        code = _run_program(args, session, text, warnings)
    finally:
        progress.close()
    if recorder is not None and code in (0, 1):
        code = max(code, _write_plot(args, session, recorder))
    return code


class _ReaderGone(BaseException):
    """The reader of the printed lines went away: the program stops there, as a program killed by
    SIGPIPE would. A BaseException, so no `try` of the program and no host catches it."""

    def __init__(self, error: BrokenPipeError):
        super().__init__(str(error))
        self.error = error


def _print_line(line: str) -> None:
    try:
        print(line, flush=True)
    except BrokenPipeError as e:
        raise _ReaderGone(e) from None


def _run_program(args, session, text: str, warnings) -> int:
    """Run the program; the repeats of its warnings are said before how it ended."""
    from ..api import CheckFailed
    from ..lang.errors import RclError
    from ..lang.source import error_count
    from ..lang.values import plural
    from .common import print_diagnostic

    def repeats() -> None:
        for note in warnings.notes():
            print(note, file=sys.stderr)

    try:
        session.run_program(text, filename=args.file)
    except CheckFailed as e:
        for d in e.diagnostics:
            print_diagnostic(d)
        print(
            f"{args.file}: not run: {plural(error_count(e.diagnostics), 'error')}", file=sys.stderr
        )
        return 2
    except RclError as e:
        repeats()
        print(e.format(), file=sys.stderr)
        return 1
    except _ReaderGone as e:
        raise e.error from None  # the entry point ends the command quietly
    except KeyboardInterrupt:
        repeats()
        print(f"{args.file}: interrupted", file=sys.stderr)
        return 130
    repeats()
    return 0


def _write_plot(args, session, recorder) -> int:
    """Draw what ran; 0, or 1 when the file cannot be written."""
    import numpy as np

    from ..sim.plate import plate_top_corners_world
    from .run_plot import RecordedRun, plot_run

    run = recorder.recorded()
    if len(run.t_s) == 0:  # nothing moved: draw the arm where it stands
        now = session.state()
        run = RecordedRun(np.array([now.time_s]), now.joints_rad[None], now.tip_mm[None])
    try:
        plot_run(run, session.model, args.plot, title=args.file, plate=plate_top_corners_world())
    except (OSError, ValueError) as e:
        why = e.strerror if isinstance(e, OSError) else e
        print(f"rclang run: cannot write {args.plot}: {why}", file=sys.stderr)
        return 1
    print(f"plot written to {args.plot}", file=sys.stderr)
    return 0
