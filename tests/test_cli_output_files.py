"""Output files the commands write (a trace, an export, saved measurements) appear whole or not
at all."""

import os
import tempfile

import pytest

from rclang.calibration.files import replacing
from tests.cli_support import rclang


def test_a_file_written_through_replacing_takes_the_name_with_the_usual_permissions(tmp_path):
    path = tmp_path / "out.csv"
    with replacing(str(path)) as (f, _):
        f.write("a,b\n")
    assert path.read_text() == "a,b\n"
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    assert os.listdir(tmp_path) == ["out.csv"]


def test_an_error_midway_leaves_the_earlier_file_and_no_temporary(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("the earlier export\n")
    with pytest.raises(OSError, match="No space"), replacing(str(path)) as (f, _):
        f.write("half of it")
        raise OSError(28, "No space left on device")
    assert path.read_text() == "the earlier export\n"
    assert os.listdir(tmp_path) == ["out.csv"]


def test_a_discarded_file_leaves_the_earlier_one(tmp_path):
    path = tmp_path / "trace.csv"
    path.write_text("earlier\n")
    with replacing(str(path)) as (f, discard):
        f.write("header only\n")
        discard()
    assert path.read_text() == "earlier\n"
    assert os.listdir(tmp_path) == ["trace.csv"]


def test_a_missing_directory_is_an_os_error_before_anything_is_written(tmp_path):
    with pytest.raises(FileNotFoundError), replacing(str(tmp_path / "no" / "out.csv")):
        raise AssertionError("the block must not run")


# ----- the commands' output options --------------------------------------------------------------

PROGRAM = 'movej HOME\nprint "ran"\n'


@pytest.fixture
def read_only(tmp_path, monkeypatch):
    """A directory nothing can be written into, whatever the tests run as (root passes chmod)."""
    where = tmp_path / "read-only"
    where.mkdir()
    made = tempfile.mkstemp

    def mkstemp(suffix=None, prefix=None, dir=None, text=False):
        if dir is not None and os.path.samefile(dir, where):
            raise PermissionError(13, "Permission denied")
        return made(suffix, prefix, dir, text)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    return where


def run_argv(tmp_path, *extra):
    program = tmp_path / "p.rcl"
    program.write_text(PROGRAM)
    return ["run", str(program), "--store", str(tmp_path / "store"), *extra]


@pytest.mark.parametrize(
    ("option", "name", "words"),
    [
        ("--trace", "-", "cannot write to standard output"),
        ("--plot", "-", "cannot write to standard output"),
        ("--trace", "read-only/t.csv", "Permission denied"),
        ("--plot", "read-only/p.png", "Permission denied"),
    ],
)
def test_run_refuses_an_output_file_it_could_not_write_before_the_program_runs(
    tmp_path, read_only, monkeypatch, option, name, words
):
    monkeypatch.chdir(tmp_path)
    code, out, err = rclang(*run_argv(tmp_path, option, name))
    assert code == 2 and out == "", err
    assert err.startswith(f"rclang run: error: {option}: ") and words in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.rcl", "read-only"]


@pytest.mark.parametrize("option", ["--trace", "--plot"])
def test_run_refuses_an_empty_output_file_name_before_the_program_runs(
    tmp_path, monkeypatch, option
):
    monkeypatch.chdir(tmp_path)
    code, out, err = rclang(*run_argv(tmp_path, option, ""))
    assert code == 2 and out == "", err
    assert err.splitlines()[-1] == f"rclang run: error: argument {option}: the name is empty"
    assert [p.name for p in tmp_path.iterdir()] == ["p.rcl"]


@pytest.mark.parametrize(
    ("option", "name", "words"),
    [
        ("--plot", "", "argument --plot: the name is empty"),
        ("--save-measurements", "", "argument --save-measurements: the name is empty"),
        ("--save-measurements", "-", "cannot write to standard output"),
        ("--plot", "read-only/p.png", "Permission denied"),
        ("--save-measurements", "read-only/m.csv", "Permission denied"),
    ],
)
def test_calibrate_refuses_an_output_file_it_could_not_write_before_the_arm_moves(
    tmp_path, read_only, monkeypatch, option, name, words
):
    monkeypatch.chdir(tmp_path)
    store = tmp_path / "store"
    code, out, err = rclang("calibrate", "--store", str(store), option, name)
    assert code == 2 and out == "" and words in err and option in err
    assert "[0/" not in err, "no touch was made"
    assert not store.exists()


@pytest.mark.parametrize("option", ["--plot", "--save-measurements"])
def test_a_dry_run_with_an_output_file_is_a_usage_error(tmp_path, option):
    code, out, err = rclang("calibrate", "--dry-run", option, str(tmp_path / "f.png"))
    assert code == 2 and out == "" and "a dry run measures nothing" in err and option in err


def test_a_trace_that_fails_midway_exits_1_and_leaves_the_earlier_trace(tmp_path, monkeypatch):
    from rclang.api.samples import Trace

    def full_disk(self, *args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Trace, "write", full_disk)
    trace = tmp_path / "t.csv"
    trace.write_text("an earlier run's trace\n")
    code, _, err = rclang(*run_argv(tmp_path, "--trace", str(trace)))
    assert code == 1 and f"rclang run: cannot write {trace}: No space left on device" in err
    assert trace.read_text() == "an earlier run's trace\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.rcl", "t.csv"]


def test_a_plot_that_fails_midway_leaves_the_earlier_plot_and_no_temporary(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    def half_written(self, f, **kwargs):
        f.write(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", half_written)
    png = tmp_path / "p.png"
    png.write_bytes(b"the earlier plot")
    code, out, err = rclang(*run_argv(tmp_path, "--plot", str(png)))
    assert code == 1 and out == "ran\n" and "No space left on device" in err
    assert png.read_bytes() == b"the earlier plot"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.png", "p.rcl"]
