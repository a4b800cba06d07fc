"""The sessions in docs/repl.md and README.md are what the REPL prints for those inputs."""

import asyncio
import io
import re
from pathlib import Path

from repl_support import cell

from rclang import __version__
from rclang.repl.app import Repl
from rclang.repl.jobs import Foreground

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "repl.md"
README = ROOT / "README.md"
_PROGRESS = re.compile(r"\[[#.]+\] \d+/\d+ ")


_LOCATION = re.compile(r"^<repl>:(\d+):")


def _session(lines: list[str]) -> tuple[str, list[str]]:
    """The inputs of a session at the terminal, as one stream, and what it prints piped: at the
    terminal each input's lines are numbered from 1, piped by their lines in the stream."""
    inputs, printed = [], []
    first = 1
    for line in lines:
        if line.startswith(("rcl> ", "...  ")):
            if line.startswith("rcl> "):
                first = len(inputs) + 1
            inputs.append(line[5:])
        else:
            m = _LOCATION.match(line)
            printed.append(
                line if m is None else f"<repl>:{int(m[1]) + first - 1}:{line[m.end() :]}"
            )
    return "\n".join(inputs) + "\n", printed


def _first_session() -> tuple[str, list[str]]:
    text = DOC.read_text()
    block = text.split("## A short session", 1)[1].split("    $ rclang repl", 1)[1]
    return _session([line[4:] for line in block.split("\n\n")[0].splitlines()[1:]])


def _calibration_session() -> tuple[str, list[str]]:
    text = DOC.read_text()
    block = text.split("Calibrating and moving precisely", 1)[1].split("\n\n", 1)[1]
    block = block.split("\n\n", 1)[0]
    inputs, printed = _session([line[4:] for line in block.splitlines()])
    return inputs, [_BANNER, *printed]


_BANNER = f"rclang {__version__} on sim-hayati1988. :help for help, Ctrl-D to leave."


def _readme_session() -> tuple[str, list[str]]:
    block = README.read_text().split("## A REPL session", 1)[1].split("\n## ", 1)[0]
    return _session([line[4:] for line in block.splitlines() if line.startswith("    ")])


def test_the_documented_session_prints_what_the_doc_says():
    _replay(*_first_session())


def test_the_documented_calibration_session_prints_what_the_doc_says():
    # From a fresh store and arm; the progress the doc describes as a bar is left out.
    _replay(*_calibration_session(), progress=False)


def test_the_readme_s_session_prints_what_the_readme_says():
    _replay(*_readme_session())


def _replay(source: str, expected: list[str], *, progress: bool = True) -> None:
    printed: list[str] = []
    foreground = Foreground(printed.append, interactive=False)
    repl = Repl(cell()(foreground), foreground, echo=printed.append, lines=io.StringIO(source))
    status = asyncio.run(repl.run())
    lines = "\n".join(printed).splitlines()
    if not progress:
        lines = [line for line in lines if not _PROGRESS.match(line)]
    assert lines == expected
    # Piped, the status says whether any input failed.
    assert status == int(any(": error: " in line for line in expected))
