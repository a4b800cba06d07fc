"""The grammar file: found from a checkout, LALR without conflicts, keywords derived from it."""

from lark import Lark

from rclang.lang import grammar


def test_grammar_builds_as_lalr_without_conflicts():
    Lark(grammar.grammar_text(), parser="lalr", lexer="contextual")


def test_keywords_come_from_the_grammar_file():
    words = grammar.keywords()
    assert {"move", "pmove", "movej", "depart", "until", "waitfor", "end", "proc"} <= words
    assert "x" not in words, "clause-only words are not keywords"
    assert grammar.word_sets()["AXIS"] == {"x", "y", "z"}


def test_quantity_terminal_is_read_from_the_grammar():
    assert "mm\\/s" in grammar.terminal_pattern("QUANTITY")
