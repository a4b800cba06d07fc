"""`rclang examples`: the example programs the docs run, for an installation without a checkout."""

import os
import tempfile
from pathlib import Path

import pytest

from rclang.cli.examples_cmd import example_programs
from rclang.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = sorted(p.stem for p in (ROOT / "programs").glob("*.rcl"))


def test_the_list_names_every_program_with_the_first_sentence_of_its_comment(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    listed = [line.split()[0] for line in out.split("\n\n")[0].splitlines()]
    assert listed == PROGRAMS
    assert "tour        A first tour of the cell: frames, motions and what the arm reports\n" in out
    # a sentence that goes on over the next comment line is given whole
    assert "loop that counts the drop-offs\n" in out


def test_an_example_is_printed_as_the_file_reads(capsys):
    assert main(["examples", "precision"]) == 0
    assert capsys.readouterr().out == (ROOT / "programs" / "precision.rcl").read_text()
    assert main(["examples", "tour.rcl"]) == 0
    assert capsys.readouterr().out == example_programs()["tour"]


def test_an_unknown_example_is_a_usage_error_that_lists_the_names(capsys):
    assert main(["examples", "precison"]) == 2
    err = capsys.readouterr().err
    assert "no example named 'precison'" in err and "precision" in err


def test_copy_writes_every_example_into_a_new_directory(tmp_path, capsys):
    target = tmp_path / "a" / "programs"
    assert main(["examples", "--copy", str(target)]) == 0
    assert sorted(p.stem for p in target.glob("*.rcl")) == PROGRAMS
    assert (target / "teach.rcl").read_text() == (ROOT / "programs" / "teach.rcl").read_text()
    assert f"{len(PROGRAMS)} examples written into {target}" in capsys.readouterr().out


def test_copy_overwrites_nothing_and_writes_nothing_when_a_file_is_there(tmp_path, capsys):
    (tmp_path / "tour.rcl").write_text("# mine\n")
    assert main(["examples", "--copy", str(tmp_path)]) == 1
    assert "not copied, these files exist" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["tour.rcl"]
    assert (tmp_path / "tour.rcl").read_text() == "# mine\n"


def test_copy_onto_existing_files_says_what_to_do_instead(tmp_path, capsys):
    assert main(["examples", "--copy", str(tmp_path)]) == 0
    assert main(["examples", "--copy", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.rstrip().endswith("give --copy another directory, or move them away first")


def fail_on_third_call(monkeypatch, module, name):
    """Make `module.name` fail as a full disk does, from its third call on."""
    real = getattr(module, name)
    calls = []

    def failing(*args, **kwargs):
        calls.append(args)
        if len(calls) >= 3:
            raise OSError(28, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, failing)
    return calls


@pytest.mark.parametrize(
    ("module", "name"), [(tempfile, "mkstemp"), (os, "replace")], ids=["writing", "moving"]
)
@pytest.mark.parametrize("folder", ["mine", "a/programs"], ids=["existing", "new"])
def test_a_copy_that_fails_midway_leaves_no_example_and_no_temporary(
    tmp_path, capsys, monkeypatch, module, name, folder
):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine\n")
    before = sorted(tmp_path.rglob("*"))
    calls = fail_on_third_call(monkeypatch, module, name)
    assert main(["examples", "--copy", str(tmp_path / folder)]) == 1
    assert "No space left on device" in capsys.readouterr().err
    assert len(calls) == 3 < len(PROGRAMS)
    assert sorted(tmp_path.rglob("*")) == before


def test_copy_into_a_file_or_with_a_name_is_a_usage_error(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    assert main(["examples", "--copy", str(tmp_path / "f")]) == 2
    assert "is a file, not a directory" in capsys.readouterr().err
    assert main(["examples", "tour", "--copy", str(tmp_path)]) == 2
    assert "give NAME or --copy DIR, not both" in capsys.readouterr().err


def test_copy_into_an_empty_path_is_a_usage_error_not_the_current_directory(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stopped:
        main(["examples", "--copy", ""])
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == "rclang examples: error: argument --copy: the name is empty"
    assert list(tmp_path.iterdir()) == []
