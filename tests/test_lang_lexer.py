"""The highlighter takes its vocabulary from the grammar."""

from pygments.token import Keyword, Name, Number

from rclang.lang.grammar import keywords
from rclang.lang.lexer import rclang_lexer


def _tokens(text):
    return [(t, v) for t, v in rclang_lexer().get_tokens(text) if v.strip()]


def test_every_grammar_keyword_is_highlighted_as_one():
    lexer = rclang_lexer()
    for word in keywords() - {"true", "false"}:
        kinds = [t for t, v in lexer.get_tokens(word) if v.strip()]
        assert kinds == [Keyword], word


def test_quantities_builtins_and_axis_names():
    toks = _tokens("move P until force z < -5 N\nprint trsl(1, 2, 30 mm)")
    assert (Number.Float, "5 N") in toks and (Number.Float, "30 mm") in toks
    assert (Name.Builtin, "trsl") in toks
    assert (Name, "z") in toks and (Keyword.Pseudo, "force") in toks
