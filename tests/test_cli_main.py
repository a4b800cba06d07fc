"""The `rclang` entry point itself: what every command shares."""

import subprocess
import sys
from pathlib import Path

import pytest
from params_helpers import make_calibration

from rclang.cli.main import EXIT_BROKEN_PIPE, main
from rclang.params import ParameterStore

ROOT = Path(__file__).resolve().parent.parent


def closed_pipe_run(*argv):
    """Run `python -m rclang ARGV` with stdout a pipe whose reader is already gone."""
    child = subprocess.Popen(
        [sys.executable, "-m", "rclang", *argv],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    child.stdout.close()  # the reader goes away before the command writes a byte
    err = child.stderr.read().decode()
    return child.wait(timeout=60), err


@pytest.mark.parametrize(
    "argv",
    [
        ("params", "export"),
        ("params", "history", "--json"),
    ],
)
def test_a_reader_that_goes_away_ends_the_command_quietly(tmp_path, argv):
    store = ParameterStore(tmp_path)
    store.save(make_calibration(0))
    code, err = closed_pipe_run(*argv, "--store", str(tmp_path))
    assert code == EXIT_BROKEN_PIPE == 141
    assert err == ""


def test_a_program_whose_output_is_not_read_stops_quietly(tmp_path):
    program = tmp_path / "p.rcl"
    program.write_text("".join(f'print "line {k}"\n' for k in range(3)))
    code, err = closed_pipe_run("run", str(program), "--store", str(tmp_path))
    assert code == EXIT_BROKEN_PIPE and err == ""


@pytest.mark.parametrize(
    ("argv", "usage"),
    [
        (["run", "a.rcl", "b.rcl"], "usage: rclang run "),
        (["params", "history", "extra"], "usage: rclang params history "),
        (["calibrate", "--bogus"], "usage: rclang calibrate "),
    ],
)
def test_an_unrecognized_argument_is_reported_with_the_command_s_own_usage(argv, usage, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.startswith(usage) and "unrecognized arguments" in err


@pytest.mark.parametrize("command", ["run", "repl"])
@pytest.mark.parametrize("pace", ["inf", "-1"])
def test_an_infinite_or_negative_pace_is_a_usage_error(tmp_path, capsys, command, pace):
    program = tmp_path / "p.rcl"
    program.write_text("print 1\n")
    args = [str(program)] if command == "run" else []
    assert main([command, *args, "--pace", pace]) == 2
    assert "--pace must be a number >= 0" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["run", "check"])
def test_run_and_check_of_a_program_import_nothing_heavy(tmp_path, command):
    program = tmp_path / "p.rcl"
    program.write_text("move PLATE * mark(4, 3) * trsl(0, 0, -30 mm)\nprint T6.p\n")
    # rclang.calibration too: a program that calibrates nothing has no use for identification
    heavy = ("scipy", "prompt_toolkit", "pygments", "matplotlib", "rclang.calibration")
    code = (
        "import sys; from rclang.cli.main import main; "
        f"code = main([{command!r}, {str(program)!r}, '--store', {str(tmp_path / 's')!r}]); "
        f"print(code, sorted(m for m in {heavy!r} if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.splitlines()[-1] == "0 []", out.stdout + out.stderr


@pytest.mark.parametrize(
    "argv, option",
    [
        (["run", "{missing}"], ""),
        (["check", "{missing}"], ""),
        (["calibrate", "--measurements", "{missing}", "--robot", "arm-1"], "--measurements: "),
        (["calibrate", "--measurements", "{dir}", "--robot", "arm-1"], "--measurements: "),
        (
            ["calibrate", "--measurements", "{csv}", "--model", "{missing}", "--robot", "arm-1"],
            "--model: ",
        ),
    ],
)
def test_an_input_file_that_cannot_be_read_is_a_usage_error_in_every_command(
    tmp_path, capsys, argv, option
):
    csv = tmp_path / "m.csv"
    csv.write_text("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm\n")
    names = {"missing": str(tmp_path / "nope"), "dir": str(tmp_path), "csv": str(csv)}
    args = [a.format(**names) for a in argv]
    assert main([*args, "--store", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    path = names["dir"] if "{dir}" in argv else names["missing"]
    assert f"rclang {argv[0]}: error: {option}cannot read {path}: " in err
    assert not (tmp_path / "s").exists()
