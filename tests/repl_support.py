"""Driving the REPL headless: prompt_toolkit's pipe input and dummy output, the REPL on its own
thread, and waits with timeouts so that no test can hang."""

from __future__ import annotations

import asyncio
import threading
import time
from contextlib import contextmanager

from prompt_toolkit.history import InMemoryHistory
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput

from rclang.params import InMemoryStore
from rclang.repl.app import Repl
from rclang.repl.jobs import Foreground
from rclang.repl.start import build_session

TIMEOUT_S = 20.0


class Driven:
    """A REPL running on a thread, fed through a pipe; `lines` is what it printed."""

    def __init__(self, make_session, pipe, history=None) -> None:
        self.lines: list[str] = []
        self.pipe = pipe
        self.foreground = Foreground(self.lines.append, input=pipe, output=DummyOutput())
        self.session = make_session(self.foreground)
        self.repl = Repl(
            self.session,
            self.foreground,
            history=history or InMemoryHistory(),
            echo=self.lines.append,
            input=pipe,
            output=DummyOutput(),
        )
        self.status: int | None = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._main, daemon=True)

    def _main(self) -> None:
        try:
            self.status = asyncio.run(self.repl.run())
        except BaseException as e:  # surfaced by finish()
            self.error = e

    @property
    def text(self) -> str:
        return "\n".join(self.lines)

    def send(self, text: str) -> None:
        self.pipe.send_text(text)

    def wait_for(self, predicate, what: str) -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while not predicate():
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise AssertionError(f"timed out waiting for {what}; printed:\n{self.text}")
            time.sleep(0.01)

    def wait_printed(self, fragment: str) -> None:
        self.wait_for(lambda: fragment in self.text, repr(fragment))

    def wait_line(self, line: str) -> None:
        self.wait_for(lambda: line in self.lines, f"the line {line!r}")

    def wait_typed(self, text: str) -> None:
        """Until the prompt's input reads `text` (completion runs in the background)."""
        buffer = self.repl.prompt.default_buffer
        self.wait_for(lambda: buffer.text == text, f"the input to read {text!r}")

    def finish(self) -> int:
        """Leave with Ctrl-D and return the exit status."""
        self.send("\x04")
        self.thread.join(TIMEOUT_S)
        assert not self.thread.is_alive(), f"the REPL did not leave; printed:\n{self.text}"
        if self.error is not None:
            raise self.error
        return self.status


@contextmanager
def driven(make_session, history=None):
    """`make_session(foreground)` builds the session with the foreground's hooks."""
    with create_pipe_input() as pipe:
        d = Driven(make_session, pipe, history)
        d.thread.start()
        try:
            yield d
        finally:
            if d.thread.is_alive():
                d.foreground.interrupt()
                pipe.close()
                d.thread.join(TIMEOUT_S)


def cell(pace: float = 0.0, on_sample=None):
    """A session factory: the REPL's own Session wiring on the default simulated cell, with an
    in-memory parameter store."""
    return lambda foreground: build_session(
        foreground, store=InMemoryStore(), pace=pace, on_sample=on_sample
    )
