"""The parser: every statement form reaches the AST, errors are located RclSyntaxErrors, the REPL's
completeness test, and no input ever escapes as a Python traceback."""

import itertools
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lang_support import check, predeclared

from rclang.lang import ast, parser
from rclang.lang.errors import RclError, RclSyntaxError
from rclang.lang.interpreter import Interpreter

TOUR = """# a tour
const TABLE = trsl(650 mm, -150 mm, 300 mm) * rotz(15 deg)
var PART = trsl(40, 60, 12)
hold GRASP = roty(180 deg)
func BELT(t) = trsl(0, 80 mm/s * t, 0)
tool GRIPPER = trsl(0, 0, 140 mm)
pos PICK : T6 * PEG = TABLE * PART * GRASP
mode cartesian
speed 50 mm/s, 30 deg/s
transition 100 ms
config righty, above, noflip
tool GRIPPER
move PICK speed 10 mm/s approach 30 mm
pmove PICK tol 0.01 mm
movej (0, -90, 180, 0, 0, 0)
depart 50 mm
stop 300 ms
r = move PICK until force z < -5 N, travel > 25 mm, time > 2 s
waitfor completed
waitfor 500 ms
waitfor motion 50%
update PART from PICK
p = measure tip
cal = calibrate using PEG on PLATE points 50 dry
"""


def test_every_statement_form_parses_to_its_node():
    kinds = [type(s).__name__ for s in parser.parse(TOUR).body]
    assert kinds == [
        "Decl", "Decl", "Decl", "FuncDecl", "Decl", "PosDecl", "Setting", "Setting", "Setting",
        "Setting", "Setting", "Motion", "Motion", "Motion", "Motion", "Stop", "Assign",
        "WaitCompleted", "WaitTime", "WaitMotion", "Update", "Assign", "Assign",
    ]  # fmt: skip


def test_guard_and_options_are_kept_in_order():
    m = parser.parse("move P speed 10 mm/s approach 3 mm until force z < -5 N, time > 2 s").body[0]
    assert [o.name for o in m.options] == ["speed", "approach"]
    assert [(g.quantity, g.axis, g.op) for g in m.guard] == [
        ("force", "z", "<"),
        ("time", None, ">"),
    ]


def test_calibrate_takes_points_noise_accept_and_dry_in_that_order():
    c = parser.parse("c = calibrate using PEG on PLATE points 30 noise 0.05 mm dry").body[0].value
    assert (c.points.value, c.noise.value, c.noise.unit, c.dry) == (30, 0.05, "mm", True)
    assert not c.accept
    c = parser.parse("calibrate using PEG on PLATE points 30 accept").body[0]
    assert (c.accept, c.dry, c.span.text()) == (True, False, c.span.source.text)
    c = parser.parse("calibrate using PEG on PLATE noise sigma").body[0]
    assert (c.points, c.noise.id, c.dry, c.span.text()) == (
        None,
        "sigma",
        False,
        c.span.source.text,
    )
    for wrong in ("noise 1 mm points 30", "dry noise 1 mm", "noise", "dry accept"):
        with pytest.raises(RclSyntaxError) as e:
            parser.parse(f"calibrate using PEG on PLATE {wrong}")
        assert "[points N] [noise SIGMA] [robust] [accept] [dry]" in e.value.message, wrong


def test_a_calibrate_option_out_of_order_is_refused_naming_the_order_after_any_options():
    options = ("points 30", "noise 0.05 mm", "robust", "accept", "dry")
    for n in range(1, len(options) + 1):
        for chosen in itertools.combinations(range(len(options)), n):
            for late in range(chosen[-1]):
                wrong = " ".join(options[i] for i in chosen) + " " + options[late]
                for head in ("", "cal = "):
                    with pytest.raises(RclSyntaxError) as e:
                        parser.parse(f"{head}calibrate using PEG on PLATE {wrong}")
                    assert "[points N] [noise SIGMA] [robust] [accept] [dry]" in e.value.message
                    assert (
                        e.value.span.col
                        == len(f"{head}calibrate using PEG on PLATE ")
                        + len(wrong)
                        - len(options[late])
                        + 1
                    ), wrong
                    assert "`points N`, `noise SIGMA`, `robust`, `accept`, `dry`" in e.value.hint


def test_spans_start_at_the_keyword_and_cover_the_statement():
    s = parser.parse("\n  const A = trsl(1, 2, 3)\n").body[0]
    assert (s.span.line, s.span.col, s.span.end_col) == (2, 3, 26)
    assert (s.name_span.col, s.name_span.end_col) == (9, 10)


def test_quantities_keep_their_units():
    e = parser.parse("print 2.5 cm, 3 ms, 1e3 mm, 80 mm/s, 5 Nm").body[0].args
    assert [(q.value, q.unit) for q in e] == [(2.5, "cm"), (3, "ms"), (1000, "mm"), (80, "mm/s"),
                                              (5, "Nm")]  # fmt: skip


def test_clause_words_remain_usable_as_names():
    src = "let time = 3\nlet x = 1\nlet speed = 2\nprint time + x + speed"
    program = parser.parse(src)
    assert isinstance(program.body[-1], ast.Print)


def test_no_lark_object_leaves_the_parser():
    def walk(node):
        assert type(node).__module__ in ("rclang.lang.ast", "builtins"), type(node)
        if isinstance(node, tuple):
            for x in node:
                walk(x)
        elif hasattr(node, "__dataclass_fields__"):
            for name in node.__dataclass_fields__:
                if name not in ("span", "name_span"):
                    walk(getattr(node, name))

    walk(parser.parse(TOUR).body)


@pytest.mark.parametrize(
    "text",
    ["if x", "proc p()\n", "for i in 1 .. 3\n  print i", "for x in L\n  print x", "while x\n",
     "try\n", "try\nexcept\n", "if a\n  if b\n  end\n"],
)  # fmt: skip
def test_open_blocks_are_incomplete(text):
    assert parser.is_incomplete(text)


@pytest.mark.parametrize(
    "text", ['print "ab', "print 1", "", "if x\nend", "let x = (1,", "let x = 1 +", "end"]
)
def test_complete_or_broken_input_is_not_incomplete(text):
    assert not parser.is_incomplete(text)


def test_syntax_errors_are_located():
    with pytest.raises(RclSyntaxError) as e:
        parser.parse("let a = 1\nlet b = (2", "f.rcl")
    assert str(e.value.span) == "f.rcl:2:9"


# ---- no tracebacks, whatever the input -----------------------------------------------------------

WORDS = [
    "let", "x", "=", "1", "mm", "move", "P", "until", "force", "z", "<", "-5 N", "if", "end",
    "else", "elif", "while", "for", "in", "..", "proc", "(", ")", ",", "return", "print", '"s"',
    "try", "except", "as", "e", "pos", ":", "T6", "*", "PEG", "trsl", "rotz", "90 deg", "[", "]",
    ".", "p", "waitfor", "motion", "50%", "completed", "\n", "\n", "\n", "+", "/", "and", "not",
    "true", "@", '"', "const", "var", "hold", "func", "tool", "update", "from", "speed", "mode",
    "cartesian", "config", "righty", "depart", "stop", "200 ms", "measure", "tip", "calibrate",
    "using", "on", "PLATE", "points", "noise", "dry", "assert", "error", "mark", "HOME", "movej", "pmove",
]  # fmt: skip
SEEDS = [
    TOUR,
    "proc f(a)\n  return a * 2\nend\nprint f(3 mm)\n",
    "for i in 1 .. 3\n  print i\nend\n",
]


def _never_a_traceback(text: str) -> None:
    try:
        program = parser.parse(text, "fuzz.rcl")
        check(text)
        Interpreter(None, predeclared=predeclared(), step_limit=200).execute(program)
    except RclError as e:
        assert not e.message.startswith("internal error"), e.message
        e.format()


@settings(max_examples=150, derandomize=True, deadline=None)
@given(st.lists(st.sampled_from(WORDS), max_size=30))
def test_random_token_streams_give_only_located_errors(tokens):
    _never_a_traceback(" ".join(tokens))


@settings(max_examples=150, derandomize=True, deadline=None)
@given(st.sampled_from(SEEDS), st.data())
def test_mutated_programs_give_only_located_errors(seed, data):
    tokens = seed.replace("\n", " \n ").split(" ")
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(tokens)))
        action = data.draw(st.sampled_from(["insert", "delete", "replace"]))
        if action == "insert" or not tokens:
            tokens.insert(i, data.draw(st.sampled_from(WORDS)))
        elif action == "delete":
            del tokens[min(i, len(tokens) - 1)]
        else:
            tokens[min(i, len(tokens) - 1)] = data.draw(st.sampled_from(WORDS))
    _never_a_traceback(" ".join(tokens))


def test_parser_tables_are_cached_in_the_user_cache_directory(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path), "PYTHONPATH": str(root)}
    code = "from rclang.lang.parser import parse; parse('let x = 1')"
    subprocess.run([sys.executable, "-c", code], env=env, check=True, cwd=tmp_path)
    assert len(list((tmp_path / "rclang").glob("grammar-*-lark*.lalr"))) == 1


def test_statement_keywords_are_the_grammar_s_statement_starts():
    words = parser.statement_keywords()
    assert {"move", "movej", "let", "print", "if", "proc", "waitfor", "speed"} <= words
    assert not words & {"true", "false", "not", "end", "until", "from"}


@pytest.mark.parametrize(
    ("text", "message", "hint"),
    [
        ("prnt 1\n", "unknown statement `prnt`", "did you mean `print`"),
        ("  wailtfor 1 s\n", "unknown statement `wailtfor`", "did you mean `waitfor`"),
        ("print 1 + measure tip\n", "`measure tip` is a statement", "let m = measure tip"),
        ("print near(move PLATE, T6, 1 mm)\n", "`move` is a statement", "let r = move ..."),
        ("move PLATE until time > 1 s until force > 2 N\n", "one `until` per motion",
         "`move PLATE until time > 1 s, force > 2 N`"),
    ],
)  # fmt: skip
def test_a_misplaced_word_is_named_for_what_it_is(text, message, hint):
    with pytest.raises(RclSyntaxError) as caught:
        parser.parse(text)
    assert message in caught.value.message and hint in caught.value.hint


@pytest.mark.parametrize(
    ("text", "message", "hint"),
    [
        ("pmove PLATE\ntol 0.01 mm\n", "`tol` is an option of `pmove`, not a statement",
         "`pmove GOAL tol 0.01 mm`"),
        ("  approach 30 mm  # back off\n", "`approach` is an option of `move` and `pmove`",
         "`move GOAL approach 30 mm`"),
        ("until force z < -5 N, time > 2 s\n", "`until` is a motion's guard, not a statement",
         "`move GOAL until force z < -5 N, time > 2 s`"),
    ],
)  # fmt: skip
def test_a_motion_option_on_a_line_of_its_own_says_which_motion_takes_it(text, message, hint):
    with pytest.raises(RclSyntaxError) as caught:
        parser.parse(text)
    word = message.split("`")[1]
    line = text.splitlines()[-1]
    assert message in caught.value.message and hint in caught.value.hint
    assert caught.value.span.col == line.index(word) + 1
    assert caught.value.span.end_col == line.index(word) + len(word) + 1


@pytest.mark.parametrize(
    ("text", "message", "hint"),
    [
        ("pmove PLATE\ntol\n", "`tol` is an option of `pmove`, not a statement",
         "`pmove GOAL tol DISTANCE`"),
        ("  approach  # back off\n", "`approach` is an option of `move` and `pmove`",
         "`move GOAL approach DISTANCE`"),
        ("until\n", "`until` is a motion's guard, not a statement", "`move GOAL until CONDITIONS`"),
    ],
)  # fmt: skip
def test_a_motion_option_alone_on_its_line_without_a_value_says_which_motion_takes_it(
    text, message, hint
):
    (d,) = check(text).errors
    word = message.split("`")[1]
    assert message in d.message and hint in d.hint
    assert (d.span.line, d.span.text()) == (text.count("\n"), word)


def test_a_defined_name_that_is_also_a_motion_option_is_still_a_value():
    (d,) = check("let tol = 1 mm\ntol\n").diagnostics
    assert d.message == "this value is computed and then unused"


@pytest.mark.parametrize("separator", ["\f", "\u2028", "\x1c"])
def test_a_form_feed_or_unicode_line_separator_does_not_shift_the_lines_an_error_shows(separator):
    text = f"# a comment with {separator} inside\nprint 1\nprint nope\n"
    (d,) = check(text).errors
    assert (d.span.line, d.span.text()) == (3, "nope")
    assert "    print nope\n" in d.format()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("\ufeffprint 1", "unexpected byte order mark U+FEFF"),
        ("print 1\rprint 2", "unexpected carriage return U+000D"),
        ("print\u00a01", "unexpected no-break space U+00A0"),
        ("print 1\x01", "unexpected invisible character U+0001"),
    ],
)
def test_an_invisible_character_is_named_by_its_code_point(text, message):
    with pytest.raises(RclSyntaxError) as e:
        parser.parse(text, "test.rcl")
    assert e.value.message == message


def test_a_non_ascii_letter_in_a_name_hints_that_names_are_ascii():
    with pytest.raises(RclSyntaxError) as e:
        parser.parse("let é = 3", "test.rcl")
    assert (e.value.message, e.value.span.col) == ("unexpected character `é`", 5)
    assert "names are ASCII" in e.value.hint


@pytest.mark.parametrize(
    ("text", "col", "hint"),
    [
        ("speed 50 %", 10, "a speed is in mm/s or deg/s, not a percentage"),
        ("move HOME speed 20%", 19, "a speed is in mm/s or deg/s, not a percentage"),
        ("let f = 50 %", 12, "a fraction is a plain number (0.5)"),
        ("let r = n % 2", 11, "`mod(a, b)` is the remainder"),
        ("let r = 7 % 2", 11, "`mod(a, b)` is the remainder"),
        ("move HOME speed 20% config lefty", 19, "a speed is in mm/s or deg/s"),
    ],
)
def test_a_percent_sign_says_what_to_write_for_a_speed_a_fraction_or_a_remainder(text, col, hint):
    with pytest.raises(RclSyntaxError) as e:
        parser.parse(text, "test.rcl")
    assert (e.value.message, e.value.span.col) == ("unexpected character `%`", col)
    assert hint in e.value.hint


def test_an_unknown_escape_in_a_string_is_a_located_error_not_dropped():
    with pytest.raises(RclSyntaxError) as e:
        parser.parse('print "C:\\dir"', "test.rcl")
    assert (e.value.message, e.value.span.col, e.value.span.end_col) == (
        "unknown escape `\\d` in a string",
        10,
        12,
    )
    program = parser.parse('print "a\\tb \\"q\\" \\\\ \\n"', "test.rcl")
    assert program.body[0].args[0].value == 'a\tb "q" \\ \n'


def test_the_parser_tables_appear_whole_under_their_name_or_not_at_all(tmp_path):
    # Tables are written under another name and moved into place: a process starting meanwhile
    # never reads a half-written file under the final name.
    written = []

    def build(cache):
        written.append(cache)
        Path(cache).write_bytes(b"tables")
        return "parser"

    final = tmp_path / "grammar.lalr"
    assert parser._cached(build, str(final)) == "parser"
    assert written[0] != str(final)
    assert final.read_bytes() == b"tables"
    assert [p.name for p in tmp_path.iterdir()] == ["grammar.lalr"]
    # Present tables are read where they are.
    assert parser._cached(build, str(final)) == "parser"
    assert written[1] == str(final)


def test_else_if_says_it_is_written_elif_with_the_condition():
    with pytest.raises(RclSyntaxError) as e:
        parser.parse("if x == 3\n  print 1\nelse if x == 4\n  print 2\nend\n", "test.rcl")
    assert e.value.message == "`else if` is written `elif`"
    assert (e.value.span.line, e.value.span.col, e.value.span.end_col) == (3, 1, 8)
    assert e.value.hint == "`elif x == 4`"


def test_else_if_s_hint_leaves_out_the_line_s_comment():
    with pytest.raises(RclSyntaxError) as e:
        parser.parse(
            'if x == 3\n  print 1\nelse if x == 4  # "#" the fourth\n  print 2\nend\n', "t"
        )
    assert e.value.hint == "`elif x == 4`"


@pytest.mark.parametrize(
    ("verb", "example"),
    [
        ("move", "move PLATE * mark(3, 3)"),
        ("pmove", "pmove PLATE * mark(3, 3)"),
        ("movej", "movej HOME"),
        ("depart", "depart 50 mm"),
    ],
)
@pytest.mark.parametrize("comment", ["", "  # the next goal"])
def test_a_motion_word_alone_says_what_it_takes(verb, example, comment):
    with pytest.raises(RclSyntaxError) as e:
        parser.parse(f"{verb}{comment}\n", "test.rcl")
    assert e.value.message == "expected a value before the end of the line"
    assert example in e.value.hint
    for written in e.value.hint.split("`")[3::2]:
        parser.parse(written + "\n", "example.rcl")


@pytest.mark.parametrize(
    ("head", "hint"),
    [
        ("for i in 1 to 3  # count", "`for i in 1 .. 3`"),
        ("for k in n to n + 3", "`for k in n .. n + 3`"),
    ],
)
def test_a_for_range_written_with_to_says_it_is_written_with_two_dots(head, hint):
    with pytest.raises(RclSyntaxError) as e:
        parser.parse(f"{head}\n  print 1\nend\n", "test.rcl")
    assert e.value.message == "a `for` range is written with `..`, not `to`"
    assert (e.value.span.line, e.value.span.col) == (1, 12)
    assert e.value.hint == hint


def test_to_after_a_number_outside_a_for_range_is_still_an_unknown_unit():
    with pytest.raises(RclSyntaxError) as e:
        parser.parse("let d = 3 to\n", "test.rcl")
    assert e.value.message == "unknown unit `to`"


def test_a_missing_end_names_every_block_still_open_innermost_first_with_its_line():
    text = "proc p()\n  for i in 1 .. 3\n    if i > 1\n      print i\n"
    with pytest.raises(RclSyntaxError) as e:
        parser.parse(text, "f.rcl")
    assert e.value.message == (
        "missing `end`: the `if` at 3:5, the `for` at 2:3 and the `proc` at 1:1 are not closed"
    )
    assert str(e.value.span) == "f.rcl:3:5"
    assert "add 3 `end`s" in e.value.hint
