"""The REPL's parts on their own: texts, completion, history path, the progress bar."""

import subprocess
import sys
from types import SimpleNamespace

import numpy as np
from prompt_toolkit.document import Document

from rclang.kinematics import fk, puma560
from rclang.kinematics.puma import PUMA560_HOME_RAD
from rclang.lang.host import MotionHandle, MotionResult, PreciseInfo
from rclang.lang.interpreter import ResultRef
from rclang.lang.values import Pose, Record
from rclang.repl.complete import ReplCompleter, fields_of, language_words
from rclang.repl.describe import explain_text, result_line, solutions_text, where_text
from rclang.repl.jobs import Foreground, progress_bar_text
from rclang.repl.prompt import BlockAbandoned, history_path


def _result(**changes):
    q = PUMA560_HOME_RAD
    base = dict(
        ok=True, reason="done", t6=fk(puma560().with_base_tool(tool=np.eye(4)), q), q=q,
        config="righty,above,noflip", config_changed=False, duration_s=1.5, verb="move",
    )  # fmt: skip
    return MotionResult(**{**base, **changes})


def test_a_result_line_says_how_the_motion_ended_and_where():
    line = result_line(_result())
    assert line.startswith("move: done in 1.50 s")
    assert "config righty,above,noflip" in line
    stopped = result_line(_result(reason="force", triggered="force z < -5 N"))
    assert "stopped by force z < -5 N" in stopped


def test_float_noise_around_zero_prints_as_zero_not_minus_zero():
    t6 = np.eye(4)
    t6[:3, 3] = (500.0, -1e-9, 393.0)
    line = result_line(_result(t6=t6))
    assert "T6 at (500.00, 0.00, 393.00) mm" in line
    state = SimpleNamespace(joints_rad=np.array([-1e-12, -0.001, 0, 0, 0, 0]) * np.pi / 180,
                            t6=t6, tip_mm=np.array([-1e-6, 0.0, 5.0]),
                            config="righty,above,noflip", calibration_version=None)  # fmt: skip
    text = where_text(state)
    assert "joints  (0.00, 0.00, 0.00, 0.00, 0.00, 0.00) deg" in text
    assert "tip     (0.00, 0.00, 5.00) mm" in text and "-0.0" not in text


def test_explain_gives_the_precise_minus_nominal_joints_of_a_pmove():
    dq = np.radians([0.01, -0.02, 0.0, 0.0, 0.05, 0.0])
    precise = PreciseInfo(0.0004, 1e-6, 3, 2, dq)
    text = explain_text(_result(verb="pmove", precise=precise, config_changed=True))
    assert "it reached its goal" in text
    assert "a change from the one before" in text
    assert "largest difference 0.0500 deg at joint 5" in text
    assert "3 iterations, calibration v2" in text
    assert explain_text(None) == "no motion has run yet"


def test_a_depart_s_line_and_explain_say_whether_it_backed_off_through_the_calibrated_model():
    precise = PreciseInfo(2e-7, 1e-9, 2, 3, np.radians([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]))
    t6 = fk(puma560().with_base_tool(tool=np.eye(4)), PUMA560_HOME_RAD)
    nominal_view = t6.copy()
    nominal_view[0, 3] += 2.0
    r = _result(verb="depart", precise=precise, t6_nominal=nominal_view)
    assert "2 iterations, calibration v3" in result_line(r)
    text = explain_text(r)
    assert "a precise depart: it leaves a precise motion" in text
    assert "2.000 mm from where the calibrated model has it: the correction depart made" in text
    nominal = explain_text(_result(verb="depart"))
    assert "a nominal depart: it leaves a nominal motion" in nominal
    assert "calibration v" not in result_line(_result(verb="depart"))


def test_show_lists_eight_solutions_that_reach_the_goal():
    model = puma560()
    t6 = fk(model.with_base_tool(tool=np.eye(4)), PUMA560_HOME_RAD)
    lines = solutions_text(model, t6, "P").splitlines()
    rows = [line for line in lines if "," in line[3:23] and line[3:8] in ("right", "lefty")]
    assert len(rows) == 8
    assert sum(line.startswith(" * righty,above,noflip") for line in rows) == 1
    home = " ".join(f"{x:8.2f}" for x in np.degrees(PUMA560_HOME_RAD))
    assert any(home in line for line in rows), "HOME's own joints are one of the solutions"


def test_fields_complete_after_a_dot_from_the_value_bound_to_the_name():
    names = {"r": _result(), "P": Pose(np.eye(4)), "cal": Record("report", {"version": 1})}
    completer = ReplCompleter(lambda: names, {":show": lambda: names, ":load": "path"})

    def texts(line):
        return [c.text for c in completer.get_completions(Document(line), None)]

    assert texts("print r.rea") == ["reason"]
    assert "ok" in texts("x = r.") and "dq_nominal" in texts("x = r.")
    assert texts("print P.ya") == ["yaw", "yaxis"]
    assert texts("print cal.") == ["version"]
    assert texts("whi") == ["while"]
    assert texts(":sh") == [":show"]
    assert texts(":show c") == ["cal"]
    assert fields_of(3) == ()


def test_fields_complete_to_any_depth_from_the_live_values_along_the_path():
    fit = Record("fit", {"rms": 0.1, "per_axis": Record("axes", {"x_mm": 0.1, "y_mm": 0.2})})
    names = {"r": _result(), "cal": Record("report", {"version": 1, "fit": fit}), "T6": None}
    completer = ReplCompleter(lambda: names, {})

    def texts(line):
        return [c.text for c in completer.get_completions(Document(line), None)]

    assert texts("print r.t6.ya") == ["yaw", "yaxis"]
    assert texts("print r.t6.p.") == ["x", "y", "z"]
    assert texts("print r.q.") == ["n"]
    assert texts("print cal.fit.") == ["rms", "per_axis"]
    assert texts("print cal.fit.per_axis.y") == ["y_mm"]
    assert texts("print T6.zaxis.") == ["x", "y", "z"]
    assert texts("print last.t6_nominal.pi") == ["pitch"]
    assert texts("print cal.fit.rms.") == []
    assert texts("print cal.nothing_here.") == []


def test_nested_fields_of_a_queued_motion_s_result_complete_without_waiting_for_it():
    asked = []

    class Host:
        def result(self, handle):
            asked.append(handle)
            raise AssertionError("completing must not wait for the motion")

    names = {"r": ResultRef(Host(), MotionHandle(1, "move"), None)}
    completer = ReplCompleter(lambda: names, {})
    texts = [c.text for c in completer.get_completions(Document("print r.t6.p."), None)]
    assert texts == ["x", "y", "z"] and asked == []


def test_the_completer_offers_the_grammar_keywords():
    words = language_words()
    assert {"move", "pmove", "proc", "end", "until", "righty", "T6"} <= words


def test_history_lives_in_the_users_data_directory_unless_given():
    assert str(history_path(environ={"XDG_DATA_HOME": "/data"})) == "/data/rclang/history"
    home = history_path(environ={})
    assert home.parts[-4:] == (".local", "share", "rclang", "history")
    assert str(history_path("/tmp/h")) == "/tmp/h"


def test_an_abandoned_block_is_named_by_the_outermost_block_left_open():
    text = "# tally\nlet n = 0\nfor i in 1 .. 3\n  if i > 1\n    n = n + i\n  end\n"
    assert BlockAbandoned(text).message() == (
        "abandoned the open `for` block (Ctrl-D); Up brings it back to finish it"
    )


def test_the_progress_bar_fills_with_the_steps_done():
    assert progress_bar_text(0, 4, "start", width=8) == "[........] 0/4  start"
    assert progress_bar_text(2, 4, "probing", width=8) == "[####....] 2/4  probing"
    assert progress_bar_text(4, 4, "", width=8) == "[########] 4/4"


def test_the_command_line_builds_without_loading_the_terminal_libraries():
    code = (
        "import sys; from rclang.cli.main import build_parser; build_parser();"
        "print(sorted(m for m in ('prompt_toolkit', 'pygments') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_long_record_is_echoed_one_field_a_line_with_long_lists_elided():
    from rclang.repl.describe import value_text

    inner = Record("ValidationReport", {"rms_mm": 0.05})
    report = Record(
        "CalibrationReport",
        {"ok": True, "marks": list(range(40)), "fit": [0.1, 0.2], "validation": inner,
         "note": "x" * 200},
    )  # fmt: skip
    lines = value_text(report).splitlines()
    assert lines[0] == "CalibrationReport:"
    assert "  ok = true" in lines and "  marks = [40 items]" in lines
    assert "  fit = [0.1, 0.2]" in lines and "  validation = ValidationReport(...)" in lines
    assert value_text(inner) == "ValidationReport(rms_mm=0.05)"


def test_without_a_terminal_calibration_progress_is_a_bar_line_per_tenth():
    printed = []
    foreground = Foreground(printed.append, interactive=False)
    for i in range(51):
        foreground.progress(i, 50, f"touch {i}")
    assert printed == [progress_bar_text(i, 50, f"touch {i}") for i in range(0, 51, 5)]


def test_an_input_that_ran_more_motions_than_the_session_keeps_shows_the_latest_and_counts_the_rest():
    import rclang
    from rclang.repl.lookup import run_input

    session = rclang.Session(history=2)
    session.execute("move PLATE * mark(4, 2) * trsl(0, 0, -30 mm)", wait=True)
    ran = run_input(session, "depart 5 mm\ndepart 5 mm\ndepart 5 mm", "<repl>")
    assert [r.verb for r in ran.results] == ["depart", "depart"] and ran.earlier == 1
    assert run_input(session, "print 1", "<repl>").results == ()
