"""Measurements and robot models from files: the CSV that `rclang calibrate --measurements` reads.

CSV: `#` lines are comments (a `# robot: ID` line names the robot); the first other line is the
header `q1_deg,...,qn_deg,x_mm,y_mm,z_mm[,mark]`, its columns in any order and any case, others
(a timestamp) not read. A joint column may end in `_deg` or `_rad` (`_mm` or `_m` for a prismatic
joint), a tip column in `_mm` or `_m`; tips are world coordinates. `mark` is `i:j` (the plate's
mark, 0-based) or empty. UTF-8 (a byte order mark allowed) or UTF-16 with its mark; comma,
semicolon or tab separators, quoted cells, and decimal commas where the separator is not a comma
(docs/calibration.md, "Measurement files from elsewhere"). Writing gives the plain format, so a
file round-trips.

MODEL.json: `{"rows": [...as for RobotModel.from_table...], "base": 4x4, "tool": 4x4}` in mm, with
optional `"name"` (a string); base and tool rigid transforms.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..kinematics import Measurements, RobotModel
from ..kinematics.transforms import PoseError, validate_pose
from .files import replacing

__all__ = [
    "MeasurementFile",
    "MeasurementFileError",
    "UnreadableFile",
    "load_model_json",
    "measurements_csv",
    "read_measurements_csv",
    "write_measurements_csv",
]

_FACTOR = {"deg": np.pi / 180.0, "rad": 1.0, "mm": 1.0, "m": 1000.0}
_JOINT = re.compile(r"^q(\d+)_(deg|rad|mm|m)$")
# q1, x, q1_grad, x_in, x [mm], q1 (deg): what could be meant for a joint or the tip (refused,
# not ignored)
_LIKE_OURS = re.compile(r"^(q\d+|[xyz])([_\s(\[].*)?$")
_TIP = re.compile(r"^([xyz])_(mm|m)$")
# a plate has a few marks a side: nine digits keep a mark within the integers an array holds
_MARK = re.compile(r"(\d{1,9})\s*:\s*(\d{1,9})")
_ROBOT = re.compile(r"^#\s*robot\s*:(.*)$", re.IGNORECASE)
_SEP_LINE = re.compile(r"sep=([,;\t])", re.IGNORECASE)


class MeasurementFileError(ValueError):
    """A measurement or model file that cannot be read; the message names the file and line."""


class UnreadableFile(MeasurementFileError):
    """A file that could not be opened at all (missing, a directory, no permission): `path` and
    the system's `reason`, for a command to report as the mistake in its arguments it is."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: cannot read: {reason}")
        self.path = path
        self.reason = reason


@dataclass(frozen=True, eq=False)
class MeasurementFile:
    """What a measurement CSV holds: the measurements (rad/mm, world mm) and the robot named in it.

    `robot` is "" when the file has no `# robot:` line; `ignored` names the columns not read
    (a timestamp, a point's id); `lines` holds each measurement's line in the file (1-based).
    """

    measurements: Measurements
    robot: str
    path: str
    ignored: tuple[str, ...] = ()
    lines: tuple[int, ...] = ()

    def where(self, i: int) -> str:
        """Where measurement i is, as `FILE:LINE`, the form of the reader's own refusals."""
        return f"{self.path}:{self.lines[i]}"


@dataclass(frozen=True)
class _Columns:
    """Where the header puts each quantity: `index` [q1..qn, x, y, z] (0-based columns) and the
    factors to rad/mm, the mark's column (-1: none), the width and the columns not read."""

    index: tuple[int, ...]
    factors: tuple[float, ...]
    n_joints: int
    mark: int
    width: int
    ignored: tuple[str, ...]
    names: tuple[str, ...]  # every column's name as written, stripped


def _header(path: str, lineno: int, cells: list[str]) -> _Columns:
    names = [c.strip().lower() for c in cells]
    if len(names) == 1 and len(words := names[0].split()) > 1 and _LIKE_OURS.match(words[0]):
        raise MeasurementFileError(
            f"{path}:{lineno}: the header's names are separated by spaces: separate the columns "
            "with commas, semicolons or tabs, as q1_deg,...,q6_deg,x_mm,y_mm,z_mm[,mark]"
        )
    where: dict[str, tuple[int, float]] = {}  # "q1".., "x", "y", "z", "mark" -> (column, factor)
    ignored = []
    for k, name in enumerate(names):
        if m := _JOINT.match(name) or _TIP.match(name):
            key, factor = m[1] if m[1] in "xyz" else f"q{int(m[1])}", _FACTOR[m[2]]
        elif name == "mark":
            key, factor = "mark", 1.0
        elif _LIKE_OURS.match(name):
            # a quantity we read in a unit we do not: never ignore it (it could be the only x)
            raise MeasurementFileError(
                f"{path}:{lineno}: column {k + 1} {name!r}: give joints as qN_deg or qN_rad (qN_mm "
                "or qN_m when prismatic) and the tip as x_mm, y_mm, z_mm (or _m); rename or remove "
                "the column"
            )
        else:
            ignored.append(name or f"column {k + 1}")
            continue
        if key in where:
            raise MeasurementFileError(
                f"{path}:{lineno}: column {k + 1} {name!r} repeats column {where[key][0] + 1} "
                f"{names[where[key][0]]!r}: keep one"
            )
        where[key] = (k, factor)
    if "q0" in where:
        raise MeasurementFileError(
            f"{path}:{lineno}: column {where['q0'][0] + 1} {names[where['q0'][0]]!r}: joints are "
            "numbered from q1"
        )
    n_joints = sum(key.startswith("q") for key in where)
    wanted = [f"q{j + 1}" for j in range(n_joints)] + ["x", "y", "z"]
    missing = [key for key in wanted if key not in where]
    if missing or n_joints == 0:
        raise MeasurementFileError(
            f"{path}:{lineno}: the header has no column {' '.join(missing) or 'q1'}: it needs "
            "q1.., x, y, z, each with its unit, as q1_deg,...,q6_deg,x_mm,y_mm,z_mm[,mark]"
        )
    return _Columns(
        index=tuple(where[key][0] for key in wanted),
        factors=tuple(where[key][1] for key in wanted),
        n_joints=n_joints,
        mark=where["mark"][0] if "mark" in where else -1,
        width=len(names),
        ignored=tuple(ignored),
        names=tuple(c.strip() for c in cells),
    )


def _mark(path: str, lineno: int, cell: str) -> tuple[int, int]:
    cell = cell.strip()
    if not cell:
        return (-1, -1)
    m = _MARK.fullmatch(cell)
    if not m:
        raise MeasurementFileError(
            f"{path}:{lineno}: mark {cell!r} is not of the form i:j (the plate's row and column, "
            "as 0:3) nor empty"
        )
    return (int(m[1]), int(m[2]))


def _robot(path: str, lineno: int, name: str, robot: str, robot_line: int) -> tuple[str, int]:
    """The robot a `# robot:` line names, checked against an earlier one; and its line."""
    if not name or len(name.split()) != 1:
        raise MeasurementFileError(
            f"{path}:{lineno}: '# robot: {name}' does not name a robot: write '# robot: ID' with "
            "the arm's identity (one word), or remove the line"
        )
    if robot and name != robot:
        # one file, one arm: never guess which of two named arms the rows are of
        raise MeasurementFileError(
            f"{path}:{lineno}: a second robot line names {name}, line {robot_line} named {robot}: "
            "keep the one the measurements are of"
        )
    return name, robot_line or lineno


def _read_bytes(path: str) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise UnreadableFile(path, exc.strerror) from None


def _read_text(path: str) -> str:
    """A UTF-8 text file's contents, or a `MeasurementFileError` naming the file."""
    try:
        # utf-8-sig: spreadsheets' "CSV UTF-8" starts the file with a byte order mark
        return _read_bytes(path).decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MeasurementFileError(
            f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}): save it as UTF-8"
        ) from None


def _csv_text(path: str, data: bytes | None = None) -> str:
    """A measurement file's text (`data`, else read from `path`): UTF-8 (bytes that are not stay
    escaped, for `_line` to judge), or UTF-16 with its byte order mark, as a spreadsheet's
    "Unicode text" is written."""
    if data is None:
        data = _read_bytes(path)
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            return data.decode("utf-16")
        except UnicodeDecodeError as exc:
            raise MeasurementFileError(
                f"{path}: not UTF-16 text after its byte order mark ({exc.reason} at byte "
                f"{exc.start}): save it as CSV UTF-8"
            ) from None
    return data.decode("utf-8-sig", errors="surrogateescape")


def _line(path: str, lineno: int, line: str, robot: re.Match | None) -> None:
    """Refuse a line that is not text; a comment's other bytes are let be (it is not read)."""
    if "\x00" in line:
        raise MeasurementFileError(
            f"{path}:{lineno}: NUL bytes: not a text file, or UTF-16 without a byte order mark; "
            "save it as CSV UTF-8"
        )
    if line.startswith("#") and not robot:
        return
    try:
        line.encode("utf-8")
    except UnicodeEncodeError as exc:
        byte = line[exc.start].encode("utf-8", errors="surrogateescape")
        raise MeasurementFileError(
            f"{path}:{lineno}: not UTF-8 text (byte 0x{byte.hex().upper()}, as Latin-1 or "
            "Windows-1252 write it): save the file as CSV UTF-8"
        ) from None


def read_measurements_csv(path, data: bytes | None = None) -> MeasurementFile:
    """Read a measurement CSV; raises `MeasurementFileError` naming file:line on a bad row.
    `data`: the file's bytes, already read (standard input); `path` then only names it."""
    path = str(path)
    text = _csv_text(path, data)
    robot, robot_line = "", 0
    cols: _Columns | None = None
    sep = ","
    declared_sep = ""  # from a `sep=;` line before the header
    decimal_seen: dict[str, int] = {}  # "." or "," -> the first line that used it
    rows, marks, linenos = [], [], []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        m = _ROBOT.match(line)
        if not line.isascii() or "\x00" in line:
            _line(path, lineno, line, m)
        if line.startswith("#"):
            if m:
                robot, robot_line = _robot(path, lineno, m[1].strip(), robot, robot_line)
            continue
        if cols is None:
            if declared := _SEP_LINE.fullmatch(raw.strip(" ")):
                # a spreadsheet's own line naming the separator (Excel writes and reads it)
                declared_sep = declared[1]
                continue
            sep = declared_sep or _separator(line)
            cols = _header(path, lineno, _cells(path, lineno, raw, sep))
            continue
        cells = _cells(path, lineno, raw, sep)
        if not any(c.strip() for c in cells):
            continue  # a spreadsheet's empty row, separators only: a blank line
        if len(cells) != cols.width:
            split = sep == "," and _split_decimal_commas(cells, cols.width)
            hint = _DECIMAL_COMMA_HINT if split else ""
            raise MeasurementFileError(
                f"{path}:{lineno}: {len(cells)} values where the header has {cols.width} "
                f"columns{hint}"
            )
        picked = [cells[k] for k in cols.index]
        if sep != ",":
            picked = _decimal_points(path, lineno, picked, decimal_seen)
        try:
            values = [float(c) for c in picked]
        except ValueError:
            raise _not_a_number(path, lineno, cells, picked, cols) from None
        if not np.all(np.isfinite(values)):
            raise MeasurementFileError(f"{path}:{lineno}: NaN or infinity in a measurement")
        rows.append(values)
        linenos.append(lineno)
        marks.append(_mark(path, lineno, cells[cols.mark]) if cols.mark >= 0 else (-1, -1))
    if cols is None:
        raise MeasurementFileError(f"{path}: no header line (q1_deg,...,x_mm,y_mm,z_mm)")
    if not rows:
        raise MeasurementFileError(f"{path}: no measurements after the header")
    data = np.array(rows) * np.array(cols.factors)
    n = cols.n_joints
    meas = Measurements(q=data[:, :n], tip_mm=data[:, n:], marks=np.array(marks))
    return MeasurementFile(
        measurements=meas, robot=robot, path=path, ignored=cols.ignored, lines=tuple(linenos)
    )


def _not_a_number(
    path: str, lineno: int, cells: list[str], picked: list[str], cols: _Columns
) -> MeasurementFileError:
    """Why a row's cell is not a number, naming its column: an empty cell, the header again (two
    files joined into one), or a cell that is not a number."""
    if [c.strip().lower() for c in cells] == [n.lower() for n in cols.names]:
        return MeasurementFileError(
            f"{path}:{lineno}: the header again (two files joined?): remove this line, or split "
            "the file where it starts"
        )
    k = next(k for k, c in enumerate(picked) if not _is_float(c))
    column = f"column {cols.index[k] + 1} {cols.names[cols.index[k]]!r}"
    bad = picked[k].strip()
    if not bad:
        return MeasurementFileError(
            f"{path}:{lineno}: {column} is empty: every row needs each joint and the tip; fill "
            "it in or remove the row"
        )
    hint = _DECIMAL_COMMA_HINT if "," in bad else ""
    return MeasurementFileError(f"{path}:{lineno}: {column}: {bad!r} is not a number{hint}")


_DECIMAL_COMMA_HINT = (
    " (numbers with decimal commas need the columns separated by ';' or tabs, as a spreadsheet "
    "set to such a locale writes them)"
)


_WHOLE = re.compile(r"[+-]?\d+")
_DIGITS = re.compile(r"\d+")


def _split_decimal_commas(cells: list[str], width: int) -> bool:
    """Whether a comma-separated row with more cells than the header's `width` looks like numbers
    with decimal commas split apart: no decimal point, and enough adjacent pairs of a whole
    number and a run of digits (`12`, `5` from `12,5`) to make up the extra cells."""
    cells = [c.strip() for c in cells]
    if any("." in c for c in cells):
        return False
    pairs, k = 0, 0
    while k + 1 < len(cells):
        if _WHOLE.fullmatch(cells[k]) and _DIGITS.fullmatch(cells[k + 1]):
            pairs, k = pairs + 1, k + 2
        else:
            k += 1
    return pairs >= len(cells) - width > 0


def _separator(header: str) -> str:
    """The header's separator: the commonest of comma, semicolon and tab (a comma on a tie)."""
    return max((",", ";", "\t"), key=header.count)


def _cells(path: str, lineno: int, raw: str, sep: str) -> list[str]:
    if '"' not in raw:
        return raw.split(sep)
    import csv

    try:
        return next(csv.reader([raw], delimiter=sep, strict=True))
    except csv.Error as exc:
        raise MeasurementFileError(f"{path}:{lineno}: bad quoting: {exc}") from None


def _decimal_points(path: str, lineno: int, cells: list[str], seen: dict[str, int]) -> list[str]:
    """Cells with their decimal commas made points, in a file whose columns are not separated by
    commas; one file uses one decimal mark (a mix could hide thousands separators)."""
    joined = "".join(cells)
    for mark in ",.":
        if mark in joined:
            seen.setdefault(mark, lineno)
    if len(seen) == 2:
        raise MeasurementFileError(
            f"{path}:{lineno}: decimal commas (from line {seen[',']}) and decimal points (from "
            f"line {seen['.']}) in one file: a comma could be a thousands separator; write the "
            "numbers with one decimal mark and no thousands separators"
        )
    return [c.replace(",", ".") for c in cells] if "," in seen else cells


def _is_float(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def write_measurements_csv(
    path, measurements: Measurements, *, robot: str = "", revolute=None
) -> None:
    """Write measurements in the format `read_measurements_csv` reads (`measurements_csv`), whole
    or not at all (`files.replacing`): whatever was at `path` stays if the write fails midway.
    Raises OSError when it cannot be written."""
    text = measurements_csv(measurements, robot=robot, revolute=revolute)
    with replacing(str(path)) as (f, _):
        f.write(text)


def measurements_csv(measurements: Measurements, *, robot: str = "", revolute=None) -> str:
    """Measurements as the text `read_measurements_csv` reads (degrees and mm).

    `revolute` (n,) says which joints are angles (default: all); prismatic joints are written in mm.
    """
    n = measurements.q.shape[1]
    rev = np.ones(n, dtype=bool) if revolute is None else np.asarray(revolute, dtype=bool)
    q = np.where(rev, np.degrees(measurements.q), measurements.q)
    header = [f"q{k + 1}_{'deg' if rev[k] else 'mm'}" for k in range(n)] + ["x_mm", "y_mm", "z_mm"]
    has_mark = bool(np.any(measurements.marks >= 0))
    lines = [f"# robot: {robot}"] if robot else []
    lines.append(",".join([*header, "mark"] if has_mark else header))
    for qi, tip, mark in zip(q, measurements.tip_mm, measurements.marks, strict=True):
        cells = [repr(float(v)) for v in (*qi, *tip)]
        if has_mark:
            cells.append(f"{mark[0]}:{mark[1]}" if np.all(mark >= 0) else "")
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def load_model_json(path) -> RobotModel:
    """A robot model from MODEL.json; raises `MeasurementFileError` naming the file, the field
    (and row) and what to write there."""
    path = str(path)
    try:
        doc = json.loads(_read_text(path))
    except json.JSONDecodeError as exc:
        raise MeasurementFileError(f"{path}:{exc.lineno}: not valid JSON: {exc.msg}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("rows"), list):
        raise MeasurementFileError(f"{path}: expected an object with a list of 'rows'")
    unknown = set(doc) - {"rows", "base", "tool", "name"}
    if unknown:
        raise MeasurementFileError(f"{path}: unknown keys {sorted(unknown)}")
    if not doc["rows"]:
        raise MeasurementFileError(
            f"{path}: rows is empty: give one object per link, from the base out, as "
            '{"alpha": 0, "a": 0, "theta": 0, "d": 0}'
        )
    name = doc.get("name", Path(path).stem)
    if not isinstance(name, str) or not name.strip():
        raise MeasurementFileError(
            f'{path}: name must be a non-empty string, as "name": "puma560", got {name!r}'
        )
    base, tool = (_transform(path, doc, key) for key in ("base", "tool"))
    try:
        return RobotModel.from_table(
            doc["rows"], base=base, tool=tool, name=name, provenance=f"from {path}"
        )
    except ValueError as exc:
        raise MeasurementFileError(f"{path}: {exc}") from None


#: What a MODEL.json's transform is, for the refusal of one that is not a rigid 4x4.
_TRANSFORMS = {
    "base": "the world to the arm's frame 0",
    "tool": "the last link's frame to the tip",
}
_IDENTITY_ROWS = "[[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]]"


def _transform(path: str, doc: dict, key: str) -> np.ndarray | None:
    """MODEL.json's `key` (base or tool) as a 4x4 array, None when absent; refused naming the
    key unless it is 4 rows of 4 numbers forming a rigid transform (mm)."""
    if key not in doc:
        return None
    value = doc[key]
    what = f"{path}: {key} ({_TRANSFORMS[key]}, mm)"
    if not (
        isinstance(value, list)
        and len(value) == 4
        and all(isinstance(row, list) and len(row) == 4 for row in value)
        and all(
            isinstance(v, int | float) and not isinstance(v, bool) for row in value for v in row
        )
    ):
        raise MeasurementFileError(
            f"{what} must be 4 rows of 4 numbers, as {_IDENTITY_ROWS} for a shift by x, y, z, "
            f"got {json.dumps(value)[:80]}"
        )
    try:
        return validate_pose(np.array(value, dtype=float), name=key)
    except PoseError as e:
        refused = e  # never for its shape: the 4 rows of 4 numbers are checked above
    if refused.check == "finite":
        raise MeasurementFileError(f"{what} must hold finite numbers, not NaN or Infinity")
    if refused.check == "homogeneous":
        raise MeasurementFileError(f"{what}: its last row must be [0, 0, 0, 1], got {value[3]}")
    if refused.check == "orthonormal":
        raise MeasurementFileError(
            f"{what} is not a rigid transform: the columns of its rotation (the first three rows "
            f"and columns) must be unit vectors at right angles, to 1e-6 (they are off by "
            f"{refused.off:.2g}): write the cosines and sines to at least 7 digits, or "
            f"{_IDENTITY_ROWS} for a shift only"
        )
    raise MeasurementFileError(
        f"{what} is not a rigid transform: its rotation is a reflection (determinant -1, a "
        "left-handed frame): check the signs of its first three columns, the frame's x, y, z axes"
    )
