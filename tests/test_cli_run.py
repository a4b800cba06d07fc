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
