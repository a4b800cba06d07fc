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

from ..kinematics import Measurements, RobotModel, TableRowError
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
    """A measurement or model file that cannot be read, and where: `path`; `line` (1-based, 0
    for the file as a whole) and its `text`; the characters at fault, `col` to `end_col`
    (1-based, the end exclusive), all of the line's text where no one place is; the `message`
    and the `hint`, what to do ("" when the message says it). `str()` is all of it on one line,
    `FILE:LINE: message: hint`, as a command prints it where it cannot show the line."""

    def __init__(
        self,
        path: str,
        message: str,
        *,
        hint: str = "",
        line: int = 0,
        text: str = "",
        cols: tuple[int, int] | None = None,
    ) -> None:
        where = f"{path}:{line}" if line else path
        super().__init__(f"{where}: {message}" + (f": {hint}" if hint else ""))
        self.path, self.message, self.hint, self.line = path, message, hint, line
        # a byte that is not UTF-8 stays escaped in the text read; shown, it is the replacement
        # character, one column as the byte was
        self.text = _ESCAPED.sub("\ufffd", text)
        if cols is None:
            cols = (len(text) - len(text.lstrip()) + 1, len(text.rstrip()) + 1)
        self.col, self.end_col = cols


_ESCAPED = re.compile("[\udc80-\udcff]")


class UnreadableFile(MeasurementFileError):
    """A file that could not be opened at all (missing, a directory, no permission): `path` and
    the system's `reason`, for a command to report as the mistake in its arguments it is."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(path, f"cannot read: {reason}")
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


@dataclass(frozen=True)
class _At:
    """A line of the file being read, for its refusals: the file's `path`, the line's number and
    `raw` text, and the separator its cells are split at."""

    path: str
    lineno: int
    raw: str
    sep: str = ","

    def error(self, message: str, hint: str = "", cell: int = -1) -> MeasurementFileError:
        """The refusal of this line, at its `cell` (0-based) or, by default, all of it."""
        cols = None if cell < 0 else _cell_span(self.raw, self.sep, cell)
        return MeasurementFileError(
            self.path, message, hint=hint, line=self.lineno, text=self.raw, cols=cols
        )


#: A comment after a cell's text (`0:3 # retouched`); a `#` that starts a cell (`#3`) is text.
_TRAILING_COMMENT = re.compile(r"\S\s+#")


def _no_comment(at: _At, cells: list[str], read=None) -> list[str]:
    """The cells of a line with no comment after the values of the cells `read` (default all):
    refused at the cell where it starts, which the row's count of values would misname."""
    k = next(
        (k for k in (range(len(cells)) if read is None else read) if 0 <= k < len(cells)
         and _TRAILING_COMMENT.search(cells[k])),
        None,
    )  # fmt: skip
    if k is not None:
        raise at.error(
            "a comment after the values: a comment goes on a line of its own",
            "move it to a line of its own, starting with #",
            cell=k,
        )
    return cells


def _header(at: _At, cells: list[str]) -> _Columns:
    names = [c.strip().lower() for c in cells]
    if len(names) == 1 and len(words := names[0].split()) > 1 and _LIKE_OURS.match(words[0]):
        raise at.error(
            "the header's names are separated by spaces",
            "separate the columns with commas, semicolons or tabs, as "
            "q1_deg,...,q6_deg,x_mm,y_mm,z_mm[,mark]",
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
            raise at.error(
                f"column {k + 1} {name!r}: give joints as qN_deg or qN_rad (qN_mm or qN_m when "
                "prismatic) and the tip as x_mm, y_mm, z_mm (or _m)",
                "rename or remove the column",
                cell=k,
            )
        else:
            ignored.append(name or f"column {k + 1}")
            continue
        if key in where:
            raise at.error(
                f"column {k + 1} {name!r} repeats column {where[key][0] + 1} "
                f"{names[where[key][0]]!r}",
                "keep one",
                cell=k,
            )
        where[key] = (k, factor)
    if not where and 2 * sum(map(_is_float, names)) >= len(names):
        raise at.error(
            "this line is numbers where the header should be: the file has no header",
            "add a header line before the rows, as q1_deg,...,q6_deg,x_mm,y_mm,z_mm[,mark]",
        )
    if "q0" in where:
        k = where["q0"][0]
        raise at.error(f"column {k + 1} {names[k]!r}: joints are numbered from q1", cell=k)
    n_joints = sum(key.startswith("q") for key in where)
    wanted = [f"q{j + 1}" for j in range(n_joints)] + ["x", "y", "z"]
    missing = [key for key in wanted if key not in where]
    if missing or n_joints == 0:
        raise at.error(
            f"the header has no {_columns(missing or ['q1'])}",
            "it needs q1.., x, y, z, each with its unit, as q1_deg,...,q6_deg,x_mm,y_mm,z_mm[,mark]",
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


def _columns(keys: list[str]) -> str:
    """`column z`, `columns x and z`, `columns x, y and z`."""
    if len(keys) == 1:
        return f"column {keys[0]}"
    return f"columns {', '.join(keys[:-1])} and {keys[-1]}"


def _mark(at: _At, cells: list[str], k: int) -> tuple[int, int]:
    cell = cells[k].strip()
    if not cell:
        return (-1, -1)
    m = _MARK.fullmatch(cell)
    if not m:
        raise at.error(
            f"mark {cell!r} is not of the form i:j (the plate's row and column, as 0:3) nor empty",
            cell=k,
        )
    return (int(m[1]), int(m[2]))


def _robot(at: _At, name: str, robot: str, robot_line: int) -> tuple[str, int]:
    """The robot a `# robot:` line names, checked against an earlier one; and its line."""
    if not name or len(name.split()) != 1:
        raise at.error(
            f"'# robot: {name}' does not name a robot",
            "write '# robot: ID' with the arm's identity (one word), or remove the line",
        )
    if robot and name != robot:
        # one file, one arm: never guess which of two named arms the rows are of
        raise at.error(
            f"a second robot line names {name}, line {robot_line} named {robot}",
            "keep the one the measurements are of",
        )
    return name, robot_line or at.lineno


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
            path, f"not UTF-8 text ({exc.reason} at byte {exc.start})", hint="save it as UTF-8"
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
                path,
                f"not UTF-16 text after its byte order mark ({exc.reason} at byte {exc.start})",
                hint="save it as CSV UTF-8",
            ) from None
    return data.decode("utf-8-sig", errors="surrogateescape")


def _line(at: _At, robot: re.Match | None) -> None:
    """Refuse a line that is not text; a comment's other bytes are let be (it is not read)."""
    line = at.raw
    if "\x00" in line:
        # shown without its NULs, UTF-16 without its mark reads as the text it is
        raise MeasurementFileError(
            at.path,
            "NUL bytes: not a text file, or UTF-16 without a byte order mark",
            hint="save it as CSV UTF-8",
            line=at.lineno,
            text=line.replace("\x00", ""),
        )
    if line.lstrip().startswith("#") and not robot:
        return
    try:
        line.encode("utf-8")
    except UnicodeEncodeError as exc:
        byte = line[exc.start].encode("utf-8", errors="surrogateescape")
        raise MeasurementFileError(
            at.path,
            f"not UTF-8 text (byte 0x{byte.hex().upper()}, as Latin-1 or Windows-1252 write it)",
            hint="save the file as CSV UTF-8",
            line=at.lineno,
            text=line,
            cols=(exc.start + 1, exc.start + 2),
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
        at = _At(path, lineno, raw, sep)
        if not line.isascii() or "\x00" in line:
            _line(at, m)
        if line.startswith("#"):
            if m:
                robot, robot_line = _robot(at, m[1].strip(), robot, robot_line)
            continue
        if cols is None:
            if declared := _SEP_LINE.fullmatch(raw.strip(" ")):
                # a spreadsheet's own line naming the separator (Excel writes and reads it)
                declared_sep = declared[1]
                continue
            sep = declared_sep or _separator(line)
            at = _At(path, lineno, raw, sep)
            cols = _header(at, _no_comment(at, _cells(at)))
            continue
        cells = _no_comment(at, _cells(at), (*cols.index, cols.mark))
        if not any(c.strip() for c in cells):
            continue  # a spreadsheet's empty row, separators only: a blank line
        if len(cells) != cols.width:
            raise _miscounted(at, cells, cols.width)
        picked = [cells[k] for k in cols.index]
        if sep != ",":
            picked = _decimal_points(at, picked, cols, decimal_seen)
        try:
            values = [float(c) for c in picked]
        except ValueError:
            raise _not_a_number(at, cells, picked, cols) from None
        if not np.all(np.isfinite(values)):
            k = cols.index[int(np.argmin(np.isfinite(values)))]
            raise at.error("NaN or infinity in a measurement", cell=k)
        rows.append(values)
        linenos.append(lineno)
        marks.append(_mark(at, cells, cols.mark) if cols.mark >= 0 else (-1, -1))
    if cols is None:
        raise MeasurementFileError(path, "no header line (q1_deg,...,x_mm,y_mm,z_mm)")
    if not rows:
        raise MeasurementFileError(path, "no measurements after the header")
    data = np.array(rows) * np.array(cols.factors)
    n = cols.n_joints
    meas = Measurements(q=data[:, :n], tip_mm=data[:, n:], marks=np.array(marks))
    return MeasurementFile(
        measurements=meas, robot=robot, path=path, ignored=cols.ignored, lines=tuple(linenos)
    )


def _miscounted(at: _At, cells: list[str], width: int) -> MeasurementFileError:
    """The refusal of a row with more or fewer cells than the header's `width`: at the cells
    beyond the header's, unless they look like numbers split at their decimal commas."""
    message = f"{len(cells)} values where the header has {width} columns"
    if at.sep == "," and _split_decimal_commas(cells, width):
        return at.error(message, _DECIMAL_COMMA_HINT)
    if len(cells) < width:
        return at.error(message)
    start = _cell_span(at.raw, at.sep, width)[0]
    end = _cell_span(at.raw, at.sep, len(cells) - 1)[1]
    return MeasurementFileError(
        at.path, message, line=at.lineno, text=at.raw, cols=(start, max(end, start + 1))
    )


def _not_a_number(
    at: _At, cells: list[str], picked: list[str], cols: _Columns
) -> MeasurementFileError:
    """Why a row's cell is not a number, naming its column: an empty cell, the header again (two
    files joined into one), or a cell that is not a number."""
    if [c.strip().lower() for c in cells] == [n.lower() for n in cols.names]:
        return at.error(
            "the header again (two files joined?)",
            "remove this line, or split the file where it starts",
        )
    k = next(k for k, c in enumerate(picked) if not _is_float(c))
    column = f"column {cols.index[k] + 1} {cols.names[cols.index[k]]!r}"
    bad = cells[cols.index[k]].strip()  # as written: `picked` has its decimal commas made points
    if not bad:
        return at.error(
            f"{column} is empty",
            "every row needs each joint and the tip; fill it in or remove the row",
            cell=cols.index[k],
        )
    hint = _DECIMAL_COMMA_HINT if "," in bad and at.sep == "," else ""
    return at.error(f"{column}: {bad!r} is not a number", hint, cell=cols.index[k])


_DECIMAL_COMMA_HINT = (
    "numbers with decimal commas need the columns separated by ';' or tabs, as a spreadsheet "
    "set to such a locale writes them"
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


def _cells(at: _At) -> list[str]:
    if '"' not in at.raw:
        return at.raw.split(at.sep)
    import csv

    try:
        return next(csv.reader([at.raw], delimiter=at.sep, strict=True))
    except csv.Error as exc:
        raise at.error(f"bad quoting: {exc}", cell=_misquoted(at.raw, at.sep)) from None


def _misquoted(raw: str, sep: str) -> int:
    """The cell (0-based) whose quoting the csv module refused in a line: the first that opens
    with a quote not closed just before its separator or the line's end; -1 for none."""
    begin = k = 0
    while True:
        if raw.startswith('"', begin):
            closed = _CLOSED.match(raw, begin)
            if closed is None or not (
                raw.startswith(sep, closed.end()) or closed.end() == len(raw)
            ):
                return k
            stop = closed.end()
        else:
            stop = raw.find(sep, begin)
        if stop < 0 or stop == len(raw):
            return -1
        begin, k = stop + len(sep), k + 1


def _cell_span(raw: str, sep: str, k: int) -> tuple[int, int]:
    """Where cell `k` (0-based) of a line `_cells` has read is in it: its first and its end
    column (1-based, exclusive), the spaces around it left out and the quotes of a quoted cell
    kept; an empty cell is where it would start."""
    begin = 0
    for _ in range(k + 1):
        start = begin
        stop = raw.find(sep, _QUOTED.match(raw, start).end())
        end = len(raw) if stop < 0 else stop
        begin = end + len(sep)
    cell = raw[start:end]
    first = start + len(cell) - len(cell.lstrip())
    return first + 1, max(first, start + len(cell.rstrip())) + 1


# a quoted cell as the csv module reads it: a quote opening the cell, doubled quotes inside, a
# separator within it; empty for a cell that does not open with a quote
_QUOTED = re.compile(r'("(?:[^"]|"")*"?)?')
# a quoted cell closed: its doubled quotes inside and the quote that ends it
_CLOSED = re.compile(r'"(?:[^"]|"")*"')


def _decimal_points(at: _At, picked: list[str], cols: _Columns, seen: dict[str, int]) -> list[str]:
    """The picked cells with their decimal commas made points, in a file whose columns are not
    separated by commas; one file uses one decimal mark (a mix could hide thousands separators),
    refused at the first cell with the mark this line brings."""
    joined = "".join(picked)
    for mark in ",.":
        if mark in joined:
            seen.setdefault(mark, at.lineno)
    if len(seen) == 2:
        new = [mark for mark in ",." if seen[mark] == at.lineno]
        k = next(k for k, c in enumerate(picked) if any(mark in c for mark in new))
        raise at.error(
            f"decimal commas (from line {seen[',']}) and decimal points (from line {seen['.']}) "
            "in one file: a comma could be a thousands separator",
            "write the numbers with one decimal mark and no thousands separators",
            cell=cols.index[k],
        )
    return [c.replace(",", ".") for c in picked] if "," in seen else picked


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
    text = _read_text(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        # json counts lines at "\n" only, as its column is counted in that line
        line = text.split("\n")[exc.lineno - 1].removesuffix("\r")
        raise MeasurementFileError(
            path,
            f"not valid JSON: {exc.msg}",
            line=exc.lineno,
            text=line,
            cols=(exc.colno, exc.colno + 1),
        ) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("rows"), list):
        at = _json_at(text, ("rows",)) if isinstance(doc, dict) else {}
        raise MeasurementFileError(path, "expected an object with a list of 'rows'", **at)
    unknown = set(doc) - {"rows", "base", "tool", "name"}
    if unknown:
        at = _json_at(text, (min(unknown),), key=True)
        raise MeasurementFileError(path, f"unknown keys {sorted(unknown)}", **at)
    if not doc["rows"]:
        raise MeasurementFileError(
            path,
            "rows is empty",
            hint='give one object per link, from the base out, as {"alpha": 0, "a": 0, '
            '"theta": 0, "d": 0}',
        )
    name = doc.get("name", Path(path).stem)
    if not isinstance(name, str) or not name.strip():
        raise MeasurementFileError(
            path,
            f'name must be a non-empty string, as "name": "puma560", got {name!r}',
            **_json_at(text, ("name",)),
        )
    base, tool = (_transform(path, text, doc, key) for key in ("base", "tool"))
    try:
        return RobotModel.from_table(
            doc["rows"], base=base, tool=tool, name=name, provenance=f"from {path}"
        )
    except TableRowError as exc:
        keys = ("rows", exc.row - 1) + (() if exc.key is None else (exc.key,))
        at = _json_at(text, keys, key=not exc.value)
        raise MeasurementFileError(path, str(exc), **at) from None
    except ValueError as exc:
        raise MeasurementFileError(path, str(exc)) from None


# JSON's own whitespace, as its decoder skips it
_JSON_SPACE = re.compile(r"[ \t\n\r]*")
_JSON = json.JSONDecoder()


def _json_members(text: str, at: int):
    """The members of the object whose `{` is at `at` in valid JSON `text`: (key, the key's
    (start, end), where its value starts), in the order written."""
    i = _JSON_SPACE.match(text, at + 1).end()
    while text[i] != "}":
        key, key_end = json.decoder.scanstring(text, i + 1)
        value = _JSON_SPACE.match(text, _JSON_SPACE.match(text, key_end).end() + 1).end()
        yield key, (i, key_end), value
        after = _JSON_SPACE.match(text, _JSON.raw_decode(text, value)[1]).end()
        i = _JSON_SPACE.match(text, after + (text[after] == ",")).end()


def _json_items(text: str, at: int):
    """Where each item of the array whose `[` is at `at` in valid JSON `text` starts."""
    i = _JSON_SPACE.match(text, at + 1).end()
    while text[i] != "]":
        yield i
        after = _JSON_SPACE.match(text, _JSON.raw_decode(text, i)[1]).end()
        i = _JSON_SPACE.match(text, after + (text[after] == ",")).end()


def _json_at(text: str, keys: tuple, *, key: bool = False) -> dict:
    """Where in valid JSON `text` the value reached by `keys` (object keys and array indices from
    the top) is written, or with `key` its last key, as `MeasurementFileError`'s `line`, `text`
    and `cols` (to the end of the line for a value written over several); {} where the text has
    no such place."""
    start = _JSON_SPACE.match(text).end()
    key_span = None
    for k in keys:
        if isinstance(k, str) and text[start] == "{":
            # json keeps a key's last value when the object repeats it: so does this
            found = [(span, value) for name, span, value in _json_members(text, start) if name == k]
        elif isinstance(k, int) and text[start] == "[":
            found = [(None, value) for i, value in enumerate(_json_items(text, start)) if i == k]
        else:
            found = []
        if not found:
            return {}
        key_span, start = found[-1]
    span = key_span if key and key_span is not None else (start, _JSON.raw_decode(text, start)[1])
    line_start = text.rfind("\n", 0, span[0]) + 1
    line_end = text.find("\n", span[0])
    line = text[line_start : len(text) if line_end < 0 else line_end].removesuffix("\r")
    end = min(span[1] - line_start, len(line))
    return {
        "line": text.count("\n", 0, span[0]) + 1,
        "text": line,
        "cols": (span[0] - line_start + 1, end + 1),
    }


#: What a MODEL.json's transform is, for the refusal of one that is not a rigid 4x4.
_TRANSFORMS = {
    "base": "the world to the arm's frame 0",
    "tool": "the last link's frame to the tip",
}
_IDENTITY_ROWS = "[[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]]"


def _transform(path: str, text: str, doc: dict, key: str) -> np.ndarray | None:
    """MODEL.json's `key` (base or tool) as a 4x4 array, None when absent; refused naming the
    key unless it is 4 rows of 4 numbers forming a rigid transform (mm)."""
    if key not in doc:
        return None
    value = doc[key]
    what = f"{key} ({_TRANSFORMS[key]}, mm)"
    if not (
        isinstance(value, list)
        and len(value) == 4
        and all(isinstance(row, list) and len(row) == 4 for row in value)
        and all(
            isinstance(v, int | float) and not isinstance(v, bool) for row in value for v in row
        )
    ):
        raise MeasurementFileError(
            path,
            f"{what} must be 4 rows of 4 numbers, as {_IDENTITY_ROWS} for a shift by x, y, z, "
            f"got {json.dumps(value)[:80]}",
            **_json_at(text, (key,)),
        )
    try:
        return validate_pose(np.array(value, dtype=float), name=key)
    except PoseError as e:
        refused = e  # never for its shape: the 4 rows of 4 numbers are checked above
    at = _json_at(text, (key,))  # a valid transform's place is never looked for
    if refused.check == "finite":
        raise MeasurementFileError(
            path, f"{what} must hold finite numbers, not NaN or Infinity", **at
        )
    if refused.check == "homogeneous":
        raise MeasurementFileError(
            path,
            f"{what}: its last row must be [0, 0, 0, 1], got {value[3]}",
            **_json_at(text, (key, 3)),
        )
    if refused.check == "orthonormal":
        raise MeasurementFileError(
            path,
            f"{what} is not a rigid transform: the columns of its rotation (the first three rows "
            f"and columns) must be unit vectors at right angles, to 1e-6 (they are off by "
            f"{refused.off:.2g})",
            hint=f"write the cosines and sines to at least 7 digits, or {_IDENTITY_ROWS} for a "
            "shift only",
            **at,
        )
    raise MeasurementFileError(
        path,
        f"{what} is not a rigid transform: its rotation is a reflection (determinant -1, a "
        "left-handed frame)",
        hint="check the signs of its first three columns, the frame's x, y, z axes",
        **at,
    )
