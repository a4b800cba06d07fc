"""The session in docs/repl.md is what the REPL prints for those inputs."""

import asyncio
import io
from pathlib import Path

from repl_support import cell

from rclang.repl.app import Repl
from rclang.repl.jobs import Foreground

DOC = Path(__file__).resolve().parent.parent / "docs" / "repl.md"


def _first_session() -> tuple[str, list[str]]:
    text = DOC.read_text()
    block = text.split("## A short session", 1)[1].split("    $ rclang repl", 1)[1]
    lines = [line[4:] for line in block.split("\n\n")[0].splitlines()[1:]]
    inputs = [line[5:] for line in lines if line.startswith(("rcl> ", "...  "))]
    printed = [line for line in lines if not line.startswith(("rcl> ", "...  "))]
    return "\n".join(inputs) + "\n", printed


def test_the_documented_session_prints_what_the_doc_says():
    source, expected = _first_session()
    printed: list[str] = []
    foreground = Foreground(printed.append, interactive=False)
    repl = Repl(cell()(foreground), foreground, echo=printed.append, lines=io.StringIO(source))
    assert asyncio.run(repl.run()) == 0
    assert "\n".join(printed).splitlines() == expected
