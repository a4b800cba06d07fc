"""The calibration service: probe the plate, identify, validate on held-out marks, save.

`calibrate_cell` runs the whole routine on a controller with guarded execution and an instrument;
`calibrate_measurements` identifies from measurements recorded elsewhere; `calibration_service` is
what a language host injects for the `calibrate` statement. Each returns a `CalibrationReport`
whose fields are those of `rclang calibrate --json` (one vocabulary: a program reads
`cal.validation.precise_rms_mm`, the JSON carries `validation.precise_rms_mm`). Lengths are mm;
the parameters' estimates and deviations are in their `unit` (mm or deg), as in the JSON.

Nothing is saved unless the calibration succeeds: a refusal (too few points, a degenerate pose
set, a failed fit, an unusable store) returns a report with `ok` false and its `error`, and the
store stays as it was, byte for byte. So does a calibration that was made but is evidently wrong
(`judge`: a fit showing more than `REFUSE_NOISE_RATIO` times the noise assumed, or precise moves
no better than nominal ones at the validation): its report has `refused` set, and `accept`
saves it all the same. A refusal that can be foreseen is found before the arm moves,
a held store lock included; if the save still fails after the probe, the measurements are written
beside the store, and the refusal says where.
"""

from __future__ import annotations

import datetime
import math
import re
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path

import numpy as np

from ..calibration import CalibrationRefused, Rejected, Unidentifiable, identifiability, identify
from ..calibration.design import CONFIGS, Design, DesignError, plan_design
from ..calibration.identify import (
    MIN_SIGMA_MM,
    Identification,
    reference_rank,
    too_few_points,
    worst_point,
)
from ..calibration.measurements import write_measurements_csv
from ..calibration.probe import Skipped, probe
from ..calibration.validate import predicted_error, workspace_joints
from ..controller import GuardCondition, MotionError
from ..kinematics import CalibratedModel, Measurements, RobotModel
from ..kinematics.puma import PUMA560_HOME_RAD
from ..lang.host import CalibrateRequest
from ..params import ParameterStore, StoreError
from ..sim.plate import GRID_SIZE, PLATE_HALF_SIZE_MM, mark_frame, plate_frame
from .probe_robot import CellProbe, PlateZone
from .samples import watched

__all__ = [
    "API_REMEDIES",
    "CANNOT_TELL_FACTOR",
    "COMMAND_REMEDIES",
    "NO_BETTER_FRACTION",
    "REFUSE_NOISE_RATIO",
    "REFUSE_PREDICTED_RATIO",
    "STATEMENT_REMEDIES",
    "VALIDATION_GUARD",
    "CalibrationReport",
    "CalibrationRun",
    "ParameterReport",
    "Remedies",
    "ValidationReport",
    "ValidationVisit",
    "Verdict",
    "assumed_noise_mm",
    "calibrate_cell",
    "calibrate_measurements",
    "calibration_service",
    "judge",
    "noise_refusal",
    "plate_marks",
]

#: Nominal validation moves stop on a touch (CELL.md): |force| > 2 N.
VALIDATION_GUARD = (GuardCondition("force_norm", ">", 2.0),)
#: The expected measurement noise per world axis (CELL.md), mm.
SIGMA_MM = 0.1
#: A fit whose residuals show more than this many times the noise assumed (σ̂ / σ) is refused.
#: A correct fit at the assumed noise has σ̂² / σ² ~ χ²(dof) / dof, so it passes 3 with probability
#: P(χ²(dof) > 9 dof): 5.4e-15 at the fewest degrees of freedom `identify` accepts (10), 1e-160 at
#: 125 (50 points). A noise mis-stated by a factor of up to 3 is only warned of: the covariance
#: follows the noise found, so such a calibration's stated accuracy is still its own.
REFUSE_NOISE_RATIO = 3.0
#: Precise moves at the validation more than this many times the error expected there (RMS over
#: the visits: the calibration's prediction with the instrument's noise) refuse it, where they do
#: not even halve the nominal moves' error (`NO_BETTER_FRACTION`): for correct calibrations that
#: ratio is about 1, per run within 0.41 to 2.05 in 90% of runs (docs/calibration.md); the second
#: condition keeps an instrument noisier than it says from refusing an arm that is already
#: accurate, whose nominal moves are as good as any.
REFUSE_PREDICTED_RATIO = 3.0
NO_BETTER_FRACTION = 0.5
#: Where the instrument does not report its noise, a nominal moves' error within this many times
#: the touches' 3D noise may be the instrument's own: the halving test cannot tell an accurate arm
#: from a wrong calibration there, and the nominal error stands for what the instrument adds.
CANNOT_TELL_FACTOR = 5.0


def assumed_noise_mm(noise_mm: float | None) -> float:
    """The measurement noise per world axis a design and a fit assume, mm: `noise_mm` where one is
    given, else the cell's `SIGMA_MM`."""
    return SIGMA_MM if noise_mm is None else noise_mm


Progress = Callable[[int, int, str], None]


# ----- the report --------------------------------------------------------------------------------


@dataclass(frozen=True)
class ParameterReport:
    """One error parameter: `estimate` (from nominal) and `std` in `unit` (mm or deg); `std` is
    NaN (JSON null) where the parameter was held at nominal."""

    name: str
    estimate: float
    std: float
    unit: str
    identifiable: bool


@dataclass(frozen=True)
class ValidationVisit:
    """One visit of a held-out mark's validation point in one configuration: the 3D tip errors
    (mm, measured by the instrument) after the guarded nominal move and after the precise move,
    and the covariance-predicted error of the calibrated model there. A nominal move stopped by a
    touch is a `nominal_contact`, its error NaN; a visit that could not be made carries a `note`."""

    mark: tuple[int, int]
    config: str
    nominal_error_mm: float
    precise_error_mm: float
    predicted_error_mm: float
    nominal_contact: bool = False
    precise_contact: bool = False
    note: str = ""


@dataclass(frozen=True)
class ValidationReport:
    """Errors at the held-out marks' validation points (3D, mm): `marks` [(i, j, config)] as
    visited; RMS and maximum over the visits for the nominal and the precise moves; the
    covariance-predicted RMS at the same points and over the whole workspace (CELL.md's 1,000
    poses)."""

    marks: tuple[tuple[int, int, str], ...]
    nominal_rms_mm: float
    nominal_max_mm: float
    precise_rms_mm: float
    precise_max_mm: float
    predicted_rms_mm: float
    predicted_workspace_rms_mm: float
    nominal_contacts: int
    visits: tuple[ValidationVisit, ...]


@dataclass(frozen=True)
class CalibrationReport:
    """What a calibration did, field for field the `rclang calibrate --json` document.

    `ok` is the one success flag; a refusal has `error` set and nothing saved (`error` is None
    otherwise). `dry`: the poses were planned and checked only, nothing measured. Counts are 0
    when there is nothing to count: `points_planned` (the touches the pose design chose; 0 for
    measurements recorded elsewhere), `points_used` (measurements in the fit), `skipped` (touches
    that gave no measurement, each with the spare touch that replaced it, if one did), `rejected`
    (measurements the robust fit left out). A figure that was not found is None (JSON null),
    never a stand-in: `rank` and `condition_number` where no poses were analysed, the fit's
    `sigma_mm` and RMS figures where nothing was fitted (a dry run), `store_version` where
    nothing was saved. `sigma_expected_mm` is the measurement noise assumed (given, not found:
    the rows' weights, the yardstick of the warnings and of the outliers), beside the fit's
    `sigma_mm`. `seconds`: wall time; `virtual_seconds`: the controller's clock time the routine
    took. `refused` names the rule (`judge`) that refused a calibration that was made ("misfit",
    "validation"; None otherwise): such a report carries every figure of the fit, and nothing
    was saved.
    """

    ok: bool
    robot: str
    error: str | None = None
    dry: bool = False
    points_requested: int = 0
    points_planned: int = 0
    points_used: int = 0
    skipped: tuple[Skipped, ...] = ()
    rejected: tuple[Rejected, ...] = ()
    identifiable: tuple[str, ...] = ()
    unidentifiable: tuple[Unidentifiable, ...] = ()
    rank: int | None = None
    condition_number: float | None = None
    sigma_mm: float | None = None
    sigma_expected_mm: float | None = None
    fit_rms_mm: float | None = None
    fit_rms_xyz_mm: tuple[float, ...] | None = None
    fit_rms_3d_mm: float | None = None
    parameters: tuple[ParameterReport, ...] = ()
    warnings: tuple[str, ...] = ()
    validation: ValidationReport | None = None
    tool: str = ""
    store_version: int | None = None
    seconds: float = 0.0
    virtual_seconds: float = 0.0
    refused: str | None = None

    def to_json(self) -> dict:
        """The JSON document: every field, NaN as null; a refusal is `{"ok": false, "error",
        "robot"}`, but for a calibration that was made and refused (`refused`), which has every
        field too."""
        if not self.ok and self.refused is None:
            return {"ok": False, "error": self.error, "robot": self.robot}
        return _plain(self)


def _plain(obj):
    if is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [_plain(x) for x in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


@dataclass(frozen=True, eq=False)
class CalibrationRun:
    """A report with what it was made from: the measurements taken (or read) and the calibration
    saved (None unless `report.ok` and not dry)."""

    report: CalibrationReport
    measurements: Measurements | None = None
    calibration: CalibratedModel | None = None
    design: Design | None = None


# ----- the plate ---------------------------------------------------------------------------------


def plate_marks(plate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The marks' world frames (M, 4, 4) and ids (M, 2) for a plate whose frame is `plate`, its
    marks laid out as on the simulated cell's."""
    F = np.asarray(plate, dtype=float)
    ids = np.array([(i, j) for i in range(GRID_SIZE) for j in range(GRID_SIZE)])
    return np.array([F @ mark_frame(int(i), int(j)) for i, j in ids]), ids


# ----- the service -------------------------------------------------------------------------------


def _now_iso() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _refusal(robot: str, error: str, t0: float, clock) -> CalibrationRun:
    return CalibrationRun(
        CalibrationReport(ok=False, robot=robot, error=error, seconds=clock() - t0)
    )


def _parameters(model: RobotModel, estimate, std, mask) -> tuple[ParameterReport, ...]:
    angle = model.parameter_is_angle()
    scale = np.where(angle, 180.0 / np.pi, 1.0)
    return tuple(
        ParameterReport(
            name=name,
            estimate=float(estimate[k] * scale[k]),
            std=float(std[k] * scale[k]),
            unit="deg" if angle[k] else "mm",
            identifiable=bool(mask[k]),
        )
        for k, name in enumerate(model.parameter_names())
    )


def noise_refusal(sigma_mm: float) -> str:
    """Why the design and the fit cannot assume `sigma_mm` of noise ('' when they can)."""
    if MIN_SIGMA_MM <= sigma_mm < math.inf:
        return ""
    return (
        f"the measurement noise assumed must be finite and at least {MIN_SIGMA_MM:g} mm "
        f"(no instrument measures finer than a nanometre), got {sigma_mm:g} mm"
    )


def foreseen_refusal(model: RobotModel, points: int) -> str:
    """The refusal `identify` would give for too few points, found before the arm moves."""
    return too_few_points(points, reference_rank(model))


# ----- the policy: a calibration that is evidently wrong is not made current ---------------------


@dataclass(frozen=True)
class Remedies:
    """How the caller spells the remedies a refused calibration's message offers: rejecting
    mis-seated touches, stating the instrument's noise, and saving the calibration anyway."""

    robust: str
    noise: str
    accept: str


COMMAND_REMEDIES = Remedies("--robust", "--noise-mm SIGMA", "--accept")
STATEMENT_REMEDIES = Remedies(
    "the statement's `robust`", "the statement's `noise SIGMA`", "the statement's `accept`"
)
API_REMEDIES = Remedies("robust=True", "sigma_mm=SIGMA", "accept=True")


@dataclass(frozen=True)
class Verdict:
    """Whether a calibration may be made current: `rule` names the rule that refuses it ("" when
    none does), `seen` says what it saw, `causes` what usually makes it so; `warning` what a
    calibration made current should say of a rule that could not judge it ("" when none)."""

    rule: str = ""
    seen: str = ""
    causes: str = ""
    warning: str = ""

    @property
    def ok(self) -> bool:
        return not self.rule


def judge(
    fit: Identification,
    measurements: Measurements,
    validation: ValidationReport | None = None,
    *,
    instrument_noise_mm: float | None = None,
    where: Callable[[int], str] | None = None,
    remedies: Remedies = API_REMEDIES,
) -> Verdict:
    """Refuse a calibration whose fit shows more than `REFUSE_NOISE_RATIO` times the noise assumed
    ("misfit"), or whose precise moves at the validation did not halve the nominal moves' error
    and were more than `REFUSE_PREDICTED_RATIO` times the error it predicts there, with what the
    instrument that measured them adds (`instrument_noise_mm` per axis; None when it does not
    say) ("validation"). Where the instrument does not say and the nominal moves' error is
    within `CANNOT_TELL_FACTOR` times the touches' noise, that error may be the instrument's
    own: it is taken as what the instrument adds, and a calibration refused only for want of it
    is saved with a warning saying so. `measurements` are those fitted; `where(i)` names where
    point i came from."""
    ratio = fit.sigma_mm / fit.sigma_expected_mm
    if ratio > REFUSE_NOISE_RATIO:
        return Verdict(
            "misfit",
            f"the fit's residuals show {fit.sigma_mm:.3g} mm of noise per axis, {ratio:.1f} times "
            f"the {fit.sigma_expected_mm:.3g} mm assumed (a correct fit shows more than "
            f"{REFUSE_NOISE_RATIO:g} times with a probability below 1e-14); the largest residual: "
            f"{worst_point(fit, measurements, where)}",
            f"mis-seated touches ({remedies.robust} rejects them), or an instrument noisier than "
            f"assumed ({remedies.noise} states its noise)",
        )
    v = validation
    if v is None or not (v.precise_rms_mm >= NO_BETTER_FRACTION * v.nominal_rms_mm):  # NaN
        return Verdict()
    # the instrument's own noise is in every reading, of an arm that is already accurate too
    reading = math.sqrt(3.0) * (instrument_noise_mm or 0.0)
    expected = math.hypot(v.predicted_rms_mm, reading)
    if v.precise_rms_mm <= REFUSE_PREDICTED_RATIO * expected:
        return Verdict()
    touches = math.sqrt(3.0) * max(fit.sigma_mm, fit.sigma_expected_mm)
    if instrument_noise_mm is None and v.nominal_rms_mm <= CANNOT_TELL_FACTOR * touches:
        # precise moves cannot halve an error that may be all the instrument's: it bounds that
        floor = math.hypot(v.predicted_rms_mm, v.nominal_rms_mm)
        if v.precise_rms_mm <= REFUSE_PREDICTED_RATIO * floor:
            return Verdict(
                warning=f"the validation could not judge this calibration: its precise moves "
                f"(RMS {v.precise_rms_mm:.3g} mm) did not halve the nominal moves' error "
                f"({v.nominal_rms_mm:.3g} mm), which is within {CANNOT_TELL_FACTOR:g} times the "
                f"touches' noise ({touches:.3g} mm in 3D) and may be all the instrument's, whose "
                "noise the controller does not report; they were "
                f"{v.precise_rms_mm / expected:.1f} times the calibration's prediction, "
                f"{v.precise_rms_mm / floor:.1f} times it with the nominal moves' error added"
            )
    return Verdict(
        "validation",
        f"at the validation the precise moves (RMS {v.precise_rms_mm:.3g} mm) did not halve "
        f"the nominal moves' error ({v.nominal_rms_mm:.3g} mm) and were "
        f"{v.precise_rms_mm / expected:.1f} times the error expected there ({expected:.3g} "
        "mm, the calibration's prediction with the instrument's noise)",
        "the plate, the tool or the instrument not where the model has them, or mis-seated "
        f"touches ({remedies.robust} rejects them)",
    )


def _refused_message(verdict: Verdict, store, robot: str, remedies: Remedies, kept: str) -> str:
    try:
        current = store.current(robot)
    except StoreError:  # read strictly before; a file damaged since is the save's to report
        current = None
    stays = (
        f"{robot}'s version {current.version} stays current"
        if current is not None
        else f"{robot} still has no calibration"
    )
    return (
        f"{verdict.seen}. {stays}. Likely causes: "
        f"{verdict.causes}. To save it anyway: {remedies.accept}{kept}"
    )


def _save_judged(
    store,
    robot: str,
    calibrated: CalibratedModel,
    verdict: Verdict,
    fit_report: Callable[..., CalibrationReport],
    *,
    accept: bool,
    remedies: Remedies,
    keep: Callable[[str, str], str] | None = None,
) -> tuple[CalibrationReport, CalibratedModel | None]:
    """Save `calibrated` unless `verdict` refuses it and not `accept`: the report
    (`fit_report(version, warnings)`, a refusal's with `ok` false) and the calibration saved (None
    when nothing was). A calibration saved against the verdict records that it was. `keep(then,
    options)` writes the measurements of one not saved where they can be taken up again and says
    where ('' when it cannot)."""
    if not verdict.ok and not accept:
        kept = keep("fit them again, or save them as they are,", " --accept") if keep else ""
        error = _refused_message(verdict, store, robot, remedies, kept and f"; {kept}")
        return replace(fit_report(None), ok=False, error=error, refused=verdict.rule), None
    warnings = (
        (verdict.warning,) * bool(verdict.warning)
        if verdict.ok
        else (f"accepted although it would have been refused: {verdict.seen}",)
    )
    if warnings:
        info = calibrated.info
        calibrated = replace(calibrated, info={**info, "warnings": [*info["warnings"], *warnings]})
    try:
        version = store.save(calibrated)
    except StoreError as e:
        kept = keep("once the store can be written, save them", "") if keep else ""
        error = f"{e}; {kept}" if kept else str(e)
        return replace(fit_report(None), ok=False, error=error), None
    return fit_report(version, warnings), store.get(robot, version)


def calibrate_cell(
    controller,
    store,
    *,
    points: int = 50,
    tool: np.ndarray | None = None,
    tool_name: str = "PEG",
    plate: np.ndarray | None = None,
    seed: int = 0,
    robust: bool = False,
    dry: bool = False,
    sigma_mm: float = SIGMA_MM,
    home=None,
    on_progress: Progress | None = None,
    clock: Callable[[], float] = time.perf_counter,
    accept: bool = False,
    remedies: Remedies = API_REMEDIES,
) -> CalibrationRun:
    """Calibrate the arm behind `controller` (guarded execution and an instrument needed) with
    `points` touches of the plate's marks, and save the result in `store` under the controller's
    identity.

    `tool` (4, 4): the probe tool, flange to tip (default: the controller model's). `plate`: the
    plate's world frame (default: the cell's). `seed` chooses among equally good pose designs.
    `sigma_mm`: the measurement noise per world axis the design and the fit assume (the cell's).
    `home`: joints clear of the plate, where crossings that would dip toward it go by and where
    the arm ends (default: the PUMA's documented HOME).
    `on_progress(i, n, status)` hears of each touch and then of each validation visit.
    A calibration `judge` refuses is not saved (the report's `refused` says which rule, its
    `error` what was seen, with `remedies` spelt as the caller spells them) unless `accept`; its
    measurements are then written beside the store.
    """
    t0 = clock()
    robot = controller.identity
    report = on_progress or (lambda i, n, status: None)
    model = controller.model if tool is None else controller.model.with_base_tool(tool=tool)
    if refusal := noise_refusal(sigma_mm):
        return _refusal(robot, refusal, t0, clock)
    try:
        store.history(robot)  # strict; a dry run writes nothing, not even the lock file
    except StoreError as e:
        return _refusal(robot, str(e), t0, clock)
    if refusal := foreseen_refusal(model, points):
        return _refusal(robot, refusal, t0, clock)
    plate = plate_frame() if plate is None else np.asarray(plate, dtype=float)
    frames, ids = plate_marks(plate)
    try:
        design = plan_design(model, frames, ids, points, sigma_mm=sigma_mm, seed=seed)
    except DesignError as e:
        return _refusal(robot, f"no usable pose design: {e}", t0, clock)
    if dry:
        return CalibrationRun(
            _dry_report(robot, model, design, points, tool_name, sigma_mm, t0, clock),
            design=design,
        )

    try:
        store.check_writable(robot)  # a held lock found now, not after minutes of probing
    except StoreError as e:
        return _refusal(robot, str(e), t0, clock)
    zone = PlateZone(plate, *(PLATE_HALF_SIZE_MM,) * 2)
    home = PUMA560_HOME_RAD if home is None else home
    arm = CellProbe(controller, zone, home, model=model)
    v0 = controller.now()
    run = probe(arm, design, on_progress=report)
    meas = run.measurements

    try:
        fit = identify(model, meas, sigma_mm=sigma_mm, robust=robust)
    except CalibrationRefused as e:
        arm.park()  # a refusal says why; where the arm ends up is secondary
        # The touches were made: what was asked, planned and skipped is known all the same.
        out = CalibrationReport(
            ok=False,
            robot=robot,
            error=e.reason + _lost_touches(run.skipped, len(meas)),
            points_requested=points,
            points_planned=len(design.q),
            skipped=tuple(run.skipped),
            sigma_expected_mm=float(sigma_mm),
            tool=tool_name,
            seconds=clock() - t0,
            virtual_seconds=controller.now() - v0,
        )
        return CalibrationRun(out, measurements=meas, design=design)
    calibrated = fit.to_calibrated_model(robot, 0, meas, tool=model.tool, created=_now_iso())
    validation = _validate(arm, design, model, calibrated, report)
    parked = arm.park()
    replaced = sum(s.replacement >= 0 for s in run.skipped)
    extra_warnings = tuple(
        w
        for w in (
            run.skipped
            and f"{len(run.skipped)} touches gave no measurement (see skipped), {replaced} of "
            f"them replaced by spare touches: {len(meas)} of {points} planned measured",
            parked,
        )
        if w
    )
    # an instrument that says how noisy it is (the simulated tracker does) sharpens the verdict
    instrument = getattr(controller, "instrument_noise_mm", None)
    verdict = judge(fit, meas, validation, instrument_noise_mm=instrument, remedies=remedies)

    def fit_report(version: int | None, warnings=()) -> CalibrationReport:
        return _fit_report(
            robot,
            model,
            fit,
            points_requested=points,
            points_planned=len(design.q),
            skipped=run.skipped,
            validation=validation,
            tool_name=tool_name,
            store_version=version,
            extra_warnings=(*extra_warnings, *warnings),
            seconds=clock() - t0,
            virtual_seconds=controller.now() - v0,
        )

    def keep(then: str, options: str) -> str:
        return _keep_measurements(store, robot, meas, model, then=then, options=options)

    out, saved = _save_judged(
        store, robot, calibrated, verdict, fit_report, accept=accept, remedies=remedies, keep=keep
    )
    return CalibrationRun(out, measurements=meas, calibration=saved, design=design)


def _reason_kind(reason: str) -> str:
    """What a skip's reason says before its figures: `force spike` of `force spike: 64 N above
    60 N`, `the peg did not seat in the mark` of it with its note."""
    return re.split(r": | \(", reason, maxsplit=1)[0]


def _lost_touches(skipped, measured: int) -> str:
    """What a refusal adds when touches gave no measurement: how many, and the commonest kind of
    reason (the first of a tie) with the first touch that gave it."""
    if not skipped:
        return ""
    kinds = [_reason_kind(s.reason) for s in skipped]
    kind, count = Counter(kinds).most_common(1)[0]
    first = skipped[kinds.index(kind)]
    return (
        f" ({len(skipped)} touches gave no measurement and {measured} did; the commonest "
        f"reason, {count} times: {kind}, as at touch {first.index}: {first.reason})"
    )


def calibrate_measurements(
    nominal: RobotModel,
    measurements: Measurements,
    store,
    *,
    robot: str,
    robust: bool = False,
    sigma_mm: float = SIGMA_MM,
    tool_name: str = "",
    clock: Callable[[], float] = time.perf_counter,
    where: Callable[[int], str] | None = None,
    accept: bool = False,
    remedies: Remedies = API_REMEDIES,
) -> CalibrationRun:
    """Identify `nominal`'s errors (its tool: the probe tool used) from measurements recorded
    elsewhere and save them under `robot`, assuming `sigma_mm` of noise per world axis. No
    validation (the report's is None). `where(i)` names where measurement i came from (a file's
    line, `FILE:LINE`) in the refusals and warnings that name a point. A fit `judge` refuses is
    not saved unless `accept` (as for `calibrate_cell`)."""
    t0 = clock()
    if refusal := noise_refusal(sigma_mm):
        return _refusal(robot, refusal, t0, clock)
    try:
        store.check_writable(robot)
        fit = identify(nominal, measurements, sigma_mm=sigma_mm, robust=robust, where=where)
    except (StoreError, CalibrationRefused) as e:
        return _refusal(robot, getattr(e, "reason", str(e)), t0, clock)
    calibrated = fit.to_calibrated_model(
        robot, 0, measurements, tool=nominal.tool, created=_now_iso()
    )
    verdict = judge(fit, measurements, where=where, remedies=remedies)

    def fit_report(version: int | None, warnings=()) -> CalibrationReport:
        return _fit_report(
            robot,
            nominal,
            fit,
            points_requested=len(measurements),
            tool_name=tool_name,
            store_version=version,
            extra_warnings=warnings,
            seconds=clock() - t0,
        )

    out, saved = _save_judged(
        store, robot, calibrated, verdict, fit_report, accept=accept, remedies=remedies
    )
    return CalibrationRun(out, measurements=measurements, calibration=saved)


def _keep_measurements(
    store, robot: str, meas: Measurements, model: RobotModel, *, then: str, options: str = ""
) -> str:
    """Write the measurements of a calibration that was not saved beside the store (else in the
    temporary directory), as `--save-measurements` writes them, so `rclang calibrate
    --measurements` can take them up again; says where, and `then` what that command (with
    `options`) does with them ('' for a store with no directory: they are in the returned run)."""
    if not isinstance(store, ParameterStore):
        return ""
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%SZ")
    name = f"{robot}.measurements-{stamp}.csv"
    for directory in (store.directory, Path(tempfile.gettempdir())):
        path = directory / name
        try:
            write_measurements_csv(path, meas, robot=robot, revolute=model.revolute)
        except OSError:
            continue
        return (
            f"the {len(meas)} measurements are kept in {path}: {then} with `rclang calibrate "
            f"--measurements {path} --store {store.directory}{options}`"
        )
    return "the measurements could not be written anywhere either"


def _fit_report(
    robot,
    model,
    fit,
    *,
    points_requested,
    tool_name,
    store_version,
    seconds,
    points_planned=0,
    skipped=(),
    validation=None,
    extra_warnings=(),
    virtual_seconds=0.0,
) -> CalibrationReport:
    return CalibrationReport(
        ok=True,
        robot=robot,
        points_requested=points_requested,
        points_planned=points_planned,
        points_used=fit.points_used,
        skipped=tuple(skipped),
        rejected=fit.rejected,
        identifiable=tuple(n for n, m in zip(fit.names, fit.identifiable, strict=True) if m),
        unidentifiable=fit.unidentifiable,
        rank=fit.rank,
        condition_number=fit.condition_number,
        sigma_mm=fit.sigma_mm,
        sigma_expected_mm=fit.sigma_expected_mm,
        fit_rms_mm=fit.fit_rms_mm,
        fit_rms_xyz_mm=tuple(float(v) for v in fit.fit_rms_xyz_mm),
        fit_rms_3d_mm=fit.fit_rms_3d_mm,
        parameters=_parameters(model, fit.estimate, fit.std, fit.identifiable),
        warnings=(*extra_warnings, *fit.warnings),
        validation=validation,
        tool=tool_name,
        store_version=store_version,
        seconds=seconds,
        virtual_seconds=virtual_seconds,
    )


def _dry_report(
    robot, model, design: Design, points, tool_name, sigma_mm, t0, clock
) -> CalibrationReport:
    """The plan's report: what the poses identify; nothing measured, fitted or saved."""
    ana = identifiability(model, design.q)
    return CalibrationReport(
        ok=True,
        robot=robot,
        dry=True,
        points_requested=points,
        points_planned=len(design.q),
        identifiable=tuple(n for n, m in zip(ana.names, ana.identifiable, strict=True) if m),
        unidentifiable=ana.unidentifiable,
        rank=ana.rank,
        condition_number=design.condition_number,
        sigma_expected_mm=float(sigma_mm),
        tool=tool_name,
        seconds=clock() - t0,
    )


# ----- validation --------------------------------------------------------------------------------


def _rms(e: np.ndarray) -> float:
    e = e[np.isfinite(e)]
    return float(np.sqrt(np.mean(e**2))) if len(e) else math.nan


def _max(e: np.ndarray) -> float:
    e = e[np.isfinite(e)]
    return float(e.max()) if len(e) else math.nan


def _validate(
    arm: CellProbe, design: Design, model: RobotModel, cal: CalibratedModel, report: Progress
) -> ValidationReport:
    """Visit each held-out mark's validation point in its first two configurations (the default
    first where it reaches), grouped by configuration: a guarded nominal move, then the precise
    move, each measured by the instrument."""
    order = {c: k for k, c in enumerate(CONFIGS)}
    plan = sorted(
        ((k, c) for k, cs in enumerate(design.validation_configs) for c in cs[:2]),
        key=lambda kc: order[kc[1]],
    )
    visits = []
    for n, (k, config) in enumerate(plan):
        mark = (int(design.validation_marks[k][0]), int(design.validation_marks[k][1]))
        report(n, len(plan), f"validation: mark {mark[0]},{mark[1]} ({config})")
        visits.append(_visit(arm, design.validation_poses[k], mark, config, model, cal))
    report(len(plan), len(plan), f"validation: {len(plan)} visits")
    nominal = np.array([v.nominal_error_mm for v in visits])
    precise = np.array([v.precise_error_mm for v in visits])
    predicted = np.array([v.predicted_error_mm for v in visits])
    ws = predicted_error(model, cal.errors, cal.covariance, workspace_joints(model))
    return ValidationReport(
        marks=tuple((v.mark[0], v.mark[1], v.config) for v in visits),
        nominal_rms_mm=_rms(nominal),
        nominal_max_mm=_max(nominal),
        precise_rms_mm=_rms(precise),
        precise_max_mm=_max(precise),
        predicted_rms_mm=_rms(predicted),
        predicted_workspace_rms_mm=ws.rms_mm,
        nominal_contacts=sum(v.nominal_contact for v in visits),
        visits=tuple(visits),
    )


def _visit(arm: CellProbe, T, mark, config, model, cal: CalibratedModel) -> ValidationVisit:
    target = T[:3, 3]
    errors, contacts, notes = [], [], []
    predicted = math.nan
    for calibrated in (None, cal.model):
        try:
            reached = arm.reach(T, config, calibrated=calibrated, guard=VALIDATION_GUARD)
        except MotionError as e:
            errors.append(math.nan)
            contacts.append(False)
            notes.append(f"{'precise' if calibrated else 'nominal'}: {e.kind}: {e}")
            continue
        contacts.append(reached.triggered)
        tip = arm.measure_tip()
        errors.append(math.nan if reached.triggered else float(np.linalg.norm(tip - target)))
        if reached.triggered:
            notes.append(f"{'precise' if calibrated else 'nominal'}: stopped by a touch")
        if calibrated is not None:
            q = arm.joints()[None]
            predicted = predicted_error(model, cal.errors, cal.covariance, q).rms_mm
    return ValidationVisit(
        mark=mark,
        config=config,
        nominal_error_mm=errors[0],
        precise_error_mm=errors[1],
        predicted_error_mm=predicted,
        nominal_contact=contacts[0],
        precise_contact=contacts[1],
        note="; ".join(notes),
    )


# ----- the language's calibration service --------------------------------------------------------


def calibration_service(request: CalibrateRequest, host) -> CalibrationReport:
    """The `calibrate using TOOL on PLATE points N [noise SIGMA] [robust] [accept] [dry]` statement, run
    through a language host: `calibrate_cell` on the host's `controller` (its samples seen by the
    host's callback, trace and pacing, its cancel checked after each motion), saving into its `store`
    (the parameter store its `pmove` reads), with its `seed` and `on_progress`. The statement's
    `noise` is the `sigma_mm` the design and the fit assume (default the cell's, `SIGMA_MM`), its
    `robust` rejects mis-seated touches, its `accept` saves a calibration `judge` refuses."""
    with watched(host) as controller:
        return calibrate_cell(
            controller,
            host.store,
            points=request.points,
            tool=request.tool,
            tool_name=request.tool_name,
            plate=request.plate,
            seed=host.seed,
            dry=request.dry,
            robust=request.robust,
            sigma_mm=assumed_noise_mm(request.noise_mm),
            on_progress=host.on_progress,
            accept=request.accept,
            remedies=STATEMENT_REMEDIES,
        ).report
