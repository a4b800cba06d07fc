"""The cell and robot options: one definition for every command, the simulator's truth rules."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from rclang.cli.main import build_parser, main
from rclang.cli.robot_args import UsageError, simulated_identity
from rclang.sim.truth import TRUTHS, resolve_truth

ROOT = Path(__file__).resolve().parent.parent
CELL = ["--store", "s", "--truth", "random", "--truth-seed", "4", "--seed", "2"]


def cell_options(namespace) -> dict:
    return {k: getattr(namespace, k) for k in ("store", "truth", "truth_seed", "seed")}


def test_run_and_repl_take_the_same_cell_options_with_the_same_defaults():
    parser = build_parser()
    run, repl = parser.parse_args(["run", "p.rcl"]), parser.parse_args(["repl"])
    assert cell_options(run) == cell_options(repl)
    assert cell_options(run) == {
        "store": None,
        "truth": "hayati1988",
        "truth_seed": None,
        "seed": 0,
    }
    given = [cell_options(parser.parse_args(argv + CELL)) for argv in (["run", "p.rcl"], ["repl"])]
    assert given[0] == given[1] == {"store": "s", "truth": "random", "truth_seed": 4, "seed": 2}


def test_commands_that_name_a_robot_leave_truth_and_seed_unset_when_not_given():
    parser = build_parser()
    calibrate = parser.parse_args(["calibrate"])
    check = parser.parse_args(["check", "p.rcl"])
    assert calibrate.robot is calibrate.truth is calibrate.seed is None
    assert check.robot is check.truth is check.seed is None


def test_check_takes_run_s_cell_options_and_its_seed_changes_nothing(tmp_path, capsys):
    program = tmp_path / "p.rcl"
    program.write_text("pmove PLATE * mark(4, 2) * trsl(0, 0, -30 mm)\n")
    options = ["--store", str(tmp_path / "s"), "--truth", "random", "--truth-seed", "4"]
    assert cell_options(build_parser().parse_args(["check", "p.rcl", *CELL])) == cell_options(
        build_parser().parse_args(["run", "p.rcl", *CELL])
    )
    seen = []
    for seed in ([], ["--seed", "2"], ["--seed", "9"]):
        code = main(["check", str(program), *options, *seed])
        seen.append((code, *capsys.readouterr()))
    assert seen[0][0] == 2 and "sim-random-4" in seen[0][2]  # pmove without its calibration
    assert seen[1] == seen[0] and seen[2] == seen[0]
    assert main(["check", str(program), *options, "--seed", "-1"]) == 2
    assert "--seed must be" in capsys.readouterr().err


@pytest.mark.parametrize("truth", TRUTHS)
def test_a_simulated_robot_s_identity_is_its_truth_s(truth):
    seed = 7 if truth == "random" else None
    assert simulated_identity(truth, seed) == resolve_truth(truth, seed).identity


@pytest.mark.parametrize(
    "truth, seed, words",
    [
        ("bogus", None, "choose one of hayati1988, random, nominal"),
        ("random", -1, "non-negative"),
        ("nominal", 3, "only applies to truth 'random'"),
        (None, 3, "only applies to truth 'random'"),
    ],
)
def test_truths_the_simulator_refuses_are_usage_errors(truth, seed, words):
    with pytest.raises(UsageError, match=words):
        simulated_identity(truth, seed)


@pytest.mark.parametrize("command", [["run", "p.rcl"], ["repl"], ["calibrate"], ["demo"]])
def test_every_command_refuses_an_unknown_truth_before_doing_anything(command, capsys):
    assert main([*command, "--truth", "bogus"]) == 2
    err = capsys.readouterr().err
    assert "unknown truth 'bogus'" in err and "Traceback" not in err


def test_building_the_parser_imports_nothing_heavy():
    code = (
        "import sys; from rclang.cli.main import build_parser; build_parser(); "
        "print(sorted(m for m in ('numpy', 'rclang.sim') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.stdout.strip() == "[]", out.stderr


def test_check_with_a_robot_identity_that_names_no_file_is_a_usage_error(tmp_path, capsys):
    program = tmp_path / "p.rcl"
    program.write_text("pmove PLATE * mark(3, 3) * trsl(0, 0, -50 mm)\n")
    code = main(["check", str(program), "--robot", "bad/id", "--store", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert code == 2 and "rclang check: error: robot identity 'bad/id' cannot name" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "p.rcl"],
        ["check", "p.rcl"],
        ["calibrate"],
        ["repl"],
        ["params", "show"],
        ["params", "history"],
        ["params", "use", "1"],
    ],
)
def test_an_empty_store_directory_is_a_usage_error_never_the_default_store(argv, capsys):
    with pytest.raises(SystemExit) as stopped:
        main([*argv, "--store", ""])
    _, err = capsys.readouterr()
    assert stopped.value.code == 2
    assert err.splitlines()[-1].endswith(": error: argument --store: the name is empty")


#: Every option or argument that names a file or directory (but --store, above): its command, the
#: rest of a command line giving it an empty name, and its name in argparse's message.
NAMED_PATHS = [
    ("run", [""], "FILE"),
    ("run", ["p.rcl", "--trace", ""], "--trace"),
    ("run", ["p.rcl", "--plot", ""], "--plot"),
    ("check", [""], "FILE"),
    ("calibrate", ["--measurements", ""], "--measurements"),
    ("calibrate", ["--measurements", "m.csv", "--model", ""], "--model"),
    ("calibrate", ["--save-measurements", ""], "--save-measurements"),
    ("calibrate", ["--plot", ""], "--plot"),
    ("examples", ["--copy", ""], "--copy"),
    ("repl", ["--history-file", ""], "--history-file"),
    ("params export", ["--output", ""], "--output/-o"),
]


def _named_paths(parser, command=()):
    """(command, name) of each option or argument whose metavar names a file or directory: FILE,
    DIR, PATH or a name with an extension (MODEL.json)."""
    for action in parser._actions:
        if isinstance(action.choices, dict):  # the subcommands
            for name, child in action.choices.items():
                yield from _named_paths(child, (*command, name))
        elif action.dest != "store" and re.search(r"FILE|DIR|PATH|\.\w+$", str(action.metavar)):
            yield " ".join(command), "/".join(action.option_strings) or action.metavar


def test_every_option_naming_a_file_or_directory_is_in_the_empty_name_table():
    assert set(_named_paths(build_parser())) == {(c, shown) for c, _, shown in NAMED_PATHS}


@pytest.mark.parametrize(("command", "rest", "shown"), NAMED_PATHS)
def test_an_empty_file_or_directory_name_is_a_usage_error_never_a_default(
    command, rest, shown, capsys
):
    with pytest.raises(SystemExit) as stopped:
        main([*command.split(), *rest])
    out, err = capsys.readouterr()
    assert stopped.value.code == 2 and out == ""
    assert err.splitlines()[-1] == f"rclang {command}: error: argument {shown}: the name is empty"
