"""Well-formed random programs, run as users run them, end in a located rclang error or run.

The programs come from `program_strategy.programs()`: every part of the language, with operands of
the right kind and of the wrong one, goals around the plate and far outside the cell. Each is
checked (`rclang.check`), run (`rclang.run`, against the simulated cell with a calibration in the
store) and entered into a session one top-level statement at a time, with the check the REPL
makes and without it. Whatever happens must be an `RclError` whose `format()` works and that is
not an internal error: a Python exception of any other kind is a traceback the user would see.
"""

import re

import pytest
from hypothesis import HealthCheck, given, settings

import rclang
from tests.api_support import perfect_store
from tests.program_strategy import Program, programs

STEPS = 5000
GOAL = "PLATE * mark(3, 3) * trsl(0, 0, -100 mm)"


def _located(error: rclang.RclError) -> None:
    error.format()
    messages = [error.message, *(d.message for d in getattr(error, "diagnostics", ()))]
    assert not any(m.startswith("internal error") for m in messages), error.format()


def _runs_or_fails_located(program: Program) -> None:
    text = program.text
    checked = rclang.check(text, filename="fuzz.rcl", store=perfect_store())
    for d in checked.diagnostics:
        d.format()
        assert not d.message.startswith("internal error"), d.format()
    limits = rclang.Limits(steps=STEPS)
    try:
        rclang.run(text, filename="fuzz.rcl", store=perfect_store(), seed=0, limits=limits)
    except rclang.RclError as e:
        _located(e)
    for check in (True, False):
        session = rclang.Session(store=perfect_store(), seed=0, limits=limits)
        for chunk in program.chunks:
            try:
                session.execute(chunk, check=check)
            except rclang.RclError as e:
                _located(e)
        try:
            session.wait()
        except rclang.RclError as e:
            _located(e)


@pytest.mark.filterwarnings("error")
@settings(
    max_examples=150,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(programs(max_chunks=6))
def test_well_formed_programs_run_or_stop_at_a_located_error(program):
    _runs_or_fails_located(program)


#: A loop's pass or a procedure's call in a note, the check's and the run's alike: the loop's
#: line and which pass, or the call's line.
_PASS = re.compile(
    r"in the `(?:for|while)` at [^,]*:(\d+):\d+, "
    r"(?:with \w+ = (-?\d+)|at item (\d+) of|on its pass (\d+))"
    r"|in \w+, called at [^ ]*:(\d+):\d+$"
)


def _run_order(span, notes) -> tuple[int, ...]:
    """Where a place stands in the order a run reaches it: the line and pass of each loop and the
    line of each call around it, outermost first (the notes name them innermost first), then its
    line."""
    frames = [m.groups() for m in map(_PASS.match, notes) if m]
    key = [int(n) for groups in reversed(frames) for n in filter(None, groups)]
    return (*key, span.line)


@settings(
    max_examples=150, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(programs(max_chunks=6, straight=True))
def test_the_check_reports_an_error_only_where_the_run_of_a_straight_program_stops(program):
    """Every statement of a straight program runs until one fails, a loop's on each pass: an error
    the check reports is one the run meets there, unless the run stopped at an earlier one."""
    errors = rclang.check(program.text, filename="fuzz.rcl", store=perfect_store()).errors
    if not errors:
        return
    session = rclang.Session(store=perfect_store(), seed=0, limits=rclang.Limits(steps=STEPS))
    with pytest.raises(rclang.RclError) as stopped:
        session.execute(program.text, filename="fuzz.rcl", check=False)
    met = _run_order(stopped.value.span, [str(f) for f in stopped.value.frames])
    assert met <= min(_run_order(d.span, d.notes) for d in errors), program.text


# ---- what random programs found, each as the smallest program that shows it --------------------


@pytest.mark.parametrize("speed", ["1e300 mm/s", "1e300 mm/s, 1e300 deg/s"])
def test_a_line_asked_for_a_speed_beyond_any_reach_runs_at_its_acceleration_limits(speed):
    fast = rclang.run(f"move {GOAL} speed {speed} mode cartesian")
    reachable = rclang.run(f"move {GOAL} speed 1e6 mm/s, 1e6 deg/s mode cartesian")
    assert fast.ok and fast.motions[0].ok
    assert fast.motions[0].duration_s == pytest.approx(reachable.motions[0].duration_s)


@pytest.mark.parametrize(
    "call", ["min(90 mm, WORLD)", "max(WORLD, 1 mm)", "abs(PLATE)", "sqrt(HOME)"]
)
def test_a_pose_or_joint_vector_given_to_abs_min_max_or_sqrt_is_found_before_the_run(call):
    checked = rclang.check(f"print {call}")
    assert [d.message.split(": ", 1)[1] for d in checked.errors] == [
        "expected a number or a quantity, got " + ("a joint vector" if "HOME" in call else "a pose")
    ]
    with pytest.raises(rclang.RclError, match="expected a number or a quantity"):
        rclang.Session().execute(f"print {call}")


def test_a_calibration_with_a_tool_beyond_any_reach_is_refused_in_its_report():
    result = rclang.run(
        "tool FAR = trsl(0, 0, 1e300)\ncal = calibrate using FAR on PLATE points 3 dry\n"
        "print cal.ok, cal.error"
    )
    assert result.output[0].startswith("false too few points")


@pytest.mark.parametrize("setting", ["speed true", 'speed "x", 1 deg/s', "speed 1 deg/s, BASE"])
def test_a_speed_that_is_no_number_or_quantity_is_found_before_the_run(setting):
    checked = rclang.check(f"if T6.z > 0 mm\n  move {GOAL} {setting}\nend")
    assert [d.code for d in checked.errors] == ["TypeError"]
    assert checked.errors[0].message.startswith("a speed is mm/s or deg/s, got a")


@pytest.mark.parametrize(
    "text, message",
    [
        ("for i in 1 .. 2.5\nend", "`for` counts whole numbers, got 2.5"),
        ("let n = 3.5\nfor i in 0 .. n\nend", "`for` counts whole numbers, got 3.5"),
        ("c = calibrate using PEG on PLATE points 2.5 dry", "expected a whole number, got 2.5"),
    ],
)
def test_a_count_known_before_the_run_that_is_not_whole_is_found_by_the_check(text, message):
    checked = rclang.check(text)
    assert [(d.code, d.message) for d in checked.errors] == [("TypeError", message)]
    with pytest.raises(rclang.CheckFailed):
        rclang.run(text)


@pytest.mark.parametrize(
    "use, message",
    [
        ("print inv(p())", "`inv`: expected a pose, got nothing"),
        ("print p() + 1", "cannot apply `+` to nothing and a number"),
        ("move p()", "expected a pose, got nothing"),
    ],
)
def test_the_value_of_a_procedure_without_return_is_named_nothing_where_it_is_refused(use, message):
    with pytest.raises(rclang.RclError) as caught:
        rclang.Session().execute(f"proc p()\nend\n{use}")
    assert caught.value.message == message


@pytest.mark.parametrize(
    "call, message",
    [
        ("atan2(1 m, 1 s)", "atan2 needs one dimension, got a length (mm) and a time (s)"),
        ("max(1 s, 1 mm)", "cannot compare a length (mm) with a time (s)"),
        ("min(1, 2 mm, 3)", "cannot compare a length (mm) with a number"),
        ("sqrt(90 deg)", "the square root of an angle (deg) has no unit"),
    ],
)
def test_min_max_atan2_or_sqrt_of_dimensions_they_refuse_are_found_before_the_run(call, message):
    text = f"if T6.z > 0 mm\n  print {call}\nend"
    assert [(d.code, d.message) for d in rclang.check(text).errors] == [("UnitError", message)]
    with pytest.raises(rclang.RclError, match=re.escape(message)):
        rclang.Session().execute(text)


def test_a_transition_too_long_to_count_in_servo_periods_blends_as_any_longer_than_the_segments():
    def blended(transition):
        result = rclang.run(f"move {GOAL}\ndepart 10 mm transition {transition}")
        return [m.duration_s for m in result.motions], [w.message for w in result.warnings]

    durations, warned = blended("1e307 s")
    assert durations == blended("1e6 s")[0]
    assert "transition shortened" in warned[0]


def test_a_line_refused_after_a_motion_s_own_config_auto_says_the_auto_held_for_that_motion():
    text = (
        "move PLATE * mark(1, 3) * trsl(5 mm, 0, -10 mm) config auto\n"
        "move PLATE * mark(1, 4) * trsl(0 mm, 0, -60 mm) mode cartesian"
    )
    held = "(the `config auto` on the `move` at line 1 held for that motion only)"
    assert held in rclang.check(text).errors[0].hint
    with pytest.raises(rclang.ConfigUnavailable) as refused:
        rclang.Session().execute(text)
    assert held in refused.value.hint
