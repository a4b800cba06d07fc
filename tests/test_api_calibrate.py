"""The calibration service as the language reaches it (`CalibrateRequest`), and the probe robot."""

import numpy as np
import pytest

from rclang.api.calibrate import SIGMA_MM, calibrate_cell, calibration_service, plate_marks
from rclang.api.probe_robot import CellProbe, PlateZone
from rclang.calibration.probe import ProbeRobot
from rclang.controller import Singular
from rclang.kinematics import fk, puma560
from rclang.kinematics.transforms import trans
from rclang.lang.host import CalibrateRequest
from rclang.lang.interpreter import Interpreter
from rclang.lang.parser import parse
from rclang.lang.values import Pose
from rclang.params import InMemoryStore
from rclang.sim import SimulatedCell, plate_frame
from rclang.sim.plate import PLATE_HALF_SIZE_MM


class CalibratingHost:
    """Just enough of a language host for `calibrate`: a controller, a store, the service."""

    def __init__(self, controller, store, seed=0):
        self.controller, self.store, self.seed, self.on_progress = controller, store, seed, None

    def calibrate(self, request):
        return calibration_service(request, self)


def run_program(text: str, host) -> list[str]:
    lines = []
    predeclared = {"PEG": Pose(puma560().tool), "PLATE": Pose(plate_frame())}
    Interpreter(host, predeclared=predeclared, output=lines.append).execute(parse(text))
    return lines


def test_a_dry_calibrate_statement_plans_without_moving_or_saving():
    cell, store = SimulatedCell(), InMemoryStore()
    out = run_program(
        "cal = calibrate using PEG on PLATE points 40 dry\n"
        "print cal.ok, cal.dry, cal.points_planned, cal.points_used, cal.rank\n",
        CalibratingHost(cell, store),
    )
    assert out == ["true true 40 0 25"]
    assert cell.now() == 0.0 and store.identities() == ()


def test_a_refused_calibrate_statement_reports_why_and_leaves_the_store_alone():
    cell, store = SimulatedCell(), InMemoryStore()
    out = run_program(
        "cal = calibrate using PEG on PLATE points 8\nprint cal.ok\nprint cal.error\n",
        CalibratingHost(cell, store),
    )
    assert out[0] == "false" and "too few points" in out[1]
    assert cell.now() == 0.0 and store.identities() == ()


def test_the_request_s_plate_places_the_marks():
    moved = plate_frame() @ trans(10.0, -5.0, 0.0)
    host = CalibratingHost(SimulatedCell(), InMemoryStore())
    far = plate_frame() @ trans(1500.0, 0.0, 0.0)
    report = calibration_service(
        CalibrateRequest("PEG", puma560().tool, "PLATE", far, 50, True), host
    )
    assert not report.ok and "no usable pose design" in report.error
    run = calibrate_cell(host.controller, host.store, plate=moved, dry=True)
    frames, _ = plate_marks(moved)
    seats = run.design.seat[:, :3, 3]
    # every planned seat is the apex of one of the moved plate's marks
    d = np.linalg.norm(seats[:, None] - frames[None, :, :3, 3], axis=-1).min(axis=1)
    assert np.all(d < 1e-9)


def test_the_report_mirrors_the_json_document():
    run = calibrate_cell(SimulatedCell(), InMemoryStore(), points=30, dry=True)
    doc = run.report.to_json()
    assert doc["ok"] and doc["points_planned"] == 30 and doc["points_used"] == 0
    assert doc["sigma_mm"] is None and doc["store_version"] is None
    assert [u["name"] for u in doc["unidentifiable"]] == [u.name for u in run.report.unidentifiable]


NOT_FOUND = ("error", "store_version", "sigma_mm", "fit_rms_mm", "fit_rms_xyz_mm", "fit_rms_3d_mm")


def test_a_dry_report_reads_the_same_in_a_program_and_in_the_json():
    cell, store = SimulatedCell(), InMemoryStore()
    names = ("points_requested", "points_planned", "points_used", "rank", *NOT_FOUND)
    out = run_program(
        "d = calibrate using PEG on PLATE points 30 dry\n"
        + "".join(f"print d.{n}\n" for n in names),
        CalibratingHost(cell, store),
    )
    doc = calibrate_cell(SimulatedCell(), InMemoryStore(), points=30, dry=True).report.to_json()
    assert out == ["30", "30", "0", "25", *["nothing"] * len(NOT_FOUND)]
    assert [doc[n] for n in names] == [30, 30, 0, 25, *[None] * len(NOT_FOUND)]


def test_the_probe_robot_satisfies_the_probe_protocol():
    cell = SimulatedCell()
    zone = PlateZone(plate_frame(), PLATE_HALF_SIZE_MM, PLATE_HALF_SIZE_MM)
    arm = CellProbe(cell, zone, cell.joints())
    assert isinstance(arm, ProbeRobot)


def test_the_probe_robot_needs_guards_and_an_instrument():
    class Bare:
        identity, model = "bare", puma560()

        def joints(self):
            return np.zeros(6)

        def now(self):
            return 0.0

        def execute(self, trajectory, *, until_t=None):
            raise AssertionError

        def stop(self):
            pass

    with pytest.raises(TypeError, match="guarded execution and an instrument"):
        CellProbe(Bare(), PlateZone(plate_frame(), 300.0, 300.0), np.zeros(6))


def test_a_nominal_visit_goes_up_across_and_down_clear_of_the_plate():
    cell = SimulatedCell()
    zone = PlateZone(plate_frame(), PLATE_HALF_SIZE_MM, PLATE_HALF_SIZE_MM)
    arm = CellProbe(cell, zone, cell.joints())
    frames, _ = plate_marks(plate_frame())
    above = frames @ trans(0.0, 0.0, -22.0)  # 10 mm above the surface, the peg down
    for k in (21, 47, 31):  # marks (3, 0), (6, 5), (4, 3)
        config = "righty,above,noflip"
        reached = arm.reach(above[k], config)
        assert not reached.triggered
        np.testing.assert_allclose(arm.measure_tip(), above[k][:3, 3], atol=8.0)
    log = cell.sample_log()
    heights = zone.height_mm(fk(puma560(), log.q)[:, :3, 3])
    assert heights.min() >= 9.0  # the lowest the tip went is the visits themselves


def test_report_fields_and_json_keys_are_one_vocabulary():
    from dataclasses import fields

    from rclang.api.calibrate import CalibrationReport, ValidationReport

    report = calibrate_cell(SimulatedCell(), InMemoryStore(), points=30, dry=True).report
    assert {f.name for f in fields(CalibrationReport)} == set(report.to_json())
    names = {f.name for f in fields(ValidationReport)}
    assert {"marks", "nominal_rms_mm", "precise_rms_mm", "predicted_workspace_rms_mm"} <= names


@pytest.mark.parametrize("truth_seed", [5, 8])
def test_a_calibration_of_a_random_robot_loses_no_touch(truth_seed):
    cell = SimulatedCell(truth="random", truth_seed=truth_seed, seed=truth_seed)
    report = calibrate_cell(cell, InMemoryStore(), seed=truth_seed).report
    assert report.ok and report.points_used == 50
    assert len(report.skipped) <= 1 and all(s.replacement >= 50 for s in report.skipped)


class BlockedDescents(SimulatedCell):
    """A cell whose second and fifth guarded descents stop at a singularity before moving."""

    def __init__(self, blocked=(2, 5)):
        super().__init__()
        self.guarded = 0
        self.blocked = blocked

    def execute(self, trajectory, guard=None, *, until_t=None):
        if guard is not None and trajectory.label == "probe":
            self.guarded += 1
            if self.blocked is all or self.guarded in self.blocked:
                raise Singular("blocked for the test", which="wrist")
        return super().execute(trajectory, guard, until_t=until_t)


def test_touches_that_fail_for_their_pose_are_replaced_by_spares_and_reported():
    run = calibrate_cell(BlockedDescents(), InMemoryStore())
    report = run.report
    assert report.ok and report.points_used == 50 and len(run.measurements) == 50
    assert [s.index for s in report.skipped] == [1, 4]
    assert all(s.reason.startswith("Singular") for s in report.skipped)
    spares = [s.replacement for s in report.skipped]
    assert len(set(spares)) == 2 and min(spares) >= 50
    assert any("2 touches gave no measurement" in w for w in report.warnings)
    doc = report.to_json()
    assert [s["replacement"] for s in doc["skipped"]] == spares


@pytest.mark.parametrize("points", [1, 8])
def test_too_few_points_are_refused_before_the_arm_moves_as_the_fit_would_refuse_them(points):
    from rclang.calibration import CalibrationRefused, identify
    from rclang.calibration.synthetic import random_joints, synthetic_measurements

    cell = SimulatedCell()
    report = calibrate_cell(cell, InMemoryStore(), points=points).report
    assert not report.ok and cell.now() == 0.0
    rng = np.random.default_rng(0)
    meas = synthetic_measurements(cell.model, random_joints(cell.model, points, rng), rng)
    with pytest.raises(CalibrationRefused) as refused:
        identify(cell.model, meas)
    assert report.error == refused.value.reason


def test_a_refusal_after_touches_that_gave_no_measurement_says_how_many_and_why():
    report = calibrate_cell(BlockedDescents(blocked=all), InMemoryStore(), points=12).report
    assert not report.ok and report.error.startswith("too few points")
    assert "touches gave no measurement and 0 did" in report.error
    assert "Singular" in report.error and "blocked for the test" in report.error


def test_a_refusal_after_probing_still_counts_what_was_asked_planned_and_skipped():
    cell = BlockedDescents(blocked=all)
    report = calibrate_cell(cell, InMemoryStore(), points=12).report
    assert not report.ok
    assert report.points_requested == 12 and report.points_planned >= 12
    assert report.points_used == 0 and len(report.skipped) == cell.guarded
    assert all(s.reason.startswith("Singular") for s in report.skipped)
    assert report.tool == "PEG" and report.sigma_expected_mm == SIGMA_MM
    assert report.virtual_seconds > 0.0 and report.store_version is None


PROBE_AFTER_CALIBRATING = """\
let cal = calibrate using PEG on PLATE points 30
const DOWN = rotx(180 deg)
var SURFACE = PLATE * trsl(0, 0, 8 mm)
pos TOUCH : T6 * PEG = SURFACE * trsl(37.5 mm, 0, 0) * DOWN
move PLATE * trsl(37.5 mm, 0, 40 mm) * DOWN
r = move PLATE * trsl(37.5 mm, 0, -10 mm) * DOWN mode cartesian speed 20 mm/s until force z < -2 N
waitfor completed
let seen = measure tip
update SURFACE from TOUCH
"""


def test_after_a_calibrate_statement_peg_is_the_calibrated_tool_and_t6_peg_is_the_tip():
    from rclang.api import Session

    store = InMemoryStore()
    s = Session(store=store)
    s.execute(PROBE_AFTER_CALIBRATING, wait=True)
    cal = store.current("sim-hayati1988")
    assert s.evaluate("cal.ok") and s.evaluate("r.reason") == "force"
    assert np.allclose(s.evaluate("PEG").m, cal.model.tool)
    seen = s.evaluate("seen").v
    tip = s.evaluate("(T6 * PEG).p").v
    assert np.linalg.norm(tip - seen) < 0.15  # the instrument's noise and the fit's residual
    assert abs(s.evaluate("SURFACE.z").value - seen[2]) < 0.15  # `update` solved from the same tip
    assert np.allclose(s.state().tip_mm, tip)

    s.execute("G = PLATE * trsl(100 mm, 50 mm, 60 mm) * DOWN\np = pmove G\nwaitfor completed")
    assert np.linalg.norm(s.evaluate("(p.t6 * PEG).p").v - s.evaluate("G.p").v) < 0.01
    nominal_tip = s.evaluate("(p.t6_nominal * PEG).p").v
    assert np.linalg.norm(nominal_tip - s.evaluate("G.p").v) > 0.1  # the nominal view stays nominal
    assert not any("another tool" in w.message for w in s.warnings)

    again = Session(store=store)  # a calibration already in the store is current from the start
    assert np.allclose(again.evaluate("PEG").m, cal.model.tool)


def test_calibrating_again_with_the_calibrated_peg_starts_from_its_nominal_geometry():
    from api_support import calibrated, errors_with

    from rclang.api import Session

    store = InMemoryStore()
    store.save(calibrated(errors_with(**{"tool.z": 0.4, "tool.x": -0.2})))
    asked = []
    s = Session(store=store, calibration=lambda request, host: asked.append(request) or 0)
    assert np.allclose(s.evaluate("PEG.p").v, (-0.2, 0.0, 175.4))
    s.execute("calibrate using PEG on PLATE points 30 dry")
    assert np.allclose(asked[0].tool, puma560().tool)


def hold_the_lock(store, robot: str, holder: str) -> int:
    """Take `robot`'s store lock as another writer would (a descriptor of its own)."""
    import fcntl
    import os

    store.directory.mkdir(parents=True, exist_ok=True)
    fd = os.open(store.directory / f"{robot}.lock", os.O_RDWR | os.O_CREAT, 0o666)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    os.pwrite(fd, holder.encode(), 0)
    return fd


def test_a_held_store_lock_refuses_the_calibration_before_the_arm_moves(tmp_path):
    import os

    from rclang.params import ParameterStore

    store, cell = ParameterStore(tmp_path), SimulatedCell()
    fd = hold_the_lock(store, "sim-hayati1988", "pid 4242 on bench, rclang params use 1")
    try:
        run = calibrate_cell(cell, store, points=30)
    finally:
        os.close(fd)
    assert not run.report.ok and "pid 4242 on bench" in run.report.error
    assert cell.now() == 0.0 and run.measurements is None
    assert store.identities() == ()


def test_measurements_of_a_calibration_the_store_refused_are_kept_beside_it(tmp_path):
    import os

    from rclang.calibration.measurements import read_measurements_csv
    from rclang.cli.main import main
    from rclang.params import ParameterStore

    store, taken = ParameterStore(tmp_path), []

    def another_writer_arrives(i, n, status):
        if status.startswith("validation") and not taken:  # after the touches, before saving
            taken.append(hold_the_lock(store, "sim-hayati1988", "pid 4242 on bench"))

    try:
        run = calibrate_cell(SimulatedCell(), store, points=30, on_progress=another_writer_arrives)
    finally:
        os.close(taken[0])
    report = run.report
    assert not report.ok and "pid 4242 on bench" in report.error
    (kept,) = tmp_path.glob("sim-hayati1988.measurements-*.csv")
    assert f"kept in {kept}" in report.error and f"--measurements {kept}" in report.error
    back = read_measurements_csv(kept)
    assert back.robot == "sim-hayati1988" and len(back.measurements) == len(run.measurements)
    np.testing.assert_array_equal(back.measurements.tip_mm, run.measurements.tip_mm)
    assert store.identities() == ()
    assert main(["calibrate", "--measurements", str(kept), "--store", str(tmp_path)]) == 0
    assert len(store.current("sim-hayati1988").measurements) == len(run.measurements)


def test_a_refused_calibrate_statement_whose_report_is_dropped_is_a_located_runtime_error():
    from rclang.lang.errors import RclRuntimeError

    cell, store = SimulatedCell(), InMemoryStore()
    with pytest.raises(RclRuntimeError, match="`calibrate` was refused: too few points") as e:
        run_program(
            'calibrate using PEG on PLATE points 8\nprint "after"\n', CalibratingHost(cell, store)
        )
    assert e.value.span.line == 1 and "cal.ok" in e.value.hint
    assert store.identities() == ()


def test_a_calibrate_statement_of_no_points_or_fewer_is_refused_before_anything_moves():
    from rclang.lang.errors import RclRuntimeError

    cell = SimulatedCell()
    with pytest.raises(RclRuntimeError, match="needs 1 point or more, got -3"):
        run_program(
            "c = calibrate using PEG on PLATE points -3\n", CalibratingHost(cell, InMemoryStore())
        )
    assert cell.now() == 0.0


@pytest.mark.parametrize(
    ("noise", "sigma"), [("noise 0.05 mm", 0.05), ("noise 0.2", 0.2), ("", 0.1)]
)
def test_a_calibrate_statement_s_noise_is_the_noise_the_design_and_the_fit_assume(noise, sigma):
    cell, store = SimulatedCell(), InMemoryStore()
    out = run_program(
        f"cal = calibrate using PEG on PLATE points 30 {noise} dry\nprint cal.sigma_expected_mm\n",
        CalibratingHost(cell, store),
    )
    assert out == [f"{sigma:g}"] and cell.now() == 0.0


@pytest.mark.parametrize("noise", ["1e-300 mm", "1e-9 mm"])
def test_a_calibrate_statement_s_noise_below_a_nanometre_is_refused_by_the_report(noise):
    cell, store = SimulatedCell(), InMemoryStore()
    out = run_program(
        f"cal = calibrate using PEG on PLATE points 30 noise {noise} dry\nprint cal.ok\n"
        "print cal.error\n",
        CalibratingHost(cell, store),
    )
    assert out[0] == "false" and "at least 1e-06 mm" in out[1]
    assert cell.now() == 0.0 and store.identities() == ()


def test_measurements_fitted_with_a_noise_below_a_nanometre_are_refused_not_a_crash():
    from rclang.api.calibrate import calibrate_measurements
    from rclang.kinematics import Measurements

    q = np.tile(np.linspace(-0.5, 0.5, 6), (20, 1)) + np.linspace(0, 1, 20)[:, None]
    meas = Measurements(q=q, tip_mm=fk(puma560(), q)[:, :3, 3])
    run = calibrate_measurements(puma560(), meas, InMemoryStore(), robot="arm", sigma_mm=1e-300)
    assert not run.report.ok and "at least 1e-06 mm" in run.report.error


def test_a_calibrate_statement_s_noise_reaches_the_service_in_mm():
    from rclang.api import Session

    asked = []
    s = Session(calibration=lambda request, host: asked.append(request) or 0)
    s.execute("calibrate using PEG on PLATE points 30 noise 0.005 cm\ncalibrate using PEG on PLATE")
    assert [r.noise_mm for r in asked] == [pytest.approx(0.05), None]


def test_a_calibrate_statement_s_noise_known_only_while_running_is_refused_located():
    from rclang.lang.errors import RclRuntimeError

    cell = SimulatedCell()
    program = "proc cal(s)\n  let c = calibrate using PEG on PLATE noise s\nend\ncal(-0.1 mm)\n"
    with pytest.raises(RclRuntimeError, match=r"`noise` must be more than 0 mm, got -0.1 mm") as e:
        run_program(program, CalibratingHost(cell, InMemoryStore()))
    assert (e.value.span.line, e.value.span.text()) == (2, "s") and cell.now() == 0.0


def test_a_misspelt_field_of_a_calibrate_report_is_found_before_the_arm_moves():
    import rclang

    src = (
        "let cal = calibrate using PEG on PLATE points 50 dry\n"
        "print cal.version, cal.validation.precise_rms\n"
        "print cal.store_version, cal.validation.precise_rms_mm, cal.parameters"
    )
    errors = rclang.check(src).errors
    assert [(e.span.line, e.message) for e in errors] == [
        (2, "the report has no field `version`"),
        (2, "the report has no field `precise_rms`"),
    ]
    assert "`store_version`" in errors[0].hint


def test_a_refusal_counts_lost_touches_by_the_kind_of_reason_not_its_figures():
    from rclang.api.calibrate import _lost_touches
    from rclang.calibration.probe import Skipped

    reasons = [
        "the peg did not seat in the mark (slipped)",
        "force spike: 64 N above 60 N",
        "force spike: 71 N above 60 N",
        "no contact: the descent reached its end without touching",
        "force spike: 88 N above 60 N",
        "the peg did not seat in the mark (tilted)",
    ]
    skipped = [Skipped(k + 3, (0, k), r) for k, r in enumerate(reasons)]
    assert _lost_touches(skipped, 40) == (
        " (6 touches gave no measurement and 40 did; the commonest reason, 3 times: force "
        "spike, as at touch 4: force spike: 64 N above 60 N)"
    )
    tie = [Skipped(0, (0, 0), reasons[3]), *skipped[:1], Skipped(9, (1, 1), reasons[3])]
    tie.append(skipped[5])
    assert "2 times: no contact, as at touch 0:" in _lost_touches(tie, 1)


def _refused_in_the_run(src: str) -> str:
    import rclang

    session = rclang.Session(seed=0)
    with pytest.raises(rclang.RclError) as stopped:
        session.execute(src, filename="t.rcl", check=False)
    return stopped.value.message


@pytest.mark.parametrize(
    ("src", "severity"),
    [
        ("calibrate using PEG on PLATE points 1", "error"),
        ("calibrate using PEG on PLATE points 8 dry", "error"),
        ("if T6.z > 0 mm\n  calibrate using PEG on PLATE points 1\nend", "warning"),
        ("try\n  calibrate using PEG on PLATE points 1\nexcept RuntimeError\nend", "warning"),
    ],
    ids=["statement", "dry", "may-not-run", "caught"],
)
def test_a_calibrate_of_too_few_points_is_refused_by_the_check_as_the_run_refuses_it(src, severity):
    import rclang

    (found,) = rclang.check(src, filename="t.rcl").diagnostics
    assert (found.severity, found.code) == (severity, "RuntimeError")
    points = src.split("points ")[1].split()[0]
    statement = f"calibrate using PEG on PLATE points {points}"
    assert found.message == _refused_in_the_run(statement)
    assert "too few points" in found.message and found.span.text().startswith(statement)


def test_a_bound_calibrate_of_too_few_points_is_a_warning_that_its_report_refuses_it():
    import rclang

    (found,) = rclang.check("cal = calibrate using PEG on PLATE points 5\nprint cal.ok").diagnostics
    assert not found.is_error and found.message.startswith("`calibrate` will be refused: too few")


def test_a_calibrate_of_too_few_points_is_no_calibration_before_a_pmove():
    import rclang

    found = rclang.check("calibrate using PEG on PLATE points 1\npmove PLATE * mark(3, 3)")
    assert [(d.severity, d.code, d.span.line) for d in found.diagnostics] == [
        ("error", "RuntimeError", 1),
        ("error", "NotCalibrated", 2),
    ]
