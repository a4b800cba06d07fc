"""Every motion statement through the real host on the simulated cell."""

import math
import threading
from pathlib import Path

import numpy as np
import pytest

import rclang
from rclang.controller import planner as pl
from rclang.kinematics import fk, puma560
from rclang.kinematics.puma import PUMA560_HOME_RAD
from rclang.lang.errors import RclError
from rclang.sim import mark_world
from tests.api_support import calibrated, errors_with, perfect_store

HOVER = "PLATE * mark(4, 2) * trsl(0, 0, -30 mm)"


def run(src, **kw):
    return rclang.run(src, **kw)


def error_of(src, **kw) -> RclError:
    with pytest.raises(RclError) as info:
        rclang.run(src, **kw)
    return info.value


def tip(result):
    return (result.state.t6 @ puma560().tool)[:3, 3]


def test_move_reaches_the_goal_in_joint_and_cartesian_mode():
    r = run(f"move {HOVER}\nmove PLATE * mark(5, 4) * trsl(0, 0, -30 mm) mode cartesian")
    assert [m.reason for m in r.motions] == ["done", "done"]
    goal = mark_world(5, 4) @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -30], [0, 0, 0, 1]])
    np.testing.assert_allclose(tip(r), goal[:3, 3], atol=1e-6)
    assert r.motions[1].config == "righty,above,noflip" and not r.motions[1].config_changed


def test_movej_home_and_depart_and_approach():
    r = run(f"move {HOVER} approach 20 mm\ndepart 40 mm mode cartesian\nmovej HOME")
    a, d, h = r.motions
    hover = mark_world(4, 2)[:3, 3] + np.array(
        [0, 0, 30.0]
    )  # a mark's z points down into the plate
    np.testing.assert_allclose(
        (a.t6 @ puma560().tool)[:3, 3], hover + np.array([0, 0, 20]), atol=1e-6
    )
    np.testing.assert_allclose(
        (d.t6 @ puma560().tool)[:3, 3], hover + np.array([0, 0, 60]), atol=1e-6
    )
    np.testing.assert_allclose(h.q, PUMA560_HOME_RAD, atol=1e-12)


def test_stop_dwells_and_waitfor_time_lets_time_run():
    r = run("stop 300 ms\nwaitfor completed\nwaitfor 500 ms")
    assert r.motions[0].duration_s == pytest.approx(0.3)
    assert r.state.time_s == pytest.approx(0.8)
    np.testing.assert_allclose(r.state.joints_rad, PUMA560_HOME_RAD)


def test_statements_take_no_time_and_waitfor_motion_stops_part_way():
    s = rclang.Session()
    s.execute(f"r = move {HOVER}")
    assert s.state().time_s == 0.0 and s.state().queued == 1
    s.execute("waitfor motion 50%")
    half = s.state()
    s.execute("waitfor completed")
    end = s.state()
    assert half.time_s == pytest.approx(end.time_s / 2, abs=0.005)
    start = fk(puma560(), PUMA560_HOME_RAD)[:3, 3]
    assert 0.2 < np.linalg.norm(half.tip_mm - start) / np.linalg.norm(end.tip_mm - start) < 0.8


def test_blending_saves_time_and_does_not_stop_at_the_via_point():
    moves = (
        "move PLATE * mark(4, 0) * trsl(0, 0, -80 mm)\nmove PLATE * mark(4, 6) * trsl(0, 0, -80 mm)"
    )
    exact = run(moves)
    blended = run("transition 300 ms\n" + moves)
    assert blended.state.time_s < exact.state.time_s - 0.1
    np.testing.assert_allclose(blended.state.joints_rad, exact.state.joints_rad, atol=1e-9)
    seen = []
    rclang.run("transition 300 ms\n" + moves, on_sample=lambda t, q, pose: seen.append(q))
    q = np.array(seen)
    speed = np.linalg.norm(np.diff(q, axis=0), axis=1)
    via = int(np.argmin(np.linalg.norm(q - blended.motions[0].q, axis=1)))
    assert speed[via] > 0.1 * speed.max()


def test_var_term_changed_mid_motion_replans_and_hold_keeps_its_latched_value():
    def program(kind):
        return f"""
{kind} TARGET = PLATE * mark(4, 1) * trsl(0, 0, -40 mm)
move TARGET
waitfor motion 40%
TARGET = PLATE * mark(4, 5) * trsl(0, 0, -40 mm)
waitfor completed
"""

    var, hold = run(program("var")), run(program("hold"))
    new = mark_world(4, 5)[:3, 3] + [0, 0, 40]
    old = mark_world(4, 1)[:3, 3] + [0, 0, 40]
    np.testing.assert_allclose(tip(var), new, atol=1e-6)
    np.testing.assert_allclose(tip(hold), old, atol=1e-6)


def test_a_remainder_that_fails_after_a_var_change_stops_with_a_located_error():
    e = error_of(
        "var T = PLATE * mark(4, 1) * trsl(0, 0, -40 mm)\nmove T\nwaitfor motion 30%\n"
        "T = trsl(3000 mm, 0, 0)\nwaitfor completed",
        filename="replan.rcl",
    )
    assert e.kind == "Unreachable" and e.span.line == 4
    assert "after `T` changed" in e.message and "replan.rcl:2" in e.format()


def test_pmove_with_the_true_calibration_puts_the_real_tip_on_the_goal():
    src = f"""
const G = {HOVER}
move G
waitfor completed
let a = measure tip
p = pmove G
waitfor completed
let b = measure tip
print distance(a, G) > 1 mm, distance(b, G) < 0.1 mm
"""
    r = run(src, store=perfect_store())
    assert r.output == ("true true",)
    p = r.motions[1]
    assert p.verb == "pmove" and p.precise.calibration_version == 1
    assert p.precise.residual_mm < 1e-3 and p.precise.iterations >= 1
    assert np.max(np.abs(p.precise.dq_from_nominal)) > 1e-4
    assert not np.allclose(p.t6, p.t6_nominal, atol=0.1)


def test_a_dwell_and_an_idle_wait_after_pmove_report_the_pose_the_arm_holds():
    # The arm does not move while it dwells or waits, so neither may its commanded tool pose.
    src = f"pmove {HOVER}\nstop 100 ms\nwaitfor completed\nwaitfor 100 ms"
    seen = []
    run(src, store=perfect_store(), on_sample=lambda t, q, pose: seen.append(pose[:3, 3]))
    p = np.array(seen)
    goal = mark_world(4, 2)[:3, 3] + [0.0, 0.0, 30.0]  # 30 mm above, the peg pointing down
    np.testing.assert_allclose(p[-1], goal, atol=1e-5)
    assert np.linalg.norm(np.diff(p[-45:], axis=0), axis=1).max() < 1e-9


#: Goals over the plate, the peg 30 mm above a mark and pointing down into it.
OVER_MARKS = ((3, 0), (4, 3), (5, 6), (6, 1))


def departures(verb, store, marks=OVER_MARKS, between=""):
    """For each mark: `verb` to 30 mm above it, `depart 50 mm`, each end measured with the
    tracker. The sideways (mm) and length (mm, minus 50) errors of the tip's measured way back
    from the goal's tool z, and the depart's result."""
    s = rclang.Session(store=store, seed=0)
    found = []
    for i, j in marks:
        s.execute(
            f"{verb} PLATE * mark({i}, {j}) * trsl(0, 0, -30 mm)\n{between}let a = measure tip\n"
            "d = depart 50 mm\nlet b = measure tip",
            wait=True,
        )
        way = s.evaluate("b").v - s.evaluate("a").v
        back = -mark_world(i, j)[:3, 2]  # a mark's z points into the plate
        along = float(way @ back)
        d = s.motion_results()[-1]
        found.append((float(np.linalg.norm(way - along * back)), along - 50.0, d))
    return found


def test_a_depart_after_pmove_backs_off_along_the_true_tool_axis():
    # Measured: 0.009-0.017 mm sideways, -0.014..+0.035 mm long (a nominal depart after the same
    # pmoves: 0.18-0.24 mm sideways, +0.10..+0.17 mm long).
    for sideways, length, d in departures("pmove", perfect_store()):
        assert sideways < 0.05 and abs(length) < 0.05
        assert d.precise.calibration_version == 1 and d.precise.iterations >= 1
        assert d.precise.residual_mm < 1e-3


def test_a_depart_after_a_move_stays_nominal_and_its_result_says_so():
    # Measured: 0.11-0.18 mm sideways, +0.10..+0.18 mm long: the nominal model's tool z.
    found = departures("move", perfect_store())
    assert max(sideways for sideways, _, _ in found) > 0.1
    assert all(d.precise is None for _, _, d in found)
    s = rclang.Session(store=perfect_store())
    s.execute(f"move {HOVER}\nd = depart 50 mm", wait=True)
    assert s.evaluate("d.precise") is False
    with pytest.raises(RclError) as info:
        s.evaluate("d.residual")
    assert info.value.kind == "TypeError" and "a nominal `depart`" in info.value.message


def test_a_depart_after_a_dwell_after_pmove_is_precise_and_so_is_the_depart_after_it():
    ((sideways, length, d),) = departures("pmove", perfect_store(), [(4, 3)], "stop 200 ms\n")
    assert sideways < 0.05 and abs(length) < 0.05 and d.precise is not None
    r = run(f"pmove {HOVER}\ndepart 20 mm\ndepart 20 mm", store=perfect_store())
    assert [m.precise is not None for m in r.motions] == [True, True, True]


def test_a_pmove_and_a_depart_queued_with_a_transition_blend_and_end_on_the_true_tool_axis():
    src = """
const G = PLATE * mark(4, 3) * trsl(0, 0, -30 mm)
pmove G
d = depart 50 mm transition 150 ms
let b = measure tip
print distance(b, G * trsl(0, 0, -50 mm)) < 0.05 mm, d.precise, d.calibration_version
"""
    blended = run(src, store=perfect_store())
    exact = run(src.replace(" transition 150 ms", ""), store=perfect_store())
    assert blended.output == exact.output == ("true true 1",)
    assert blended.state.time_s < exact.state.time_s - 0.1


def test_a_depart_plans_with_the_calibration_and_tol_of_the_pmove_it_leaves(monkeypatch):
    from rclang.api import host as host_module

    seen = []
    depart = host_module.pl.depart

    def watched(model, start, distance_mm, **kw):
        seen.append((kw["calibrated"], kw["precision"].tol_mm))
        return depart(model, start, distance_mm, **kw)

    monkeypatch.setattr(host_module.pl, "depart", watched)
    store = perfect_store()
    run(f"pmove {HOVER} tol 0.2 mm\ndepart 10 mm\nmove {HOVER}\ndepart 10 mm", store=store)
    (calibrated_model, tol_mm), (nominal, _) = seen
    assert calibrated_model is store.current("sim-hayati1988").model and tol_mm == 0.2
    assert nominal is None


def test_a_depart_after_pmove_whose_calibration_is_gone_is_a_located_not_calibrated_error():
    class Forgets:
        def __init__(self):
            self.kept = perfect_store()

        def current(self, identity):
            return self.kept.current(identity) if self.kept else None

    store = Forgets()
    s = rclang.Session(store=store)
    s.execute(f"pmove {HOVER}", wait=True)
    store.kept = None
    with pytest.raises(RclError) as info:
        s.execute("x = 1\ndepart 50 mm", wait=True)
    e = info.value
    assert e.kind == "NotCalibrated" and e.span.line == 2
    assert "follows a `pmove`" in e.message and "no calibration for robot" in e.message
    assert "calibrate" in e.hint and "move T6 * PEG * trsl(0, 0, -50 mm)" in e.hint
    assert s.host.queued() == 0


def test_a_depart_after_a_calibrate_leaves_the_probe_routine_s_last_motion_nominally():
    def probe(request, host):
        # as the probe routine does, straight on the controller: it ends at a nominal pose
        if not request.dry:
            start = pl.MotionState.at_rest(host.joints(), host.now())
            host.controller.execute(pl.plan_joint(host.model, start, PUMA560_HOME_RAD).trajectory)
        return 0

    src = f"pmove {HOVER}\ncalibrate using PEG on PLATE\nd = depart 50 mm"
    r = run(src, store=perfect_store(), calibration=probe)
    assert r.motions[-1].verb == "depart" and r.motions[-1].precise is None
    dry = run(src.replace("PLATE\n", "PLATE dry\n"), store=perfect_store(), calibration=probe)
    assert dry.motions[-1].precise is not None


def test_check_says_of_a_depart_after_pmove_what_it_says_of_the_pmove():
    src = f"pmove {HOVER}\ndepart 50 mm"
    assert [(d.code, d.span.line) for d in rclang.check(src).errors] == [("NotCalibrated", 1)]
    assert rclang.check(src, store=perfect_store()).diagnostics == ()


def test_t6_uses_the_current_calibration():
    store = perfect_store()
    s = rclang.Session(store=store)
    cal = store.current("sim-hayati1988")
    flange = fk(cal.model.with_base_tool(tool=np.eye(4)), PUMA560_HOME_RAD)
    np.testing.assert_allclose(s.state().t6, flange, atol=1e-9)
    assert s.state().calibration_version == 1


def executed(src, **kw) -> RclError:
    """The runtime error of `src`, run without the static pass (as a REPL runs it)."""
    with pytest.raises(RclError) as info:
        rclang.Session(**kw).execute(src, wait=True)
    return info.value


def test_pmove_without_a_calibration_says_how_to_get_one():
    e = executed(f"pmove {HOVER}")
    assert e.kind == "NotCalibrated" and "calibrate" in e.hint
    assert error_of(f"pmove {HOVER}").kind == "CheckError"


def test_pmove_refuses_another_robots_calibration():
    class Foreign:
        def current(self, identity):
            return calibrated(np.zeros(37), robot="sim-nominal")

    e = executed(f"pmove {HOVER}", store=Foreign())
    assert e.kind == "NotCalibrated" and "sim-nominal" in e.message and "--store" in e.hint


def test_pmove_that_cannot_converge_is_an_error_not_a_nominal_move():
    store = perfect_store()
    store.save(calibrated(errors_with(alpha4=0.5)))
    e = executed(f"pmove {HOVER}", store=store)
    assert e.kind == "NotConverged" and "did not converge" in e.message


@pytest.mark.parametrize(
    "guard, reason, words",
    [
        ("force z < -5 N", "force", "force z < -5 N"),
        ("force > 4 N", "force", "force > 4 N"),
        ("travel > 15 mm", "travel", "travel > 15 mm"),
        ("time > 300 ms", "time", "time > 0.3 s"),
    ],
)
def test_guarded_motions_report_the_condition_that_ended_them_in_the_programs_words(
    guard, reason, words
):
    src = f"""
move {HOVER}
r = move {HOVER} * trsl(0, 0, 60 mm) mode cartesian speed 20 mm/s until {guard}
print r.reason, r.triggered
"""
    r = run(src)
    assert r.output[0] == f"{reason} {words}"
    assert r.motions[1].reason == reason and r.motions[1].triggered == words


def test_every_guard_a_program_writes_is_worded_back_as_written():
    from rclang.lang.motions import GUARD_QUANTITY

    unit = {"force": "N", "torque": "Nm", "length": "mm", "time": "s"}
    written = [
        f"{' '.join(w for w in words if w)} > 100000 {unit[slot]}"
        for words, (_, slot) in GUARD_QUANTITY.items()
    ]
    src = f"move {HOVER}\nmove {HOVER} * trsl(0, 0, 5 mm) until {', '.join(written)}"
    e = error_of(src)
    assert e.kind == "GuardNotTriggered" and e.message.endswith(f"({', '.join(written)})")


def test_a_guarded_motion_that_reaches_its_goal_raises_guard_not_triggered():
    src = f"move {HOVER}\nmove {HOVER} * trsl(0, 0, 10 mm) mode cartesian until force z < -5 N"
    e = error_of(src)
    assert e.kind == "GuardNotTriggered"
    assert e.message.endswith("reached the goal with none of its conditions met (force z < -5 N)")


def test_an_unguarded_motion_into_the_plate_is_a_collision_and_the_arm_stays_at_contact():
    src = f"""
move {HOVER}
try
    move {HOVER} * trsl(0, 0, 40 mm) mode cartesian
    waitfor completed
except Collision as e
    print e.kind
end
"""
    r = run(src)
    assert r.output == ("Collision",)
    assert 186.0 < tip(r)[2] < 201.0  # stopped in the mark's dimple, where it first touched


def test_a_line_that_fails_in_the_middle_is_refused_before_the_arm_moves():
    src = """
const A = trsl(300 mm, 300 mm, 500 mm) * rotx(180 deg)
move A
waitfor completed
try
    move trsl(-300 mm, -300 mm, 500 mm) * rotx(180 deg) mode cartesian
except JointLimit as e
    print e.kind, e.fraction > 0, e.fraction < 1
end
print distance(T6 * PEG, A) < 0.001 mm
"""
    r = run(src)
    assert r.output == ("JointLimit true true", "true")


def test_measure_tip_reads_the_instrument_near_the_true_tip():
    from rclang.sim import true_model

    r = run("let m = measure tip\nprint m")
    true_tip = fk(true_model("hayati1988"), PUMA560_HOME_RAD)[:3, 3]
    seen = np.array([float(x) for x in r.output[0].removesuffix(" mm")[1:-1].split(",")])
    np.testing.assert_allclose(seen, true_tip, atol=0.1)


def test_update_solves_a_term_from_the_arm_where_it_stopped():
    src = """
var SURFACE = PLATE * trsl(0, 0, 10 mm)
pos TOUCH : T6 * PEG = SURFACE * trsl(37.5 mm, 0, 0) * rotx(180 deg)
pos ABOVE : T6 * PEG = SURFACE * trsl(37.5 mm, 0, 0) * rotx(180 deg) * trsl(0, 0, -30 mm)
pos BELOW : T6 * PEG = SURFACE * trsl(37.5 mm, 0, 0) * rotx(180 deg) * trsl(0, 0, 40 mm)
move ABOVE
r = move BELOW mode cartesian speed 20 mm/s until force z < -5 N
print r.reason
update SURFACE from TOUCH
print SURFACE.z > 199 mm, SURFACE.z < 202 mm
"""
    assert run(src).output == ("force", "true true")


def test_update_right_after_a_guarded_motion_reads_where_it_stopped():
    src = """
var SURFACE = PLATE * trsl(37.5 mm, 0, 10 mm)
pos HOVER : T6 * PEG = SURFACE * rotx(180 deg) * trsl(0, 0, -40 mm)
pos TOUCH : T6 * PEG = SURFACE * rotx(180 deg)
pos DEEP : T6 * PEG = SURFACE * rotx(180 deg) * trsl(0, 0, 30 mm)
move HOVER
move DEEP mode cartesian speed 20 mm/s until force z < -5 N, travel > 60 mm
update SURFACE from TOUCH
let seen = measure tip
print SURFACE.z > 199 mm, SURFACE.z < 202 mm, seen.z < 201 mm
"""
    assert run(src).output == ("true true true",)


def test_a_reading_after_a_partial_wait_is_taken_mid_motion():
    src = f"""
move {HOVER}
move {HOVER} * trsl(0, 0, -100 mm)
waitfor motion 50%
let mid = measure tip
let done = measure tip
waitfor completed
let final = measure tip
print distance(mid, final) > 10 mm, distance(mid, done) < 1 mm
"""
    assert run(src).output == ("true true",)


def test_on_sample_sees_every_executed_sample_with_its_commanded_pose():
    from rclang.sim import SimulatedCell

    seen = []
    cell = SimulatedCell()
    run(f"move {HOVER}\nstop 100 ms", controller=cell, on_sample=lambda *a: seen.append(a))
    log = cell.sample_log()
    assert len(seen) == len(log.t_s)
    t = np.array([s[0] for s in seen])
    np.testing.assert_array_equal(t, log.t_s)
    q, pose = seen[-1][1], seen[-1][2]
    np.testing.assert_allclose(pose, fk(puma560(), q), atol=1e-9)


def test_cancel_from_another_thread_stops_a_paced_motion_with_a_located_error():
    cancel = threading.Event()
    threading.Timer(0.2, cancel.set).start()
    s = rclang.Session(cancel=cancel, pace=1.0, filename="c.rcl")
    with pytest.raises(RclError) as info:
        s.execute("movej (250, -80, 20, 60, -30, 90)\nmovej HOME\nwaitfor completed")
    e = info.value
    assert e.kind == "Cancelled" and e.span.line == 3
    assert s.state().queued == 0
    assert not np.allclose(s.state().joints_rad, PUMA560_HOME_RAD)


def test_cancel_stops_a_loop_that_never_moves():
    cancel = threading.Event()
    threading.Timer(0.1, cancel.set).start()
    e = error_of("let i = 0\nwhile true\n  i = i + 1\nend", cancel=cancel)
    assert e.kind == "Cancelled" and e.span.line in (2, 3)


def test_a_moving_goal_is_tracked_in_cartesian_mode():
    src = """
func BELT(t) = trsl(0, 80 mm/s * t, 0)
pos TRACK : T6 * PEG = BELT * trsl(600 mm, -300 mm, 250 mm) * rotx(180 deg)
move trsl(600 mm, -150 mm, 320 mm) * rotx(180 deg)
r = move TRACK mode cartesian speed 150 mm/s
depart 50 mm
print r.reason
"""
    r = run(src)
    track = r.motions[1]
    t_end = r.state.time_s - r.motions[2].duration_s
    assert math.isclose((track.t6 @ puma560().tool)[1, 3], -300 + 80 * t_end, abs_tol=0.5)


def test_a_conveyor_faster_than_the_line_is_refused_by_the_planner_as_unreachable():
    src = """
func BELT(t) = trsl(0, 160 mm/s * t, 0)
pos TRACK : T6 * PEG = BELT * trsl(600 mm, -300 mm, 250 mm) * rotx(180 deg)
move trsl(600 mm, -150 mm, 320 mm) * rotx(180 deg)
try
    move TRACK mode cartesian speed 150 mm/s
except Unreachable as e
    print e.reason
    print e.message
end
"""
    r = run(src)
    assert r.output[0] == "too_fast"
    assert "the goal moves at" in r.output[1] and "faster than the line's 150 mm/s" in r.output[1]


@pytest.mark.parametrize("watched", [{}, {"cancel": threading.Event()}])
def test_waiting_past_the_end_of_a_motion_runs_on_into_the_next(watched):
    s = rclang.Session(**watched)
    s.execute(f"move {HOVER}\nmove PLATE * mark(5, 4) * trsl(0, 0, -30 mm)\nwaitfor 1.4 s")
    assert s.host.results()[0].duration_s < 1.2 and s.state().time_s == pytest.approx(1.4)
    s.wait()
    assert [r.reason for r in s.host.results()] == ["done", "done"]


def test_a_program_that_calibrates_then_uses_pmove_gets_the_new_calibration():
    src = """
const G = PLATE * mark(4, 2) * trsl(0, 0, -10 mm)
cal = calibrate using PEG on PLATE points 30
p = pmove G
waitfor completed
let b = measure tip
print p.calibration_version, distance(b, G) < 0.3 mm
"""
    progress = []
    r = run(src, on_progress=lambda i, n, status: progress.append(i))
    assert r.output == ("1 true",)
    assert r.state.calibration_version == 1 and progress


SIX_R_NOT_A_PUMA = [
    {"alpha": 90, "a": 0, "theta": 0, "d": 400},
    {"alpha": 0, "a": 500, "theta": 90, "d": 0},
    {"alpha": 90, "a": 50, "theta": 0, "d": 0},
    {"alpha": -90, "a": 0, "theta": 0, "d": 450},
    {"alpha": 90, "a": 0, "theta": 0, "d": 0},
    {"alpha": 0, "a": 0, "theta": 0, "d": 100},
]


@pytest.mark.parametrize("verb", ["move", "pmove"])
def test_a_pose_goal_on_an_arm_without_a_closed_form_says_so_and_points_to_movej(verb):
    from rclang.kinematics import RobotModel
    from tests.api_support import IdealArm

    model = RobotModel.from_table(SIX_R_NOT_A_PUMA, name="arm6")
    arm = IdealArm(model, np.zeros(6))
    with pytest.raises(rclang.CheckFailed) as info:
        rclang.run(f"{verb} trsl(500 mm, 100 mm, 600 mm) * rotx(180 deg)", controller=arm)
    (d,) = [
        d for d in info.value.diagnostics if "closed-form" in d.message
    ]  # pmove: uncalibrated too
    assert d.is_error and d.message.startswith(
        f"`{verb}` to `trsl(500 mm, 100 mm, 600 mm) * rotx(180 deg)`: the robot model 'arm6' has "
        "no closed-form inverse kinematics, which a motion to a pose needs: the PUMA solution "
        "needs a1 = 0"
    )
    assert "`movej`" in d.hint
    # at run time too (in a branch the checker cannot decide), and movej works
    program = "movej (10, 20, 30, 0, 0, 0)\nif T6.z > 0 mm\n  move trsl(500 mm, 0, 600 mm)\nend"
    with pytest.raises(rclang.MotionError, match="no closed-form inverse kinematics") as info:
        rclang.run(program, controller=IdealArm(model, np.zeros(6)))
    assert info.value.span.line == 3


THREE_R = [
    {"alpha": 0, "a": 0, "theta": 0, "d": 0},
    {"alpha": 90, "a": 300, "theta": 0, "d": 0},
    {"alpha": 0, "a": 250, "theta": 0, "d": 0},
]


def test_an_arm_of_three_joints_moves_by_its_joints_given_its_own_limits():
    from rclang.controller.planner import MotionLimits
    from rclang.kinematics import RobotModel
    from tests.api_support import IdealArm

    model = RobotModel.from_table(THREE_R, name="arm3")
    program = (
        "r = movej joints(10 deg, 20 deg, 30 deg)\nwaitfor completed\nprint r.reason, T6.z > 0 mm"
    )
    with pytest.raises(ValueError, match=r"the model 'arm3' has 3 .* with 3 values each"):
        rclang.run(program, controller=IdealArm(model, np.zeros(3)))
    limits = rclang.Limits(
        motion=MotionLimits(joint_speed_rad_s=[1.0] * 3, joint_accel_rad_s2=[3.0] * 3)
    )
    result = rclang.run(program, controller=IdealArm(model, np.zeros(3)), limits=limits)
    assert result.ok and result.output == ("done true",)


def test_a_caught_errors_missing_field_names_its_kind_and_lists_the_fields_it_has():
    err = error_of(
        "try\n  move PLATE * mark(0, 1) * trsl(0, 0, -80 mm)\n  waitfor completed\n"
        "except JointLimit as e\n  print e.reason\nend"
    )
    assert err.message == "a JointLimit error has no field `reason`"
    assert err.span.line == 5
    assert "`joint`" in err.hint and "`kind`" in err.hint and "`message`" in err.hint


def test_the_conveyor_program_follows_its_part_however_late_the_clock_is():
    # minutes of virtual time, as a `calibrate` before it takes
    program = (Path(__file__).resolve().parent.parent / "programs" / "conveyor.rcl").read_text()
    early = run(program)
    late = run("waitfor 300 s\n" + program)
    assert late.output == early.output
    assert late.state.time_s > 300 + early.state.time_s - 0.01


def test_a_failure_met_when_a_later_statement_reads_the_result_says_which_statement_waited():
    src = (
        "try\n"
        "  r = move PLATE * mark(3, 3) * trsl(0, 0, 5 mm)\n"
        "except Collision\n"
        "end\n"
        'print "between"\n'
        "print r.reason\n"
    )
    with pytest.raises(rclang.Collision) as e:
        rclang.Session().execute(src, filename="late.rcl", check=False)
    assert (e.value.span.line, e.value.span.col) == (2, 7)  # the motion that failed
    assert e.value.notes == (
        "it failed as the arm ran it, when the statement at late.rcl:6:1 waited for the motion",
    )
    with pytest.raises(rclang.Collision) as at_the_motion:
        rclang.Session().execute(
            "move PLATE * mark(3, 3) * trsl(0, 0, 5 mm)\nwaitfor completed\n", check=False
        )
    assert len(at_the_motion.value.notes) == 1  # the wait's own note, not a second one


def test_a_motion_bound_to_a_name_and_refused_as_it_is_planned_says_no_later_statement_waited():
    # the line from HOME to a goal computed at run time passes the wrist singularity: refused
    # as `r = move ...` plans it, which no statement waited for
    src = (
        "move PLATE * mark(2, 3) * trsl(0, 0, -50 mm)\n"
        "waitfor completed\n"
        "let P = T6 * PEG\n"
        "movej HOME\n"
        "r = move P * trsl(0, 0, 80 mm) mode cartesian\n"
    )
    with pytest.raises(rclang.Singular) as e:
        rclang.Session().execute(src, filename="bound.rcl", check=False)
    assert (e.value.span.line, e.value.span.col) == (5, 5)
    assert not any("waited" in note for note in e.value.notes)


def _pass_notes(err: RclError) -> list[str]:
    return [n for n in err.diagnostic().notes if n.startswith("in the `")]


def test_an_error_inside_loops_notes_each_loop_s_pass_innermost_first_after_the_call():
    src = (
        "proc go(k)\n"
        "  move PLATE * mark(k, 3) * trsl(0, 0, -50 mm)\n"
        "end\n"
        "let n = 0\n"
        "while n < 2\n"
        "  n = n + 1\n"
        "  for k in 2 .. 0 + n * 3\n"
        "    go(k)\n"
        "  end\n"
        "end\n"
    )
    err = error_of(src.replace("mark(k, 3) * trsl(0, 0, -50 mm)", "trsl(k * 300 mm, 0, 0)"))
    notes = err.diagnostic().notes
    calls = [n for n in notes if n.startswith("in go")]
    assert calls and notes.index(calls[0]) < notes.index(_pass_notes(err)[0])
    assert _pass_notes(err) == [
        "in the `for` at <string>:7:3, with k = 2",
        "in the `while` at <string>:5:1, on its pass 1",
    ]
    walked = error_of("let t = 0 mm\nfor x in [1 mm, 2 mm, 3 s]\n  t = t + x\nend\n")
    assert _pass_notes(walked) == ["in the `for` at <string>:2:1, at item 3 of 3: x = 3 s"]
    posed = error_of("for P in [PLATE, PLATE * trsl(0, 0, 0.5 s)]\n  move P\nend\n")
    assert _pass_notes(posed) == []  # the list's own error, before any pass


def test_a_failure_of_a_motion_an_earlier_pass_queued_names_no_pass():
    # the move queued in pass k = 3 fails as pass k = 4 waits: k = 4 would mislead (run
    # unchecked, as the check finds the collision before it)
    with pytest.raises(RclError) as info:
        rclang.Session().execute(
            "for k in 3 .. 5\n  waitfor completed\n  move PLATE * mark(k, 3) * trsl(0, 0, 5 mm)\n"
            "end\n",
            filename="<string>",
            wait=True,
        )
    err = info.value
    assert isinstance(err, rclang.Collision)
    assert _pass_notes(err) == []
    assert "the motion was queued at <string>:3:3" in err.diagnostic().notes[0]
