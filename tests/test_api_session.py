"""The embedding API: run, check and Session, the documented custom controller, the import rule."""

import io
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rclang
from rclang.kinematics.puma import PUMA560_HOME_RAD
from rclang.lang.errors import RclError, RclSyntaxError
from rclang.lang.values import Pose
from rclang.params import InMemoryStore
from tests.api_support import IdealArm, perfect_store
from tests.docs_support import resolve_dotted

ROOT = Path(__file__).resolve().parent.parent
HOVER = "PLATE * mark(4, 2) * trsl(0, 0, -30 mm)"
HEAVY = ("prompt_toolkit", "pygments", "scipy", "matplotlib")


def test_import_check_and_run_stay_light():
    code = f"""
import sys
import rclang
assert rclang.check("move {HOVER}").ok
r = rclang.run("move {HOVER}\\nprint T6.p")
assert r.ok
print(sorted(m for m in {HEAVY!r} if m in sys.modules))
"""
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]"


def test_import_rclang_loads_nothing_until_a_name_is_used():
    code = f"""
import sys
import rclang
print(sorted(m for m in sys.modules if m == "numpy" or m.startswith("rclang.")))
assert issubclass(rclang.Unreachable, rclang.MotionError)
assert issubclass(rclang.CheckFailed, rclang.RclError)
assert issubclass(rclang.NotCalibrated, rclang.RclError)
print(sorted(m for m in {HEAVY!r} if m in sys.modules))
"""
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.split("\n")[:2] == ["[]", "[]"]


def test_a_motion_error_at_run_time_is_caught_by_its_exported_class():
    # In a branch the checker cannot be sure the goal is reached, so the program runs.
    with pytest.raises(rclang.Unreachable) as info:
        rclang.run(f"move {HOVER}\nif T6.z > 0 mm\n    move trsl(3 m, 0, 0)\nend")
    e = info.value
    assert isinstance(e, rclang.RclError) and isinstance(e, rclang.MotionError)
    assert e.kind == "Unreachable" and e.span.line == 3 and e.reason == "too_far"
    assert not e.result.ok and e.result.error is e
    with pytest.raises(rclang.NotCalibrated):
        rclang.run(f"if T6.z > 0 mm\n    pmove {HOVER}\nend")
    with pytest.raises(rclang.Collision):
        rclang.run(
            f"move {HOVER}\nif T6.z > 0 mm\n    move PLATE * trsl(0, 0, -100 mm) * rotx(180 deg)\nend"
        )


def test_run_reports_output_motions_and_the_final_state():
    lines = []
    r = rclang.run(f"move {HOVER}\nprint 1 + 2", output=lines.append)
    assert r.ok and r.output == ("3",) and lines == ["3"]
    assert len(r.motions) == 1 and r.state.queued == 0
    np.testing.assert_allclose(r.state.tip_mm, [575.0, -75.0, 218.0], atol=1e-6)
    assert r.state.config == "righty,above,noflip" and r.state.calibration_version is None


def test_output_may_be_a_text_stream():
    stream = io.StringIO()
    rclang.run('print "a"\nprint "b"', output=stream)
    assert stream.getvalue() == "a\nb\n"


def test_a_check_error_refuses_the_program_before_anything_runs():
    from rclang.sim import SimulatedCell

    cell = SimulatedCell()
    with pytest.raises(rclang.CheckFailed) as info:
        rclang.run(f'print "x"\nmove {HOVER}\nmove trsl(3 m, 0, 0)', controller=cell)
    assert [d.code for d in info.value.diagnostics if d.is_error] == ["Unreachable"]
    assert cell.now() == 0.0 and len(cell.sample_log().t_s) == 0


def test_a_runtime_error_carries_the_partial_result():
    with pytest.raises(RclError) as info:
        rclang.run('print "before"\nerror "stop here"\nprint "after"', filename="p.rcl")
    e = info.value
    assert e.kind == "UserError" and str(e.span) == "p.rcl:2:1"
    assert e.result.output == ("before",) and not e.result.ok


def test_the_step_limit_stops_a_runaway_program():
    with pytest.raises(RclError) as info:
        rclang.run("while true\nend", limits=rclang.Limits(steps=50))
    assert info.value.kind == "StepLimit"


def test_run_program_parses_its_text_once(monkeypatch):
    import rclang.api.session as session_module

    parsed = []
    real_parse = session_module.parse
    monkeypatch.setattr(
        session_module, "parse", lambda *a, **k: parsed.append(a) or real_parse(*a, **k)
    )
    printed = []
    result = rclang.Session(output=printed.append).run_program("let n = 2\nprint n * 3")
    assert result.ok and printed == ["6"]
    assert len(parsed) == 1


def test_check_returns_located_diagnostics_for_editors():
    result = rclang.check(
        f"move {HOVER}\nlet x = 1 mm + 1 s\nmove trsl(3 m, 0, 0)", filename="e.rcl"
    )
    assert not result.ok
    assert [(d.code, d.span.line) for d in result.errors] == [("UnitError", 2), ("Unreachable", 3)]
    syntax = rclang.check("if true\n", filename="e.rcl")
    assert [d.code for d in syntax.diagnostics] == ["SyntaxError"]


def test_a_session_s_check_starts_from_the_sticky_settings_its_run_starts_from():
    s = rclang.Session(store=perfect_store())
    assert s.check(f"pmove {HOVER}").diagnostics == ()
    s.execute("tool GRIPPER = trsl(0, 0, 200 mm)\ntool GRIPPER\nspeed 10 mm/s")
    (warning,) = s.check(f"pmove {HOVER}").diagnostics
    assert warning.code == "NotCalibrated" and "tool `GRIPPER`" in warning.message
    # whether a straight line has used that speed since is not in the settings: no guess
    assert s.check("movej HOME").diagnostics == ()
    assert [d.code for d in s.check("speed 10 mm/s\nmovej HOME").warnings] == [""]


def test_a_session_s_check_and_run_program_know_the_names_its_earlier_statements_left():
    s = rclang.Session()
    s.execute(f"const H = {HOVER}\nlet FAR = trsl(3 m, 0, 0)")
    assert s.check("move H").ok
    assert [d.code for d in s.check("move FAR").errors] == ["Unreachable"]
    assert s.run_program("move H").ok
    with pytest.raises(rclang.CheckFailed):
        s.run_program("move FAR")


def test_a_checked_execute_refuses_an_error_before_running_and_carries_the_sticky_speed():
    warned = []
    s = rclang.Session(on_warning=warned.append)
    with pytest.raises(rclang.CheckFailed) as info:
        s.execute('print "before"\nmove trsl(3 m, 0, 0)', check=True)
    assert s.output == [] and info.value.diagnostics[0].code == "Unreachable"
    s.execute("speed 10 mm/s", check=True)
    s.execute("movej HOME", check=True, wait=True)
    (w,) = warned
    assert "the speed set by the earlier input `speed 10 mm/s` is for straight lines" in w.message
    s.evaluate("T6.z", check=True)
    assert len(warned) == 1  # a value asked for is not an unused one


def test_a_warning_the_check_gave_a_motion_is_not_given_again_when_it_runs():
    result = rclang.run(
        "move PLATE * mark(2, 2) * trsl(0, 0, -30 mm)\n"
        "mode cartesian\n"
        "move PLATE * mark(6, 6) * trsl(0, 0, -30 mm)"  # a line starting near the wrist singularity
    )
    near = [d for d in result.warnings if d.span.line == 3]
    assert len(near) == 1 and "passes near the wrist singularity" in near[0].message


def test_check_makes_motion_errors_that_may_not_happen_warnings():
    caught = rclang.check("try\n  move trsl(3 m, 0, 0)\nexcept Unreachable\nend")
    assert caught.ok and [d.code for d in caught.warnings] == ["Unreachable"]
    after_calibrate = rclang.check(f"calibrate using PEG on PLATE\npmove {HOVER}")
    assert after_calibrate.ok and after_calibrate.diagnostics == ()
    assert [d.code for d in rclang.check(f"pmove {HOVER}").errors] == ["NotCalibrated"]
    assert rclang.check(f"pmove {HOVER}", store=perfect_store()).diagnostics == ()


def test_check_samples_straight_lines_and_warns_about_configuration_changes():
    line = rclang.check(
        "move trsl(300 mm, 300 mm, 500 mm) * rotx(180 deg)\n"
        "move trsl(-300 mm, -300 mm, 500 mm) * rotx(180 deg) mode cartesian"
    )
    assert [d.code for d in line.errors] == ["JointLimit"] and "% of the motion" in line.errors[
        0
    ].message
    # from HOME with the wrist flipped to the default noflip, which no `config` asked for
    flipped = "movej (195 deg, -110 deg, -10 deg, 0, 60 deg, 15 deg)"
    change = rclang.check(f"{flipped}\nmove {HOVER}")
    assert change.ok and [d.code for d in change.warnings] == ["ConfigUnavailable"]


def test_a_movej_into_another_configuration_is_no_warning_as_its_joints_ask_for_it():
    there = rclang.check("movej (180, -90, 0, 0, 10, 0)\nmovej HOME")
    assert there.diagnostics == ()
    after = rclang.check("movej (180, -90, 0, 0, 10, 0)\nmove " + HOVER)
    assert [d.code for d in after.warnings] == ["ConfigUnavailable"]


@pytest.mark.parametrize(
    "program", ["const M = mark(7, 0)", "move PLATE * mark(3, -1) * trsl(0, 0, -50 mm)"]
)
def test_a_mark_outside_the_grid_known_before_running_is_refused_by_the_check_as_the_run(program):
    (found,) = rclang.check(program, filename="<session>").diagnostics
    with pytest.raises(RclError) as ran:
        rclang.Session().execute(program, wait=True)
    assert (found.severity, found.code) == ("error", "RuntimeError")
    assert (found.message, found.span) == (ran.value.message, ran.value.span)
    assert found.message.endswith("is outside 0..6") and found.span.text().startswith("mark(")


def test_a_mark_inside_the_grid_or_not_known_is_no_finding():
    assert rclang.check(
        "let i = 6\nconst M = mark(i, 0)\nfor k in 0 .. 6\n    print mark(k, 0)\nend\n"
        "for k in 0 .. floor(T6.z / 1 mm)\n    print mark(k, 0)\nend"
    ).ok


def test_predeclared_names_join_the_cells():
    names = {
        "FIXTURE": Pose(np.array([[1, 0, 0, 600], [0, 1, 0, 100], [0, 0, 1, 300], [0, 0, 0, 1.0]]))
    }
    r = rclang.run(
        "move FIXTURE * rotx(180 deg)\nwaitfor completed\nprint (T6 * PEG).p", predeclared=names
    )
    assert r.output == ("(600.000, 100.000, 300.000) mm",)
    refused = rclang.check("const FIXTURE = trsl(0, 0, 0)", predeclared=names)
    assert "cannot be redeclared" in refused.errors[0].message


def test_session_executes_incrementally_and_resets():
    s = rclang.Session()
    s.execute(f"const P = {HOVER}")
    s.execute("r = move P")
    assert s.state().queued == 1 and s.state().time_s == 0.0
    s.wait()
    assert s.state().queued == 0 and s.state().time_s > 0
    assert {"P", "r", "PLATE", "mark", "HOME", "trsl", "T6"} <= set(s.names())
    with pytest.raises(RclError, match="unknown name `UNKNOWN_NAME`"):
        s.execute("move UNKNOWN_NAME")
    s.execute("print r.reason")
    assert s.output[-1] == "done"
    s.reset()
    assert "P" not in s.names() and s.state().time_s == 0.0
    np.testing.assert_allclose(s.state().joints_rad, PUMA560_HOME_RAD)


def test_session_evaluates_an_expression_in_its_scope_with_located_errors():
    s = rclang.Session()
    s.execute("let n = 3\nfunc f(x) = f(x) + 1")
    assert s.evaluate("n * 2") == 6
    with pytest.raises(RclError, match="nested too deeply") as e:
        s.evaluate("2 * f(1)", filename="repl")
    assert (e.value.span.file, e.value.span.col) == ("repl", 1)
    with pytest.raises(RclSyntaxError, match="expected one expression"):
        s.evaluate("let m = 1")


def test_evaluating_nothing_or_statements_is_located_and_says_what_to_give():
    s = rclang.Session()
    with pytest.raises(RclSyntaxError) as nothing:
        s.evaluate("  ", filename="e")
    assert str(nothing.value.span) == "e:1:1" and "`T6.p`" in nothing.value.hint
    with pytest.raises(RclSyntaxError) as statements:
        s.evaluate("print 1\nprint 2", check=True)
    assert statements.value.message == "expected one expression, got 2 statements"
    assert "are run, not evaluated" in statements.value.hint
    with pytest.raises(TypeError, match="text must be"):
        s.check(None)


def test_store_none_stays_in_memory_and_never_writes_the_users_files(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.delenv("RCLANG_STORE", raising=False)
    s = rclang.Session()
    assert isinstance(s.store, InMemoryStore)
    s.execute(f"move {HOVER}", wait=True)
    assert not (tmp_path / "data").exists()


def test_the_documented_custom_controller_runs():
    text = (ROOT / "docs" / "embedding.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    example = next(b for b in blocks if "class IdealArm" in b)
    namespace = {}
    exec(compile(example, "docs/embedding.md", "exec"), namespace)
    arm = namespace["arm"]
    with pytest.raises(RclError) as info:
        rclang.Session(controller=arm).execute("move trsl(600, 0, 300) until force z < -5 N")
    assert "force sensing" in info.value.message
    with pytest.raises(RclError) as info:
        rclang.Session(controller=arm).execute("let m = measure tip")
    assert "instrument" in info.value.message


BELOW_THE_PLATE = "PLATE * trsl(0, 0, -100 mm) * rotx(180 deg)"  # its path from HOME crosses it


def test_check_refuses_a_first_motion_whose_path_from_home_crosses_the_plate():
    errors = rclang.check(f"move {BELOW_THE_PLATE}").errors
    assert [d.code for d in errors] == ["Collision"]
    assert errors[0].message.startswith("the path runs the peg into the plate")
    assert "joint motion's tool path crosses the plate" in errors[0].hint
    with pytest.raises(rclang.Collision):  # what the check foresaw
        rclang.run(f"if T6.z > 0 mm\n    move {BELOW_THE_PLATE}\nend")


def test_a_path_into_the_plate_that_may_not_run_or_is_caught_is_a_warning():
    for src in (
        f"if T6.z > 0 mm\n    move {BELOW_THE_PLATE}\nend",
        f"try\n    move {BELOW_THE_PLATE}\n    waitfor completed\nexcept Collision\n    print 1\nend",
    ):
        result = rclang.check(src)
        assert result.ok and [d.code for d in result.warnings] == ["Collision"]


def test_a_path_into_the_plate_in_a_try_that_ends_before_it_runs_is_said_to_escape_it():
    src = f"try\n    move {BELOW_THE_PLATE}\nexcept Collision\n    print 1\nend"
    result = rclang.check(src)
    assert result.ok and len(result.warnings) == 2
    assert "queues and returns at once" in result.warnings[0].message
    with pytest.raises(rclang.Collision):  # the `try` has ended when the arm meets the plate
        rclang.Session().execute(src, check=False, wait=True)


SHORT_TOOL = (
    "tool GRIPPER = trsl(0, 0, 140 mm)\n"  # 35 mm short of the peg that stays mounted
    "const G = PLATE * mark(4, 3) * trsl(0, 0, -22 mm)\n"
    "move G\n"
    "tool GRIPPER\n"
)


@pytest.mark.parametrize("goal", ["move G", "pmove G tol 0.001 mm"])
def test_check_tests_the_mounted_peg_against_the_plate_whatever_tool_is_declared(goal):
    errors = [d for d in rclang.check(SHORT_TOOL + goal).errors if d.code == "Collision"]
    assert [d.span.line for d in errors] == [5]
    assert "the peg into the plate" in errors[0].message
    with pytest.raises(rclang.Collision):  # what the check foresaw
        rclang.run(SHORT_TOOL + f"if T6.z > 0 mm\n    {goal}\nend", store=perfect_store())


def test_check_still_tests_a_declared_tool_point_beyond_the_peg():
    src = (
        "tool LONG = trsl(0, 0, 210 mm)\n"
        "const G = PLATE * mark(4, 3) * trsl(0, 0, -30 mm)\n"
        "move G\n"
        "tool LONG\n"
        "move PLATE * mark(4, 3) * trsl(0, 0, 15 mm)\n"
    )
    errors = rclang.check(src).errors
    assert [(d.code, d.span.line) for d in errors] == [("Collision", 5)]
    assert "the tool point" in errors[0].message


def test_check_follows_known_motions_over_the_plate_and_clear_of_it():
    over = "PLATE * trsl(0, 0, 60 mm) * rotx(180 deg)"
    assert rclang.check(f"move {over}\nmovej HOME").ok
    under = "movej (197.3, -173.9, 2.9, 0, -9, 17.3)"  # the peg 100 mm below the plate's top
    src = f"move {over}\n{under}\nmovej HOME\nmove {BELOW_THE_PLATE}"
    assert [(d.code, d.span.line) for d in rclang.check(src).errors] == [
        ("Collision", 2),
        ("Collision", 3),  # back up through it
        ("Collision", 4),
    ]
    # A guarded motion ends where its guard stops it, not at its goal inside the plate.
    probe = (
        "move PLATE * trsl(37.5 mm, 0, -10 mm) * rotx(180 deg) mode cartesian until force z < -5 N"
    )
    assert rclang.check(f"move {over}\n{probe}\nmove {over}").ok
    # A session checks from where its arm is.
    s = rclang.Session()
    s.execute(f"move {over}", wait=True)
    assert [d.code for d in s.check(under).errors] == ["Collision"]


def test_check_refuses_a_line_to_a_goal_inside_the_singularity_threshold_and_warns_for_joints():
    goal = "PLATE * mark(1, 0) * trsl(0, 0, -22 mm)"  # |sin q5| = 0.016 < 0.02
    line = rclang.check(f"move {goal} mode cartesian")
    assert [d.code for d in line.errors] == ["Singular"]
    assert "too close to the wrist singularity" in line.errors[0].message
    joint = rclang.check(f"move {goal}")
    assert joint.ok and [d.code for d in joint.warnings] == ["Singular"]


def test_pmove_with_another_tool_warns_that_only_the_probe_tool_was_calibrated():
    r = rclang.run(
        f"tool GRIPPER = trsl(0, 0, 190 mm)\ntool GRIPPER\npmove {HOVER}", store=perfect_store()
    )
    assert any("only the probe tool's tip position" in d.message for d in r.warnings)


def test_a_store_that_cannot_answer_is_a_not_calibrated_error_with_its_reason():
    from rclang.kinematics import CalibrationSourceError

    class Broken:
        def current(self, identity):
            raise CalibrationSourceError("store.json: corrupt")

    with pytest.raises(RclError) as info:
        rclang.Session(store=Broken()).execute(f"pmove {HOVER}")
    assert info.value.kind == "NotCalibrated" and "corrupt" in info.value.message
    assert [d.code for d in rclang.check(f"pmove {HOVER}", store=Broken()).errors] == [
        "NotCalibrated"
    ]


@pytest.mark.parametrize(
    ("call", "error", "words"),
    [
        (lambda: rclang.run(b"print 1"), TypeError, "got bytes: decode it first"),
        (lambda: rclang.run(Path("p.rcl")), TypeError, "got a path"),
        (lambda: rclang.check(None), TypeError, "source must be the program's text"),
        (lambda: rclang.run("print 1", seed="3"), TypeError, "seed must be a whole number"),
        (lambda: rclang.run("print 1", seed=1.5), TypeError, "seed must be a whole number"),
        (lambda: rclang.run("print 1", pace="fast"), TypeError, "pace must be a number"),
        (lambda: rclang.run("print 1", store="/tmp/s"), TypeError, "ParameterStore(directory)"),
        (lambda: rclang.check("print 1", store="/tmp/s"), TypeError, "ParameterStore"),
        (lambda: rclang.run("print 1", limits=5), TypeError, "limits must be an rclang.Limits"),
        (lambda: rclang.run("print 1", controller="sim"), TypeError, "lacks identity, model"),
        (lambda: rclang.run("print 1", model="puma560"), TypeError, "must be a RobotModel"),
        (lambda: rclang.run("print 1", trace="t.csv"), TypeError, "trace must be a text stream"),
        (lambda: rclang.run("print 1", on_sample=3), TypeError, "on_sample must be a callable"),
        (lambda: rclang.run("print 1", predeclared=[1]), TypeError, "must be a mapping"),
        (lambda: rclang.run("print 1", predeclared={"T6": 5}), ValueError, "the language's own"),
        (lambda: rclang.run("print 1", predeclared={"a b": 5}), ValueError, "is not a name"),
        (lambda: rclang.Session().execute(b"print 1"), TypeError, "got bytes"),
    ],
)
def test_an_argument_of_the_wrong_kind_is_refused_at_once_naming_it(call, error, words):
    with pytest.raises(error) as e:
        call()
    assert words in str(e.value)


def test_a_bare_numpy_transform_as_a_predeclared_name_is_refused_with_the_wrapper_to_use():
    with pytest.raises(TypeError, match=r"Pose\(m\)"):
        rclang.run("print X.p", predeclared={"X": np.eye(4)})
    result = rclang.run("print X.p, N, S", predeclared={"X": Pose(np.eye(4)), "N": 2, "S": "a"})
    assert result.output == ("(0.000, 0.000, 0.000) mm 2 a",)


def test_checking_pmove_for_an_identity_that_names_no_store_file_is_a_located_error(tmp_path):
    from rclang.params import ParameterStore

    result = rclang.check(f"pmove {HOVER}", store=ParameterStore(tmp_path), robot="bad/id")
    (error,) = result.errors
    assert "cannot name a store file" in error.message and error.span.line == 1


_LOOP = """
let i = 0
while i < {n}
  movej (200 deg, -110 deg, -10 deg, 0, -60 deg, 15 deg)
  movej (190 deg, -110 deg, -10 deg, 0, -60 deg, 15 deg)
  i = i + 1
end
"""


def _kept_bytes(session, text: str, *, first: str = "") -> int:
    """The memory still held after `session` runs `text` (tracemalloc's count), having run
    `first` traced too (so what `text` replaces of it counts as freed)."""
    import gc
    import tracemalloc

    tracemalloc.start()
    try:
        if first:
            session.execute(first, wait=True)
        gc.collect()
        before = tracemalloc.get_traced_memory()[0]
        session.execute(text, wait=True)
        gc.collect()
        return tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()


def test_a_long_program_keeps_its_motions_outcomes_not_their_trajectories():
    from rclang.sim import SimulatedCell

    session = rclang.Session(
        controller=SimulatedCell(log_capacity=10), store=InMemoryStore(), filename="loop.rcl"
    )
    session.execute(_LOOP.format(n=10), wait=True)
    kept = _kept_bytes(session, _LOOP.format(n=50))
    assert len(session.motion_results()) == 120
    # A motion's result is a few poses (about 2 kB); its trajectory and samples were ten times that.
    assert kept / 100 < 6_000, kept / 100


@pytest.fixture(scope="module")
def weeks_long_session():
    """A session keeping a history of 50 that binds `first` to a motion, then runs 2,000 more:
    (the session, the memory the last 150 of them kept)."""
    from tests.api_support import IdealArm

    session = rclang.Session(controller=IdealArm(), history=50)
    session.execute("first = movej (180 deg, -110 deg, -10 deg, 0, -60 deg, 15 deg)")
    session.execute(_LOOP.format(n=900), wait=True)
    # The next 50 motions replace the whole history, so only the last 150 may add to it.
    kept = _kept_bytes(session, _LOOP.format(n=75), first=_LOOP.format(n=25))
    return session, kept


def test_memory_per_motion_is_flat_once_the_history_is_full(weeks_long_session):
    session, kept = weeks_long_session
    assert len(session.motion_results()) == 50 and session.motion_count() == 2001
    # Unbounded, each motion kept its result: about 0.9 kB on this arm (1.6 kB on the cell's).
    assert kept / 150 < 200, kept / 150


def test_a_bound_result_still_reads_after_2000_later_motions(weeks_long_session):
    session, _ = weeks_long_session
    assert session.evaluate("first.reason") == "done"
    q = session.evaluate("first.q").q
    assert np.allclose(np.degrees(q[:3]), [180.0, -110.0, -10.0], atol=1e-6)
    # The latest results are the loop's, oldest first.
    assert [np.degrees(r.q[0]).round(6) for r in session.motion_results()[-2:]] == [200.0, 190.0]


def test_a_result_no_longer_bound_is_forgotten_once_its_motion_has_ended():
    import gc
    import weakref

    session = rclang.Session(history=1)
    session.execute(f"r = move {HOVER}", wait=True)
    first = weakref.ref(session.motion_results()[0])
    session.execute(f"r = depart 10 mm\nmove {HOVER}", wait=True)
    gc.collect()
    assert first() is None, "r is bound again, `last` is a later motion, the history is full"
    assert session.evaluate("r.verb") == "depart" and session.evaluate("last.verb") == "move"
    assert len(session.motion_results()) == 1 and session.motion_count() == 3


def test_a_program_run_on_a_session_reports_its_own_output_motions_and_warnings():
    session = rclang.Session(history=3)
    session.execute(f'print "earlier"\nmove {HOVER}', wait=True)
    result = session.run_program(
        f"let i = 0\nwhile i < 5\n  print i\n  i = i + 1\nend\nmove {HOVER}\ndepart 5 mm"
    )
    assert result.output == ("2", "3", "4")  # the latest `history` of its five lines
    assert [m.verb for m in result.motions] == ["move", "depart"]
    assert session.output == ["2", "3", "4"] and session.motion_count() == 3


def test_a_run_result_says_how_many_of_its_motions_the_history_bound_dropped():
    cut = rclang.run(f"move {HOVER}\ndepart 5 mm\ndepart 6 mm\ndepart 7 mm", history=2)
    assert [m.verb for m in cut.motions] == ["depart", "depart"] and cut.motions_dropped == 2
    session = rclang.Session(history=3)
    session.execute(f"move {HOVER}\ndepart 5 mm", wait=True)  # earlier: not the program's
    whole = session.run_program("depart 6 mm")
    assert len(whole.motions) == 1 and whole.motions_dropped == 0
    with pytest.raises(RclError) as info:
        session.run_program(
            'depart 1 mm\ndepart 2 mm\ndepart 3 mm\ndepart 4 mm\nwaitfor completed\nerror "stop"'
        )
    partial = info.value.result
    assert len(partial.motions) == 3 and partial.motions_dropped == 1


def test_the_results_since_a_count_are_what_ran_after_it_as_far_as_the_history_keeps():
    session = rclang.Session(history=2)
    session.execute(f"move {HOVER}", wait=True)
    before = session.motion_count()
    assert session.motion_results_since(before) == ()
    session.execute("depart 5 mm\ndepart 6 mm", wait=True)
    assert [r.verb for r in session.motion_results_since(before)] == ["depart", "depart"]
    session.execute(f"move {HOVER}", wait=True)
    assert [r.verb for r in session.motion_results_since(before + 2)] == ["move"]
    assert [r.verb for r in session.motion_results_since(before)] == ["depart", "move"]


def test_the_count_results_are_asked_since_must_be_a_whole_number_of_zero_or_more():
    session = rclang.Session()
    with pytest.raises(TypeError, match="count must be a whole number >= 0, got str 'a'"):
        session.motion_results_since("a")
    with pytest.raises(TypeError, match="count must be a whole number >= 0, got float"):
        session.motion_results_since(1.5)
    with pytest.raises(ValueError, match="count must be a whole number >= 0, got -1"):
        session.motion_results_since(-1)


def test_history_must_be_a_whole_number_of_one_or_more():
    with pytest.raises(ValueError, match="history must be a whole number >= 1, got 0"):
        rclang.Session(history=0)
    with pytest.raises(TypeError, match="history must be a whole number"):
        rclang.run("print 1", history=2.5)


def _documented_parameters(doc: str, call: str) -> list[tuple[str, object]]:
    """`call(...)`'s parameters in docs/embedding.md's signature block: (name, default) pairs, the
    default `inspect.Parameter.empty` where none is written."""
    import ast
    import inspect

    text = re.search(rf"^    {re.escape(call)}\((.*?)\)", doc, re.S | re.M).group(1)
    out = []
    for part in (p.strip() for p in text.split(",")):
        if part == "*":
            continue
        name, _, default = part.partition("=")
        out.append((name, ast.literal_eval(default) if default else inspect.Parameter.empty))
    return out


def test_the_signatures_in_the_embedding_docs_are_the_codes():
    import inspect

    doc = (ROOT / "docs" / "embedding.md").read_text()
    for call, fn in (("rclang.run", rclang.run), ("rclang.check", rclang.check)):
        code = [(p.name, p.default) for p in inspect.signature(fn).parameters.values()]
        assert code == _documented_parameters(doc, call), call
    # "rclang.Session(same parameters as run, filename="<session>")"
    session = inspect.signature(rclang.Session).parameters
    run = inspect.signature(rclang.run).parameters
    assert set(session) == set(run) - {"source"}
    assert session["filename"].default == "<session>"


def test_every_public_name_is_documented_and_every_documented_name_exists():

    doc = (ROOT / "docs" / "embedding.md").read_text()
    for name in rclang.__all__:
        if name != "__version__":
            assert f"`rclang.{name}`" in doc or re.search(rf"\b{name}\b", doc), name
    for dotted in set(re.findall(r"\brclang(?:\.[A-Za-z_]\w*)+", doc)):
        assert resolve_dotted(dotted) is not None, dotted


def test_a_host_catches_a_cancel_by_its_exported_name():
    cancel = lambda: True  # noqa: E731
    with pytest.raises(rclang.Cancelled):
        rclang.run("print 1", cancel=cancel)
    with pytest.raises(rclang.StepLimit):
        rclang.run("while true\n    let x = 1\nend", limits=rclang.Limits(steps=50))


def test_the_step_limit_bounds_each_execute_not_the_sessions_life():
    s = rclang.Session(limits=rclang.Limits(steps=20))
    for _ in range(50):  # 50 statements in all, more than the limit, in calls of one
        s.execute("print 1")
    s.evaluate("T6.p")
    with pytest.raises(rclang.StepLimit, match="ran 20 steps"):
        s.execute("let i = 0\nwhile i < 30\n    i = i + 1\nend")
    s.execute("print 2")  # the next call starts its count afresh
    assert s.output[-1] == "2"


def test_the_session_docstring_names_every_parameter():
    import inspect

    doc = inspect.getdoc(rclang.Session)
    missing = [p for p in inspect.signature(rclang.Session).parameters if f"`{p}" not in doc]
    assert missing == []


def test_the_host_hears_each_pass_of_a_warned_motion_in_a_loop_but_the_one_the_check_foretold():
    text = (
        "move PLATE * mark(2, 4) * trsl(0, 0, -60 mm)\nfor i in 1 .. 3\n"
        "  move PLATE * mark(2, 4) * trsl(0, 0, -20 mm) mode cartesian\n  depart 40 mm\nend"
    )
    warned = []
    result = rclang.Session(on_warning=warned.append).run_program(text)
    assert result.ok
    at_line_3 = [d for d in warned if d.span.line == 3]
    near = "the motion passes near the wrist singularity (|sin q5| = 0.053) at the goal"
    ran = f"`move` to `PLATE * mark(2, 4) * trsl(0, 0, -20 mm)`: {near}"
    assert [d.message for d in at_line_3] == [ran, ran, ran]  # the check's, in the run's words
    assert {(d.code, d.figure.name, d.figure.text) for d in at_line_3} == {
        ("Singular", "|sin q5|", "0.053")
    }
    assert list(result.warnings) == warned


def test_the_host_hears_every_warning_a_loop_repeats_with_its_figure():
    text = (
        "move PLATE * mark(2, 4) * trsl(0, 0, -60 mm)\nmode cartesian\nfor i in 0 .. 19\n"
        "  move PLATE * mark(2, 4) * trsl(0, 0, -20 mm + i * 0.5 mm)\nend"
    )
    warned = []
    session = rclang.Session(on_warning=warned.append)
    session.run_program(text)
    figures = [d.figure.value for d in warned if d.span.line == 4]
    assert len(figures) == 20 and figures == sorted(figures, reverse=True)
    assert session.warnings == warned


def _refused_pmove_hints(**host) -> tuple[str, str]:
    """The hints of `pmove` without a calibration: refused before running, and met in a branch
    as the program runs."""
    goal = "trsl(600 mm, 100 mm, 400 mm) * rotx(180 deg)"
    with pytest.raises(rclang.CheckFailed) as checked:
        rclang.run(f"pmove {goal}", controller=IdealArm(), **host)
    with pytest.raises(rclang.NotCalibrated) as ran:
        rclang.run(f"if T6.z > 0 mm\n    pmove {goal}\nend", controller=IdealArm(), **host)
    return checked.value.hint, ran.value.hint


def _service(request, host):
    raise AssertionError("not called")


@pytest.mark.parametrize(
    ("host", "says", "not_said"),
    [
        ({}, ("this host provides no calibration", "store.save("), ("calibrate using", "PLATE")),
        (
            {"calibration": _service},
            ("`calibrate using PEG on FRAME`", "this host provides no `PLATE`"),
            ("on PLATE", "store.save("),
        ),
        (
            {"calibration": _service, "predeclared": {"PLATE": Pose(np.eye(4))}},
            ("`calibrate using PEG on PLATE` in the program",),
            ("FRAME", "store.save("),
        ),
    ],
)
def test_pmove_without_a_calibration_hints_what_a_host_of_its_own_arm_provides(
    host, says, not_said
):
    for hint in _refused_pmove_hints(**host):
        assert all(s in hint for s in says), hint
        assert not any(s in hint for s in not_said), hint
        assert "rclang calibrate" not in hint and "same --store" not in hint


def test_pmove_without_a_calibration_on_the_cell_hints_its_plate_and_the_command_line():
    with pytest.raises(rclang.NotCalibrated) as ran:
        rclang.run(f"if T6.z > 0 mm\n    pmove {HOVER}\nend")
    for hint in (rclang.check(f"pmove {HOVER}").errors[0].hint, ran.value.hint):
        assert hint == (
            "calibrate first: `calibrate using PEG on PLATE` in the program, or `rclang "
            "calibrate` (then run with the same --store)"
        )


@pytest.mark.parametrize(
    ("options", "said"),
    [
        # the cell's 0.1 mm of noise stated as 0.02 mm: the fit shows five times the noise
        ("points 15 noise 0.02 mm", "was refused by its `misfit` rule and saved nothing: its "
         "report's `error` gives the remedies, or `accept` on the statement saves it all the same"),
        ("points 8", "was refused and saved nothing: its report's `error` says why"),
    ],
)  # fmt: skip
def test_pmove_after_a_refused_calibration_says_where_it_was_refused_and_what_to_do(options, said):
    src = f"cal = calibrate using PEG on PLATE {options}\nprint cal.ok\npmove {HOVER}"
    # The check knows a refusal for too few points; not one for a fit it cannot foresee.
    found = [(d.severity, d.code) for d in rclang.check(src).diagnostics]
    foreseen = [("warning", ""), ("error", "NotCalibrated")]
    assert found == (foreseen if options == "points 8" else [])
    session = rclang.Session(output=lambda line: None)
    with pytest.raises(rclang.NotCalibrated) as ran:
        session.execute(src, filename="<string>", check=False)
    assert ran.value.hint == f"the `calibrate` at <string>:1:7 {said}"
    assert ran.value.span.line == 3


def test_pmove_after_a_refused_then_a_dry_calibration_still_says_where_it_was_refused():
    src = f"calibrate using PEG on PLATE points 40 dry\npmove {HOVER}"
    src = "cal = calibrate using PEG on PLATE points 8\n" + src
    assert rclang.check(src).errors[0].code == "NotCalibrated"  # it saw the refusal coming
    with pytest.raises(rclang.NotCalibrated) as ran:
        rclang.Session().execute(src, filename="<string>", check=False)
    assert ran.value.hint.startswith("the `calibrate` at <string>:1:7 was refused")


def test_a_calibrate_that_may_not_run_hints_the_hosts_own_way_not_the_command_line():
    s = rclang.Session(
        controller=IdealArm(),
        calibration=_service,
        predeclared={"FIXTURE": Pose(np.eye(4))},
    )
    found = s.check(
        "if T6.z > 0 mm\n    calibrate using PEG on FIXTURE\nend\n"
        "pmove trsl(600 mm, 100 mm, 400 mm) * rotx(180 deg)"
    ).warnings
    assert [(d.code, d.span.line) for d in found] == [("NotCalibrated", 4)]
    assert "may not run" in found[0].hint and "this host provides no `PLATE`" in found[0].hint
    assert "rclang calibrate" not in found[0].hint


def test_calibrate_on_a_plate_the_host_lacks_says_so_and_suggests_no_far_name():
    with pytest.raises(rclang.CheckFailed) as info:
        rclang.run("calibrate using PEG on PLATE", controller=IdealArm(), calibration=_service)
    assert info.value.message == "unknown name `PLATE`"
    assert info.value.hint == (
        "this host provides no `PLATE`: that is the simulated cell's plate frame"
    )


def test_the_cell_names_a_host_may_lack_are_the_cells_own():
    from rclang.api.session import cell_names
    from rclang.kinematics import puma560
    from rclang.lang.errors import CELL_NAMES

    assert set(cell_names(puma560())) == set(CELL_NAMES)


def test_the_calibrate_statement_s_options_reach_the_host_s_calibration_service():
    asked = []

    def service(request, host):
        asked.append((request.robust, request.accept, request.dry, request.noise_mm))
        return 0

    fixture = {"FIXTURE": Pose(np.eye(4))}
    for options in ("", " robust", " noise 0.05 mm robust accept", " robust dry"):
        rclang.run(
            f"calibrate using PEG on FIXTURE points 20{options}",
            controller=IdealArm(),
            calibration=service,
            predeclared=fixture,
        )
    assert asked == [
        (False, False, False, None),
        (True, False, False, None),
        (True, True, False, 0.05),
        (True, False, True, None),
    ]
