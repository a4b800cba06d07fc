"""docs/tutorial.md: every example in it runs, and prints what the page says it prints.

Blocks, by info string:
- ```rcl: a program run through `rclang.run` (fresh simulated cell, store in memory, seed 0),
  its printed lines compared with the ```output block that follows, if any;
- ```rcl file=NAME: written into the tutorial's working directory for a later ```console block;
- ```console: `$ rclang ...` commands run through `rclang.cli.main.main` in that directory,
  stdout and stderr together compared with the lines shown under each command (when some are),
  and the exit status with `exit=N` (default 0);
- ```python: exec'd in that directory, its stdout compared with the ```output block that follows;
- ```sh: installation and the interactive REPL, shown but not run (the README's commands and the
  REPL's own tests cover them).

The blocks run in page order in one directory, as a reader would type them: a test runs the
earlier files and commands it depends on first.
"""

from __future__ import annotations

import contextlib
import io
import shlex
from dataclasses import dataclass

import pytest

import rclang
from rclang.cli.main import main
from rclang.lang.errors import RclError
from tests.docs_support import DOCS, Block, fenced_blocks, output_matches

TUTORIAL = DOCS / "tutorial.md"
BLOCKS = fenced_blocks(TUTORIAL)
RUN = {"rcl", "console", "python"}
SHOWN_ONLY = {"sh"}


@dataclass(frozen=True)
class Step:
    """A block to run and the output shown after it (None: not compared)."""

    block: Block
    expected: str | None

    @property
    def id(self) -> str:
        name = self.block.attrs.get("file")
        return f"{self.block.kind}-{name or self.block.where.replace(' ', '')}"

    @property
    def writes_file(self) -> bool:
        return self.block.kind == "rcl" and "file" in self.block.attrs

    @property
    def has_effects(self) -> bool:
        return self.writes_file or self.block.kind == "console"


def _steps() -> list[Step]:
    steps = []
    for i, block in enumerate(BLOCKS):
        if block.kind not in RUN:
            continue
        following = BLOCKS[i + 1] if i + 1 < len(BLOCKS) else None
        expected = following.text if following and following.kind == "output" else None
        steps.append(Step(block, expected))
    return steps


STEPS = _steps()


@dataclass(frozen=True)
class Command:
    """One `$ rclang ...` line of a console block, what the page shows under it, and what ran."""

    line: str
    shown: str
    output: str
    status: int


def _commands(text: str) -> list[tuple[str, str]]:
    commands: list[tuple[str, list[str]]] = []
    for line in text.splitlines():
        if line.startswith("$ "):
            commands.append((line[2:], []))
        elif commands:
            commands[-1][1].append(line)
        else:
            raise AssertionError(f"console output before any command: {line!r}")
    return [(cmd, "\n".join(shown)) for cmd, shown in commands]


def _run_rclang(command: str) -> tuple[str, int]:
    argv = shlex.split(command)
    assert argv[0] == "rclang", f"the tutorial runs only rclang commands: {command!r}"
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        try:
            status = main(argv[1:])
        except SystemExit as e:  # --help and --version leave through argparse
            status = int(e.code or 0)
    return sink.getvalue(), status


def _exec_python(code: str) -> str:
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink):
        exec(compile(code, str(TUTORIAL), "exec"), {"__name__": "__tutorial__"})
    return sink.getvalue()


class Workspace:
    """The reader's working directory: steps run once each, in page order as needed."""

    def __init__(self, root) -> None:
        self.root = root
        self.results: dict[int, object] = {}

    def run(self, index: int):
        for earlier in range(index):
            if STEPS[earlier].has_effects and earlier not in self.results:
                self._run(earlier)
        if index not in self.results:
            self._run(index)
        return self.results[index]

    def _run(self, index: int) -> None:
        block = STEPS[index].block
        if STEPS[index].writes_file:
            (self.root / block.attrs["file"]).write_text(block.text, encoding="utf-8")
            result = None
        elif block.kind == "console":
            result = [
                Command(cmd, shown, *_run_rclang(cmd)) for cmd, shown in _commands(block.text)
            ]
        elif block.kind == "python":
            result = _exec_python(block.text)
        else:
            try:
                result = "\n".join(rclang.run(block.text, filename="tutorial.rcl", seed=0).output)
            except RclError as e:
                result = e
        self.results[index] = result


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    root = tmp_path_factory.mktemp("tutorial")
    with pytest.MonkeyPatch.context() as mp:
        # Commands without --store must not touch the user's own store.
        mp.setenv("RCLANG_STORE", str(root / "default-store"))
        mp.chdir(root)
        yield Workspace(root)


def test_every_block_of_the_tutorial_is_run_or_shown_only_by_design():
    kinds = {b.kind for b in BLOCKS}
    assert kinds <= RUN | SHOWN_ONLY | {"output"}, kinds
    for i, block in enumerate(BLOCKS):
        if block.kind == "output":
            before = BLOCKS[i - 1]
            assert i > 0 and before.kind in {"rcl", "python"}, f"stray output at {block.where}"
            assert "file" not in before.attrs, f"output of a file block at {block.where}"


def test_every_program_file_of_the_tutorial_is_run_by_a_later_command():
    for i, step in enumerate(STEPS):
        if step.writes_file:
            name = step.block.attrs["file"]
            later = [s.block.text for s in STEPS[i + 1 :] if s.block.kind == "console"]
            run = [shlex.split(cmd) for text in later for cmd, _ in _commands(text)]
            assert any(name in argv for argv in run), f"{name} is never run"


SHOWN = [i for i, s in enumerate(STEPS) if not s.writes_file]


@pytest.mark.parametrize("index", SHOWN, ids=[STEPS[i].id for i in SHOWN])
def test_tutorial_example_runs_as_shown(index, workspace, monkeypatch):
    monkeypatch.chdir(workspace.root)
    step = STEPS[index]
    result = workspace.run(index)
    if step.block.kind == "console":
        want = int(step.block.attrs.get("exit", "0"))
        for command in result:
            assert "Traceback" not in command.output, command.output
            assert command.status == want, (
                f"$ {command.line}: exit {command.status}\n{command.output}"
            )
            if command.shown.strip() and not output_matches(command.shown, command.output):
                pytest.fail(f"$ {command.line} printed:\n{command.output}")
        return
    if isinstance(result, RclError):
        pytest.fail(f"the example at {step.block.where} failed:\n{result.format()}")
    if step.expected is not None and not output_matches(step.expected, result):
        pytest.fail(f"the example at {step.block.where} printed:\n{result}")
