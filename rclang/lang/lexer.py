"""A Pygments lexer for rclang, for the REPL and the docs. Its keywords and literal patterns come
from the grammar file; Pygments is imported only by this module, when `RclangLexer` is first
read."""

from __future__ import annotations

import functools
import re
from typing import ClassVar

from .grammar import keywords, terminal_pattern, word_sets
from .library import BUILTINS
from .scope import RESERVED

__all__ = ["RclangLexer", "rclang_lexer"]  # noqa: F822 (RclangLexer: the module's __getattr__)

# Clause words that are also common variable names stay plain names.
_PLAIN_WORD_SETS = {"AXIS"}


def _words(words) -> str:
    return r"\b(" + "|".join(sorted(map(re.escape, words), key=len, reverse=True)) + r")\b"


@functools.cache
def _lexer_class():
    from pygments.lexer import RegexLexer
    from pygments.token import (
        Comment,
        Keyword,
        Name,
        Number,
        Operator,
        Punctuation,
        String,
        Text,
        Whitespace,
    )

    soft = set().union(*(w for k, w in word_sets().items() if k not in _PLAIN_WORD_SETS))

    class RclangLexer(RegexLexer):
        name = "rclang"
        aliases: ClassVar = ["rclang", "rcl"]
        filenames: ClassVar = ["*.rcl"]

        tokens: ClassVar = {
            "root": [
                (r"#[^\n]*", Comment.Single),
                (r"\s+", Whitespace),
                (terminal_pattern("STRING"), String.Double),
                (terminal_pattern("QUANTITY"), Number.Float),
                (terminal_pattern("PERCENT"), Number.Float),
                (terminal_pattern("NUMBER"), Number),
                (_words({"true", "false"}), Keyword.Constant),
                (_words(keywords() - {"true", "false"}), Keyword),
                (_words(soft), Keyword.Pseudo),
                (_words(RESERVED), Name.Builtin.Pseudo),
                (_words(BUILTINS), Name.Builtin),
                (r"[A-Za-z_]\w*", Name),
                (r"==|!=|<=|>=|\.\.|[-+*/<>=]", Operator),
                (r"[(),.:\[\]]", Punctuation),
                (r".", Text),
            ]
        }

    return RclangLexer


def rclang_lexer():
    """A new Pygments lexer instance for rclang source."""
    return _lexer_class()()


def __getattr__(name: str):
    # `RclangLexer` subclasses Pygments' RegexLexer, so it is built on first access.
    if name == "RclangLexer":
        return _lexer_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
