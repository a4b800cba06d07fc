"""What the commands share: reading a program, printing diagnostics, text tables, checking an
output file's path, and whether `--plot` can draw (matplotlib is the optional `plot` extra).
Output files are written whole or not at all through `rclang.calibration.files.replacing`."""

from __future__ import annotations

import json as _json
import os
import sys

from .robot_args import UsageError

__all__ = [
    "PLOT_INSTALL_HINT",
    "can_plot",
    "check_output_path",
    "fail_usage",
    "plot_format",
    "print_diagnostic",
    "read_program",
    "table",
]

PLOT_INSTALL_HINT = (
    "--plot needs matplotlib: pip install 'rclang[plot]' (or pip install matplotlib)"
)


def plot_format(path: str) -> str:
    """The format a plot is written in: its name's extension, png when it has none."""
    return os.path.splitext(path)[1].lstrip(".").lower() or "png"


#: The file types matplotlib writes (by the name's extension; none means png).
PLOT_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp",
                "gif", "avif", "pgf", "raw", "rgba")  # fmt: skip


#: FILE for a program on standard input, and the name its diagnostics give it.
STDIN_FILE, STDIN_NAME = "-", "<stdin>"


def check_output_path(option: str, path: str, formats: tuple[str, ...] = ()) -> None:
    """A usage error, before anything runs, for an output file that could not be written at the
    end: `-` (standard output carries the command's own output), a directory that does not
    exist or cannot be written into, a directory's name, or (with `formats`) an extension that
    names none of them. (An empty name is refused as the command line is read: `given_name`.)"""
    if path == STDIN_FILE:
        raise UsageError(
            f"{option}: cannot write to standard output (`-`), which carries the command's own "
            "output; give a file name"
        )
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise UsageError(f"{option}: cannot write {path}: no such directory")
    if os.path.isdir(path):
        raise UsageError(f"{option}: cannot write {path}: it is a directory")
    if formats and (ext := plot_format(path)) not in formats:
        raise UsageError(
            f"{option}: cannot write a .{ext} file; the name's extension chooses the format, one "
            f"of {', '.join(formats)}"
        )
    _check_writable(option, path, directory)


def _check_writable(option: str, path: str, directory: str) -> None:
    """Make and remove a temporary where the file will be written, as `replacing` will: the
    one test that permissions, a read-only file system and the process's privileges all pass."""
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(".part", f".{os.path.basename(path)}.", directory)
    except OSError as e:
        raise UsageError(f"{option}: cannot write {path}: {e.strerror}") from None
    os.close(fd)
    os.unlink(probe)


def read_program(path: str) -> tuple[str, str]:
    """The program's name for diagnostics and its text (`-`: standard input); a missing or
    unreadable file is a usage error."""
    try:
        if path == STDIN_FILE:
            return STDIN_NAME, sys.stdin.read().removeprefix("\ufeff")
        # utf-8-sig: editors on Windows start a UTF-8 file with a byte order mark
        with open(path, encoding="utf-8-sig") as f:
            return path, f.read()
    except OSError as e:
        raise UsageError(f"cannot read {path}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise UsageError(f"{path} is not UTF-8 text") from None


def print_diagnostic(d) -> None:
    print(d.format(), file=sys.stderr)


def fail_usage(command: str, e: UsageError, *, json: bool = False, robot: str | None = None) -> int:
    """Say the usage error on stderr; with `json`, stdout still gets its one document, so a
    script reading it learns the error (and the robot it was for) too."""
    print(f"rclang {command}: error: {e}", file=sys.stderr)
    if json:
        print(_json.dumps({"ok": False, "error": str(e), "usage": True, "robot": robot}))
    return 2


def can_plot(command: str) -> bool:
    """Whether matplotlib can be imported; if not, say how to install it (the command goes on)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print(f"rclang {command}: {PLOT_INSTALL_HINT}; continuing without it", file=sys.stderr)
        return False
    return True


def table(header: tuple[str, ...], rows: list[tuple[str, ...]], align: str) -> list[str]:
    """Text lines of a table: each column as wide as its widest cell, `align` one `<` (left) or
    `>` (right) per column, two spaces between columns, no trailing blanks."""
    widths = [max(len(r[k]) for r in [header, *rows]) for k in range(len(header))]

    def line(cells):
        parts = [
            c.ljust(w) if a == "<" else c.rjust(w)
            for c, w, a in zip(cells, widths, align, strict=True)
        ]
        return "  ".join(parts).rstrip()

    return [line(header), *(line(r) for r in rows)]
