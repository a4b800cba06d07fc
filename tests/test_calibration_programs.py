"""The calibration example programs: the paper's experiment and move against pmove parse, and
visit only held-out marks."""

import ast as pyast
import re
from pathlib import Path

import pytest

from rclang.lang.parser import parse

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"


@pytest.mark.parametrize("name", ["hayati1988.rcl", "precision.rcl"])
def test_the_calibration_programs_parse(name):
    parse((PROGRAMS / name).read_text(), name)


def test_the_paper_s_experiment_validates_on_marks_the_fit_never_touches():
    text = (PROGRAMS / "hayati1988.rcl").read_text()
    line = next(x for x in text.splitlines() if x.startswith("const MARKS"))
    marks = pyast.literal_eval(line.split("=", 1)[1].strip())
    assert len(marks) >= 16 and len(set(marks)) == len(marks)
    # the design holds out the marks with i + j odd (rclang.calibration.design)
    assert all((i + j) % 2 == 1 for i, j in marks)


def test_the_paper_s_experiment_runs_end_to_end_and_beats_the_paper():
    from rclang.api import run
    from rclang.params import InMemoryStore

    store = InMemoryStore()
    result = run((PROGRAMS / "hayati1988.rcl").read_text(), filename="hayati1988.rcl", store=store)
    assert result.ok
    rows = [
        re.split(r"\s{2,}", line.strip())
        for line in result.output
        if line.startswith(("   nominal model", "   calibrated model"))
    ]
    table = {row[0]: float(row[1]) for row in rows}
    assert table["nominal model, max"] > 1.0  # millimetres before
    assert table["calibrated model (pmove), max"] <= 0.30  # hundredths after (paper: < 2 mm)
    assert table["calibrated model (pmove), RMS"] <= 0.10
    cal = store.current("sim-hayati1988")
    assert cal is not None and cal.version == 1


def test_move_against_pmove_prints_a_table_whose_columns_line_up_with_its_header():
    from rclang.api import run
    from rclang.params import InMemoryStore

    result = run((PROGRAMS / "precision.rcl").read_text(), filename="precision.rcl",
                 store=InMemoryStore())  # fmt: skip
    assert result.ok
    header = next(line for line in result.output if line.startswith("goal"))
    rows = [line for line in result.output if re.match(r"\s+\d+\s", line)]
    assert len(rows) == 5
    for row in rows:
        assert len(row) == len(header), row
        residual = row[-len("pmove IK residual") :]
        assert re.fullmatch(r" *\d+\.\d{6} mm", residual), row
