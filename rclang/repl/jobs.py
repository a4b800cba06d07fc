"""The statement running in the foreground: a worker thread executes it while a one-line view shows
what runs, takes Ctrl-C as a request to cancel, and prints the program's output above itself.

The view is a small prompt_toolkit `Application` reading the same input as the prompt, so the
interrupt key arrives the same way on a terminal and through a pipe. Keys typed while a statement
runs are kept and handed to the next prompt. Calibration progress (`on_progress(i, n, status)`)
becomes a bar in the same view.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from typing import TypeVar

from prompt_toolkit.application import Application
from prompt_toolkit.application.current import set_app
from prompt_toolkit.application.run_in_terminal import run_in_terminal
from prompt_toolkit.input.typeahead import store_typeahead
from prompt_toolkit.key_binding import KeyBindings
from prompt_toolkit.layout import FormattedTextControl, Layout, Window

from ..api.progress import SparseProgress
from ..api.repeats import WarningRepeats

__all__ = ["Foreground", "progress_bar_text"]

T = TypeVar("T")

#: Width of the calibration progress bar, in cells.
BAR_WIDTH = 30


def progress_bar_text(i: int, n: int, status: str, width: int = BAR_WIDTH) -> str:
    """`[#######.......]  7/20  status`: step `i` of `n` (i counts finished steps)."""
    filled = 0 if n <= 0 else round(width * min(max(i, 0), n) / n)
    return f"[{'#' * filled}{'.' * (width - filled)}] {i}/{n}  {status}".rstrip()


class Foreground:
    """Runs one job at a time in a worker thread while the view takes the keyboard.

    `cancel` is the event handed to the session: Ctrl-C sets it and the session stops at its next
    check (a paced motion between samples, a loop at its next step). `output` and `progress` may be
    called from the worker; `echo` prints a finished line (stdout, or a test's list), `diagnose`
    a warning or a progress line (default: `echo`; stderr without a terminal, so that stdout
    carries only the results). `repeats` takes the session's warnings: an input's warning that
    comes again at its statement is counted, and said in one note once the input has run.
    """

    def __init__(
        self,
        echo: Callable[[str], None],
        *,
        interactive: bool = True,
        input=None,
        output=None,
        diagnose: Callable[[str], None] | None = None,
    ) -> None:
        self.echo = echo
        self.diagnose = echo if diagnose is None else diagnose
        self.interactive = interactive
        self.cancel = threading.Event()
        self._input = input
        self._output = output
        self._lock = threading.Lock()
        self._pending: list[str] = []
        self._progress: tuple[int, int, str] | None = None
        # Without the view (no terminal), progress is printed as lines: a few of each count.
        self._progress_lines = SparseProgress(
            lambda i, n, status: self.diagnose(progress_bar_text(i, n, status))
        )
        self.repeats = WarningRepeats(lambda d: self.warning(d.format()))
        self._app: Application | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._label = ""
        self._started_s = 0.0

    # ---- called from the worker ------------------------------------------------------------------

    def output(self, line: str) -> None:
        """A line the program printed."""
        with self._lock:
            app, loop = self._app, self._loop
            if app is None:
                self.echo(line)
                return
            self._pending.append(line)
            first = len(self._pending) == 1
        if first:
            loop.call_soon_threadsafe(self._flush_soon, app)

    def warning(self, text: str) -> None:
        """A warning the session gave: under the view as a printed line, else to `diagnose`."""
        with self._lock:
            shown = self._app is not None
        if shown:
            self.output(text)
        else:
            self.diagnose(text)

    def progress(self, i: int, n: int, status: str) -> None:
        """Calibration progress: step `i` of `n`."""
        with self._lock:
            self._progress = (i, n, status)
            app = self._app
        if app is None:
            self._progress_lines(i, n, status)
        else:
            app.invalidate()

    def interrupt(self) -> None:
        """What Ctrl-C does while a job runs."""
        self.cancel.set()

    # ---- called from the REPL's event loop -------------------------------------------------------

    async def run(self, job: Callable[[], T], label: str) -> T:
        """Run `job` in a worker thread under the view; its result or exception comes back here,
        after the notes of its warnings' repeats. Without a terminal there is no view: Ctrl-C
        reaches `interrupt` as a signal."""
        try:
            return await self._run(job, label)
        finally:
            for note in self.repeats.notes():
                self.warning(note)

    async def _run(self, job: Callable[[], T], label: str) -> T:
        self.cancel.clear()
        if not self.interactive:
            return await self._outlast(asyncio.ensure_future(asyncio.to_thread(job)))
        loop = asyncio.get_running_loop()
        kept_keys = []
        app = self._view(kept_keys)
        worker: asyncio.Future | None = None

        def start() -> None:
            nonlocal worker
            worker = asyncio.ensure_future(asyncio.to_thread(job))
            worker.add_done_callback(lambda _: _exit(app))

        with self._lock:
            self._app, self._loop = app, loop
            self._label, self._progress = label, None
            self._started_s = time.monotonic()
        try:
            await app.run_async(pre_run=start, handle_sigint=True)
        except EOFError:
            pass  # the input closed (end of a piped script): let the job finish without the view
        except (
            asyncio.CancelledError
        ):  # Ctrl-C as asyncio delivers it: the view is gone, not the job
            asyncio.current_task().uncancel()
            self.interrupt()
        finally:
            with self._lock:
                self._app = None
                pending, self._pending = self._pending, []
            for line in pending:
                self.echo(line)
            if kept_keys:
                store_typeahead(app.input, kept_keys)
        return await self._outlast(worker)

    async def _outlast(self, worker: asyncio.Future):
        """The job's outcome, whatever reaches this loop meanwhile: a Ctrl-C that arrives as a
        KeyboardInterrupt or as this task's cancellation (asyncio's own SIGINT handling) is the
        same request to cancel, and the job is still waited for, so the session is never left
        part-way through a statement while the worker still drives the arm."""
        while True:
            try:
                return await asyncio.shield(worker)
            except asyncio.CancelledError:
                asyncio.current_task().uncancel()
                self.interrupt()
            except KeyboardInterrupt:
                self.interrupt()

    # ---- the view --------------------------------------------------------------------------------

    def _view(self, kept_keys: list) -> Application:
        kb = KeyBindings()

        @kb.add("c-c")
        @kb.add("<sigint>")
        def _(event) -> None:
            self.interrupt()

        @kb.add("<any>")
        def _(event) -> None:
            kept_keys.extend(event.key_sequence)

        return Application(
            layout=Layout(Window(FormattedTextControl(self.status_text), height=1)),
            key_bindings=kb,
            input=self._input,
            output=self._output,
            refresh_interval=0.25,
            erase_when_done=True,
        )

    def status_text(self):
        """What the view shows: the job and its time, or the calibration's progress bar."""
        with self._lock:
            label, progress = self._label, self._progress
        if self.cancel.is_set():
            return [("class:running", f"  stopping {label} ...")]
        elapsed = time.monotonic() - self._started_s
        text = f"  {label}  {elapsed:.1f} s"
        if progress is not None:
            text = f"  {progress_bar_text(*progress)}"
        return [("class:running", text), ("class:hint", "   (Ctrl-C stops)")]

    def _flush_soon(self, app: Application) -> None:
        async def flush() -> None:
            with self._lock:
                lines, self._pending[:] = list(self._pending), []
            if lines:
                with set_app(app):
                    await run_in_terminal(lambda: [self.echo(line) for line in lines])

        app.create_background_task(flush())


def _exit(app: Application) -> None:
    if app.future is not None and not app.future.done():
        app.exit()
