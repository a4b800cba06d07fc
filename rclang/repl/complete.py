"""Completion from the grammar's keywords and the session's live names: after `NAME.` the fields
of that name's value (`r.` -> ok, reason, ...), to any depth (`r.t6.` -> p, x, ..., `cal.fit.`),
after `:` the helpers and their arguments."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping

from prompt_toolkit.completion import Completer, Completion, PathCompleter
from prompt_toolkit.document import Document

from ..lang.check_types import RESULT, field_types
from ..lang.errors import ERROR_FIELDS
from ..lang.grammar import keywords, word_sets
from ..lang.host import MotionResult
from ..lang.interpreter import RESULT_FIELDS, ErrorValue, PosValue, ResultRef
from ..lang.library import POSE, Builtin, Ty
from ..lang.scope import RESERVED
from ..lang.values import FIELDS, Joints, Pose, Record, Vec, get_field, type_name

__all__ = ["ReplCompleter", "fields_along", "fields_of", "language_words"]

_FIELD_ACCESS = re.compile(
    r"([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)\.([A-Za-z0-9_]*)$"
)
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*$")
# The reserved names have no value until a statement reads them (`T6` waits for the arm), but
# what they are is fixed, and so are their fields.
_RESERVED_TYPES = {"T6": POSE, "WORLD": POSE, "I": POSE, "last": RESULT}


def language_words() -> frozenset[str]:
    """The grammar's keywords and clause words, and the language's reserved names."""
    return keywords().union(*word_sets().values(), RESERVED)


def fields_of(value) -> tuple[str, ...]:
    """The fields a program can read from `value`, in the order the language lists them."""
    if isinstance(value, (ResultRef, MotionResult)):
        return RESULT_FIELDS
    if isinstance(value, (Pose, PosValue)):
        return FIELDS["pose"]
    if isinstance(value, Vec):
        return FIELDS["vector"]
    if isinstance(value, Joints):
        return FIELDS["joints"]
    if isinstance(value, Record):
        return tuple(value.fields)
    if isinstance(value, ErrorValue):
        details = getattr(value.error, "motion", None)
        return ERROR_FIELDS + tuple(getattr(details, "details", {}))
    return ()


def _type_of(value) -> Ty | None:
    """The static type of a value whose fields are not read from it: a motion's result (reading
    one waits for the motion, which may still be queued) and a position equation (reading one
    solves it)."""
    if isinstance(value, (ResultRef, MotionResult)):
        return RESULT
    return POSE if isinstance(value, PosValue) else None


def fields_along(names: Mapping[str, object], path: list[str]) -> tuple[str, ...]:
    """The fields of the value `path` reaches (`["r", "t6"]` for `r.t6`), read from the live value
    of its first name down through its fields, () when nothing is there to complete."""
    value = names.get(path[0])
    ty = _RESERVED_TYPES.get(path[0]) if value is None else _type_of(value)
    for name in path[1:]:
        if ty is None:
            try:
                value = get_field(value, name)
            # A host's own value may raise anything from its fields; Tab never fails for it.
            except Exception:
                return ()
            ty = _type_of(value)
        else:
            ty = (field_types(ty) or {}).get(name)
            if ty is None:
                return ()
    if ty is None:
        return fields_of(value)
    known = field_types(ty)
    return () if known is None else tuple(known)


def _meta(value) -> str:
    return "builtin" if isinstance(value, Builtin) else type_name(value).removeprefix("a ")


class ReplCompleter(Completer):
    """`names()` gives the session's names and values at the moment of completing; `helpers` maps
    each `:` helper to the completer of its argument (None: it takes none)."""

    def __init__(
        self,
        names: Callable[[], Mapping[str, object]],
        helpers: Mapping[str, Callable[[], Iterable[str]] | str | None],
    ) -> None:
        self._names = names
        self._helpers = helpers
        self._words = language_words()
        self._paths = PathCompleter(expanduser=True)

    def get_completions(self, document: Document, complete_event):
        line = document.current_line_before_cursor
        if document.text.lstrip().startswith(":"):
            yield from self._helper_completions(line.lstrip())
            return
        access = _FIELD_ACCESS.search(line)
        if access is not None:
            fields = fields_along(self._names(), access.group(1).split("."))
            yield from _matching(fields, access.group(2), meta="field")
            return
        word = _WORD.search(line)
        prefix = word.group(0) if word else ""
        if not prefix:
            return
        names = self._names()
        for name in sorted(names):
            if name.startswith(prefix) and name != prefix:
                yield Completion(name, -len(prefix), display_meta=_meta(names[name]))
        yield from _matching(sorted(self._words - names.keys()), prefix, meta="keyword")

    def _helper_completions(self, line: str):
        command, space, arg = line.partition(" ")
        if not space:
            yield from _matching(sorted(self._helpers), command, meta="helper")
            return
        source = self._helpers.get(command)
        if source == "path":
            yield from self._paths.get_completions(Document(arg.lstrip()), None)
        elif callable(source):
            yield from _matching(sorted(source()), arg.strip(), meta="")


def _matching(words: Iterable[str], prefix: str, meta: str):
    for word in words:
        if word.startswith(prefix) and word != prefix:
            yield Completion(word, -len(prefix), display_meta=meta)
