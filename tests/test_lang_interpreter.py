"""The interpreter: every non-motion statement, steps and cancel, and its side of the motion
protocol (goals, settings, guards, waits, results, errors) against a recording host."""

import re
import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lang_support import RecordingHost, run

from rclang.controller import Unreachable
from rclang.kinematics import transforms as tf
from rclang.lang.errors import (
    AssertFailed,
    Cancelled,
    MotionFailed,
    RclError,
    RclRuntimeError,
    RclTypeError,
    StepLimit,
    UnitError,
    UserError,
)
from rclang.lang.library import BUILTINS
from rclang.lang.parser import parse_expression


def test_let_assignment_and_print_with_units():
    out, _ = run('let x = 3\nx = x + 1\nprint "x =", x, 10 mm + 2 cm, 1.5 m/s')
    assert out == ["x = 4 30 mm 1500 mm/s"]


def test_if_elif_else_takes_the_first_true_branch():
    src = 'let n = {}\nif n > 5\n  print \'big\'\nelif n > 2\n  print "mid"\nelse\n  print "small"\nend'
    src = src.replace("'big'", '"big"')
    assert run(src.format(9))[0] == ["big"]
    assert run(src.format(3))[0] == ["mid"]
    assert run(src.format(1))[0] == ["small"]


def test_while_loops_until_the_condition_fails():
    out, _ = run("let n = 0\nwhile n < 4\n  n = n + 1\nend\nprint n")
    assert out == ["4"]


def test_for_includes_both_ends():
    out, _ = run("for i in 2 .. 4\n  print i\nend")
    assert out == ["2", "3", "4"]


def test_for_with_an_empty_range_runs_no_iteration():
    assert run("for i in 3 .. 2\n  print i\nend")[0] == []


def test_proc_returns_a_value_and_sees_globals():
    out, _ = run("const K = 2\nproc scale(a)\n  return a * K\nend\nprint scale(4 mm)")
    assert out == ["8 mm"]


def test_proc_without_return_gives_nothing():
    assert run("proc p()\n  let a = 1\nend\nprint p()")[0] == ["nothing"]


def test_assert_failure_is_located_with_its_message():
    with pytest.raises(AssertFailed) as e:
        run('let n = 1\nassert n == 2, "n must be 2"')
    assert e.value.span.line == 2 and "n must be 2" in e.value.message


def test_error_statement_raises_a_user_error():
    with pytest.raises(UserError, match="stop here"):
        run('error "stop here"')


def test_try_catches_by_kind_and_binds_the_error():
    src = "try\n  let z = 1 mm + 2 deg\nexcept UnitError as e\n  print e.kind, e.line\nend"
    assert run(src)[0] == ["UnitError 2"]


def test_try_without_a_matching_handler_lets_the_error_through():
    with pytest.raises(UnitError):
        run("try\n  let z = 1 mm + 2 deg\nexcept AssertionError\n  print 1\nend")


def test_bare_except_catches_user_errors():
    assert run('try\n  error "x"\nexcept\n  print "caught"\nend')[0] == ["caught"]


def test_step_limit_is_not_catchable():
    with pytest.raises(StepLimit) as e:
        run("try\n  while true\n  end\nexcept\n  print 1\nend", step_limit=500)
    assert e.value.span.line == 2


def test_step_limit_stops_a_runaway_loop_with_a_location():
    with pytest.raises(StepLimit) as e:
        run("let n = 0\nwhile true\n  n = n + 1\nend", step_limit=1000)
    assert e.value.span is not None and e.value.span.line in (2, 3)


def test_cancel_event_stops_the_program():
    event = threading.Event()
    event.set()
    with pytest.raises(Cancelled):
        run("print 1", cancel=event)


def test_cancel_callable_is_checked_every_step():
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 3

    with pytest.raises(Cancelled) as e:
        run("let a = 1\nlet b = 2\nlet c = 3\nlet d = 4\nlet e = 5", cancel=cancel)
    assert e.value.span.line == 4


def test_current_is_the_last_statement_run_and_the_call_site_once_a_procedure_returns():
    _, interp = run("proc p()\n  print 1\nend\nlet a = 1\np()\nlet b = 2")
    assert interp.current.line == 6
    _, interp = run("proc p()\n  print 1\nend\nlet a = 1\np()")
    assert interp.current.line == 5


def test_runtime_errors_carry_the_procedure_frames():
    src = "proc inner(d)\n  assert d < 1\nend\nproc outer(d)\n  inner(d)\nend\nouter(5)"
    with pytest.raises(AssertFailed) as e:
        run(src)
    text = e.value.format()
    assert "in inner, called at test.rcl:5:3" in text and "in outer, called at test.rcl:7:1" in text


def test_deep_recursion_is_a_located_error_not_a_crash():
    with pytest.raises(RclRuntimeError, match="nested deeper"):
        run("proc f(n)\n  f(n + 1)\nend\nf(0)")


def test_evaluating_an_endless_func_is_a_located_error_not_a_crash():
    _, interp = run("func f(x) = f(x) + 1")
    expr = parse_expression("2 * f(1)", "repl")
    with pytest.raises(RclRuntimeError, match="nested too deeply") as e:
        interp.evaluate(expr)
    assert e.value.span == expr.span


def test_a_pose_prints_its_coordinates_and_angles_and_inv_a_times_a_is_the_identity():
    out, _ = run(
        "const A = trsl(10, 20, 30) * rotz(90 deg)\nprint A.x, A.p, A.yaw\nprint inv(A) * A"
    )
    assert out[0] == "10 mm (10.000, 20.000, 30.000) mm 90 deg"
    assert out[1] == "trsl(0.000 mm, 0.000 mm, 0.000 mm) * rpy(0.000 deg, 0.000 deg, 0.000 deg)"


def test_func_term_is_evaluated_vectorised_over_sample_times():
    host = RecordingHost()
    run("func BELT(t) = trsl(0, 80 mm/s * t, 0)\nmove BELT * trsl(500, 0, 300)", host)
    goal = host.requests[0].goal
    assert goal.moving
    poses = goal.at(np.array([0.0, 0.5, 1.0]))
    assert poses.shape == (3, 4, 4)
    np.testing.assert_allclose(poses[:, 1, 3], [0.0, 40.0, 80.0])


def test_pos_equation_is_solved_for_t6():
    host = RecordingHost()
    run("const X = trsl(500, 0, 300) * roty(180 deg)\npos P : T6 * PEG = X\nmove P", host)
    goal = host.requests[0].goal
    X = tf.trans(500, 0, 300) @ tf.roty(np.pi)
    np.testing.assert_allclose(goal.t6(0.0), X @ tf.inv(tf.trans(0, 0, 175)), atol=1e-12)
    np.testing.assert_allclose(goal.tool, tf.trans(0, 0, 175))


def test_hold_is_latched_at_queue_time_and_var_is_read_live():
    host = RecordingHost()
    src = (
        "var V = trsl(0, 0, 0)\nhold H = trsl(0, 0, 0)\n"
        "pos P : T6 * PEG = trsl(500, 0, 300) * V * H\nmove P\n"
        "V = trsl(10, 0, 0)\nH = trsl(0, 20, 0)"
    )
    run(src, host)
    goal = host.requests[0].goal
    p = goal.t6(0.0) @ tf.trans(0, 0, 175)
    np.testing.assert_allclose(p[:3, 3], [510.0, 0.0, 300.0])
    assert goal.reads == {"V"} and host.changed == ["V"]


def test_sticky_settings_and_per_statement_overrides():
    host = RecordingHost()
    src = (
        "mode cartesian\nspeed 50 mm/s, 30 deg/s\ntransition 100 ms\nconfig lefty\n"
        "move PLATE speed 10 mm/s config below\nmove PLATE"
    )
    run(src, host)
    first, second = (r.settings for r in host.requests)
    assert first.speed_mm_s == 10 and second.speed_mm_s == 50
    assert first.config == ("lefty", "below", "noflip")
    assert second.config == ("lefty", "above", "noflip")
    assert second.mode == "cartesian" and second.transition_s == pytest.approx(0.1)
    assert second.speed_rad_s == pytest.approx(np.radians(30))


def test_user_tool_is_used_for_plain_targets():
    host = RecordingHost()
    run("tool GRIP = trsl(0, 0, 140 mm)\ntool GRIP\nmove PLATE", host)
    r = host.requests[0]
    assert r.settings.tool_name == "GRIP"
    np.testing.assert_allclose(r.goal.t6(0.0), tf.trans(500, -225, 60))


def test_approach_backs_off_along_the_tool_z():
    host = RecordingHost()
    run("move PLATE approach 30 mm", host)
    tip = host.requests[0].goal.t6(0.0) @ tf.trans(0, 0, 175)
    np.testing.assert_allclose(tip[:3, 3], [500, -225, 170])


def test_guard_conditions_are_converted_to_controller_units():
    host = RecordingHost()
    run("r = move PLATE until force z < -5 N, travel > 2.5 cm, time > 200 ms, torque > 1 Nm", host)
    guard = host.requests[0].guard
    assert [(g.quantity, g.op, g.threshold) for g in guard] == [
        ("force_z", "<", -5.0),
        ("travel_mm", ">", 25.0),
        ("time_s", ">", pytest.approx(0.2)),
        ("torque_norm", ">", pytest.approx(1.0)),
    ]


def test_reading_a_result_waits_for_that_motion():
    host = RecordingHost()
    out, _ = run("r = move PLATE until force < 3 N\nprint r.reason, last.ok", host)
    assert out == ["force true"]
    assert ("result", 1) in host.waits


class _SevenJointHost(RecordingHost):
    def joints(self):
        return np.zeros(7)


def test_a_movej_goal_of_the_wrong_length_is_a_catchable_type_error_counted_by_the_host():
    host = _SevenJointHost()
    with pytest.raises(
        RclTypeError, match=r"needs 7 joint values \(this arm has 7 joints\), got 6"
    ):
        run("movej (0, -90, 180, 0, 0, 0)", host)
    out, _ = run("let q = (195, -110)\ntry\n  movej q\nexcept TypeError as e\n  print e.line\nend",
                 RecordingHost())  # fmt: skip
    assert out == ["3"]
    assert host.requests == []


@pytest.mark.parametrize(
    "statement",
    ["speed 0 mm/s", "speed -5 mm/s", "speed 10 mm/s, -1 deg/s", "transition -5 ms",
     "stop -3 s", "waitfor -1 s", "move PLATE approach -3 mm", "pmove PLATE tol 0 mm",
     "depart -10 mm", "stop 1e308 * 10 s", "move PLATE * trsl(0, 0, 1e308 mm * 10)"],
)  # fmt: skip
def test_a_motion_number_out_of_range_is_a_located_runtime_error_before_the_host(statement):
    host = RecordingHost()
    with pytest.raises(RclRuntimeError, match=r"must be|not finite") as caught:
        run(f"let x = 1\n{statement}\nmovej HOME", host)
    assert caught.value.span.line == 2
    assert host.requests == [] and host.waits == []


def test_movej_depart_stop_and_waits_reach_the_host():
    host = RecordingHost()
    run("movej HOME\nmovej (0, -90, 180, 0, 0, 0)\ndepart 50 mm\nstop 300 ms\n"
        "waitfor completed\nwaitfor 500 ms\nwaitfor motion 50%", host)  # fmt: skip
    verbs = [r.verb for r in host.requests]
    assert verbs == ["movej", "movej", "depart", "stop"]
    np.testing.assert_allclose(host.requests[1].joints_rad, np.radians([0, -90, 180, 0, 0, 0]))
    assert host.requests[2].distance_mm == 50 and host.requests[3].dwell_s == pytest.approx(0.3)
    assert [w.kind for w in host.waits] == ["completed", "time", "motion"]
    assert host.waits[2].fraction == 0.5


def test_motion_error_is_located_and_caught_by_its_kind():
    host = RecordingHost(fail=Unreachable("too far", reason="too_far", margin_mm=12.5))
    src = "try\n  move PLATE\nexcept Unreachable as e\n  print e.kind, e.reason, e.margin_mm\nend"
    assert run(src, host)[0] == ["Unreachable too_far 12.5"]
    with pytest.raises(MotionFailed) as e:
        run("print 1\nmove PLATE", host)
    assert e.value.span.line == 2 and e.value.kinds[:2] == ("Unreachable", "MotionError")


def test_update_solves_the_term_from_where_the_arm_is():
    host = RecordingHost()
    host.t6_pose = tf.trans(510, 5, 300) @ tf.inv(tf.trans(0, 0, 175))
    src = (
        "var PART = trsl(0, 0, 0)\npos P : T6 * PEG = trsl(500, 0, 300) * PART\n"
        "update PART from P\nprint PART.p"
    )
    assert run(src, host)[0] == ["(10.000, 5.000, 0.000) mm"]
    assert host.changed == ["PART"]


_READINGS = "var PART = trsl(0, 0, 0)\npos P : T6 * PEG = trsl(500, 0, 300) * PART\n"


@pytest.mark.parametrize("reading", ["update PART from P", "let m = measure tip"])
def test_a_reading_after_a_motion_first_waits_for_the_queue_to_empty(reading):
    host = RecordingHost()
    run(_READINGS + f"move PLATE\n{reading}", host)
    assert [w.kind for w in host.waits] == ["completed"]


@pytest.mark.parametrize(
    ("wait", "kind"), [("waitfor 500 ms", "time"), ("waitfor motion 50%", "motion")]
)
@pytest.mark.parametrize("reading", ["update PART from P", "let m = measure tip"])
def test_a_reading_after_a_partial_wait_stays_mid_motion_until_the_next_motion(reading, wait, kind):
    host = RecordingHost()
    run(_READINGS + f"move PLATE\n{wait}\nprint 1\n{reading}", host)
    assert [w.kind for w in host.waits] == [kind]
    host = RecordingHost()
    run(_READINGS + f"move PLATE\n{wait}\nmove PLATE\n{reading}", host)
    assert [w.kind for w in host.waits][-1] == "completed"


def test_measure_and_calibrate_go_to_the_host():
    host = RecordingHost()
    src = "p = measure tip\nprint p.z\ncal = calibrate using PEG on PLATE points 20 dry\nprint cal.validation.precise_rms_mm"
    out, _ = run(src, host)
    assert out == ["175 mm", "0.05"]
    assert host.calibrations[0].points == 20 and host.calibrations[0].dry


def test_a_motion_without_an_arm_is_a_located_error():
    with pytest.raises(RclRuntimeError, match="no arm") as e:
        run("print 1\nmove PLATE")
    assert e.value.span.line == 2


def test_t6_is_the_host_s_pose_and_world_and_base_are_the_reserved_frames():
    host = RecordingHost()
    host.t6_pose = tf.trans(1, 2, 3)
    assert run("print T6.p, WORLD.x, BASE.z", host)[0] == ["(1.000, 2.000, 3.000) mm 0 mm 660 mm"]


@settings(max_examples=60, derandomize=True)
@given(
    st.lists(st.sampled_from(["in f, called at a:1:1", "in g, called at a:2:1", "x"]), max_size=40)
)
def test_collapsed_notes_stand_for_every_note_and_repeat_no_cycle(notes):
    from rclang.lang.source import collapse_repeats

    out = collapse_repeats(tuple(notes))
    more = [int(n.split()[1]) for n in out if n.startswith("... ")]
    assert len(out) - len(more) + sum(more) == len(notes)
    assert all(not (a == b == c) for a, b, c in zip(out, out[1:], out[2:], strict=False))


@pytest.mark.parametrize("use", ["mark(n, 0)", "[1, 2][n - n]"])
def test_an_infinite_or_undefined_whole_number_is_a_type_error_not_an_internal_error(use):
    with pytest.raises(RclTypeError, match=r"whole number, got (inf|nan)") as e:
        run(f"let n = 1e308 * 10\nprint {use}")
    assert e.value.span.line == 2


@pytest.mark.parametrize("stop", ["n", "n - n"])
def test_a_for_loop_to_infinity_or_nan_is_a_located_type_error(stop):
    with pytest.raises(RclTypeError, match=r"`for` counts whole numbers, got (inf|nan)") as e:
        run(f"let n = 1e308 * 10\nfor i in 1 .. {stop}\nend")
    assert (e.value.span.line, e.value.span.col) == (2, 15)


def test_round_keeps_infinity_and_rounds_finite_numbers_to_whole_ones():
    out, _ = run("let n = 1e308 * 10\nprint round(n), round(-n), round(3.7), round(-2.2)")
    assert out == ["inf -inf 4 -2"]


def test_floor_and_ceil_give_the_whole_numbers_below_and_above_and_keep_infinity():
    out, _ = run(
        "let n = 1e308 * 10\nprint floor(2.7), ceil(2.2), floor(-2.5), ceil(-2.5), floor(4), ceil(-n)"
    )
    assert out == ["2 3 -3 -2 4 -inf"]


def test_mod_of_whole_numbers_is_a_whole_number_with_the_sign_of_the_divisor():
    out, _ = run("print mod(7, 3), mod(-1, 3), mod(1, -3), mod(7.5, 2), mod(6, 3)")
    assert out == ["1 2 -2 1.5 0"]


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.integers(-10_000, 10_000), st.integers(-50, 50).filter(bool))
def test_mod_and_floor_divide_a_whole_number_back_into_itself(a, b):
    q = BUILTINS["floor"].call([a / b])
    r = BUILTINS["mod"].call([a, b])
    assert isinstance(q, int) and isinstance(r, int)
    assert q * b + r == a
    assert 0 <= r * (1 if b > 0 else -1) < abs(b)


@pytest.mark.parametrize(
    ("call", "hint"),
    [
        ("floor(q[0])", "floor(q[0] / 1 mm)"),
        ("mod(q[1], 2)", "mod(q[1] / 1 s, 2)"),
        ("round(q[0] * q[1])", "round(q[0] * q[1] / (1 mm * 1 s))"),
    ],
)
def test_a_quantity_a_whole_number_function_meets_while_running_is_told_its_unit(call, hint):
    with pytest.raises(UnitError, match="expected a number, got ") as e:
        run(f"let q = [2.5 mm, 7 s]\nprint {call}")
    assert e.value.hint == f"divide by a unit first: {hint}" and e.value.span.line == 2
    out, _ = run(f"let q = [2.5 mm, 7 s]\nprint {hint}")
    assert len(out) == 1


def test_mod_by_zero_is_a_located_runtime_error():
    with pytest.raises(RclRuntimeError, match="`mod` by zero has no remainder") as e:
        run("let k = 0\nprint mod(5, k)")
    assert (e.value.span.line, e.value.span.col) == (2, 7)


def test_fmt_gives_fixed_decimals_in_the_display_unit_right_aligned_to_a_width():
    out, _ = run('print "|" + fmt(3.14159, 2) + "|" + fmt(2.5 mm, 2, 9) + "|" + fmt(1 m, 0) + "|"')
    assert out == ["|3.14|  2.50 mm|1000 mm|"]
    out, _ = run("print fmt(90 deg, 1), fmt(-0.0000001, 3), fmt(1e308 * 10, 1)")
    assert out == ["90.0 deg 0.000 inf"]


@pytest.mark.parametrize(
    ("call", "message", "col"),
    [
        ("fmt(HOME, 2)", "`fmt` formats a number or a quantity, got a joint vector", 7),
        ("fmt(1, 16)", "`fmt` takes 0 to 15 decimals, got 16", 7),
        ("fmt(1, 2, -1)", "`fmt` pads to a width of 0 to 200 characters, got -1", 7),
        ("fmt(1, 2.5)", "`fmt`: expected a whole number, got 2.5", 14),
    ],
)
def test_fmt_refuses_what_it_cannot_format_with_a_located_error(call, message, col):
    with pytest.raises(RclError, match=re.escape(message)) as e:
        run(f"print {call}")
    assert (e.value.span.line, e.value.span.col) == (1, col)


def test_sqrt_of_an_area_is_a_length_and_of_a_length_a_unit_error():
    out, _ = run("let a = 3 mm * 4 mm\nprint sqrt(4 mm * 4 mm + 3 mm * 3 mm), sqrt(16)")
    assert out == ["5 mm 4"]
    with pytest.raises(UnitError, match=r"the square root of a length \(mm\) has no unit"):
        run("print sqrt(3 mm)")


def test_near_refuses_a_negative_tolerance():
    with pytest.raises(RclRuntimeError, match="`near` needs a tolerance of 0 or more, got -2 mm"):
        run("print near(trsl(0, 0, 0), trsl(0, 0, 0), -2 mm)")


def test_comparing_joint_vectors_at_run_time_hints_at_comparing_joint_by_joint():
    with pytest.raises(RclTypeError) as e:
        run("let q = HOME\nlet same = q == HOME")
    assert "near" not in e.value.hint and "abs(a[i] - b[i])" in e.value.hint


def test_a_half_turn_prints_as_plus_180_degrees_from_either_side():
    out, _ = run("print rotx(-180 deg)\nprint rotx(180 deg) * rotx(1e-12 deg)")
    assert all("rpy(180.000 deg, 0.000 deg, 0.000 deg)" in line for line in out)


def test_now_is_the_clock_once_the_queued_motions_have_ended():
    host = RecordingHost()
    host.clock = 250.0
    out, _ = run("move trsl(500, 0, 300)\nlet t0 = now()\nprint t0, now() - t0", host)
    assert out == ["250 s 0 s"]
    assert [w.kind for w in host.waits] == ["completed", "completed"]


def test_now_without_an_arm_says_there_is_no_clock_to_read_not_no_arm_to_move():
    with pytest.raises(RclRuntimeError) as e:
        run("let t = now()")
    message = e.value.message
    assert message.startswith("`now()` reads the arm's controller (the virtual time")
    assert "move" not in message and e.value.span.text() == "now()"


def test_now_after_a_partial_wait_is_read_mid_motion_without_waiting():
    host = RecordingHost()
    out, _ = run("move trsl(500, 0, 300)\nwaitfor 1.5 s\nprint now()", host)
    assert out == ["1.5 s"]
    assert [w.kind for w in host.waits] == ["time"]


def test_a_func_term_follows_a_part_from_the_time_now_read():
    host = RecordingHost()
    host.clock = 200.0
    run("let t0 = now()\nfunc BELT(t) = trsl(0, 80 mm/s * t, 0)\n"
        "func PART(t) = BELT(t - t0) * trsl(500, 0, 300)\nmove PART", host)  # fmt: skip
    poses = host.requests[0].goal.at(np.array([200.0, 201.0, 202.5]))
    np.testing.assert_allclose(poses[:, 1, 3], [0.0, 80.0, 200.0])


@pytest.mark.parametrize(
    ("src", "where"),
    [
        ("func F(t) = trsl(0, 1 mm/s * now(), 0)\nmove F * trsl(500, 0, 300)", "a func term"),
        ("pos P : T6 = trsl(500, 0, 1 mm/s * now())\nmove P", "a position equation"),
    ],
)
def test_now_in_what_a_motion_samples_is_a_located_runtime_error(src, where):
    with pytest.raises(RclRuntimeError, match=f"`now\\(\\)` cannot be read in {where}") as e:
        run(src, RecordingHost())
    assert e.value.span.text() == "now()"
    assert "let t0 = now()" in e.value.hint


@pytest.mark.parametrize(
    ("call", "col"), [("floor(q[0])", 13), ("mod(3, q[1])", 14), ("sin(q[1])", 11)]
)
def test_a_builtin_s_argument_of_the_wrong_kind_met_while_running_is_named_as_the_check_names_it(
    call, col
):
    with pytest.raises(RclError) as e:
        run(f'let q = [2.5 mm, "a"]\nprint {call}')
    name = call[: call.index("(")]
    assert e.value.message.startswith(f"`{name}`: expected ")
    assert (e.value.span.line, e.value.span.col) == (2, col)


def test_a_unit_read_as_a_name_is_unknown_with_a_hint_to_write_it_after_a_number():
    with pytest.raises(RclError) as e:
        run("print 5 cm/s")
    assert e.value.message == "unknown name `s`"
    assert e.value.hint.startswith("`s` is a unit, written after a number (`2 s`); the units with")


def test_a_call_with_a_wrong_count_lists_the_counts_it_takes_in_ascending_order():
    with pytest.raises(RclTypeError, match=re.escape("`trsl` takes 1 or 3 arguments, got 2")):
        run("let n = 2\nprint trsl(n, n)")
