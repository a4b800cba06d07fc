"""The REPL driven headless through prompt_toolkit's pipe input on the simulated cell: blocks,
errors, completion, Ctrl-C during a paced motion and during a loop, Ctrl-D."""

import asyncio
import io
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from repl_support import cell, driven

import rclang
from rclang.repl.app import Repl
from rclang.repl.jobs import Foreground

ROOT = Path(__file__).resolve().parent.parent

# From HOME, a joint move of about 135 degrees: over a second at the default joint speeds.
LONG_MOVE = "movej (60, -90, 0, 0, -45, 0)"


def test_a_proc_over_several_lines_runs_once_its_end_is_entered():
    with driven(cell()) as d:
        d.send("proc greet(n)\r")
        d.send('  print "hello", n\r')
        d.send("end\r")
        d.send("greet(3)\r")
        d.wait_printed("hello 3")
        assert d.finish() == 0
    assert d.text.count("hello") == 1


def test_an_error_prints_its_caret_and_the_session_goes_on():
    with driven(cell()) as d:
        d.send("let x = 10 mm + 5 deg\r")
        d.wait_printed("^")
        d.send('print "still here"\r')
        d.wait_printed("still here")
        d.finish()
    assert "<repl>:1:9: error: cannot add a length (mm) and an angle (deg)" in d.text
    assert "    let x = 10 mm + 5 deg\n            ^^^^^^^^^^^^^" in d.text


def test_a_motion_waits_and_prints_its_result_and_an_expression_shows_its_value():
    with driven(cell()) as d:
        d.send("move PLATE * mark(3, 3) * trsl(0, 0, -30 mm)\r")
        d.wait_printed("move: done in")
        d.send("T6.z\r")
        d.wait_line("393 mm")
        d.finish()
    assert "T6 at (500.00, 0.00, 393.00) mm, config righty,above,noflip" in d.text


def test_ctrl_c_stops_a_paced_motion_and_keeps_the_session():
    moving = threading.Event()
    with driven(cell(pace=1.0, on_sample=lambda t, q, pose: moving.set())) as d:
        d.send(LONG_MOVE + "\r")
        d.wait_for(moving.is_set, "the motion to start")
        d.send("\x03")
        d.wait_printed("error: the program was cancelled while the arm was moving")
        d.send("print distance(T6, PLATE) > 0 mm\r")
        d.wait_line("true")
        d.finish()
    assert "movej: done" not in d.text
    assert d.session.state().joints_rad[0] > 61 * 3.14159 / 180, "stopped on its way"


def test_ctrl_c_stops_a_running_while_loop():
    with driven(cell()) as d:
        d.send("let n = 0\r")
        d.send("while true\r")
        d.send("  n = n + 1\r")
        d.send("end\r")
        d.wait_for(lambda: d.session.interpreter.steps > 1000, "the loop to run")
        d.send("\x03")
        d.wait_printed("error: the program was cancelled")
        d.send("n > 100\r")
        d.wait_line("true")
        d.finish()


def test_a_walk_entered_line_by_line_runs_once_its_end_is_entered_and_ctrl_c_stops_a_long_one():
    with driven(cell()) as d:
        d.send("let taught = [1 mm, 2 mm]\r")
        d.send("for P in taught\r")
        d.send('  print "at", P\r')
        d.send("end\r")
        d.wait_printed("at 2 mm")
        d.send("let L = [0]\r")
        d.send("for k in 1 .. 10\r")
        d.send("  L = L + L\r")
        d.send("end\r")
        d.send("let n = 0\r")
        d.send("for x in L\r")
        d.send("  for y in L\r")
        d.send("    n = n + 1\r")
        d.send("  end\r")
        d.send("end\r")
        d.wait_for(lambda: d.session.interpreter.steps > 1000, "the walk to run")
        d.send("\x03")
        d.wait_printed("error: the program was cancelled")
        d.send("n > 100\r")
        d.wait_line("true")
        d.finish()
    assert d.text.count("at 1 mm") == 1


def test_tab_completes_names_in_scope_keywords_and_result_fields():
    with driven(cell()) as d:
        d.send("let position_a = 3\r")
        d.send("print posi\t")
        d.wait_typed("print position_a")
        d.send("\r")
        d.wait_line("3")
        d.send("r = movej HOME\r")
        d.wait_printed("movej: done")
        d.send("print r.rea\t")
        d.wait_typed("print r.reason")
        d.send("\r")
        d.wait_line("done")
        d.send("move PLA\t")
        d.wait_typed("move PLATE")
        d.send("\x03")  # at the prompt Ctrl-C clears the input
        d.send("whi\t")
        d.wait_typed("while")
        d.send("\x03")
        d.send("let k = flo\t")  # the builtins are names in scope
        d.wait_typed("let k = floor")
        d.send("\x03")
        d.finish()


def test_tab_completes_the_fields_of_a_field_of_a_motion_result():
    with driven(cell()) as d:
        d.send("r = movej HOME\r")
        d.wait_printed("movej: done")
        d.send("print r.t6.pi\t")
        d.wait_typed("print r.t6.pitch")
        d.send("\x03")
        d.send("print last.t6.rol\t")
        d.wait_typed("print last.t6.roll")
        d.send("\x03")
        d.finish()


def test_tab_completes_the_fields_of_t6_and_last_which_have_no_value_until_read():
    with driven(cell()) as d:
        d.send("print T6.pit\t")
        d.wait_typed("print T6.pitch")
        d.send("\x03")
        d.send("print last.rea\t")  # before any motion, as after one
        d.wait_typed("print last.reason")
        d.send("\x03")
        d.send("print WORLD.xa\t")
        d.wait_typed("print WORLD.xaxis")
        d.send("\x03")
        d.finish()


def test_calibration_shows_a_progress_bar_while_it_runs_and_then_its_store_version():
    seen = set()
    with driven(cell()) as d:
        d.send("cal = calibrate using PEG on PLATE points 30\r")

        def bar_seen():
            text = "".join(t for _, t in d.foreground.status_text())
            if "/30  " in text:
                seen.add(text.split("]")[0].strip())
            return len(seen) >= 3

        d.wait_for(bar_seen, "the progress bar to advance")
        d.send("cal.store_version\r")
        d.wait_line("1")
        d.finish()
    assert all(s.startswith("[") for s in seen)


def _piped(source: str) -> tuple[int, str]:
    printed: list[str] = []
    foreground = Foreground(printed.append, interactive=False)
    lines = io.StringIO(source)
    status = asyncio.run(
        Repl(cell()(foreground), foreground, echo=printed.append, lines=lines).run()
    )
    return status, "\n".join(printed)


def test_piped_inputs_that_all_succeed_leave_with_status_0():
    status, text = _piped('let x = 2\nprint "x is", x\n')
    assert status == 0
    assert "x is 2" in text


def test_a_piped_input_that_fails_makes_the_status_1_after_the_rest_has_run():
    status, text = _piped('let x = 10 mm + 5 deg\nprint "after the error"\n')
    assert status == 1
    assert "error: cannot add a length (mm) and an angle (deg)" in text
    assert "after the error" in text


def test_a_piped_block_with_an_error_inside_is_refused_whole_and_none_of_its_body_runs():
    status, text = _piped(
        'for i in 0 .. 2\n  print i +\n  print "the body ran"\nend\nprint "after the block"\n'
    )
    assert status == 1
    assert "expected a value before the end of the line" in text
    assert "the body ran" not in text and "without an open block" not in text
    assert "after the block" in text


def test_piped_inputs_nested_to_the_rule_run_and_one_level_past_it_is_refused():
    calls = "f(" * 998 + "1" + ")" * 998  # `print`, 998 calls and the number: 1000 levels
    status, text = _piped(f"proc f(x)\n  return x\nend\nprint {calls}\nprint f({calls})\n")
    assert status == 1
    assert "\n1\n" in f"\n{text}\n"
    assert "error: statements and expressions nested more than 1000 levels deep" in text


def test_an_error_in_a_piped_input_is_numbered_by_its_line_in_the_stream():
    status, text = _piped(
        "let a = 1\n"
        "for i in 0 .. 1\n"
        "  let g = 1 mm + 2 deg\n"
        "end\n"
        "\n"
        "T6.zz\n"
        ":where\n"
        "while a < 3\n"
        "  a = a +\n"
        "end\n"
        "if a > 0\n"
        "  print a\n"
    )
    assert status == 1
    assert (
        "<repl>:3:11: error: cannot add a length (mm) and an angle (deg)\n"
        "      let g = 1 mm + 2 deg\n"
        "              ^^^^^^^^^^^^\n"
    ) in text
    assert "<repl>:6:1: error: a pose has no field `zz`\n    T6.zz\n    ^^^^^\n" in text
    assert "<repl>:9:10: error: expected a value before the end of the line\n" in text
    assert (
        "<repl>:11:1: error: missing `end`: the `if` block opened at line 11 is not closed\n"
        "    if a > 0\n"
        "    ^^\n"
        "hint: add `end` after the block's last statement (the input ends at line 12)\n"
        "note: the `if` block did not run, none of it"
    ) in text


def test_a_piped_helper_that_fails_makes_the_status_1():
    assert _piped(":load /nonexistent/program.rcl\n")[0] == 1
    assert _piped(":nosuchhelper\n")[0] == 1
    assert _piped(":where\n:help\n")[0] == 0


def test_an_error_at_the_terminal_does_not_change_the_status_on_leaving():
    with driven(cell()) as d:
        d.send("let x = 10 mm + 5 deg\r")
        d.wait_printed("^")
        assert d.finish() == 0


def test_a_joint_motion_after_an_earlier_input_set_a_speed_in_mm_s_warns_before_it_runs():
    status, text = _piped("speed 10 mm/s\n:show T6\nmovej HOME\n")
    assert status == 0
    warning = (
        "<repl>:3:1: warning: `movej` here is a joint motion: the speed set by the earlier input "
        "`speed 10 mm/s` is"
    )
    assert warning in text
    assert text.index(warning) < text.index("movej: done")


def test_a_loaded_file_with_a_goal_out_of_reach_is_refused_before_any_of_it_runs(tmp_path):
    program = tmp_path / "far.rcl"
    program.write_text('print "before"\nmove trsl(3 m, 0, 0)\n')
    status, text = _piped(f":load {program}\n")
    assert status == 1
    found = f"{program}:2:1: error: `move` to `trsl(3 m, 0, 0)`: out of reach (too far) at the goal"
    assert found in text
    assert "before" not in text


def test_a_unit_error_the_run_would_not_reach_is_found_in_the_input():
    status, text = _piped("if T6.z < 0 mm\n  let gap = 1 mm + 1 deg\nend\n")
    assert status == 1
    assert "<repl>:2:13: error: cannot add a length (mm) and an angle (deg)" in text


def test_an_input_is_checked_with_the_names_and_values_earlier_inputs_left():
    status, text = _piped(
        "let far = trsl(3 m, 0, 0)\n"
        "let x = 1\n"
        "let x = 2\n"  # declaring again in a later input is allowed, as it runs
        "proc show_gap(d)\n"
        '  print "gap"\n'
        "  print d + 5 deg\n"
        "end\n"
        'print "ready", x\n'
        "move far\n"
        "show_gap(3 mm)\n"
    )
    assert status == 1
    assert "ready 2" in text
    assert "<repl>:9:1: error: `move` to `far`: out of reach (too far) at the goal" in text
    assert "<repl>:6:9: error: cannot add a length (mm) and an angle (deg)" in text
    assert "in show_gap, called at <repl>:10:1" in text
    assert "gap\n" not in text + "\n"  # the procedure did not start
    assert text.count("error:") == 2


def test_an_expression_on_its_own_is_not_an_unused_value_and_a_procedure_s_warning_shows_once():
    status, text = _piped("T6.z\nproc idle()\n  3 mm\nend\nidle()\nidle()\n")
    assert status == 0
    assert text.count("this value is computed and then unused") == 1


def test_ctrl_d_inside_an_open_block_abandons_it_with_a_line_and_the_repl_goes_on():
    with driven(cell()) as d:
        d.send("for i in 1 .. 3\r")
        d.send('  print "in the loop", i\r')
        d.send("\x04")
        d.wait_printed("abandoned the open `for` block (Ctrl-D)")
        d.send('print "still here"\r')
        d.wait_line("still here")
        d.send("\x1b[A\x1b[A")  # Up twice: the abandoned block is in the history
        d.wait_typed('for i in 1 .. 3\n  print "in the loop", i\n')
        d.send("\x03")
        assert d.finish() == 0
    assert "in the loop" not in d.text


def test_a_helper_that_takes_no_argument_refuses_one_and_does_nothing():
    status, text = _piped("let x = 2\n:reset x\nprint x\n:quit now\nprint x + 1\n")
    assert status == 1
    assert (
        ":reset takes no argument: :reset (forget your names, settings and queued motions)" in text
    )
    assert "reset:" not in text and "\n2\n" in text + "\n" and text.endswith("3")


def test_piped_the_results_alone_go_to_stdout_and_the_banner_errors_and_warnings_to_stderr(
    tmp_path,
):
    source = "print foo\nprint 3\nspeed 10 mm/s\nmovej HOME\nif 1 > 0\n"
    ran = subprocess.run(
        [sys.executable, "-m", "rclang", "repl", "--pace", "0", "--store", str(tmp_path)],
        input=source,
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert ran.returncode == 1
    out = ran.stdout.splitlines()
    assert out[0] == "3" and out[1].startswith("movej: done") and len(out) == 2
    err = ran.stderr
    assert err.startswith("rclang ") and "Ctrl-D to leave" in err.splitlines()[0]
    assert "error: unknown name `foo`" in err
    assert "warning: `movej` here is a joint motion" in err
    assert "error: missing `end`" in err and "Traceback" not in err


def test_a_helper_typed_without_its_colon_is_shown_with_it():
    status, text = _piped("help\nexit\nlet where = 3 mm\nwhere\n")
    assert status == 1
    assert "error: unknown name `help`" in text
    assert "hint: REPL helpers begin with `:`: `:help`" in text
    assert "hint: REPL helpers begin with `:`: `:quit`" in text
    assert text.endswith("3 mm")  # a name of the user's own is not a helper


@pytest.mark.parametrize("when", ["while it runs", "after its output"])
def test_up_typed_ahead_of_the_next_prompt_brings_back_the_input_just_run(when):
    with driven(cell()) as d:
        d.send('print "first"\r')
        d.wait_line("first")
        if when == "while it runs":
            d.send('print "second"\r\x1b[A')
            d.wait_line("second")
        else:
            d.send('print "second"\r')
            d.wait_line("second")
            d.send("\x1b[A")
        d.wait_typed('print "second"')
        d.send("\x1b[A")
        d.wait_typed('print "first"')
        d.send("\x03")  # clears the input, for Ctrl-D to leave
        assert d.finish() == 0


def test_a_block_refused_at_the_terminal_says_none_of_it_ran_and_its_stray_end_says_why():
    with driven(cell()) as d:
        d.send("for i in 0 .. 2\r")
        d.send("  print i +\r")
        d.send('  print "on its own"\r')
        d.send("end\r")
        d.send('print "after"\r')
        d.wait_printed("after")
        d.finish()
    assert "note: the `for` block did not run, none of it; the lines typed next run on" in d.text
    assert "error: `end` without an open block" in d.text
    assert "note: the `for` block it would end was refused above" in d.text
    assert d.text.count("note:") == 2


def test_a_stray_end_names_its_refused_block_after_a_body_line_that_failed_on_its_own():
    with driven(cell()) as d:
        d.send("for i in 0 .. 2\r")
        d.send("  print i +\r")
        d.send("  print i\r")  # on its own, `i` is unknown
        d.send("end\r")
        d.send('print "after"\r')
        d.wait_printed("after")
        d.finish()
    assert "error: unknown name `i`" in d.text
    assert "error: `end` without an open block" in d.text
    assert "note: the `for` block it would end was refused above" in d.text


def test_each_stray_end_after_a_refused_nested_block_names_the_block_it_would_end():
    with driven(cell()) as d:
        d.send("for i in 0 .. 2\r")
        d.send("  if i > 0\r")
        d.send("    print i +\r")
        d.send("  end\r")
        d.send("end\r")
        d.send('print "after"\r')
        d.wait_printed("after")
        d.finish()
    assert "note: the `for` block did not run, none of it" in d.text
    assert d.text.count("error: `end` without an open block") == 2
    first = d.text.index("note: the `if` block it would end was refused above")
    assert d.text.index("note: the `for` block it would end was refused above") > first


class _CountingParser:
    """The parser, noting each text it parses (completion's other uses of it pass through)."""

    def __init__(self, parser) -> None:
        self.parser = parser
        self.texts: list[str] = []

    def parse(self, text: str):
        self.texts.append(text)
        return self.parser.parse(text)

    def __getattr__(self, name: str):
        return getattr(self.parser, name)


@pytest.fixture
def parses(monkeypatch) -> list[str]:
    from rclang.lang import parser

    counting = _CountingParser(parser._lark())
    monkeypatch.setattr(parser, "_lark", lambda: counting)
    return counting.texts


_INPUTS = ("let x = 2\n", "proc f(a)\n  print a\n  print a + x\nend\n", "f(1)\n", "x\n")


def test_each_piped_input_is_parsed_once_from_reading_it_to_running_it(parses):
    status, text = _piped("".join(_INPUTS))
    assert status == 0
    assert text.endswith("1\n3\n2")
    assert parses == list(_INPUTS)


def test_each_input_entered_is_parsed_once_when_complete_from_enter_to_its_run(parses):
    with driven(cell()) as d:
        for text in _INPUTS:
            d.send(text.replace("\n", "\r"))
        d.wait_line("2")
        assert d.finish() == 0
    assert d.text.endswith("1\n3\n2")
    assert [parses.count(text) for text in _INPUTS] == [1, 1, 1, 1]


def test_a_break_at_the_prompt_outside_a_block_gets_the_check_s_message_and_one_in_a_loop_runs():
    (expected,) = rclang.check("break", filename="<repl>").errors
    with driven(cell()) as d:
        d.send("break\r")
        d.wait_printed("^")
        for line in ("let n = 0", "while true", "  n = n + 1", "  if n == 3", "    break",
                     "  end", "end", 'print "n is", n'):  # fmt: skip
            d.send(line + "\r")
        d.wait_printed("n is 3")
        d.finish()
    assert expected.format() in d.text
    assert "<repl>:1:1: error: `break` outside a loop" in d.text


def test_a_warning_an_input_s_loop_repeats_is_printed_once_and_counted_after_that_input():
    drop = "for i in 0 .. 4\n  move PLATE * mark(2, 4) * trsl(0, 0, -20 mm + i * 0.5 mm)\nend\n"
    status, text = _piped(
        f"move PLATE * mark(2, 4) * trsl(0, 0, -60 mm)\nmode cartesian\n{drop}{drop}"
    )
    assert status == 0
    # the loops' motions are at lines 4 and 7 of the stream
    said = [
        line.split(": ")[1] if line.startswith(("<repl>:4:3:", "<repl>:7:3:")) else "done"
        for line in text.splitlines()
        if line.startswith(("<repl>:4:3:", "<repl>:7:3:", "move: done"))
    ]
    # each input's warning once and its note, before the input's results
    assert said == ["done"] + (["warning", "note"] + ["done"] * 5) * 2
    assert "<repl>:4:3: note: the warning above came 4 more times (|sin q5| down to" in text
    # the second loop's first warning showed its worst figure already, and its repeats differ
    assert "<repl>:7:3: note: the warning above came 4 more times\n" in text
