"""The `:` helpers and the plain line mode, driven headless."""

import io

import numpy as np
from params_helpers import make_calibration
from repl_support import cell, driven

from rclang.params import InMemoryStore
from rclang.repl.app import read_input
from rclang.repl.helpers import params_text
from rclang.repl.prompt import open_history


def test_where_shows_joints_t6_tip_and_configuration():
    with driven(cell()) as d:
        d.send(":where\r")
        d.wait_printed("model   not calibrated")
        d.finish()
    assert "joints  (195.00, -110.00, -10.00, 0.00, -60.00, 15.00) deg" in d.text  # HOME
    assert "T6      trsl(" in d.text and "tip     (" in d.text
    assert "config  righty,above,noflip" in d.text


def test_show_gives_a_positions_eight_solutions_and_a_plain_values_value():
    with driven(cell()) as d:
        d.send("pos P : T6 * PEG = trsl(500, 0, 300) * rotx(180 deg)\r")
        d.send(":show P\r")
        d.wait_printed("the default configuration")
        d.send("let n = 4\r:show n\r")
        d.wait_line("n = 4")
        d.send(":show nn\r")
        d.wait_printed("unknown name `nn`")
        d.finish()
    rows = [
        line
        for line in d.text.splitlines()
        if line[3:8] in ("right", "lefty") and "," in line[3:23]
    ]
    assert len(rows) == 8
    assert "did you mean `n`?" in d.text


def test_help_lists_the_helpers_and_answers_topics():
    with driven(cell()) as d:
        d.send(":help\r")
        d.wait_printed("more: :help")
        d.send(":help units\r")
        d.wait_printed("units are mm")
        d.send(":help show\r")
        d.wait_printed(":show NAME\n")
        d.send(":help functions\r")
        d.wait_printed("the cell's mark(i, j)")
        d.send(":help unitz\r")
        d.wait_printed("no help on `unitz` (did you mean `units`")
        d.send(":nope\r")
        d.wait_printed("unknown helper `:nope`")
        d.finish()
    for helper in (":where", ":show", ":explain", ":params", ":load", ":reset", ":quit"):
        assert f"  {helper}" in d.text
    for usage in ("now()  ", "floor(number)  ", "mod(number, number)  ", "trsl(vector)  "):
        assert usage in d.text


def test_load_runs_a_file_into_the_session_and_reports_its_errors_by_file(tmp_path):
    good = tmp_path / "good.rcl"
    good.write_text("let k = 7\nproc twice(x)\n  print x * 2\nend\n")
    bad = tmp_path / "bad.rcl"
    bad.write_text("let a = 1\nlet b = a + 1 mm\n")
    with driven(cell()) as d:
        d.send(f":load {good}\r")
        d.send("twice(k)\r")
        d.wait_line("14")
        d.send(f":load {bad}\r")
        d.wait_printed(f"{bad}:2:9: error")
        d.send(f":load {tmp_path / 'missing.rcl'}\r")
        d.wait_printed("cannot read")
        d.finish()


def test_explain_and_reset_and_quit():
    with driven(cell()) as d:
        d.send(":explain\r")
        d.wait_line("no motion has run yet")
        d.send("movej (180, -90, 0, 0, -45, 0)\r:explain\r")
        d.wait_printed("s because it reached its goal")
        d.send("let z = 1\r:reset\rz\r")
        d.wait_printed("unknown name `z`")
        d.send(":quit\r")
        d.thread.join(10)
        assert not d.thread.is_alive() and d.status == 0


def test_entered_inputs_are_kept_in_the_history_file(tmp_path):
    path = tmp_path / "new" / "history"
    with driven(cell(), history=open_history(path, print)) as d:
        d.send("proc p()\r  print 1\rend\r")
        d.send("let h = 2\r")
        d.wait_for(lambda: "let h = 2" in path.read_text(), "the history file")
        d.finish()
    text = path.read_text()
    assert "+proc p()\n+  print 1\n+end\n" in text


def test_a_stream_gives_whole_blocks_one_input_at_a_time():
    stream = io.StringIO("let a = 1\nwhile a < 3\n  a = a + 1\nend\n:where\nif a\n")
    assert read_input(stream) == "let a = 1\n"
    assert read_input(stream) == "while a < 3\n  a = a + 1\nend\n"
    assert read_input(stream) == ":where\n"
    assert read_input(stream) == "if a\n"
    try:
        read_input(stream)
    except EOFError:
        pass
    else:
        raise AssertionError("the end of the stream is EOFError")


def test_a_history_file_that_cannot_be_opened_is_said_once_and_kept_in_memory(tmp_path):
    said = []
    history = open_history(tmp_path, said.append)  # a directory where the file should be
    assert said == [f"history is not kept: {tmp_path}: Is a directory"]
    with driven(cell(), history=history) as d:
        d.send('print "kept"\r')
        d.wait_line("kept")
        d.finish()
    assert list(history.get_strings()) == ['print "kept"']


def test_a_history_file_that_cannot_be_read_when_the_prompt_starts_is_said_once(tmp_path):
    path = tmp_path / "history"
    said = []
    history = open_history(path, said.append)
    path.unlink()
    path.mkdir()
    with driven(cell(), history=history) as d:
        d.send('print "one"\r')
        d.wait_line("one")
        d.finish()
    assert said == [f"history is no longer kept in {path}: Is a directory"]
    assert list(history.get_strings()) == ['print "one"']


def test_a_history_write_that_fails_later_is_said_once_and_the_session_goes_on(tmp_path):
    path = tmp_path / "history"
    said = []
    history = open_history(path, said.append)
    with driven(cell(), history=history) as d:
        d.send('print "one"\r')
        d.wait_line("one")
        assert '+print "one"' in path.read_text()
        path.unlink()
        path.mkdir()  # every append now fails, as on a full disk
        d.send('print "two"\r')
        d.wait_line("two")
        d.finish()
    assert said == [f"history is no longer kept in {path}: Is a directory"]
    assert list(history.get_strings()) == ['print "one"', 'print "two"']


def test_the_joint_target_help_motion_shows_is_one_the_arm_can_take():
    import rclang
    from rclang.repl.helpers import HELP_TOPICS

    line = next(t for t in HELP_TOPICS["motion"]().splitlines() if t.startswith("movej"))
    result = rclang.check(line.split("   ")[0])
    assert result.ok and not result.warnings, [d.message for d in result.diagnostics]


def test_explain_after_a_failed_motion_explains_the_failure_not_the_motion_before_it():
    above = "PLATE * mark(4, 3) * trsl(0, 0, -30 mm)"
    with driven(cell()) as d:
        d.send(f"move {above}\r")
        d.wait_printed("move: done")
        d.send(f"move {above} until force z < -5 N\r")
        d.wait_printed("none of its conditions met")
        d.send(":explain\r")
        d.wait_printed("the last motion failed (GuardNotTriggered)")
        assert "because it reached its goal" not in d.text
        d.send(f"move {above} * trsl(0, 0, -30 mm)\r:explain\r")
        d.wait_printed("because it reached its goal")
        d.finish()


def test_explain_after_an_input_the_check_refused_says_nothing_of_it_moved():
    above = "PLATE * mark(4, 3) * trsl(0, 0, -30 mm)"
    with driven(cell()) as d:
        d.send(f"move {above}\r")
        d.wait_printed("move: done")
        d.send(f"move {above} * trsl(0, 0, 35 mm)\r")
        d.wait_printed("a protective stop")
        d.send(":explain\r")
        d.wait_printed("because it reached its goal")
        assert "the last input was refused before it ran, so nothing moved (" in d.text
        assert "the last motion that ran:" in d.text
        d.send(f"move {above} * trsl(0, 0, -10 mm)\r")
        d.wait_printed("move: done in")
        d.lines.clear()
        d.send(":explain\r")
        d.wait_printed("because it reached its goal")
        d.finish()
    assert "refused" not in d.text


def test_show_of_an_expression_says_it_takes_a_name_and_how_to_see_the_value():
    with driven(cell()) as d:
        d.send("const ABOVE = PLATE * mark(4, 3) * trsl(0, 0, -30 mm)\r:show ABOVE.p\r")
        d.wait_printed("`:show` takes a name")
        d.finish()
    assert "type `ABOVE.p` on its own to see its value" in d.text


def test_params_gives_the_fit_rms_without_the_points_a_robust_fit_rejected():
    residuals = np.full((12, 3), 0.1)
    residuals[4] = (75.0, 0.0, 0.0)
    info = {**make_calibration().info, "rejected": [{"index": 4, "mark": [6, 2]}]}
    store = InMemoryStore()
    store.save(make_calibration(residuals_mm=residuals, info=info))
    assert "fit RMS 0.1000 mm" in params_text(store, "sim-hayati1988")
