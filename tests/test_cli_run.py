"""`rclang run` beyond the golden transcripts: the trace file and `python -m rclang`."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rclang.api import TRACE_COLUMNS
from rclang.cli.main import main
from rclang.params import ParameterStore
from tests.params_helpers import make_calibration

ROOT = Path(__file__).resolve().parent.parent


def test_trace_has_a_row_per_sample_with_the_commanded_pose_and_instrument_readings(tmp_path):
    program = tmp_path / "p.rcl"
    program.write_text("move PLATE * mark(4, 2) * trsl(0, 0, -30 mm)\nstop 200 ms\n")
    trace = tmp_path / "t.csv"
    assert main(["run", str(program), "--store", str(tmp_path / "s"), "--trace", str(trace)]) == 0
    with open(trace, newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == TRACE_COLUMNS
    data = rows[1:]
    t = np.array([float(r[0]) for r in data])
    assert np.all(np.diff(t) > 0) and len(t) > 250
    np.testing.assert_allclose(np.diff(t), 1 / 250, atol=1e-9)
    pose = np.array([[float(x) for x in r[7:10]] for r in data])
    np.testing.assert_allclose(pose[-1], [575.0, -75.0, 218.0], atol=1e-6)
    measured = [(k, [float(x) for x in r[13:16]]) for k, r in enumerate(data) if r[13]]
    assert 5 < len(measured) < len(data) / 10
    for k, tip in measured:
        assert np.linalg.norm(np.array(tip) - pose[k]) < 5.0  # the real tip, mm from the model's


def test_python_dash_m_rclang_is_the_command(tmp_path):
    program = tmp_path / "p.rcl"
    program.write_text('print "hello"\nlet x = 1 mm + 1 s\n')
    out = subprocess.run(
        [sys.executable, "-m", "rclang", "check", str(program), "--store", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert "p.rcl:2:9: error: cannot add a length (mm) and a time (s)" in out.stderr
    assert "Traceback" not in out.stderr


def _wrong_type(path: Path) -> None:
    doc = json.loads(path.read_text())
    doc["current"]["parameters"][8]["error"] = "oops"
    path.write_text(json.dumps(doc))


CORRUPTIONS = {
    "wrong type": _wrong_type,
    "not JSON": lambda path: path.write_text("{not json"),
}
PMOVE = "pmove PLATE * mark(4, 3) * trsl(0, 0, -30 mm)"


@pytest.mark.parametrize("kind", CORRUPTIONS)
@pytest.mark.parametrize("program", [PMOVE, f"if T6.z > 0 mm\n    {PMOVE}\nend"])
def test_a_corrupt_store_names_its_file_and_the_way_out_not_calibrating_first(
    tmp_path, capsys, kind, program
):
    store = tmp_path / "s"
    ParameterStore(store).save(make_calibration())
    document = store / "sim-hayati1988.json"
    CORRUPTIONS[kind](document)
    (tmp_path / "p.rcl").write_text(program + "\n")
    code = main(["run", str(tmp_path / "p.rcl"), "--store", str(store)])
    assert code == (2 if program == PMOVE else 1)  # the check refuses what it sees for certain
    hint = next(line for line in capsys.readouterr().err.splitlines() if line.startswith("hint:"))
    assert str(document) in hint and "move it aside" in hint and "--store" in hint
    assert "rclang params" in hint and "calibrate first" not in hint


def test_a_program_saved_with_a_utf8_byte_order_mark_runs(tmp_path, capsys):
    program = tmp_path / "bom.rcl"
    program.write_bytes('\ufeffprint "hi"\r\nprint 1 mm\r\n'.encode())
    assert main(["run", str(program), "--store", str(tmp_path / "s")]) == 0
    assert capsys.readouterr().out == "hi\n1 mm\n"


def test_a_refused_program_s_findings_are_printed_once_each_in_source_order(tmp_path, capsys):
    program = tmp_path / "p.rcl"
    program.write_text(
        "print nope\ntry\n  pmove PLATE * mark(3, 3) * trsl(0, 0, -50 mm)\nexcept\nend\n"
    )
    assert main(["run", str(program), "--store", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    located = [line for line in err.splitlines() if line.startswith(str(program))]
    assert [line.split(": ")[1] for line in located] == ["error", "warning", "not run"]
    assert located[0].startswith(f"{program}:1:7:") and located[1].startswith(f"{program}:3:3:")


def test_a_program_refused_before_it_runs_leaves_no_trace_and_an_earlier_trace_stands(
    tmp_path, capsys
):
    trace = tmp_path / "t.csv"
    trace.write_text("an earlier run's trace\n")
    program = tmp_path / "p.rcl"
    program.write_text("print nope\n")
    assert main(["run", str(program), "--store", str(tmp_path / "s"), "--trace", str(trace)]) == 2
    assert trace.read_text() == "an earlier run's trace\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.rcl", "t.csv"]
    assert "trace written" not in capsys.readouterr().err
    program.write_text("stop 100 ms\n")
    assert main(["run", str(program), "--store", str(tmp_path / "s"), "--trace", str(trace)]) == 0
    assert capsys.readouterr().err == f"trace written to {trace}\n"
    assert trace.read_text().startswith("t_s,") and sorted(p.name for p in tmp_path.iterdir()) == [
        "p.rcl",
        "t.csv",
    ]


@pytest.mark.parametrize("program", [PMOVE, f"if T6.z > 0 mm\n    {PMOVE}\nend"])
def test_pmove_on_a_store_of_another_robot_only_names_the_robots_it_holds(
    tmp_path, capsys, program
):
    store = tmp_path / "s"
    ParameterStore(store).save(make_calibration(robot="sim-random-3"))
    (tmp_path / "p.rcl").write_text(program + "\n")
    assert main(["run", str(tmp_path / "p.rcl"), "--store", str(store)]) in (1, 2)
    hint = next(line for line in capsys.readouterr().err.splitlines() if line.startswith("hint:"))
    assert "calibrations of sim-random-3 only" in hint and "--truth" in hint


def test_a_program_on_standard_input_runs_and_its_errors_name_stdin(tmp_path, monkeypatch, capsys):
    import io

    store = ["--store", str(tmp_path / "s")]
    monkeypatch.setattr(sys, "stdin", io.StringIO('\ufeffprint "from a pipe"\n'))
    assert main(["run", "-", *store]) == 0
    assert capsys.readouterr().out == "from a pipe\n"
    monkeypatch.setattr(sys, "stdin", io.StringIO("let x = 1 mm + 1 deg\n"))
    assert main(["check", "-", *store]) == 2
    out, err = capsys.readouterr()
    assert "<stdin>:1:9: error: cannot add a length (mm) and an angle (deg)" in out + err
    assert "<stdin>: 1 error, 0 warnings" in out + err


def test_max_steps_sets_the_step_limit_and_its_hint_names_the_option(tmp_path, capsys):
    program = tmp_path / "loop.rcl"
    program.write_text("let n = 0\nfor i in 1 .. 50\n  n = n + 1\nend\nprint n\n")
    store = ["--store", str(tmp_path / "s")]
    assert main(["run", str(program), "--max-steps", "20", *store]) == 1
    assert "ran 20 steps without finishing" in capsys.readouterr().err
    assert main(["run", str(program), "--max-steps", "200", *store]) == 0
    assert capsys.readouterr().out == "50\n"
    assert main(["run", str(program), "--max-steps", "0", *store]) == 2
    assert "--max-steps must be a whole number >= 1" in capsys.readouterr().err


def test_a_pace_too_slow_to_sleep_at_once_waits_in_bounded_sleeps_until_ctrl_c(
    tmp_path, capsys, monkeypatch
):
    from rclang.api import samples

    slept = []

    def sleep(seconds):
        slept.append(seconds)
        raise KeyboardInterrupt  # the user gives up waiting

    monkeypatch.setattr(samples.time, "sleep", sleep)
    program = tmp_path / "p.rcl"
    program.write_text("movej HOME\nmove PLATE * mark(3, 3) * trsl(0, 0, -40 mm)\n")
    code = main(["run", str(program), "--store", str(tmp_path / "s"), "--pace", "1e308"])
    _, err = capsys.readouterr()
    assert code == 130 and err == f"{program}: interrupted\n"
    assert len(slept) == 1 and 0.0 < slept[0] <= 86_400.0


def test_a_step_limit_of_one_says_one_step(tmp_path, capsys):
    program = tmp_path / "p.rcl"
    program.write_text("let x = 1\nlet y = 2\n")
    assert main(["run", str(program), "--store", str(tmp_path / "s"), "--max-steps", "1"]) == 1
    assert "the program ran 1 step without finishing" in capsys.readouterr().err


#: Twenty drops, each nearer the wrist singularity than the last, and the lift after each.
_DROPS = (
    "move PLATE * mark(2, 4) * trsl(0, 0, -60 mm)\nmode cartesian\nfor i in 0 .. 19\n"
    "  move PLATE * mark(2, 4) * trsl(0, 0, -20 mm + i * 0.5 mm)\n  depart 40 mm\nend\n"
)


def _warned(err: str) -> list[str]:
    return [line for line in err.splitlines() if ": warning: " in line or ": note: " in line]


def test_a_warning_a_loop_repeats_is_printed_once_then_counted_with_its_worst_figure(
    tmp_path, capsys
):
    program = tmp_path / "drops.rcl"
    program.write_text(_DROPS)
    assert main(["run", str(program), "--store", str(tmp_path / "s")]) == 0
    lines = [line.removeprefix(f"{program}:") for line in _warned(capsys.readouterr().err)]
    assert [line.split(": ")[:2] for line in lines] == [
        ["1:1", "warning"],
        ["4:3", "warning"],
        ["5:3", "warning"],
        ["4:3", "note"],
        ["5:3", "note"],
    ]
    assert "(|sin q5| = 0.053) at the goal" in lines[1]
    assert lines[3] == "4:3: note: the warning above came 19 more times (|sin q5| down to 0.045)"


def test_the_repeats_of_a_warning_are_counted_apart_at_each_statement(tmp_path, capsys):
    program = tmp_path / "two.rcl"
    line = "  move PLATE * mark(2, 4) * trsl(0, 0, -20 mm + i * 0.5 mm)\n  depart 40 mm\n"
    program.write_text(
        "move PLATE * mark(2, 4) * trsl(0, 0, -60 mm)\nmode cartesian\n"
        f"for i in 0 .. 2\n{line}end\nfor i in 3 .. 7\n{line}end\n"
    )
    assert main(["run", str(program), "--store", str(tmp_path / "s")]) == 0
    notes = [w for w in _warned(capsys.readouterr().err) if ": note: " in w]
    assert [n.removeprefix(f"{program}:").split(" (")[0] for n in notes] == [
        "4:3: note: the warning above came 2 more times",
        "5:3: note: the warning above came 2 more times",
        # the check's warning on the first pass (of the goal alone, after a `depart`) is
        # printed first, and all five of the run's come after it
        "8:3: note: the warning above came 5 more times",
        "9:3: note: the warning above came 4 more times",
    ]


def test_a_run_ending_in_an_error_counts_its_warnings_repeats_before_the_error(tmp_path, capsys):
    program = tmp_path / "fails.rcl"
    program.write_text(_DROPS + "if T6.z > 0 mm\n  move trsl(3 m, 0, 0)\nend\n")
    assert main(["run", str(program), "--store", str(tmp_path / "s")]) == 1
    err = capsys.readouterr().err
    note = f"{program}:4:3: note: the warning above came 19 more times"
    error = f"{program}:8:3: error:"
    assert note in err and error in err and err.index(note) < err.index(error)


def test_a_run_stopped_by_ctrl_c_counts_its_warnings_repeats(tmp_path, capsys, monkeypatch):
    from rclang.api import samples

    def sleep(seconds):
        raise KeyboardInterrupt  # the first paced wait: the loop's motions are all queued by then

    monkeypatch.setattr(samples.time, "sleep", sleep)
    program = tmp_path / "drops.rcl"
    program.write_text(_DROPS)
    code = main(["run", str(program), "--store", str(tmp_path / "s"), "--pace", "1"])
    err = capsys.readouterr().err
    assert code == 130 and err.endswith(f"{program}: interrupted\n")
    assert f"{program}:4:3: note: the warning above came" in err
