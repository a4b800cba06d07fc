"""The read-run-print loop: the prompt reads a complete input, the foreground runs it against the
session, the result or the located error is printed, and the session lives on.

Ctrl-C at the prompt clears the input; while a statement runs it cancels that statement. Ctrl-D on
an empty line (or `:quit`) leaves.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from ..lang.errors import RclError
from ..lang.parser import is_incomplete
from .complete import ReplCompleter
from .describe import result_line, toolbar_text
from .helpers import HELP_TOPICS, HELPERS, run_helper
from .jobs import Foreground
from .lookup import name_values, run_input
from .prompt import build_prompt
from .protocol import ReplSession

__all__ = ["BANNER", "Repl"]

BANNER = "rclang {version} on {identity}. :help for help, Ctrl-D to leave."

_LABEL_WIDTH = 40


def _label(text: str) -> str:
    first = text.strip().splitlines()[0]
    return first if len(first) <= _LABEL_WIDTH else first[: _LABEL_WIDTH - 3] + "..."


class Repl:
    """One interactive session: `await run()` until the user leaves; returns the exit status."""

    def __init__(
        self,
        session: ReplSession,
        foreground: Foreground,
        *,
        history,
        echo: Callable[[str], None],
        input=None,
        output=None,
    ) -> None:
        self.session = session
        self.foreground = foreground
        self.echo = echo
        self._toolbar = ""
        arguments = {"names": session.names, "topics": lambda: HELP_TOPICS, "path": "path"}
        completer = ReplCompleter(
            lambda: name_values(session),
            {name: arguments.get(h.argument) for name, h in HELPERS.items()},
        )
        self.prompt = build_prompt(
            completer=completer,
            history=history,
            toolbar=lambda: self._toolbar,
            is_incomplete=is_incomplete,
            input=input,
            output=output,
        )

    async def run(self) -> int:
        from .. import __version__

        self.echo(BANNER.format(version=__version__, identity=self.session.controller.identity))
        while True:
            self._toolbar = toolbar_text(self.session.state())
            try:
                text = await self.prompt.prompt_async()
            except KeyboardInterrupt:
                continue
            except EOFError:
                return 0
            if not text.strip():
                continue
            if text.lstrip().startswith(":"):
                if not await run_helper(self, text):
                    return 0
            else:
                await self.run_source(text, "<repl>", _label(text))

    async def run_source(self, text: str, filename: str, label: str) -> None:
        """Run text in the session; print its motions' results and a final expression's value, or
        the located error. Nothing here ends the session."""
        try:
            ran = await self.foreground.run(lambda: run_input(self.session, text, filename), label)
        except RclError as e:
            self.echo(e.format())
            return
        for result in ran.results:
            self.echo(result_line(result))
        if ran.shown:
            self.echo(ran.shown)


def run_repl(session: ReplSession, foreground: Foreground, *, history, echo, input=None,
             output=None) -> int:  # fmt: skip
    """Run the REPL on this thread's own event loop until the user leaves."""
    repl = Repl(session, foreground, history=history, echo=echo, input=input, output=output)
    return asyncio.run(repl.run())
