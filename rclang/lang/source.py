"""Source text, locations in it, and the one formatter of every diagnostic a user sees.

A diagnostic reads

    FILE:LINE:COL: error: message
        the source line
        ^^^^^^
    hint: what to do about it

with `warning:` for warnings. Lines and columns are 1-based; a span's end column is exclusive.
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass, field

__all__ = [
    "Diagnostic",
    "Figure",
    "Source",
    "Span",
    "collapse_repeats",
    "error_count",
    "format_diagnostic",
]


@dataclass(frozen=True, slots=True, eq=False)
class Source:
    """A program's text and the name it is reported under (a path, `<repl>`, `<string>`);
    `first_line` is the number its first line is reported as: 1 for a file, the line it began at
    for a part read from a longer stream (an input piped to the REPL). Spans in it count its
    lines from 1 all the same; only what a user reads is numbered from `first_line`."""

    name: str
    text: str
    first_line: int = 1
    lines: tuple[str, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Lines as the lexer counts them: only `\n` ends one (str.splitlines would also break at
        # a form feed or a Unicode line separator, and every later line number would be off).
        lines = self.text.split("\n")
        if lines[-1] == "":
            lines.pop()
        object.__setattr__(self, "lines", tuple(line.removesuffix("\r") for line in lines))

    def shown_line(self, number: int) -> int:
        """The number line `number` (1-based in this text) is reported as."""
        return number + self.first_line - 1

    def line(self, number: int) -> str:
        """Line `number` (1-based) without its newline; empty beyond the end."""
        return self.lines[number - 1] if 1 <= number <= len(self.lines) else ""

    def span(self, line: int, col: int, end_line: int | None = None, end_col: int | None = None):
        """A span in this source; by default one character wide."""
        return Span(
            self.name,
            line,
            col,
            line if end_line is None else end_line,
            col + 1 if end_col is None else end_col,
            self,
        )


@dataclass(frozen=True, slots=True)
class Span:
    """Where something is: `file`, start `line`/`col`, `end_line`/`end_col` (exclusive)."""

    file: str
    line: int
    col: int
    end_line: int
    end_col: int
    source: Source | None = field(default=None, compare=False, repr=False)

    @property
    def shown_line(self) -> int:
        """The number the span's line is reported as (see `Source.first_line`)."""
        return self.line if self.source is None else self.source.shown_line(self.line)

    def join(self, other: Span) -> Span:
        """From the start of this span to the end of `other`."""
        return Span(self.file, self.line, self.col, other.end_line, other.end_col, self.source)

    def text(self) -> str:
        """The source text the span covers on its first line ("" when the source is unknown)."""
        if self.source is None:
            return ""
        line = self.source.line(self.line)
        end = self.end_col if self.end_line == self.line else len(line) + 1
        return line[self.col - 1 : end - 1]

    def __str__(self) -> str:
        return f"{self.file}:{self.shown_line}:{self.col}"

    def to_json(self) -> dict:
        """The span as the text shows it: `file`, `line`, `col`, `end_line`, `end_col`, 1-based,
        the lines as numbered for the reader (`shown_line`), `end_col` exclusive."""
        shift = self.shown_line - self.line
        return {
            "file": self.file,
            "line": self.shown_line,
            "col": self.col,
            "end_line": self.end_line + shift,
            "end_col": self.end_col,
        }


def _columns(ch: str) -> int:
    """How many terminal columns `ch` takes: two for a wide East Asian character, none for a
    combining mark."""
    if unicodedata.combining(ch):
        return 0
    return 2 if unicodedata.east_asian_width(ch) in "WF" else 1


def _caret_line(text: str, col: int, end_col: int) -> str:
    # Keep the tabs of the source line, and the width of the characters before and under the
    # span, so the caret stays under the column it names on a terminal.
    prefix = "".join(ch if ch == "\t" else " " * _columns(ch) for ch in text[: col - 1])
    width = sum(_columns(ch) for ch in text[col - 1 : min(end_col, len(text) + 1) - 1])
    return prefix + "^" * max(1, width)


#: A longer source line is shown as a window of this many characters around the span.
_WIDEST_LINE = 120


def _window(text: str, col: int, end_col: int) -> tuple[str, int, int]:
    """The source line as shown and the span's columns in it: a long line (a generated program)
    is cut to the part around the span's start, with `…` where it goes on."""
    if len(text) <= _WIDEST_LINE:
        return text, col, end_col
    start = max(0, min(col - 1 - 20, len(text) - (_WIDEST_LINE - 2)))
    stop = start + _WIDEST_LINE - 2
    head, tail = ("…" if start > 0 else ""), ("…" if stop < len(text) else "")
    shift = start - len(head)
    return head + text[start:stop] + tail, col - shift, min(end_col, stop + 1) - shift


def format_diagnostic(
    severity: str, message: str, span: Span | None, hint: str | None = None, notes=()
) -> str:
    """The text of one diagnostic: location, severity, message, source line, caret, hint, notes."""
    if span is None:
        lines = [f"{severity}: {message}"]
    else:
        lines = [f"{span}: {severity}: {message}"]
        if span.source is not None:
            text = span.source.line(span.line)
            if text.strip():
                end_col = span.end_col if span.end_line == span.line else len(text) + 1
                text, col, end_col = _window(text, span.col, end_col)
                lines.append(f"    {text}")
                lines.append(f"    {_caret_line(text, col, end_col)}")
    if hint:
        lines.append(f"hint: {hint}")
    lines.extend(f"note: {note}" for note in collapse_repeats(tuple(notes)))
    return "\n".join(lines)


_LONGEST_CYCLE = 4
_CALL = re.compile(r"in (\S+), called at ")


def collapse_repeats(notes: tuple[str, ...]) -> list[str]:
    """Notes with each run of a repeated cycle (a recursion's call frames: `g` calling `g`, or
    `f` and `g` calling each other) given once, then how many more times it repeats."""
    out: list[str] = []
    i = 0
    while i < len(notes):
        for period in range(1, _LONGEST_CYCLE + 1):
            block = notes[i : i + period]
            reps = 1
            while notes[i + reps * period : i + (reps + 1) * period] == block:
                reps += 1
            if reps > 2:
                out.extend(block)
                more = (reps - 1) * period
                names = list(dict.fromkeys(m.group(1) for n in block if (m := _CALL.match(n))))
                what = f"calls of {' and '.join(names)}" if names else "of the same"
                out.append(f"... {more} more {what}")
                i += reps * period
                break
        else:
            out.append(notes[i])
            i += 1
    return out


@dataclass(frozen=True, slots=True)
class Figure:
    """The measure a warning reports, that its repeats can be compared by: `name` (`|sin q5|`,
    `the transition`), `value` in the house units (mm, rad, s, or a bare ratio), `text` the value
    as the message shows it, and `low_is_worse` (a margin: the smaller the worse; else an excess,
    the larger the worse)."""

    name: str
    value: float
    text: str
    low_is_worse: bool = True

    def worse(self, other: Figure) -> bool:
        """Whether this figure is worse than `other` (of the same measure)."""
        return self.value < other.value if self.low_is_worse else self.value > other.value


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One located finding of the checker (or an error turned into one): `severity` is
    "error" or "warning"; `code` names its class (e.g. `NameError`, `Unreachable`); `figure`
    the measure a warning reports, when it has one (a margin from a singularity); `unlisted`
    how many more errors after it were counted but not described (a parse describes its first
    `MOST_SYNTAX_ERRORS` syntax errors: the last of them counts the rest, as its note says)."""

    severity: str
    message: str
    span: Span | None
    hint: str | None = None
    code: str = ""
    notes: tuple[str, ...] = ()
    figure: Figure | None = None
    unlisted: int = 0

    @property
    def is_error(self) -> bool:
        return self.severity == "error"

    def format(self) -> str:
        return format_diagnostic(self.severity, self.message, self.span, self.hint, self.notes)

    def to_json(self) -> dict:
        """The diagnostic as JSON values, every field under its own name: the span as
        `Span.to_json` gives it, the figure's fields; null for a missing span, hint or figure."""
        figure = self.figure
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "hint": self.hint,
            "notes": list(self.notes),
            "span": None if self.span is None else self.span.to_json(),
            "figure": None
            if figure is None
            else {
                "name": figure.name,
                "value": float(figure.value),
                "text": figure.text,
                "low_is_worse": figure.low_is_worse,
            },
            "unlisted": self.unlisted,
        }


def error_count(diagnostics: Iterable[Diagnostic]) -> int:
    """How many errors `diagnostics` report: each error, and the unlisted ones it counts."""
    return sum(1 + d.unlisted for d in diagnostics if d.is_error)
