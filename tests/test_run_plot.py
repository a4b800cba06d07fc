"""`rclang run --plot`: the PNG, the recorder behind it, and the path without matplotlib."""

import struct
import sys

import numpy as np

from rclang.cli.main import main
from rclang.cli.run_plot import SampleRecorder, arm_instants
from rclang.kinematics import fk_frames, puma560

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

PROGRAM = (
    "move PLATE * mark(3, 3) * trsl(0, 0, -100 mm)\n"
    "mode cartesian\n"
    "move PLATE * mark(6, 0) * trsl(0, 0, -22 mm)\n"
)

# The guarded line reaches its goal without touching: a runtime error after some motion.
STOPS_AT_RUN_TIME = (
    "move PLATE * mark(4, 2) * trsl(0, 0, -30 mm)\n"
    "move PLATE * mark(4, 2) * trsl(0, 0, -20 mm) mode cartesian until force z < -5 N\n"
)


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_SIGNATURE and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def rclang_run(tmp_path, capsys, program: str, *extra: str):
    path = tmp_path / "p.rcl"
    path.write_text(program)
    code = main(["run", str(path), "--store", str(tmp_path / "store"), *extra])
    out, err = capsys.readouterr()
    return code, out, err


def test_plot_writes_a_png_of_a_readable_size(tmp_path, capsys):
    png = tmp_path / "run.png"
    code, _, err = rclang_run(tmp_path, capsys, PROGRAM, "--plot", str(png))
    assert code == 0, err
    assert f"plot written to {png}" in err
    data = png.read_bytes()
    width, height = png_size(data)
    assert 1000 <= width <= 2000 and 500 <= height <= 1200
    assert len(data) > 50_000  # two panels of lines and text, not a blank canvas


def test_a_program_stopped_by_an_error_is_plotted_up_to_the_error(tmp_path, capsys):
    png = tmp_path / "run.png"
    program = STOPS_AT_RUN_TIME
    code, _, err = rclang_run(tmp_path, capsys, program, "--plot", str(png))
    assert code == 1 and "Traceback" not in err
    assert png.read_bytes()[:8] == PNG_SIGNATURE


def test_without_matplotlib_the_run_says_how_to_install_it_and_exits_as_usual(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # any `import matplotlib` now fails
    png = tmp_path / "run.png"
    code, out, err = rclang_run(tmp_path, capsys, 'print "ran"\n' + PROGRAM, "--plot", str(png))
    assert code == 0 and out == "ran\n"
    assert "pip install 'rclang[plot]'" in err and "Traceback" not in err
    assert not png.exists()


def test_without_matplotlib_a_failing_run_keeps_its_exit_code(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    program = STOPS_AT_RUN_TIME
    code, _, err = rclang_run(tmp_path, capsys, program, "--plot", str(tmp_path / "p.png"))
    assert code == 1 and "pip install" in err


def test_a_plot_into_a_missing_directory_is_a_usage_error_before_anything_moves(tmp_path, capsys):
    code, out, err = rclang_run(
        tmp_path, capsys, 'print "ran"\n', "--plot", str(tmp_path / "no" / "p.png")
    )
    assert code == 2 and out == "" and "no such directory" in err


def test_recorder_stays_bounded_and_evenly_spaced_and_keeps_the_last_sample():
    recorder = SampleRecorder(capacity=16)
    pose = np.eye(4)
    for k in range(1001):
        pose[:3, 3] = (k, 0.0, 0.0)
        recorder(k * 0.004, np.full(6, float(k)), pose)
    run = recorder.recorded()
    assert len(recorder) == 1001 and len(run.t_s) <= 17
    kept = run.q_rad[:, 0]
    assert kept[0] == 0 and kept[-1] == 1000
    assert len(set(np.diff(kept[:-1]))) == 1  # one stride between the thinned samples
    np.testing.assert_array_equal(run.tool_mm[:, 0], kept)


def test_arm_instants_draw_a_repeated_arm_once_with_both_times():
    t = np.linspace(0.0, 10.0, 2501)
    q = np.zeros((len(t), 6))
    q[:, 1] = t * (10.0 - t) * (t + 1.0) / 100.0  # out and back: the last instant repeats the first
    instants = arm_instants(t, q, count=6)
    assert list(t[instants.index]) == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert instants.label(t, 0) == "arm at t = 0.0, 10.0 s"
    assert instants.label(t, 1) == "arm at t = 2.0 s"


def test_the_drawn_arm_ends_at_the_recorded_tool_point(tmp_path):
    import rclang

    recorder = SampleRecorder()
    rclang.run(PROGRAM, on_sample=recorder)
    run = recorder.recorded()
    ends = fk_frames(puma560(), run.q_rad)[:, -1, :3, 3]
    np.testing.assert_allclose(ends, run.tool_mm, atol=1e-9)


def test_a_plot_of_an_unknown_file_type_is_a_usage_error_before_anything_runs(tmp_path, capsys):
    code, out, err = rclang_run(tmp_path, capsys, 'print "ran"\n', "--plot", str(tmp_path / "p.x"))
    assert code == 2 and out == "" and "cannot write a .x file" in err and "png" in err


def test_a_plot_named_without_an_extension_is_a_png_under_that_very_name(tmp_path, capsys):
    code, _, err = rclang_run(tmp_path, capsys, PROGRAM, "--plot", str(tmp_path / "plot"))
    assert code == 0 and f"plot written to {tmp_path / 'plot'}" in err
    assert (tmp_path / "plot").read_bytes()[:8] == PNG_SIGNATURE
