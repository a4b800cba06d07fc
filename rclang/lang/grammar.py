"""The grammar text, found in the installed package or, failing that, in a source checkout.

The wheel carries `grammar/rclang.lark` as `rclang/_grammar/rclang.lark` (pyproject force-include);
a checkout run from its root has only `grammar/`. Everything that needs the syntax (the parser, the
highlighter's keywords, the REPL's completer) reads it through `grammar_text()`.
"""

from __future__ import annotations

import functools
import hashlib
import re
from importlib import resources
from pathlib import Path

__all__ = [
    "grammar_hash",
    "grammar_text",
    "keyword_terminals",
    "keywords",
    "terminal_pattern",
    "word_sets",
]

_PACKAGED = "_grammar/rclang.lark"
_CHECKOUT = Path(__file__).resolve().parents[2] / "grammar" / "rclang.lark"


@functools.cache
def grammar_text() -> str:
    """The grammar source (Lark EBNF)."""
    packaged = resources.files("rclang").joinpath(_PACKAGED)
    if packaged.is_file():
        return packaged.read_text(encoding="utf-8")
    return _CHECKOUT.read_text(encoding="utf-8")


def grammar_hash() -> str:
    """A short digest of the grammar text, to key caches built from it."""
    return hashlib.sha256(grammar_text().encode("utf-8")).hexdigest()[:16]


def _without_comments(text: str) -> str:
    return "\n".join(line.split("//", 1)[0] for line in text.splitlines())


_WORD = r'"([A-Za-z_][A-Za-z0-9_]*)"'


@functools.cache
def keywords() -> frozenset[str]:
    """The words the grammar spells as keywords: a terminal that is one word (`IF: "if"`) or a
    word written inside a rule (`"from"`)."""
    words = set()
    for line in _without_comments(grammar_text()).splitlines():
        m = re.match(r"^[A-Z_][A-Z0-9_]*(?:\.\d+)?:(.*)$", line)
        if m is None:
            words.update(re.findall(_WORD, line))
        elif re.fullmatch(rf"\s*{_WORD}\s*", m.group(1)):
            words.update(re.findall(_WORD, m.group(1)))
    return frozenset(words)


@functools.cache
def keyword_terminals() -> dict[str, str]:
    """The terminals that are one word, by name: `{"IF": "if", "MOVE": "move", ...}`."""
    found = {}
    for line in _without_comments(grammar_text()).splitlines():
        m = re.match(rf"^([A-Z_][A-Z0-9_]*)(?:\.\d+)?:\s*{_WORD}\s*$", line)
        if m:
            found[m.group(1)] = m.group(2)
    return found


@functools.cache
def word_sets() -> dict[str, frozenset[str]]:
    """Terminals that are a choice of words (`AXIS: "x" | "y" | "z"`), by terminal name: words
    that mean something only in one clause, so programs may still use them as names."""
    sets = {}
    for line in _without_comments(grammar_text()).splitlines():
        m = re.match(r"^([A-Z_][A-Z0-9_]*)(?:\.\d+)?:(.*)$", line)
        if m and "|" in m.group(2):
            words = re.findall(_WORD, m.group(2))
            if words:
                sets[m.group(1)] = frozenset(words)
    return sets


def terminal_pattern(name: str) -> str:
    """The regular expression of a terminal defined as `NAME[.prio]: /regex/` in the grammar."""
    m = re.search(rf"^{name}(?:\.\d+)?:\s*/(.*)/\s*$", grammar_text(), re.MULTILINE)
    if m is None:
        raise KeyError(f"the grammar defines no regular-expression terminal {name}")
    return m.group(1)
