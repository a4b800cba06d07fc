"""docs/embedding.md: its Python examples run, in page order in one namespace as a reader would
type them, and each `print(...)  # TEXT` line prints TEXT."""

from __future__ import annotations

import ast
import contextlib
import io
import re
import tempfile

from tests.docs_support import DOCS, fenced_blocks

EMBEDDING = DOCS / "embedding.md"
BLOCKS = [b for b in fenced_blocks(EMBEDDING) if b.kind == "python"]
_SHOWN = re.compile(r"^\s*print\(.*\)\s+#\s?(.*)$")


def _shown(text: str) -> list[str]:
    return [m[1].rstrip() for line in text.splitlines() if (m := _SHOWN.match(line))]


def test_the_page_has_python_examples_that_show_what_they_print():
    assert len(BLOCKS) >= 4
    assert sum(len(_shown(b.text)) for b in BLOCKS) >= 5


def test_every_python_example_of_the_embedding_page_prints_what_its_comments_show(
    tmp_path, monkeypatch
):
    # The calibration example makes its store with tempfile.mkdtemp(): keep it in tmp_path.
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    namespace: dict = {"__name__": "__embedding__"}
    for block in BLOCKS:
        sink = io.StringIO()
        with contextlib.redirect_stdout(sink):
            exec(compile(block.text, f"{EMBEDDING}:{block.line}", "exec"), namespace)
        printed = [line.rstrip() for line in sink.getvalue().splitlines()]
        assert printed == _shown(block.text), (
            f"docs/embedding.md, the example at {block.where}: it printed {printed}, "
            f"its comments show {_shown(block.text)}"
        )


def _parameters(fn) -> str:
    """A function's parameters as the docs write them: `text, *, filename=None`."""
    import inspect

    parts, starred = [], False
    for p in list(inspect.signature(fn).parameters.values())[1:]:  # after self
        if p.kind is p.KEYWORD_ONLY and not starred:
            parts.append("*")
            starred = True
        parts.append(p.name if p.default is p.empty else f"{p.name}={p.default!r}")
    return ", ".join(parts)


def test_the_session_methods_the_page_gives_have_the_parameters_it_shows():
    import rclang

    text = " ".join(EMBEDDING.read_text(encoding="utf-8").split())
    for name in ("execute", "evaluate"):
        shown = re.search(rf"`{name}\((.*?)\)`", text)
        assert shown, f"docs/embedding.md no longer gives `{name}(...)`"
        code = _parameters(getattr(rclang.Session, name))
        assert shown[1] == code, (
            f"docs/embedding.md shows {name}({shown[1]}); the code's is ({code})"
        )


def test_the_page_shows_how_a_host_builds_its_own_function_with_the_builtins_parameters():
    import dataclasses

    from rclang.lang import library

    text = " ".join(EMBEDDING.read_text(encoding="utf-8").split())
    shown = re.search(r"`Builtin\(([^`]*)\)` of `rclang.lang.library`", text)
    assert shown, "docs/embedding.md does not say how to build a `Builtin`"
    fields = {f.name: f for f in dataclasses.fields(library.Builtin)}
    for part in shown[1].split(", "):
        name, _, default = part.partition("=")
        assert name in fields, f"the page shows Builtin({shown[1]}); it has no `{name}`"
        if default:
            code = fields[name].default
            assert code == ast.literal_eval(default), f"`{name}` defaults to {code!r}"
    for ty in re.findall(r"`([A-Z_]+)`", text[shown.end() : shown.end() + 400]):
        assert hasattr(library, ty), f"the page names `{ty}`, which rclang.lang.library lacks"
