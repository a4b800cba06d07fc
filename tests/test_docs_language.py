"""docs/language.md: every example parses, the complete ones run as shown, and every statement form
the grammar has appears in an example, and every builtin, field and error kind is named.

Blocks, by info string: ```rcl parses (a fragment whose names are defined elsewhere); ```rcl run
runs through `rclang.run` on the simulated cell (store in memory, seed 0), its printed lines
compared with the ```output block that follows; ```rcl refused is refused by `rclang.check`, its
diagnostics compared with the ```output block that follows (`file=NAME` names the file in them).
"""

from __future__ import annotations

import dataclasses
import re

import pytest

import rclang
from rclang.lang import ast
from rclang.lang.errors import CATCHABLE_KINDS, RclError
from rclang.lang.grammar import grammar_text
from rclang.lang.library import BUILTINS
from rclang.lang.parser import parse
from rclang.lang.runtime import RESULT_FIELDS
from rclang.lang.values import FIELDS
from tests.docs_support import DOCS, fenced_blocks, output_matches

LANGUAGE = DOCS / "language.md"
BLOCKS = fenced_blocks(LANGUAGE)
PROGRAMS = [b for b in BLOCKS if b.kind == "rcl"]
MODES = {"", "run", "refused"}


def _mode(block) -> str:
    modes = set(block.attrs) - {"file"}
    assert len(modes) <= 1 and modes <= MODES, f"unknown info string at {block.where}"
    return next(iter(modes), "")


def _expected(block) -> str | None:
    i = BLOCKS.index(block)
    after = BLOCKS[i + 1] if i + 1 < len(BLOCKS) else None
    return after.text if after is not None and after.kind == "output" else None


def _filename(block) -> str:
    return block.attrs.get("file", "example.rcl")


def _forms(node) -> set[str]:
    """The statement forms in a tree: each statement's class, with its declaration kind, motion
    verb or setting, and the motion options and guard quantities used."""
    found = set()
    if isinstance(node, ast.Stmt):
        found.add(type(node).__name__)
    if isinstance(node, ast.For) and node.stop is None:
        found.add("for ITEMS")
    if isinstance(node, ast.Decl):
        found.add(node.kind)
    if isinstance(node, ast.Motion):
        found.add(node.verb)
    if isinstance(node, ast.Option):
        found.add(node.name)
    if isinstance(node, ast.GuardCond):
        found.add(f"until {node.quantity}")
    if isinstance(node, tuple):
        for item in node:
            found |= _forms(item)
    elif dataclasses.is_dataclass(node):
        for f in dataclasses.fields(node):
            found |= _forms(getattr(node, f.name))
    return found


def _rule(grammar: str, name: str) -> str:
    return re.search(rf"^{name}(?:\.\d+)?:(.*)$", grammar, re.M)[1]


def _grammar_forms() -> set[str]:
    """Every statement form the grammar defines, named as `_forms` names them."""
    grammar = grammar_text()
    statements = {
        c.__name__ for c in vars(ast).values() if isinstance(c, type) and issubclass(c, ast.Stmt)
    } - {"Stmt"}
    kinds = set(re.findall(r'^(\w+)_decl: [A-Z]+ NAME "=" expr$', grammar, re.M))
    verbs = {w.lower() for w in re.findall(r"[A-Z]+", _rule(grammar, "_motion_verb"))}
    options = {w.removesuffix("_opt") for w in re.findall(r"\w+", _rule(grammar, "_option"))}
    guards = {f"until {w}" for w in re.findall(r'"(\w+)"', _rule(grammar, "GUARD_QUANTITY"))}
    walks = {"for ITEMS"} if '[".." expr]' in _rule(grammar, "for_stmt") else set()
    return statements | kinds | verbs | options | guards | walks


def test_every_block_of_the_reference_is_a_program_or_its_output():
    assert {b.kind for b in BLOCKS} <= {"rcl", "output"}
    for i, block in enumerate(BLOCKS):
        if block.kind == "output":
            assert i > 0 and BLOCKS[i - 1].kind == "rcl", f"stray output at {block.where}"
            assert _mode(BLOCKS[i - 1]), f"output of a fragment at {block.where}"


@pytest.mark.parametrize("block", PROGRAMS, ids=[b.where.replace(" ", "") for b in PROGRAMS])
def test_every_example_in_the_reference_parses(block):
    try:
        parse(block.text, _filename(block))
    except RclError as e:
        pytest.fail(f"the example at {block.where} does not parse:\n{e.format()}")


RUNS = [b for b in PROGRAMS if _mode(b) == "run"]


@pytest.mark.parametrize("block", RUNS, ids=[b.where.replace(" ", "") for b in RUNS])
def test_complete_examples_in_the_reference_run_as_shown(block):
    try:
        result = rclang.run(block.text, filename=_filename(block), seed=0)
    except RclError as e:
        pytest.fail(f"the example at {block.where} failed:\n{e.format()}")
    printed = "\n".join(result.output)
    expected = _expected(block)
    if expected is not None and not output_matches(expected, printed):
        pytest.fail(f"the example at {block.where} printed:\n{printed}")


REFUSED = [b for b in PROGRAMS if _mode(b) == "refused"]


@pytest.mark.parametrize("block", REFUSED, ids=[b.where.replace(" ", "") for b in REFUSED])
def test_refused_examples_in_the_reference_give_the_diagnostics_shown(block):
    result = rclang.check(block.text, filename=_filename(block))
    assert not result.ok, f"the example at {block.where} was not refused"
    shown = "\n".join(d.format() for d in result.diagnostics)
    expected = _expected(block)
    assert expected is not None, f"a refused example without its output at {block.where}"
    if not output_matches(expected, shown):
        pytest.fail(f"the example at {block.where} gave:\n{shown}")


def test_every_statement_form_of_the_grammar_has_an_example_in_the_reference():
    shown = set()
    for block in PROGRAMS:
        shown |= _forms(parse(block.text, _filename(block)))
    missing = _grammar_forms() - shown
    assert not missing, f"docs/language.md has no example of: {sorted(missing)}"


def _words_in_inline_code(text: str) -> set[str]:
    prose = re.sub(r"^```.*?^```$", "", text, flags=re.S | re.M)
    return {w for code in re.findall(r"`([^`\n]+)`", prose) for w in re.findall(r"\w+", code)}


def test_every_builtin_field_and_error_kind_of_the_language_is_named_in_the_reference():
    named = _words_in_inline_code(LANGUAGE.read_text(encoding="utf-8"))
    language = {
        "builtin": set(BUILTINS),
        "motion result field": set(RESULT_FIELDS),
        "value field": {f for fields in FIELDS.values() for f in fields},
        "error kind": set(CATCHABLE_KINDS),
    }
    missing = {what: sorted(names - named) for what, names in language.items() if names - named}
    assert not missing, f"docs/language.md does not name: {missing}"
