"""`rclang run` beyond the golden transcripts: the trace file and `python -m rclang`."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np

from rclang.api import TRACE_COLUMNS
from rclang.cli.main import main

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
