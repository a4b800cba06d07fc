"""The prompt, composed from prompt_toolkit's parts: a `PromptSession` with the rclang Pygments lexer,
the live completer, a file history and an Enter key that submits only complete input.

Completeness is the parser's one `is_incomplete()`: an open `proc`, `if`, `while`, ... gets a new
line under a continuation prompt; anything else (complete, or an error no further line can fix) is
submitted, so errors are reported as soon as the line that makes them is entered.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path

from prompt_toolkit import PromptSession
from prompt_toolkit.application.current import get_app
from prompt_toolkit.completion import Completer
from prompt_toolkit.filters import Condition, completion_is_selected, has_completions
from prompt_toolkit.history import FileHistory, History, InMemoryHistory
from prompt_toolkit.input.typeahead import get_typeahead
from prompt_toolkit.key_binding import KeyBindings
from prompt_toolkit.lexers import PygmentsLexer
from prompt_toolkit.styles import Style

from ..lang.lexer import RclangLexer
from ..lang.parser import outermost_open_block
from ..params.store import data_home

__all__ = [
    "CONTINUATION",
    "PROMPT",
    "BlockAbandoned",
    "build_prompt",
    "enter_submits_complete_input",
    "history_path",
    "open_history",
    "prompt_with_history",
]

PROMPT = "rcl> "
CONTINUATION = "...  "

STYLE = Style.from_dict(
    {
        "bottom-toolbar": "noreverse bg:#303030 #d0d0d0",
        "running": "bold",
        "hint": "#808080",
    }
)


def history_path(
    override: str | os.PathLike | None = None, environ: Mapping[str, str] = os.environ
):
    """`override`, else `rclang/history` in the user's data directory (`params.store.data_home`:
    `$XDG_DATA_HOME`, default `~/.local/share`)."""
    if override:
        return Path(override).expanduser()
    return data_home(environ) / "rclang" / "history"


def open_history(path: Path, warn: Callable[[str], None]) -> History:
    """A file history at `path`; in memory (with a warning) when it cannot be read and appended
    to, and from the first write that fails on (a full disk, a file made read-only meanwhile)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "ab"), open(path, "rb"):  # what FileHistory does: read it, append to it
            pass
    except OSError as e:
        warn(f"history is not kept: {path}: {e.strerror}")
        return InMemoryHistory()
    return _FileHistory(path, warn)


class _FileHistory(FileHistory):
    """A file history that, when reading or writing it fails, says so once and keeps the history
    in memory: an exception here would reach prompt_toolkit's event loop."""

    def __init__(self, path: Path, warn: Callable[[str], None]) -> None:
        super().__init__(str(path))
        self._warn: Callable[[str], None] | None = warn

    def _failed(self, e: OSError) -> None:
        if self._warn is not None:
            self._warn(f"history is no longer kept in {self.filename}: {e.strerror}")
            self._warn = None

    def load_history_strings(self):
        try:
            return list(super().load_history_strings())
        except OSError as e:
            self._failed(e)
            return []

    def store_string(self, string: str) -> None:
        if self._warn is None:
            return
        try:
            super().store_string(string)
        except OSError as e:
            self._failed(e)


def _is_helper(text: str) -> bool:
    return text.lstrip().startswith(":")


class BlockAbandoned(Exception):
    """Ctrl-D inside an open block: the block is dropped (and kept in the history); `text` is
    what had been typed of it."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def message(self) -> str:
        opener = outermost_open_block(self.text)
        block = "block" if opener is None else f"`{opener}` block"
        return f"abandoned the open {block} (Ctrl-D); Up brings it back to finish it"


def enter_submits_complete_input(is_incomplete: Callable[[str], bool]) -> KeyBindings:
    """Enter accepts a selected completion, submits complete input and otherwise opens a line;
    Ctrl-D inside an open block abandons it (on an empty line it still leaves)."""
    kb = KeyBindings()

    @Condition
    def in_open_block() -> bool:
        text = get_app().current_buffer.text
        return bool(text.strip()) and not _is_helper(text) and is_incomplete(text)

    @kb.add("c-d", filter=in_open_block)
    def _(event) -> None:
        buffer = event.current_buffer
        buffer.append_to_history()
        event.app.exit(exception=BlockAbandoned(buffer.text))

    @kb.add("enter", filter=has_completions & completion_is_selected)
    def _(event) -> None:
        event.current_buffer.complete_state = None

    @kb.add("enter", filter=~(has_completions & completion_is_selected))
    def _(event) -> None:
        buffer = event.current_buffer
        if _is_helper(buffer.text) or not is_incomplete(buffer.text):
            buffer.validate_and_handle()
        else:
            buffer.insert_text("\n")

    return kb


def _continuation(width: int, line_number: int, is_soft_wrap: bool) -> str:
    return CONTINUATION.rjust(width)


def build_prompt(
    *,
    completer: Completer,
    history: History,
    toolbar: Callable[[], str],
    is_incomplete: Callable[[str], bool],
    input=None,
    output=None,
) -> PromptSession:
    """The REPL's prompt: multi-line, highlighted, completing on Tab, with the arm's toolbar."""
    return PromptSession(
        PROMPT,
        multiline=True,
        prompt_continuation=_continuation,
        key_bindings=enter_submits_complete_input(is_incomplete),
        lexer=PygmentsLexer(RclangLexer),
        completer=completer,
        complete_while_typing=False,
        history=history,
        bottom_toolbar=toolbar,
        style=STYLE,
        include_default_pygments_style=True,
        input=input,
        output=output,
    )


async def prompt_with_history(session: PromptSession) -> str:
    """`session.prompt_async()`, with the keys typed ahead (an Up while the last input ran) handled
    once the history is in the input's buffer, not before, when they would find it empty."""
    return await session.prompt_async(pre_run=lambda: _history_before_typeahead(session))


def _history_before_typeahead(session: PromptSession) -> None:
    """The prompt fills its buffer from the history in a task started by its first drawing, after
    it has handled the keys typed ahead. Here, before that: start the loading task now and hand
    those keys on in a task made after it; a file's or memory's history loads without waiting, so
    its task is done before the next one starts."""
    app = session.app
    keys = get_typeahead(app.input)
    session.default_buffer.load_history_if_not_yet_loaded()
    if not keys:
        return

    async def handle() -> None:
        app.key_processor.feed_multiple(keys)
        app.key_processor.process_keys()

    app.create_background_task(handle())
