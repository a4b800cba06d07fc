"""Measurement CSV and MODEL.json: round trips, unit variants, and errors that name file and line."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rclang.calibration.measurements import (
    MeasurementFileError,
    load_model_json,
    read_measurements_csv,
    write_measurements_csv,
)
from rclang.calibration.synthetic import random_joints, synthetic_measurements
from rclang.kinematics import Measurements, fk, puma560
from rclang.kinematics.puma import PUMA560_BASE, PUMA560_PEG, PUMA560_ROWS

NOMINAL = puma560()


def _meas(n=12, with_marks=True):
    rng = np.random.default_rng(0)
    marks = np.column_stack([np.arange(n) % 7, np.arange(n) // 7]) if with_marks else None
    if with_marks:
        marks[3] = (-1, -1)
    return synthetic_measurements(NOMINAL, random_joints(NOMINAL, n, rng), rng, marks=marks)


@pytest.mark.parametrize("with_marks", [True, False])
def test_written_measurements_read_back_the_same(tmp_path, with_marks):
    meas = _meas(with_marks=with_marks)
    path = tmp_path / "m.csv"
    write_measurements_csv(path, meas, robot="sim-hayati1988")
    back = read_measurements_csv(path)
    assert back.robot == "sim-hayati1988"
    np.testing.assert_allclose(back.measurements.q, meas.q, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(back.measurements.tip_mm, meas.tip_mm)
    np.testing.assert_array_equal(back.measurements.marks, meas.marks)
    write_measurements_csv(tmp_path / "again.csv", back.measurements, robot=back.robot)
    again = read_measurements_csv(tmp_path / "again.csv").measurements
    np.testing.assert_allclose(again.q, meas.q, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(again.marks, meas.marks)


def test_radian_and_metre_columns_and_comments_are_accepted(tmp_path):
    q = np.array([[0.1, -0.5, 1.2, 0.3, 0.4, 0.5]])
    tip = fk(NOMINAL, q)[:, :3, 3]
    path = tmp_path / "r.csv"
    cells = ",".join(repr(float(v)) for v in (*q[0], *(tip[0] / 1000)))
    path.write_text(
        "# from the lab\n\n"
        "q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,x_m,y_m,z_m\n"
        f"# first touch\n{cells}\n"
    )
    back = read_measurements_csv(path)
    assert back.robot == ""
    np.testing.assert_allclose(back.measurements.q, q)
    np.testing.assert_allclose(back.measurements.tip_mm, tip, atol=1e-9)
    assert np.all(back.measurements.marks == -1)


HEADER = "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm,mark\n"


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (
            HEADER + "1,2,3,4,5,6,7,8,9,0:1\n1,2,3,4,5,six,7,8,9,\n",
            r"b\.csv:3: column 6 'q6_deg': 'six' is not a number",
        ),
        (HEADER + "1,2,3,4,5,6,7,8\n", r"b\.csv:2: 8 values where the header has 10"),
        (HEADER + "1,2,3,4,5,6,7,8,9,a1\n", r"b\.csv:2: mark 'a1'"),
        (HEADER + "1,2,3,4,5,6,7,8,9,-1:0\n", r"b\.csv:2: mark '-1:0' is not of the form i:j"),
        (HEADER + "1,2,3,4,5,6,7,8,9," + "9" * 30 + ":1\n", r"b\.csv:2: mark '9{30}:1'"),
        (HEADER + "1,2,3,4,5,6,7,8,nan,\n", r"b\.csv:2: NaN"),
        ("q1_deg,x_mm,y_mm,w_mm\n", r"b\.csv:1: the header has no column z"),
        ("q1_deg,q2_deg,q4_deg,x_mm,y_mm,z_mm\n", r"b\.csv:1: the header has no column q3"),
        ("x_mm,y_mm,z_mm,id\n", r"b\.csv:1: the header has no column q1"),
        ("q1_deg,q2_deg,q3_deg\n", r"b\.csv:1: the header has no columns x, y and z"),
        ("1,2,3,4,5,6,7,8,9,0:1\n", r"b\.csv:1: this line is numbers where the header should"),
        ("1;2;3;4;5;6;7;8;9\n", r"b\.csv:1: this line is numbers .*: add a header line"),
        (HEADER + "1,2,3,4,5,6,7,8,9,0:1 # a\n", r"b\.csv:2: a comment after the values: a"),
        (HEADER + "1,2,3,4,5,6,7,8,9 # a, b\n", r"b\.csv:2: a comment after the values"),
        ("q1_deg,x_mm,y_mm,z_mm  # mm\n", r"b\.csv:1: a comment after the values"),
        ("q1_deg,x_mm,y_mm,z_mm\n1,2,3,4 # a,b\n", r"b\.csv:2: a comment after the values"),
        ("q0_deg,q1_deg,x_mm,y_mm,z_mm\n", r"b\.csv:1: column 1 'q0_deg': joints are numbered"),
        ("q1_deg,x_mm,y_mm,z_mm,y_m\n", r"b\.csv:1: column 5 'y_m' repeats column 3 'y_mm'"),
        ("q1_deg,q1_rad,x_mm,y_mm,z_mm\n", r"b\.csv:1: column 2 'q1_rad' repeats column 1"),
        ("q1_deg,x_mm,y_mm,z_mm,mark,mark\n", r"b\.csv:1: column 6 'mark' repeats column 5"),
        ("q1_deg,x_in,y_mm,z_mm\n", r"b\.csv:1: column 2 'x_in': give joints as qN_deg"),
        ("q1,x_mm,y_mm,z_mm\n", r"b\.csv:1: column 1 'q1': give joints as qN_deg"),
        ("q1_deg,x [mm],y_mm,z_mm\n", r"b\.csv:1: column 2 'x \[mm\]': give joints as qN_deg"),
        ("q1 (deg),x_mm,y_mm,z_mm\n", r"b\.csv:1: column 1 'q1 \(deg\)': give joints as"),
        (
            "q1_deg x_mm y_mm z_mm\n",
            r"b\.csv:1: the header's names are separated by spaces: separate the columns with",
        ),
        (
            HEADER + ",2,3,4,5,6,7,8,9,\n",
            r"b\.csv:2: column 1 'q1_deg' is empty: every row needs each joint and the tip",
        ),
        (
            HEADER + "1,2,3,4,5,6,7,8,9,\n" + HEADER.upper(),
            r"b\.csv:3: the header again \(two files joined\?\): remove this line",
        ),
        (HEADER, r"b\.csv: no measurements"),
        ("# robot:\n" + HEADER, r"b\.csv:1: '# robot: ' does not name a robot"),
        ("# robot: arm 2\n" + HEADER, r"b\.csv:1: '# robot: arm 2' does not name a robot"),
        (
            "# robot: arm-1\n# robot: arm-1\n# Robot: arm-2\n" + HEADER,
            r"b\.csv:3: a second robot line names arm-2, line 1 named arm-1",
        ),
        ("# only a comment\n", r"b\.csv: no header"),
    ],
)
def test_a_bad_file_is_refused_naming_file_and_line(tmp_path, body, message):
    path = tmp_path / "b.csv"
    path.write_text(body)
    with pytest.raises(MeasurementFileError, match=message):
        read_measurements_csv(path)


def test_columns_in_any_order_and_columns_not_read_give_the_same_measurements(tmp_path):
    meas = _meas()
    plain, other = tmp_path / "m.csv", tmp_path / "other.csv"
    write_measurements_csv(plain, meas, robot="sim-hayati1988")
    robot, header, *rows = plain.read_text().splitlines()
    order = [9, 6, 7, 8, 5, 4, 3, 2, 1, 0]  # mark first, the tip, then the joints backwards
    lines = [robot, "point_id,Note," + ",".join(header.upper().split(",")[k] for k in order)]
    for n, row in enumerate(rows):
        cells = row.split(",")
        # a `#` in a column not read is its text, not a comment
        lines.append(f"P{n},touch #{n}," + ",".join(cells[k] for k in order))
    other.write_text("\n".join(lines) + "\n")
    back = read_measurements_csv(other)
    assert back.ignored == ("point_id", "note")
    np.testing.assert_array_equal(back.measurements.q, read_measurements_csv(plain).measurements.q)
    np.testing.assert_array_equal(back.measurements.tip_mm, meas.tip_mm)
    np.testing.assert_array_equal(back.measurements.marks, meas.marks)


def _rewritten(tmp_path, cell):
    """The good file and its rows rewritten cell by cell, `cell(text, is_mark) -> text`, joined
    by what `cell` returns for the separator (`cell(",", None)`)."""
    meas = _meas()
    plain, other = tmp_path / "m.csv", tmp_path / "other.csv"
    write_measurements_csv(plain, meas, robot="sim-hayati1988")
    robot, *lines = plain.read_text().splitlines()
    sep = cell(",", None)
    out = [sep.join(cell(c, k == 9) for k, c in enumerate(line.split(","))) for line in lines]
    other.write_text("\r\n".join([robot, *out]) + "\r\n")
    return meas, other


@pytest.mark.parametrize(
    "cell",
    [
        lambda c, mark: "\t" if mark is None else c,
        lambda c, mark: ";" if mark is None else c,
        lambda c, mark: ";" if mark is None else c if mark else c.replace(".", ","),
        lambda c, mark: "\t" if mark is None else c if mark else c.replace(".", ","),
        lambda c, mark: "," if mark is None else f'"{c}"',
        lambda c, mark: ";" if mark is None else f'"{c.replace(".", ",")}"',
    ],
    ids=["tabs", "semicolons", "semicolons-decimal-commas", "tabs-decimal-commas", "quoted",
         "quoted-semicolons-decimal-commas"],
)  # fmt: skip
def test_a_spreadsheet_s_separators_decimal_commas_and_quotes_read_the_same(tmp_path, cell):
    meas, other = _rewritten(tmp_path, cell)
    back = read_measurements_csv(other)
    assert back.robot == "sim-hayati1988"
    np.testing.assert_allclose(back.measurements.q, meas.q, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(back.measurements.tip_mm, meas.tip_mm)
    np.testing.assert_array_equal(back.measurements.marks, meas.marks)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (
            HEADER + "1.5,2,3,4,5,6,7,8,9,\n1,5,2,3,4,5,6,7,8,9,\n",
            r"b\.csv:3: 11 values where the header has 10 columns: numbers with decimal commas",
        ),
        (
            HEADER + '"1,5",2,3,4,5,6,7,8,9,\n',
            r"b\.csv:2: column 1 'q1_deg': '1,5' is not a number: numbers with",
        ),
        (
            HEADER.replace(",", ";") + "1,5;2;3;4;5;6;7;8;9;\n1;2;3;4;5;6;7.5;8;9;\n",
            r"b\.csv:3: decimal commas \(from line 2\) and decimal points \(from line 3\)",
        ),
        (
            HEADER.replace(",", "\t") + "1.234,5\t2\t3\t4\t5\t6\t7\t8\t9\t\n",
            r"b\.csv:2: decimal commas \(from line 2\) and decimal points \(from line 2\)",
        ),
        (HEADER + '"1,2,3,4,5,6,7,8,9,\n', r"b\.csv:2: bad quoting"),
    ],
)
def test_decimal_commas_that_could_be_misread_are_refused_saying_what_to_do(
    tmp_path, body, message
):
    path = tmp_path / "b.csv"
    path.write_text(body)
    with pytest.raises(MeasurementFileError, match=message):
        read_measurements_csv(path)


def test_a_mark_may_have_spaces_around_its_colon(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text(HEADER + "1,2,3,4,5,6,7,8,9, 2 : 3 \n")
    assert read_measurements_csv(path).measurements.marks.tolist() == [[2, 3]]


def test_a_spreadsheet_s_utf8_csv_with_a_byte_order_mark_reads_the_same(tmp_path):
    meas = _meas()
    plain, bom = tmp_path / "m.csv", tmp_path / "excel.csv"
    write_measurements_csv(plain, meas, robot="sim-hayati1988")
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    back = read_measurements_csv(bom)
    assert back.robot == "sim-hayati1988"
    np.testing.assert_array_equal(back.measurements.q, read_measurements_csv(plain).measurements.q)
    np.testing.assert_array_equal(back.measurements.tip_mm, meas.tip_mm)


def test_a_line_that_is_not_utf8_is_refused_naming_it_and_what_to_do(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes(b"# robot: caf\xe9\nq1_deg,x_mm,y_mm,z_mm\n1,2,3,4\n")
    with pytest.raises(
        MeasurementFileError, match=r"latin\.csv:1: not UTF-8 text \(byte 0xE9.*UTF-8"
    ):
        read_measurements_csv(path)
    path.write_bytes(b"q1_deg,x_mm,y_mm,z_mm\n1,2,3\xb04\n")
    with pytest.raises(MeasurementFileError, match=r"latin\.csv:2: not UTF-8 text \(byte 0xB0"):
        read_measurements_csv(path)


def test_latin1_bytes_in_a_comment_are_let_be(tmp_path):
    meas = _meas()
    plain, latin = tmp_path / "m.csv", tmp_path / "latin.csv"
    write_measurements_csv(plain, meas, robot="sim-hayati1988")
    latin.write_bytes("# opérateur: José, 23 °C\n".encode("latin-1") + plain.read_bytes())
    back = read_measurements_csv(latin)
    assert back.robot == "sim-hayati1988"
    np.testing.assert_array_equal(back.measurements.tip_mm, meas.tip_mm)


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-be"])
def test_a_utf16_file_with_its_byte_order_mark_reads_the_same(tmp_path, encoding):
    meas = _meas()
    plain, wide = tmp_path / "m.csv", tmp_path / "unicode.csv"
    write_measurements_csv(plain, meas, robot="sim-hayati1988")
    bom = b"\xfe\xff" if encoding == "utf-16-be" else b""
    wide.write_bytes(bom + plain.read_text().encode(encoding))
    back = read_measurements_csv(wide)
    assert back.robot == "sim-hayati1988"
    np.testing.assert_array_equal(back.measurements.tip_mm, meas.tip_mm)


def test_utf16_without_a_byte_order_mark_is_refused_saying_what_to_do(tmp_path):
    path = tmp_path / "wide.csv"
    path.write_bytes("q1_deg,x_mm,y_mm,z_mm\n1,2,3,4\n".encode("utf-16-le"))
    with pytest.raises(MeasurementFileError, match=r"wide\.csv:1: NUL bytes.*save it as CSV UTF-8"):
        read_measurements_csv(path)


def test_a_model_json_with_a_byte_order_mark_reads_and_one_not_utf8_is_refused(tmp_path):
    path = tmp_path / "MODEL.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps({"rows": PUMA560_ROWS}).encode())
    assert load_model_json(path).n_joints == 6
    path.write_bytes(b'{"name": "caf\xe9", "rows": []}')
    with pytest.raises(MeasurementFileError, match=r"MODEL\.json: not UTF-8"):
        load_model_json(path)


def test_a_missing_file_is_refused_by_name(tmp_path):
    with pytest.raises(MeasurementFileError, match=r"nope\.csv: cannot read"):
        read_measurements_csv(tmp_path / "nope.csv")


def test_model_json_gives_the_same_kinematics_as_the_builtin_model(tmp_path):
    doc = {"rows": list(PUMA560_ROWS), "base": PUMA560_BASE.tolist(), "tool": PUMA560_PEG.tolist()}
    path = tmp_path / "arm.json"
    path.write_text(json.dumps(doc))
    model = load_model_json(path)
    assert model.name == "arm"
    q = random_joints(NOMINAL, 5, np.random.default_rng(1))
    np.testing.assert_allclose(fk(model, q), fk(NOMINAL, q), atol=1e-9)
    assert model.parameter_names() == NOMINAL.parameter_names()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", r"arm\.json:1: not valid JSON"),
        ('{"links": []}', "expected an object with a list of 'rows'"),
        ('{"rows": [], "extra": 1}', "unknown keys"),
        ('{"rows": [{"alpha": 0, "a": 0, "theta": 0}]}', "missing keys"),
        ('{"rows": [{"alpha": 0, "a": 0, "theta": 0, "d": 0}], "tool": [[1, 2]]}', "tool"),
    ],
)
def test_a_bad_model_file_is_refused_naming_the_problem(tmp_path, text, message):
    path = tmp_path / "arm.json"
    path.write_text(text)
    with pytest.raises(MeasurementFileError, match=message):
        load_model_json(path)


def test_measurements_keep_marks_as_integers():
    m = Measurements(np.zeros((2, 6)), np.zeros((2, 3)))
    assert m.marks.dtype.kind == "i"


@pytest.mark.parametrize(
    "row",
    ["1.5,2,3,4,5,6,7,8,9,0:1,17.25", "1.5,2,3,4,5,6,7,8,9,,0:1", "1.5,2,3,4,5,6,7,8,9,0:1,p7"],
    ids=["a-number-too-many", "an-empty-cell-too-many", "an-id-too-many"],
)
def test_a_row_with_an_ordinary_extra_value_is_refused_without_the_decimal_comma_hint(
    tmp_path, row
):
    path = tmp_path / "b.csv"
    path.write_text(HEADER + row + "\n")
    with pytest.raises(MeasurementFileError) as refused:
        read_measurements_csv(path)
    assert str(refused.value).endswith("b.csv:2: 11 values where the header has 10 columns")


def test_each_measurement_keeps_the_line_it_was_read_from(tmp_path):
    path = tmp_path / "m.csv"
    row = "1,2,3,4,5,6,7,8,9,"
    path.write_text(f"# robot: arm-1\n\n{HEADER}{row}\n# a comment\n\n{row}\r\n{row}\n")
    found = read_measurements_csv(path)
    assert found.lines == (4, 7, 8)
    assert found.where(1) == f"{path}:7"


def test_measurements_that_cannot_be_written_whole_leave_the_earlier_file_and_no_part(tmp_path):
    """A disk that fills midway (a file size limit in a child process) must not leave a truncated
    CSV, which would read back as fewer measurements than were taken."""
    import subprocess
    import sys
    from pathlib import Path

    path = tmp_path / "kept.csv"
    path.write_text("the earlier file\n")
    child = (
        "import resource, signal, sys\n"
        "import numpy as np\n"
        "from rclang.calibration.measurements import write_measurements_csv\n"
        "from rclang.kinematics import Measurements\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (2000, resource.RLIM_INFINITY))\n"
        "meas = Measurements(np.full((200, 6), 0.1), np.full((200, 3), 500.0))\n"
        "try:\n"
        "    write_measurements_csv(sys.argv[1], meas, robot='arm-1')\n"
        "except OSError as e:\n"
        "    print('refused', e.strerror)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", child, str(path)],
        cwd=Path(__file__).resolve().parent.parent,
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.startswith("refused"), out.stdout + out.stderr
    assert path.read_text() == "the earlier file\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.csv"]


@pytest.mark.parametrize("sep", [",", ";", "\t"])
def test_a_spreadsheet_s_sep_line_and_empty_rows_read_as_the_plain_file(tmp_path, sep):
    meas = synthetic_measurements(
        puma560(), random_joints(puma560(), 5, np.random.default_rng(3)), np.random.default_rng(4)
    )
    plain = tmp_path / "plain.csv"
    write_measurements_csv(plain, meas, robot="arm-1")
    robot, header, *rows = plain.read_text().splitlines()
    empty = sep * header.count(",")
    cells = [line.replace(",", sep) for line in (header, *rows)]
    lines = [robot, f"sep={sep}", cells[0], *cells[1:3], empty, *cells[3:], empty, empty]
    other = tmp_path / "sheet.csv"
    other.write_text("\n".join(lines) + "\n")
    back = read_measurements_csv(other)
    np.testing.assert_array_equal(back.measurements.q, read_measurements_csv(plain).measurements.q)
    np.testing.assert_array_equal(back.measurements.tip_mm, meas.tip_mm)
    assert back.lines == (4, 5, 7, 8, 9)


_ROW = {"alpha": 0, "a": 0, "theta": 0, "d": 0}
_SHIFT = [[1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"name": 5, "rows": [_ROW]}, 'name must be a non-empty string, as "name": "puma560", got 5'),
        ({"name": " ", "rows": [_ROW]}, "name must be a non-empty string"),
        ({"rows": []}, "rows is empty: give one object per link"),
        (
            {"rows": [_ROW, dict(_ROW, limits=[10, -10])]},
            "row 2: limits [10, -10] (degrees) have the lower above the upper; write them as "
            "[lower, upper]: [-10, 10]",
        ),
        (
            {"rows": [dict(_ROW, type="P", limits=[400, 0])]},
            "row 1: limits [400, 0] (mm) have the lower above the upper",
        ),
        ({"rows": [dict(_ROW, limits=[0])]}, "row 1: limits must be [lower, upper], two numbers in degrees, got [0]"),
        ({"rows": [dict(_ROW, limits="-90,90")]}, "row 1: limits must be [lower, upper]"),
        ({"rows": [dict(_ROW, limits=[0, "90"])]}, "row 1: limits must be [lower, upper]"),
        ({"rows": [dict(_ROW, type=1)]}, 'row 1: type must be "R" (revolute) or "P" (prismatic), got 1'),
        ({"rows": [dict(_ROW, type="revolute")]}, "row 1: type must be \"R\""),
        ({"rows": [dict(_ROW, a="12")]}, "row 1: a must be a number, got '12' (the link length in mm)"),
        ({"rows": [_ROW, dict(_ROW, beta=1.5, parallel=False)]}, "row 2: beta is defined only on a parallel (Hayati) link"),
        ({"rows": [dict(_ROW, parallel="no")]}, "row 1: parallel must be true or false, got 'no'"),
        ({"rows": [_ROW], "base": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "base (the world to the arm's frame 0, mm) must be 4 rows of 4 numbers, as [[1, 0, 0, x],"),
        ({"rows": [_ROW], "tool": [_SHIFT]}, "tool (the last link's frame to the tip, mm) must be 4 rows of 4 numbers"),
        ({"rows": [_ROW], "tool": [[1, 0, 0, "5"], *_SHIFT[1:]]}, "tool (the last link's frame to the tip, mm) must be 4 rows of 4 numbers"),
        ({"rows": [_ROW], "tool": [*_SHIFT[:3], [0, 0, 175, 1]]}, "tool (the last link's frame to the tip, mm): its last row must be [0, 0, 0, 1], got [0, 0, 175, 1]"),
        (
            {"rows": [_ROW], "base": [[0.866, -0.5, 0, 0], [0.5, 0.866, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
            "base (the world to the arm's frame 0, mm) is not a rigid transform: the columns of its rotation (the first three rows and columns) must be unit vectors at right angles, to 1e-6 (they are off by 4.4e-05)",
        ),
        ({"rows": [_ROW], "tool": [[1, 0, 0, float("nan")], *_SHIFT[1:]]}, "tool (the last link's frame to the tip, mm) must hold finite numbers, not NaN or Infinity"),
        (
            {"rows": [_ROW], "base": [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
            "base (the world to the arm's frame 0, mm) is not a rigid transform: its rotation is a reflection",
        ),
    ],
)  # fmt: skip
def test_a_model_file_field_that_cannot_be_meant_is_refused_naming_it_and_what_to_write(
    tmp_path, doc, message
):
    path = tmp_path / "arm.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(MeasurementFileError) as e:
        load_model_json(path)
    # the document is written on one line: a field's mistake is on it; no links is the model's
    where = f"{path}: " if message.startswith("rows is empty") else f"{path}:1: "
    assert str(e.value).startswith(where)
    assert message in str(e.value)


def test_a_model_file_with_a_rigid_base_written_to_seven_digits_and_a_parallel_row_is_read(
    tmp_path,
):
    c, s = 0.8660254, 0.5
    base = [[c, -s, 0, 10], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    rows = [_ROW, dict(_ROW, beta=1.5), dict(_ROW, parallel=True, type="p", limits=[0, 5])]
    path = tmp_path / "arm.json"
    path.write_text(json.dumps({"name": "arm", "rows": rows, "base": base, "tool": _SHIFT}))
    model = load_model_json(path)
    assert [link.parallel for link in model.links] == [False, True, True]
    assert model.joint_types == ("R", "R", "P")
    np.testing.assert_array_equal(model.joint_limits[2], [0.0, 5.0])


def test_a_refusal_carries_its_line_the_cell_at_fault_the_message_and_the_hint(tmp_path):
    path = tmp_path / "b.csv"
    path.write_text(HEADER + "1,2,3,4,5,6,7,8,9,\n 1,2,3, ,5,6,7,8,9,\n")
    with pytest.raises(MeasurementFileError) as refused:
        read_measurements_csv(path)
    e = refused.value
    assert (e.path, e.line, e.text, e.col, e.end_col) == (str(path), 3, " 1,2,3, ,5,6,7,8,9,", 9, 9)
    assert e.message == "column 4 'q4_deg' is empty"
    assert e.hint == "every row needs each joint and the tip; fill it in or remove the row"
    assert str(e) == f"{path}:3: {e.message}: {e.hint}"


def test_a_refusal_of_the_file_as_a_whole_has_no_line(tmp_path):
    path = tmp_path / "b.csv"
    path.write_text(HEADER)
    with pytest.raises(MeasurementFileError) as refused:
        read_measurements_csv(path)
    e = refused.value
    assert (e.line, e.message, e.hint) == (0, "no measurements after the header", "")
    assert str(e) == f"{path}: no measurements after the header"


def _float_either_way(cell: str) -> bool:
    try:
        float(cell.replace(",", "."))
    except ValueError:
        return False
    return True


_CELL = st.text(alphabet=' ab1.,;\t"', max_size=6)


def _written(cell: str, sep: str, quote: bool, pad: str) -> str:
    """A cell as a spreadsheet writes it: quoted where it must be (or always), else as it is
    with spaces around it."""
    if quote or sep in cell or '"' in cell:
        return '"' + cell.replace('"', '""') + '"'
    return pad + cell + pad


@settings(derandomize=True, max_examples=80)
@given(
    sep=st.sampled_from([",", ";", "\t"]),
    before=st.lists(_CELL, max_size=4),
    bad=_CELL.filter(lambda c: c.strip() and not _float_either_way(c)),
    quote=st.booleans(),
    pad=st.sampled_from(["", " "]),
)
def test_the_columns_of_a_bad_cell_cover_it_however_it_is_quoted(sep, before, bad, quote, pad):
    """The refusal's columns cover the cell at fault, its quotes and all, without the spaces
    around it, whatever the cells before it hold."""
    header = sep.join([f"c{k}" for k in range(len(before))] + ["q1_deg", "x_mm", "y_mm", "z_mm"])
    cells = [_written(c, sep, quote, pad) for c in before]
    cell = _written(bad, sep, quote, pad)
    row = sep.join([*cells, cell, "1", "2", "3"])
    with pytest.raises(MeasurementFileError) as refused:
        read_measurements_csv("m.csv", f"{header}\n{row}\n".encode())
    e = refused.value
    assert e.line == 2 and e.text == row
    assert row[e.col - 1 : e.end_col - 1] == cell.strip()
    assert e.col - 1 == len(sep.join([*cells, ""])) + len(cell) - len(cell.lstrip())


@pytest.mark.parametrize("sep", [";", "\t"])
def test_a_bad_cell_of_a_file_with_decimal_commas_is_named_as_written(sep):
    header = sep.join(["q1_deg", "x_mm", "y_mm", "z_mm"])
    with pytest.raises(MeasurementFileError) as refused:
        read_measurements_csv("m.csv", f"{header}\n1,5{sep}2{sep}4,5x{sep}6\n".encode())
    e = refused.value
    assert e.message == "column 3 'y_mm': '4,5x' is not a number"
    assert e.hint == ""  # the columns are separated as decimal commas need
