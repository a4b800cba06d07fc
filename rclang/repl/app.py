"""The read-run-print loop: the prompt reads a complete input, the foreground runs it against the
session, the result or the located error is printed, and the session lives on.

Ctrl-C at the prompt clears the input; while a statement runs it cancels that statement. Ctrl-D on
an empty line (or `:quit`) leaves; inside an open block it abandons the block.
"""

from __future__ import annotations

import asyncio
import signal
import threading
from collections.abc import Callable
from typing import TextIO

from ..api.session import CheckFailed
from ..lang.errors import MotionFailed, RclError
from ..lang.parser import Parsed, is_incomplete, open_blocks, outermost_open_block, parse_text
from .complete import ReplCompleter
from .describe import result_line, toolbar_text
from .helpers import HELP_TOPICS, HELPERS, run_helper
from .jobs import Foreground
from .lookup import Ran, name_values, run_input
from .prompt import BlockAbandoned, build_prompt, prompt_with_history
from .protocol import ReplSession

__all__ = ["BANNER", "Repl", "read_input", "run_repl"]

BANNER = "rclang {version} on {identity}. :help for help, Ctrl-D to leave."

_LABEL_WIDTH = 40


def _label(text: str) -> str:
    first = text.strip().splitlines()[0]
    return first if len(first) <= _LABEL_WIDTH else first[: _LABEL_WIDTH - 3] + "..."


class _LastParse:
    """The parse of the text last asked about, kept for its run: whether an input is complete is
    the parser's answer (on Enter, or reading a stream), and the run takes that same parse
    rather than parsing the input again."""

    def __init__(self) -> None:
        self._key: tuple[str, str, int] | None = None
        self._parsed: Parsed | None = None

    def __call__(self, text: str, filename: str = "<repl>", first_line: int = 1) -> Parsed:
        key = (text, filename, first_line)
        if self._key != key:
            self._key, self._parsed = key, parse_text(text, filename, first_line)
        return self._parsed

    def is_incomplete(self, text: str) -> bool:
        return self(text).incomplete

    def take(self, text: str, filename: str, first_line: int) -> Parsed:
        """The parse of `text` for its run, forgotten here: an input entered again is parsed
        again."""
        parsed = self(text, filename, first_line)
        self._key = self._parsed = None
        return parsed


class Repl:
    """One session at the keyboard: `await run()` until the user leaves; returns the exit status.

    With `lines` (a text stream, when standard input is not a terminal) inputs are read from it
    without the prompt's interface, a block ending where its `end` completes it, and the status
    is 1 when any input failed (a script's caller learns of it), else 0.
    """

    def __init__(
        self,
        session: ReplSession,
        foreground: Foreground,
        *,
        echo: Callable[[str], None],
        history=None,
        lines: TextIO | None = None,
        input=None,
        output=None,
    ) -> None:
        self.session = session
        self.foreground = foreground
        self.echo = echo
        # the banner and errors go where the foreground's warnings do (stderr when piped)
        self.diagnose = foreground.diagnose
        self._lines = lines
        self._toolbar = ""
        self.failed = False  # some input ended in an error
        # The motion error that ended the latest motion, which left no result for `:explain`.
        self.motion_failure: MotionFailed | None = None
        # The check's refusal of the latest input, when it was refused: nothing of it moved, so
        # `:explain` must not pass off the motion before it as the answer.
        self.refused: CheckFailed | None = None
        # The blocks the latest refused input left open, outermost first: the lines typed after
        # it run on their own, and each `end` meant for one of them finds no block open.
        self.refused_blocks: list[str] = []
        self._parse = _LastParse()
        # Piped, the line of the stream the next input starts at, and the one the latest began
        # at: its errors are numbered by their lines in the stream (at the terminal, from 1).
        self._next_line = self._first_line = 1
        if lines is not None:
            return
        arguments = {"names": session.names, "topics": lambda: HELP_TOPICS, "path": "path"}
        completer = ReplCompleter(
            lambda: name_values(session),
            {name: arguments.get(h.argument) for name, h in HELPERS.items()},
        )
        self.prompt = build_prompt(
            completer=completer,
            history=history,
            toolbar=lambda: self._toolbar,
            is_incomplete=self._parse.is_incomplete,
            input=input,
            output=output,
        )

    async def run(self) -> int:
        from .. import __version__

        self.diagnose(BANNER.format(version=__version__, identity=self.session.controller.identity))
        while True:
            try:
                text = await self._read()
            except KeyboardInterrupt:
                continue
            except BlockAbandoned as e:
                self.diagnose(e.message())
                continue
            except EOFError:
                return self._status()
            if not text.strip():
                continue
            if text.lstrip().startswith(":"):
                if not await run_helper(self, text):
                    return self._status()
            else:
                await self.run_source(text, "<repl>", _label(text), first_line=self._first_line)

    def report_error(self, text: str) -> None:
        """Print what went wrong with an input; the session goes on."""
        self.failed = True
        self.diagnose(text)

    def _status(self) -> int:
        return int(self.failed and self._lines is not None)

    async def _read(self) -> str:
        if self._lines is None:
            self._toolbar = toolbar_text(self.session.state())
            return await prompt_with_history(self.prompt)
        first = self._next_line
        text = await asyncio.to_thread(
            read_input, self._lines, lambda text: self._parse(text, first_line=first).incomplete
        )
        self._first_line = first
        self._next_line += text.count("\n") + (not text.endswith("\n"))
        return text

    async def run_source(self, text: str, filename: str, label: str, first_line: int = 1) -> None:
        """Run text in the session; print its motions' results and a final expression's value, or
        the located error, numbered from `first_line`. Nothing here ends the session."""

        def run() -> Ran:
            parsed = self._parse.take(text, filename, first_line)
            return run_input(self.session, text, filename, parsed)

        try:
            ran = await self.foreground.run(run, label)
        except RclError as e:
            if isinstance(e, MotionFailed):
                self.motion_failure = e
            self.refused = e if isinstance(e, CheckFailed) else None
            self.report_error(_error_text(e, text) + self._block_note(text))
            return
        except Exception as e:  # a fault of rclang's own: say so, and keep the user's session
            self.report_error(f"internal error: {type(e).__name__}: {e}")
            return
        self.refused = None
        if ran.results:
            self.motion_failure = None
        if ran.earlier:
            shown = len(ran.results)
            self.echo(
                f"({ran.earlier} motions ran before these {shown}; their results are not kept)"
            )
        for result in ran.results:
            self.echo(result_line(result))
        if ran.shown:
            self.echo(ran.shown)

    def _block_note(self, text: str) -> str:
        """For an input refused inside a block it left open: that none of the block ran. For a
        stray `end` after one: which of its blocks, the innermost still unended, it was meant
        for. Kept through the inputs that run on their own, up to the `end`s meant for them."""
        blocks = open_blocks(text)
        if blocks:
            self.refused_blocks = blocks
            return (
                f"\nnote: the `{blocks[0]}` block did not run, none of it; the lines typed next run "
                "on their own: type the block again (Up brings it back)"
            )
        if text.strip() == "end" and self.refused_blocks:
            return f"\nnote: the `{self.refused_blocks.pop()}` block it would end was refused above"
        # A body line that fails on its own (its loop variable unknown outside the block) is one
        # of those inputs too: it leaves the blocks for the `end`s still to come.
        return ""


#: Words typed without their `:` that mean a helper, and other shells' ways of leaving.
_HELPER_WORDS = {h[1:]: h for h in HELPERS} | {"exit": ":quit", "q": ":quit"}


def _error_text(e: RclError, text: str) -> str:
    """The located error; for an input that is one bare word naming a helper (`help`, `exit`),
    the helper to call: the name is unknown because helpers begin with `:`."""
    helper = _HELPER_WORDS.get(text.strip())
    if helper is None or e.hint is not None or e.kind not in ("NameError", "CheckError"):
        return e.format()
    return f"{e.format()}\nhint: REPL helpers begin with `:`: `{helper}`"


def read_input(lines: TextIO, is_incomplete: Callable[[str], bool] = is_incomplete) -> str:
    """One input from a stream: a line, or the lines up to the one that completes a block
    (`is_incomplete` the parser's answer). Raises EOFError at the end of the stream."""
    text = ""
    while True:
        line = lines.readline()
        if not line:
            if text:
                return text  # an open block at the end: the parser says what is missing
            raise EOFError
        text += line
        if text.lstrip().startswith(":"):
            return text
        # A block with an error before its `end` is read to its end all the same, so that its
        # body is refused with it instead of running line by line as inputs of its own.
        # The parse is asked last: inside a block every line but its `end` leaves it open.
        if outermost_open_block(text) is None and not is_incomplete(text):
            return text


def run_repl(repl: Repl) -> int:
    """Run the REPL on this thread's own event loop until the user leaves.

    Ctrl-C outside the prompt and the running view (a signal, in the main thread) only asks the
    foreground job to stop; it never ends the REPL.
    """
    in_main = threading.current_thread() is threading.main_thread()
    previous = (
        signal.signal(signal.SIGINT, lambda *_: repl.foreground.interrupt()) if in_main else None
    )
    try:
        return asyncio.run(repl.run())
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
