"""Output files the commands write (a trace, an export, saved measurements) appear whole or not
at all."""

import os

import pytest

from rclang.calibration.files import replacing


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
