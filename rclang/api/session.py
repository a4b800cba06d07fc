"""The embedding API: `run`, `check` and `Session`, the one place that wires the parts.

A session owns a controller (by default the simulated cell), a `CalibrationSource` (by default an
in-memory store: the user's files are never touched unless a host passes a store), the `ArmHost`
over them and an interpreter whose global names persist between `execute` calls (the REPL).
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import ParamSpec, TypeVar

import numpy as np

from ..controller import ControllerFault, MotionError
from ..controller import planner as pl
from ..kinematics.puma import PUMA560_HOME_RAD
from ..lang import ast
from ..lang import check as lang_check
from ..lang.errors import Cancelled, MotionFailed, RclError, RclSyntaxError
from ..lang.host import Settings
from ..lang.interpreter import DEFAULT_STEP_LIMIT, Interpreter
from ..lang.library import BUILTINS, POSE, Builtin
from ..lang.parser import only_expression, parse
from ..lang.source import Diagnostic, Span, error_count
from ..lang.values import Joints, Pose
from ..params import InMemoryStore
from . import arguments as argcheck
from .calibrations import HowToCalibrate, calibrated_tool, current_calibration, host_calibration
from .checks import MotionChecker
from .host import DEFAULT_HISTORY, DEFAULT_QUEUE_LIMIT, ArmHost, CalibrationService
from .running import config_text
from .samples import HostCallbackError, SampleSink, Trace, hosts_own

__all__ = [
    "DEFAULT_HISTORY",
    "DEFAULT_QUEUE_LIMIT",
    "DEFAULT_ROBOT",
    "ArmState",
    "CheckFailed",
    "Limits",
    "RunResult",
    "Session",
    "cell_names",
    "check",
    "run",
]

#: The default simulated robot's identity (CELL.md).
DEFAULT_ROBOT = "sim-hayati1988"


@dataclass(frozen=True)
class Limits:
    """Bounds on a run: interpreter `steps` (statements and loop iterations of one run, `execute`
    or `evaluate` call) and the planner's `motion` limits (joint and Cartesian speeds and
    accelerations)."""

    steps: int = DEFAULT_STEP_LIMIT
    motion: pl.MotionLimits = pl.DEFAULT_LIMITS


@dataclass(frozen=True, eq=False)
class ArmState:
    """Where the arm is: joints (rad), the flange `t6` and the tool tip (world mm) through the
    calibrated model when one is current, the configuration, the calibration version in use
    (None: nominal), the virtual time and the number of motions still queued."""

    joints_rad: np.ndarray
    t6: np.ndarray
    tip_mm: np.ndarray
    config: str
    calibration_version: int | None
    time_s: float
    queued: int


@dataclass(frozen=True, eq=False)
class RunResult:
    """A program's run: the lines it printed, its motions' results in order, the final state and
    the warnings met, each the program's own (not those of earlier calls on the session) and
    each the most recent `history` of them when the program made more. `motions_dropped` is how
    many of its motions ended before those in `motions` and are no longer kept (0: `motions` holds
    them all). `ok` is False when it stopped on `error` (which `run` also raises)."""

    ok: bool
    output: tuple[str, ...]
    motions: tuple
    state: ArmState
    warnings: tuple[Diagnostic, ...] = ()
    error: RclError | None = None
    motions_dropped: int = 0


class CheckFailed(RclError):
    """The static pass refused the program before it ran: `diagnostics` holds all findings."""

    kind = "CheckError"
    catchable = False

    def __init__(self, diagnostics: tuple[Diagnostic, ...]) -> None:
        errors = [d for d in diagnostics if d.is_error]
        first = errors[0]
        count = error_count(errors)
        more = f" (and {count - 1} more)" if count > 1 else ""
        super().__init__(first.message + more, first.span, hint=first.hint)
        self.diagnostics = diagnostics

    def format(self) -> str:
        return "\n".join(d.format() for d in self.diagnostics)


def cell_names(model) -> dict[str, object]:
    """The simulated cell's predeclared names: PLATE, mark(i, j), PEG, HOME and BASE."""
    from ..sim import mark_frame, mark_index_problem, plate_frame

    def mark(i, j):
        return Pose(mark_frame(i, j))

    return {
        "PLATE": Pose(plate_frame()),
        "mark": Builtin("mark", (("int", "int"),), POSE, mark,
                        "index mark i, j of the plate (0-based, 7 x 7), relative to PLATE",
                        value_problem=mark_index_problem),
        "PEG": Pose(np.asarray(model.tool)),
        "HOME": Joints(np.asarray(PUMA560_HOME_RAD)),
        "BASE": Pose(np.asarray(model.base)),
    }  # fmt: skip


def _host_names(controller, model) -> dict[str, object]:
    from ..sim import SimulatedCell

    if isinstance(controller, SimulatedCell):
        return cell_names(model)
    return {"PEG": Pose(np.asarray(model.tool)), "BASE": Pose(np.asarray(model.base))}


def _plate_depth():
    from ..sim.plate import plate_contact

    return lambda points: plate_contact(points).depth_mm


def _probe_routine(request, host):
    """rclang's calibration service, loaded when a program first calibrates (it needs scipy)."""
    from .calibrate import calibration_service

    return calibration_service(request, host)


_P = ParamSpec("_P")
_R = TypeVar("_R")


def _raising_hosts_own(method: Callable[_P, _R]) -> Callable[_P, _R]:
    """The session's entry point, raising an exception of the host's own callbacks and functions
    as the host's (its type and its traceback from the callback), not as the carrier that took it
    through the program. One met while no motion ran (a host's function a statement called) stops
    the arm and drops the queue first, as one met while the arm moves does."""

    @functools.wraps(method)
    def call(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return method(*args, **kwargs)
        except HostCallbackError as e:
            error = e.error
            session = args[0]
            if session.host.queued():  # met between motions, by a host's function: stop there
                session.host.stop(e.why)
        raise error

    return call


def _hosts_builtins(names: Mapping[str, object]) -> dict[str, Builtin]:
    """The host's own functions among `names`, their exceptions carried as the host's (as its
    callbacks' are), but for the program's own errors, which a program's `try` may catch. Only
    the running program's: the static pass, which may call them too, sees their exceptions as
    values it cannot know, and leaves them to the run."""
    return {
        name: replace(
            fn,
            fn=hosts_own(f"function `{name}`", fn.fn, passes=(RclError, MotionError)),
        )
        for name, fn in names.items()
        if isinstance(fn, Builtin)
    }


def _writer(output) -> Callable[[str], None]:
    if output is None:
        return lambda line: None
    if callable(output):
        return output
    if hasattr(output, "write"):
        return lambda line: output.write(line + "\n")
    raise TypeError("output must be a callable taking a line, a text stream or None")


class Session:
    """Incremental execution against one arm (what the REPL uses).

    `controller` None builds the simulated cell, seeded by `seed`; `model` overrides the nominal
    model used for planning; `predeclared` adds the host's own names (frames, tools, positions) to
    the cell's; `store` is the `CalibrationSource` (None: in memory); `calibration` the service
    `calibrate` statements go to (default: rclang's probe routine); `output` receives printed
    lines (a callable or a text stream); `on_sample(t_s, q, pose)` sees every executed sample;
    `limits` a `Limits`; `cancel` a `threading.Event` or callable that stops a running program
    from another thread; `pace` wall seconds per virtual second (0: as fast as possible);
    `on_warning(diagnostic)` receives every warning (a loop's repeats too); `trace` a text stream for the per-sample CSV;
    `on_progress(i, n, status)` hears of a `calibrate` statement's touches and validation visits;
    `filename` names the statements in errors; `history` how many of the most recent motion
    results, printed lines and warnings the session keeps (`motion_results()`, `output`,
    `warnings`; a result the program holds, `r = move X`, is kept as long as it holds it);
    `queue_limit` how many motions the queue holds (a motion queued when it is full first lets
    the arm run until the oldest queued one has ended). An exception of the host's own callbacks,
    or of its functions among `predeclared` (but an `RclError` or `MotionError`, the program's
    own), is raised as it is, once the arm has stopped.
    """

    def __init__(
        self,
        *,
        filename: str = "<session>",
        controller=None,
        model=None,
        predeclared: Mapping[str, object] | None = None,
        store=None,
        seed: int | None = None,
        output=None,
        on_sample=None,
        limits: Limits | None = None,
        cancel=None,
        calibration: CalibrationService | None = None,
        pace: float = 0.0,
        on_warning: Callable[[Diagnostic], None] | None = None,
        trace=None,
        on_progress=None,
        history: int = DEFAULT_HISTORY,
        queue_limit: int = DEFAULT_QUEUE_LIMIT,
    ) -> None:
        self.filename = str(filename)
        self.history = argcheck.checked_history(history)
        self.queue_limit = argcheck.whole_number(queue_limit, "queue_limit", 1)
        self._given_controller = argcheck.checked_controller(controller)
        self._seed = argcheck.checked_seed(seed)
        self._given_model = argcheck.checked_model(model)
        self._extra_names = argcheck.checked_predeclared(predeclared)
        self.store = InMemoryStore() if store is None else argcheck.checked_store(store)
        self.limits = argcheck.checked_limits(limits) or Limits()
        self._write = hosts_own("output", _writer(output))
        self._cancel = cancel
        self._on_warning = hosts_own(
            "on_warning", argcheck.callable_or_none(on_warning, "on_warning")
        )
        self._sink_args = dict(
            on_sample=argcheck.callable_or_none(on_sample, "on_sample"),
            pace=argcheck.checked_pace(pace),
            cancel=cancel,
            trace=None if trace is None else Trace(argcheck.checked_stream(trace, "trace")),
        )
        self._service = (
            _probe_routine
            if calibration is None
            else hosts_own(
                "calibration service",
                argcheck.callable_or_none(calibration, "calibration"),
                passes=(RclError, MotionError),  # the program's own errors
            )
        )
        self.on_progress = hosts_own(
            "on_progress", argcheck.callable_or_none(on_progress, "on_progress")
        )
        self._build()

    def _build(self) -> None:
        if self._given_controller is None:
            from ..sim import SimulatedCell

            self.controller = SimulatedCell(seed=self._seed)
        else:
            self.controller = self._given_controller
        self.model = self.controller.model if self._given_model is None else self._given_model
        self._output: deque[str] = deque(maxlen=self.history)
        self._warnings: deque[Diagnostic] = deque(maxlen=self.history)
        self._printed = self._warned = 0
        self._unused_linear_speed = None
        # What the static pass warned of in the text running now, where: the run's first warning
        # of the same is the one the check foretold, not another (a loop's later passes are).
        self._foretold: set[tuple] = set()
        names = {**_host_names(self.controller, self.model), **self._extra_names}
        calibrating = host_calibration(
            self.controller,
            plate=isinstance(names.get("PLATE"), Pose),
            service=self._service is not _probe_routine,
        )
        self.host = ArmHost(
            self.controller,
            model=self.model,
            calibration=self.store,
            calibration_service=self._calibrate,
            limits=self.limits.motion,
            warn=self._warn,
            sink=SampleSink(**self._sink_args),
            seed=self._seed,
            on_progress=self.on_progress,
            history=self.history,
            queue_limit=self.queue_limit,
            calibrating=calibrating,
        )
        self.predeclared = names
        if "PEG" not in self._extra_names:
            self.predeclared["PEG"] = Pose(self.host.tool())
        self.interpreter = Interpreter(
            self.host,
            predeclared={**self.predeclared, **_hosts_builtins(self._extra_names)},
            output=self._print,
            step_limit=self.limits.steps,
            cancel=self._cancel,
        )

    # ---- running ---------------------------------------------------------------------------------

    @_raising_hosts_own
    def execute(
        self,
        text: str | ast.Program,
        *,
        filename: str | None = None,
        wait: bool = False,
        check: bool = False,
    ) -> None:
        """Parse and run `text` in the session's global scope; with `wait`, also let the queued
        motions run to completion. With `check`, `text` goes through the static pass first, as
        `check` sees it: an error (a syntax error too) refuses it with `CheckFailed` before
        anything runs, and its warnings go to `on_warning` before it runs. Raises a located
        `RclError` (the session stays usable). `text` may be a program `rclang.lang.parser.parse`
        made already (named as it was parsed; `filename` is then not used)."""
        program = self._program(text, filename, check)
        try:
            self.interpreter.execute(program)
        except RclError as e:
            raise e.located(self._where()) from None
        if wait:
            self.wait()

    @_raising_hosts_own
    def evaluate(
        self, text: str | ast.Program, *, filename: str | None = None, check: bool = False
    ):
        """The value of one expression `text` (`T6.p`, `r.reason`) in the session's global scope;
        a procedure it calls may queue motions, which `wait()` lets run. With `check`, the static
        pass sees it first, as `execute` does. Raises a located `RclError` (a syntax error when
        `text` is not one expression). `text` may be a parsed program, as for `execute`."""
        program = self._program(text, filename, check, value_shown=True)
        return self.interpreter.evaluate(only_expression(program))

    def _program(self, text, filename, check: bool, value_shown: bool = False) -> ast.Program:
        """`text` parsed, and with `check` through the static pass (refused on an error, its
        warnings emitted). Statements run unchecked may use the sticky speed unseen: what the
        session knew of it is gone (an expression read unchecked, as the REPL's helpers read
        names, keeps it)."""
        if not isinstance(text, ast.Program):
            text = argcheck.source_text(text, "text")
        filename = filename or self.filename
        self._follow_calibration()
        self._foretold.clear()
        if not check:
            if not value_shown:
                self._unused_linear_speed = None
            return _parsed(text, filename)
        try:
            program = _parsed(text, filename)
        except RclSyntaxError as e:
            raise CheckFailed(e.diagnostics) from None
        if value_shown:
            only_expression(program)  # not one expression: refused as it is, before checking
        result = self._check_program(program, value_shown)
        if not result.ok:
            # every finding, warnings too, in source order: `diagnostics` holds them all
            raise CheckFailed(result.diagnostics)
        for d in result.warnings:
            self._emit(d)
        self._foretold = {_said(d) for d in result.warnings}
        self._unused_linear_speed = result.unused_linear_speed
        return program

    @_raising_hosts_own
    def wait(self) -> None:
        """Let every queued motion run; errors, a cancel too, are located at the statement that
        queued the motion they stopped."""
        from ..lang.host import Wait

        try:
            self.host.wait(Wait("completed"))
        except MotionError as e:
            request = e.details.get("request")
            span = getattr(request, "span", None)
            notes = e.details.get("notes", ())
            raise MotionFailed(e, span, hint=e.details.get("hint"), notes=notes) from None
        except Cancelled as e:
            raise e.located(e.motion_span or self._where()) from None

    def check(
        self, text: str, *, filename: str | None = None, value_shown: bool = False
    ) -> lang_check.CheckResult:
        """The static pass over `text` as it would run next in this session: against its arm and
        store, from the names its earlier statements defined (with their values now) and the
        sticky settings in force (the mode, speed, tool, ... the run starts from): a
        `lang.check.CheckResult` (syntax errors become its diagnostics). `value_shown`: `text`
        is one expression whose value is shown, not an unused one."""
        self._follow_calibration()
        text = argcheck.source_text(text, "text")
        try:
            program = parse(text, filename or self.filename)
        except RclSyntaxError as e:
            return lang_check.CheckResult(e.diagnostics)
        return self._check_program(program, value_shown)

    def _check_program(self, program: ast.Program, value_shown: bool) -> lang_check.CheckResult:
        return lang_check.check(
            program,
            predeclared=self.predeclared,
            motion_check=self._motion_checker(),
            settings=self.interpreter.settings,
            earlier=lang_check.Earlier(self.interpreter.globals.names, self._unused_linear_speed),
            value_shown=value_shown,
        )

    @_raising_hosts_own
    def run_program(self, text: str, *, filename: str | None = None) -> RunResult:
        """Check `text` (refusing it with `CheckFailed` on any error), run it, wait for its
        motions, and report. A runtime error is raised with `.result` the partial report."""
        marks = self._marks()
        try:
            self.execute(text, filename=filename, wait=True, check=True)
        except CheckFailed:
            raise  # nothing ran
        except RclError as e:
            try:
                e.result = self._report(e, marks)
            except ControllerFault:  # a controller that has failed may not say where the arm is
                e.result = None
            raise
        return self._report(None, marks)

    def _marks(self) -> tuple[int, int, int]:
        """The running counts of lines, warnings and motion results, to report a run's own."""
        return self._printed, self._warned, self.host.results_count()

    def _report(self, error: RclError | None, marks: tuple[int, int, int]) -> RunResult:
        printed, warned, ended = marks
        motions = self.motion_results_since(ended)
        return RunResult(
            ok=error is None,
            output=_latest(self._output, self._printed - printed),
            motions=motions,
            state=self.state(),
            warnings=_latest(self._warnings, self._warned - warned),
            error=error,
            motions_dropped=self.host.results_count() - ended - len(motions),
        )

    def _motion_checker(self) -> MotionChecker:
        from ..sim import SimulatedCell

        return MotionChecker(
            self.model,
            store=self.store,
            identity=self.controller.identity,
            contact_depth=_plate_depth() if isinstance(self.controller, SimulatedCell) else None,
            limits=self.limits.motion,
            start_joints=None if self.host.queued() else self.host.joints(),
            calibrating=self.host.calibrating,
        )

    # ---- what a REPL or host reads -----------------------------------------------------------------

    @property
    def output(self) -> list[str]:
        """The most recent lines printed (`history` of them at most), oldest first."""
        return list(self._output)

    @property
    def warnings(self) -> list[Diagnostic]:
        """The most recent warnings met (`history` of them at most, a loop's repeats each),
        oldest first."""
        return list(self._warnings)

    def motion_results(self) -> tuple:
        """Results of the most recent motions that have ended (`history` of them at most), in
        the order they were queued."""
        return self.host.results()

    def motion_count(self) -> int:
        """How many motions have ended with a result since the session began or was reset: a
        running count, so `motion_count() - before` of the latest results (up to `history`) are
        those of what ran since `before` was read."""
        return self.host.results_count()

    def motion_results_since(self, count: int) -> tuple:
        """Results of the motions that ended since `motion_count()` was `count`, in the order
        they were queued: the latest `motion_count() - count` of `motion_results()`, all of those
        kept when more ran than the history holds."""
        count = argcheck.whole_number(count, "count", 0)
        return _latest(self.host.results(), self.host.results_count() - count)

    def names(self) -> list[str]:
        """Every name a statement can use here (for completion)."""
        from ..lang.scope import RESERVED

        return sorted(self.interpreter.globals.visible() | set(RESERVED) | set(BUILTINS))

    def state(self) -> ArmState:
        q = self.host.joints()
        cal = self.host.current_calibration()  # once: a calibration may come in meanwhile
        t6 = self.host.t6_through(cal)
        tool = self.interpreter.settings.tool
        return ArmState(
            joints_rad=q,
            t6=t6,
            tip_mm=(t6 @ tool)[:3, 3],
            config=config_text(self.model, q),
            calibration_version=None if cal is None else cal.version,
            time_s=self.host.now(),
            queued=self.host.queued(),
        )

    def reset(self) -> None:
        """Forget the program's names and settings and the queue; a default cell starts afresh
        (a given controller stays where it is). The store is kept."""
        self.host.stop("the session was reset")
        self._build()

    # ---- plumbing --------------------------------------------------------------------------------

    def _calibrate(self, request, host):
        report = self._service(request, host)
        self._follow_calibration()
        return report

    def _follow_calibration(self) -> None:
        """`PEG` is the tool as calibrated while a calibration made with it is current: one a
        `calibrate` statement made, or one that came into the store since the last statement."""
        if "PEG" in self._extra_names:
            return
        tool = self.host.tool()
        peg = self.predeclared.get("PEG")
        if isinstance(peg, Pose) and np.array_equal(peg.m, tool):
            return
        self.predeclared["PEG"] = Pose(tool)
        self.interpreter.redeclare("PEG", Pose(tool))

    def _print(self, line: str) -> None:
        self._output.append(line)
        self._printed += 1
        self._write(line)

    def _warn(self, d: Diagnostic) -> None:
        """A warning of the run: every one, a loop's repeats too, but the one the check gave."""
        key = _said(d)
        if key in self._foretold:
            self._foretold.discard(key)
            return
        self._emit(d)

    def _emit(self, d: Diagnostic) -> None:
        self._warnings.append(d)
        self._warned += 1
        if self._on_warning is not None:
            self._on_warning(d)

    def _where(self) -> Span | None:
        """The statement running now (for errors raised while the arm moved)."""
        return self.interpreter.current


def _parsed(text: str | ast.Program, filename: str) -> ast.Program:
    return text if isinstance(text, ast.Program) else parse(text, filename)


def _said(d: Diagnostic) -> tuple:
    """What a warning says, and where: its message after the motion it names (the planner's
    finding, which the check of a goal alone words for the goal), at its statement's start."""
    where = None if d.span is None else (d.span.file, d.span.line, d.span.col)
    return where, d.message.partition("`: ")[2] or d.message


def _latest(items, n: int) -> tuple:
    """The last `n` of `items` (all of them kept when fewer are)."""
    items = tuple(items)
    return items[len(items) - min(n, len(items)) :]


def _check_text(text, filename, *, predeclared, motion_check):
    text = argcheck.source_text(text)
    try:
        program = parse(text, str(filename))
    except RclSyntaxError as e:
        return lang_check.CheckResult(e.diagnostics)
    peg = predeclared.get("PEG")
    settings = Settings(tool=peg.m) if isinstance(peg, Pose) else None
    return lang_check.check(
        program, predeclared=predeclared, motion_check=motion_check, settings=settings
    )


def check(source: str, *, filename: str = "<string>", model=None, predeclared=None, store=None,
          robot: str | None = None) -> lang_check.CheckResult:  # fmt: skip
    """Check a program without running it (for editors): a `CheckResult` of located diagnostics.

    `model` is the nominal robot (default: the simulated cell's PUMA 560, whose PLATE, mark, PEG
    and HOME are then predeclared, and where the program's first motion starts from HOME); `store` the calibration source `pmove` is checked against
    (None: an empty one in memory); `robot` the identity asked of it (default sim-hayati1988).
    """
    from ..kinematics import puma560

    cell = argcheck.checked_model(model) is None
    extra = argcheck.checked_predeclared(predeclared)
    names = cell_names(puma560()) if cell else {"PEG": Pose(np.asarray(model.tool)),
                                                "BASE": Pose(np.asarray(model.base))}  # fmt: skip
    model = puma560() if cell else model
    store = InMemoryStore() if store is None else argcheck.checked_store(store)
    identity = robot or DEFAULT_ROBOT
    names["PEG"] = Pose(calibrated_tool(model, current_calibration(store, identity)))
    names.update(extra)
    checker = MotionChecker(
        model,
        store=store,
        identity=identity,
        contact_depth=_plate_depth() if "PLATE" in names and "mark" in names else None,
        start_joints=PUMA560_HOME_RAD if cell else None,
        # the arm that will run the program is not known here: a `calibrate` is taken to run
        calibrating=HowToCalibrate(plate=isinstance(names.get("PLATE"), Pose), command_line=cell),
    )
    return _check_text(source, filename, predeclared=names, motion_check=checker)


def run(
    source: str,
    *,
    filename: str = "<string>",
    controller=None,
    model=None,
    predeclared: Mapping[str, object] | None = None,
    store=None,
    seed: int | None = None,
    output=None,
    on_sample=None,
    limits: Limits | None = None,
    cancel=None,
    pace: float = 0.0,
    on_warning: Callable[[Diagnostic], None] | None = None,
    trace=None,
    calibration: CalibrationService | None = None,
    on_progress=None,
    history: int = DEFAULT_HISTORY,
    queue_limit: int = DEFAULT_QUEUE_LIMIT,
) -> RunResult:
    """Check and run a program on `controller` (default: the simulated cell seeded by `seed`),
    wait for its motions and report: a `RunResult`. Raises `CheckFailed` before moving when the
    static pass finds an error, or the located runtime error (its `.result` the partial report).
    The parameters are `Session`'s."""
    session = Session(
        filename=filename,
        controller=controller,
        model=model,
        predeclared=predeclared,
        store=store,
        seed=seed,
        output=output,
        on_sample=on_sample,
        limits=limits,
        cancel=cancel,
        pace=pace,
        on_warning=on_warning,
        trace=trace,
        calibration=calibration,
        on_progress=on_progress,
        history=history,
        queue_limit=queue_limit,
    )
    return session.run_program(source, filename=filename)
