"""`rclang calibrate`: probe the simulated cell's plate, identify, validate and save a calibration;
or identify from measurements recorded elsewhere (`--measurements FILE.csv --robot ID`).

With `--json`, stdout carries one JSON document and nothing else; progress and diagnostics go to
stderr (a progress bar on a terminal; otherwise plain lines, at the start, every tenth and the end
of the touches and of the validation visits). Exit 0 on success, 1 on a refusal or a runtime
failure (the store unchanged), 2 on a usage error.
"""

from __future__ import annotations

import argparse
import json
import sys

from .common import (
    PLOT_FORMATS,
    STDIN_FILE,
    STDIN_NAME,
    can_plot,
    check_output_path,
    fail_usage,
    table,
)
from .robot_args import (
    DEFAULT_TRUTH,
    UsageError,
    add_cell_arguments,
    check_cell_arguments,
    given_name,
    simulated_identity,
)

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--points", type=int, metavar="N", help="touches of the plate's marks (default 50)"
    )
    add_cell_arguments(parser, robot=True)  # --seed also seeds the pose selection
    parser.add_argument(
        "--noise-mm",
        type=float,
        metavar="SIGMA",
        help="the measurement noise per axis, mm: of the measurements file, or the simulated "
        "cell's; the fit's weights, warnings and outlier test assume it (default 0.1)",
    )
    parser.add_argument(
        "--robust", action="store_true", help="reject mis-seated touches from the fit"
    )
    parser.add_argument(
        "--dry-run", action="store_true", help="plan and check the poses only; nothing moves"
    )
    parser.add_argument(
        "--accept",
        action="store_true",
        help="save the calibration even if it looks wrong (a fit far noisier than assumed, or "
        "precise moves no better than nominal ones), which is otherwise refused",
    )
    parser.add_argument(
        "--measurements",
        type=given_name,
        metavar="FILE.csv",
        help="identify from measurements recorded elsewhere (needs --robot or a '# robot:' line); "
        "- reads them from standard input",
    )
    parser.add_argument(
        "--model",
        type=given_name,
        metavar="puma560|MODEL.json",
        help="with --measurements: the nominal model (default puma560)",
    )
    parser.add_argument(
        "--save-measurements",
        type=given_name,
        metavar="FILE.csv",
        help="write the measurements used as CSV",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    parser.add_argument(
        "--plot",
        type=given_name,
        metavar="FILE.png",
        help="draw the validation errors and the parameter errors",
    )


def _check_usage(args: argparse.Namespace) -> None:
    if args.points is not None and args.points < 1:
        raise UsageError("--points must be a positive whole number")
    from ..api.calibrate import noise_refusal

    if args.noise_mm is not None and (why := noise_refusal(args.noise_mm)):
        raise UsageError(f"--noise-mm: {why}")
    if args.measurements is not None:
        clash = [
            name
            for name, given in (
                ("--points", args.points is not None),
                ("--truth", args.truth is not None),
                ("--truth-seed", args.truth_seed is not None),
                ("--seed", args.seed is not None),
                ("--dry-run", args.dry_run),
            )
            if given
        ]
        if clash:
            raise UsageError(
                f"{', '.join(clash)} cannot go with --measurements (they choose the simulated cell)"
            )
        return
    if args.robot is not None:
        raise UsageError(
            "--robot goes with --measurements; the simulated robot is chosen with --truth"
        )
    if args.model is not None:
        raise UsageError("--model goes with --measurements")
    check_cell_arguments(args)


def _check_outputs(args) -> None:
    outputs = {"--plot": args.plot, "--save-measurements": args.save_measurements}
    given = [option for option, path in outputs.items() if path is not None]
    if args.dry_run and given:
        raise UsageError(f"{' and '.join(given)}: a dry run measures nothing, so writes nothing")
    if args.plot is not None:
        check_output_path("--plot", args.plot, PLOT_FORMATS)
    if args.save_measurements is not None:
        check_output_path("--save-measurements", args.save_measurements)


def run(args: argparse.Namespace) -> int:
    robot = args.robot or ""
    try:
        _check_usage(args)
        _check_outputs(args)
        if args.measurements is None:
            robot = simulated_identity(args.truth, args.truth_seed)
        before = _saved_version(args, robot)
        try:
            return _run(args, robot)
        except KeyboardInterrupt:
            _fail(args, _interrupted(args, robot, before), robot)
            return 130
    except UsageError as e:
        return fail_usage("calibrate", e, json=args.json, robot=robot)
    except _Failure as e:
        _fail(args, str(e), robot, e.shown)
        return 1


class _Failure(Exception):
    """A runtime failure before a report exists (an unreadable file, an unusable store); `shown`
    is its text for a person where it is not the message on one line (a file's mistake, at its
    line)."""

    def __init__(self, message: str, shown: str = "") -> None:
        super().__init__(message)
        self.shown = shown


def _fail(args, message: str, robot: str, shown: str = "") -> None:
    if args.json:
        print(json.dumps({"ok": False, "error": message, "robot": robot}))
    else:
        print(shown or f"rclang calibrate: {message}", file=sys.stderr)


def _file_mistake(e) -> str:
    """A `MeasurementFileError` as every mistake in a user's file is shown: `FILE:LINE:COL:
    error: message`, the line with a caret under the place, the hint; `FILE: error: message`
    for a mistake in the file as a whole."""
    from ..lang.source import Source, format_diagnostic

    if not e.line:
        return f"{e.path}: {format_diagnostic('error', e.message, None, e.hint)}"
    # the reader numbered the lines itself (a lone CR ends one too): a source holding only the
    # line at fault, at its number, keeps the number and the text together
    source = Source(e.path, "\n" * (e.line - 1) + e.text)
    span = source.span(e.line, e.col, end_col=e.end_col)
    return format_diagnostic("error", e.message, span, e.hint)


def _interrupted(args, robot: str, before: int | None) -> str:
    """What Ctrl-C left: the store as it was, or (stopped just after saving) the new version."""
    if not robot:  # --measurements naming the robot in the file only: it was not read yet
        return "interrupted"
    after = _saved_version(args, robot)
    if after != before:
        return f"interrupted after saving version {after} of {robot}"
    return "interrupted; the parameter store is unchanged"


def _saved_version(args, robot: str) -> int | None:
    """The robot's current version in the store (None: none, or no robot or store to read)."""
    from ..params import StoreError

    try:
        current = _store(args).current(robot) if robot else None
    except StoreError:
        return None
    return None if current is None else current.version


def _store(args):
    from ..params import ParameterStore

    return ParameterStore(args.store)


def _run(args: argparse.Namespace, robot: str) -> int:
    from ..params import StoreError

    plot = args.plot is not None and can_plot("calibrate")
    try:
        # the model's joint kinds write a saved file's joint columns (a prismatic one in mm)
        run, model = (
            _from_measurements(args)
            if args.measurements is not None
            else (_on_cell(args, robot), None)
        )
    except StoreError as e:
        raise _Failure(str(e)) from None
    report = run.report
    code = 0
    if args.save_measurements and run.measurements is not None:
        revolute = None if model is None else model.revolute
        code = _save_measurements(args.save_measurements, run, report.robot, revolute)
    if args.json:
        print(json.dumps(report.to_json()))
    elif report.ok or report.refused:
        print(render(report))
    if not report.ok:
        if not args.json:
            print(f"rclang calibrate: refused: {report.error}", file=sys.stderr)
            print("the parameter store is unchanged", file=sys.stderr)
        return 1
    if plot and not report.dry:
        from .calibrate_plot import plot_report

        try:
            plot_report(report, args.plot)
        except (OSError, ValueError) as e:
            why = e.strerror if isinstance(e, OSError) else e
            print(f"rclang calibrate: cannot write {args.plot}: {why}", file=sys.stderr)
            return 1
        print(f"plot written to {args.plot}", file=sys.stderr)
    return code


def _on_cell(args, robot: str):
    from ..api.calibrate import COMMAND_REMEDIES, assumed_noise_mm, calibrate_cell
    from ..sim import SimulatedCell

    seed = 0 if args.seed is None else args.seed
    # a simulated cell's noise is known: the fit assumes the noise the cell has
    noise_mm = assumed_noise_mm(args.noise_mm)
    cell = SimulatedCell(args.truth or DEFAULT_TRUTH, args.truth_seed, seed=seed, noise_mm=noise_mm)
    progress = Progress(sys.stderr)
    try:
        return calibrate_cell(
            cell,
            _store(args),
            points=50 if args.points is None else args.points,
            seed=seed,
            robust=args.robust,
            dry=args.dry_run,
            on_progress=progress,
            sigma_mm=noise_mm,
            accept=args.accept,
            remedies=COMMAND_REMEDIES,
        )
    finally:
        progress.close()


def _from_measurements(args):
    from ..api.calibrate import COMMAND_REMEDIES, assumed_noise_mm, calibrate_measurements
    from ..calibration.measurements import (
        MeasurementFileError,
        UnreadableFile,
        load_model_json,
        read_measurements_csv,
    )
    from ..kinematics import puma560
    from ..lang.values import plural
    from ..params.store import StoreError, check_identity

    option = "--model"  # the small file first: a missing one is said at once
    try:
        model = puma560() if args.model in (None, "puma560") else load_model_json(args.model)
        option = "--measurements"
        if args.measurements == STDIN_FILE:  # `record | rclang calibrate --measurements - ...`
            found = read_measurements_csv(STDIN_NAME, sys.stdin.buffer.read())
        else:
            found = read_measurements_csv(args.measurements)
    except UnreadableFile as e:
        # an input file that is not there is a mistake in the arguments, as for `rclang run`
        raise UsageError(f"{option}: cannot read {e.path}: {e.reason}") from None
    except MeasurementFileError as e:
        raise _Failure(str(e), _file_mistake(e)) from None
    if found.ignored:
        print(
            f"rclang calibrate: note: {found.path}: columns not read: " + ", ".join(found.ignored),
            file=sys.stderr,
        )
    if args.robot and found.robot and args.robot != found.robot:
        # one arm's measurements calibrate that arm only (never save them under another identity)
        raise UsageError(
            f"--robot {args.robot} contradicts {found.path}'s '# robot: {found.robot}' "
            f"line: these are measurements of {found.robot}; drop --robot, or correct the file's "
            "robot line if it names the wrong arm"
        )
    robot = args.robot or found.robot
    if not robot:
        raise UsageError(f"{found.path} names no robot: give --robot ID or a '# robot: ID' line")
    try:
        check_identity(robot)
    except StoreError as e:
        raise UsageError(str(e)) from None
    if found.measurements.q.shape[1] != model.n_joints:
        raise _Failure(
            f"{found.path}: {found.measurements.q.shape[1]} joint columns, but the model "
            f"{model.name} has {plural(model.n_joints, 'joint')}: give one column per joint (q1.. "
            "in the header), or --model MODEL.json for the arm measured"
        )
    run = calibrate_measurements(
        model,
        found.measurements,
        _store(args),
        robot=robot,
        robust=args.robust,
        sigma_mm=assumed_noise_mm(args.noise_mm),
        where=found.where,
        accept=args.accept,
        remedies=COMMAND_REMEDIES,
    )
    return run, model


def _save_measurements(path: str, run, robot: str, revolute=None) -> int:
    """Write the measurements (`revolute`: which joints are angles, default all); 0, or 1 (said
    on stderr) when the file cannot be written."""
    from ..calibration.measurements import write_measurements_csv

    try:
        write_measurements_csv(path, run.measurements, robot=robot, revolute=revolute)
    except OSError as e:
        print(f"rclang calibrate: cannot write {path}: {e.strerror}", file=sys.stderr)
        return 1
    return 0


# ----- progress ----------------------------------------------------------------------------------


class Progress:
    """`on_progress(i, n, status)` on a stream: a prompt_toolkit progress bar on a terminal;
    otherwise plain `[i/n] status` lines, only the start, every tenth and the end of each count,
    so a log keeps a few lines of a calibration rather than one per touch. A new bar starts
    whenever the count restarts."""

    def __init__(self, stream) -> None:
        from ..api.progress import SparseProgress

        self.stream = stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._bar = None
        self._counter = None
        self._lines = SparseProgress(
            lambda i, n, status: print(f"[{i}/{n}] {status}", file=self.stream, flush=True)
        )

    def __call__(self, i: int, n: int, status: str) -> None:
        if not self.tty:
            self._lines(i, n, status)
            return
        if self._counter is None or i == 0:
            self._start(n)
        self._counter.total = n  # grows when a failed touch is replaced
        self._counter.label = status
        self._counter.items_completed = i
        self._bar.invalidate()

    def _start(self, n: int) -> None:
        from prompt_toolkit.output import create_output
        from prompt_toolkit.shortcuts import ProgressBar

        self.close()
        self._bar = ProgressBar(output=create_output(stdout=self.stream))
        self._bar.__enter__()
        self._counter = self._bar(label="", total=n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.__exit__(None, None, None)
            self._bar, self._counter = None, None


# ----- the human-readable report -----------------------------------------------------------------


def _parameter_row(p, held: dict) -> tuple[str, ...]:
    """One row of the parameter table; `held`: what each held parameter is absorbed by."""
    if p.identifiable:
        return (p.name, f"{p.estimate:.4f}", f"{p.std:.4f}", p.unit, "")
    on = ", ".join(held.get(p.name, ()))
    why = f"held (absorbed by {on})" if on else "held (no effect on the tip)"
    return (p.name, "", "", p.unit, why)


def render(report) -> str:
    """The report as text: the fit, the parameters, the validation (mm, deg); each rejected
    point with where it came from (`FILE:LINE`) when known."""
    lines = [f"robot {report.robot}"]
    if report.dry:
        lines.append(
            f"dry run: {report.points_planned} touches planned and checked; rank {report.rank}, "
            f"condition number {report.condition_number:.1f}; nothing moved, nothing saved"
        )
        return "\n".join(lines)
    lines.append(
        f"points: {report.points_used} used of {report.points_requested}"
        f" ({len(report.skipped)} skipped, {len(report.rejected)} rejected)"
    )
    for s in report.skipped:
        instead = f" (replaced by touch {s.replacement})" if s.replacement >= 0 else ""
        lines.append(f"  skipped touch {s.index} at mark {s.mark}: {s.reason}{instead}")
    for r in report.rejected:
        lines.append(f"  rejected {r.point}: {r.reason}")
    x, y, z = report.fit_rms_xyz_mm
    lines.append(
        f"fit: rank {report.rank}, condition number {report.condition_number:.1f}, "
        f"sigma {report.sigma_mm:.3f} mm ({report.sigma_expected_mm:.3g} assumed), "
        f"RMS {report.fit_rms_mm:.3f} mm "
        f"(x {x:.3f}, y {y:.3f}, z {z:.3f}; 3D {report.fit_rms_3d_mm:.3f})"
    )
    held = {u.name: u.dependent_on for u in report.unidentifiable}
    lines += table(
        ("parameter", "estimate", "std", "unit", ""),
        [_parameter_row(p, held) for p in report.parameters],
        "<>><<",
    )
    v = report.validation
    if v is not None:
        lines.append(f"validation on {len(v.marks)} visits of held-out marks (3D tip error, mm):")
        lines.append(f"  nominal move  RMS {v.nominal_rms_mm:7.3f}  max {v.nominal_max_mm:7.3f}")
        lines.append(f"  precise move  RMS {v.precise_rms_mm:7.3f}  max {v.precise_max_mm:7.3f}")
        lines.append(
            f"  predicted     RMS {v.predicted_rms_mm:7.3f} here, "
            f"{v.predicted_workspace_rms_mm:.3f} over the whole workspace"
        )
        if v.nominal_contacts:
            lines.append(f"  {v.nominal_contacts} nominal moves stopped by a touch")
    lines.extend(f"warning: {w}" for w in report.warnings)
    if report.refused:
        lines.append(f"not saved: refused ({report.seconds:.2f} s)")
    else:
        lines.append(f"saved as version {report.store_version} ({report.seconds:.2f} s)")
    return "\n".join(lines)
