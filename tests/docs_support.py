"""Reading the fenced code blocks of the docs, and comparing shown output with actual output.

A block's info string is its kind and `key=value` attributes: ```rcl file=hello.rcl. Expected
output may elide: a line that is just `...` stands for any number of lines, and `...` inside a
line for any text on that line.
"""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass, field
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"

_FENCE = re.compile(r"^```(.*)$")


def resolve_dotted(dotted: str) -> object | None:
    """The object a doc's dotted name (`rclang.api.session.Session`) names: the longest module
    prefix imported, then attributes; None when a part is missing."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
            break
        except ImportError:
            continue
    else:
        return None
    for attr in parts[k:]:
        if not hasattr(obj, attr):
            return None
        obj = getattr(obj, attr)
    return obj


@dataclass(frozen=True)
class Block:
    """One fenced block: its kind (the info string's first word), attributes, text and the line
    of its opening fence (1-based)."""

    kind: str
    attrs: dict[str, str] = field(hash=False)
    text: str
    line: int

    @property
    def where(self) -> str:
        return f"line {self.line}"


def fenced_blocks(path: Path) -> list[Block]:
    """The fenced blocks of a markdown file, in order. An unclosed fence is an error."""
    blocks, info, start, body = [], None, 0, []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        fence = _FENCE.match(line)
        if info is None:
            if fence:
                info, start, body = fence[1].strip(), n, []
        elif fence and not fence[1].strip():
            words = info.split()
            kind = words[0] if words else ""
            attrs = dict(w.split("=", 1) if "=" in w else (w, "") for w in words[1:])
            blocks.append(Block(kind, attrs, "\n".join(body) + "\n", start))
            info = None
        else:
            body.append(line)
    if info is not None:
        raise ValueError(f"{path.name}: the fence opened at line {start} is not closed")
    return blocks


def _line_pattern(expected: str) -> re.Pattern:
    return re.compile(".*".join(re.escape(part) for part in expected.split("...")) + r"\Z")


def output_matches(expected: str, actual: str) -> bool:
    """Whether `actual` is `expected` up to trailing spaces, with `...` elisions (see above)."""
    want = [line.rstrip() for line in expected.rstrip("\n").splitlines()]
    got = [line.rstrip() for line in actual.rstrip("\n").splitlines()]
    return _match(want, got)


def _match(want: list[str], got: list[str]) -> bool:
    # Backtracks only at the `...` lines, and the outputs shown in docs are short.
    if not want:
        return not got
    head, rest = want[0], want[1:]
    if head == "...":
        return any(_match(rest, got[k:]) for k in range(len(got) + 1))
    return bool(got) and bool(_line_pattern(head).match(got[0])) and _match(rest, got[1:])
