"""The REPL driven headless through prompt_toolkit's pipe input: blocks, errors, Ctrl-C, Ctrl-D."""

from repl_support import StandInSession, driven


def test_a_proc_over_several_lines_runs_once_its_end_is_entered():
    with driven(StandInSession) as d:
        d.send("proc greet(n)\r")
        d.send('  print "hello", n\r')
        d.send("end\r")
        d.send("greet(3)\r")
        d.wait_printed("hello 3")
        assert d.finish() == 0
    assert d.text.count("hello") == 1


def test_an_error_prints_its_caret_and_the_session_goes_on():
    with driven(StandInSession) as d:
        d.send("let x = 10 mm + 5 deg\r")
        d.wait_printed("^")
        d.send('print "still here"\r')
        d.wait_printed("still here")
        d.finish()
    assert "<repl>:1:" in d.text and "error:" in d.text


def _paced(pace):
    return lambda foreground: StandInSession(foreground, pace=pace)


def test_ctrl_c_stops_a_paced_motion_and_keeps_the_session():
    with driven(_paced(100.0)) as d:
        d.send("movej (0, -90, 180, 0, 0, 0)\r")
        d.wait_for(d.session.arm.moving.is_set, "the motion to start")
        d.send("\x03")
        d.wait_printed("error: the motion was stopped")
        d.send('print "alive"\r')
        d.wait_printed("alive")
        d.finish()
    assert "movej: done" not in d.text


def test_ctrl_c_stops_a_running_while_loop():
    with driven(StandInSession) as d:
        d.send("let n = 0\r")
        d.send("while true\r")
        d.send("  n = n + 1\r")
        d.send("end\r")
        d.wait_for(lambda: d.session.interpreter.steps > 1000, "the loop to run")
        d.send("\x03")
        d.wait_printed("error: the program was cancelled")
        d.send("print n > 100\r")
        d.wait_line("true")
        d.finish()


def test_tab_completes_names_in_scope_keywords_and_result_fields():
    with driven(StandInSession) as d:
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
        d.send("whi\t")
        d.wait_typed("while")
        d.send("\x03")  # at the prompt Ctrl-C clears the input
        d.finish()
