"""Golden tests: `rclang run` and `rclang check` on the example programs and on programs with
mistakes, pinning the exit codes, the printed output and every diagnostic's wording.

Regenerate after a deliberate change with `RCLANG_UPDATE_GOLDEN=1 pytest tests/test_golden.py`
(the cases it rewrites fail that run: read the diff, then run again).
"""

import os
from pathlib import Path

import pytest

from rclang.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "golden"

CASES = {
    "run_tour": ["run", "programs/tour.rcl"],
    "run_pick_place": ["run", "programs/pick_place.rcl"],
    "run_probing": ["run", "programs/probing.rcl"],
    "run_conveyor": ["run", "programs/conveyor.rcl"],
    "run_palletize": ["run", "programs/palletize.rcl"],
    "run_fallback": ["run", "programs/fallback.rcl"],
    "run_via_points": ["run", "programs/via_points.rcl"],
    "run_teach": ["run", "programs/teach.rcl"],
    "run_toolchange": ["run", "programs/toolchange.rcl"],
    "run_probing_random_truth": [
        "run", "programs/probing.rcl", "--truth", "random", "--truth-seed", "3", "--seed", "1",
    ],
    "run_runtime_error": ["run", "tests/golden/cases/runtime_error.rcl"],
    "run_syntax_error": ["run", "tests/golden/cases/syntax_error.rcl"],
    "run_check_errors": ["run", "tests/golden/cases/check_errors.rcl"],
    "run_warnings": ["run", "tests/golden/cases/warnings_run.rcl"],
    "run_usage_truth_seed": ["run", "programs/tour.rcl", "--truth-seed", "2"],
    "run_missing_file": ["run", "programs/no_such_program.rcl"],
    "check_programs_clean": ["check", "programs/tour.rcl"],
    "check_errors": ["check", "tests/golden/cases/check_errors.rcl"],
    "check_warnings": ["check", "tests/golden/cases/check_warnings.rcl"],
    "check_syntax_error": ["check", "tests/golden/cases/syntax_error.rcl"],
    "check_movej_joints": ["check", "tests/golden/cases/movej_joints.rcl"],
    "run_movej_joints": ["run", "tests/golden/cases/movej_joints.rcl"],
    "check_motion_values": ["check", "tests/golden/cases/motion_values.rcl"],
    "check_usage_robot_and_truth": [
        "check", "tests/golden/cases/check_warnings.rcl", "--robot", "x", "--truth", "nominal",
    ],
}  # fmt: skip


def _transcript(argv, code, out, err) -> str:
    return f"$ rclang {' '.join(argv)}\n--- exit {code}\n--- stdout\n{out}--- stderr\n{err}"


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_command_exits_and_prints_as_its_golden_transcript(name, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("RCLANG_STORE", str(tmp_path / "store"))
    argv = CASES[name]
    code = main(argv)
    out, err = capsys.readouterr()
    got = _transcript(argv, code, out, err)
    path = GOLDEN / f"{name}.txt"
    want = path.read_text(encoding="utf-8") if path.exists() else None
    if os.environ.get("RCLANG_UPDATE_GOLDEN") and got != want:
        # A rewritten transcript still fails this run: the change is there to be read.
        path.write_text(got, encoding="utf-8")
        pytest.fail(f"{path.name} rewritten: read its diff")
    assert got == want
    assert "Traceback" not in err


def test_every_example_program_is_run_by_a_test():
    """Programs without a golden transcript here (the calibration demos) are run elsewhere."""
    programs = {p.name for p in (ROOT / "programs").glob("*.rcl")}
    covered = {Path(a[1]).name for a in CASES.values() if a[0] == "run" and "programs/" in a[1]}
    others = "".join(
        p.read_text(encoding="utf-8")
        for p in Path(__file__).parent.glob("test_*.py")
        if p.name != Path(__file__).name
    )
    assert {name for name in programs - covered if f'"{name}"' not in others} == set()
