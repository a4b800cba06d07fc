"""The highlighter takes its vocabulary from the grammar."""

import subprocess
import sys

from pygments.token import Keyword, Name, Number

from rclang.lang.grammar import keywords
from rclang.lang.lexer import RclangLexer, rclang_lexer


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


def test_the_lexer_class_is_exported_and_pygments_loads_only_when_it_is_read():
    assert isinstance(rclang_lexer(), RclangLexer) and RclangLexer.name == "rclang"
    code = (
        "import sys; import rclang.lang.lexer as m; before = 'pygments' in sys.modules;"
        "m.RclangLexer; print(before, 'pygments' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]
