"""A text's syntax errors are reported in one pass: each independent error once, in file order,
in the words it has alone, and no error that only an earlier one caused."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rclang
from rclang.lang import parser
from rclang.lang.errors import RclSyntaxError
from rclang.lang.source import error_count
from tests.cli_support import rclang as cli
from tests.program_strategy import programs


def errors(text: str) -> list[tuple[int, int, str]]:
    """(line, column, message) of each syntax error the text has, in the order reported."""
    return [(e.span.line, e.span.col, e.message) for e in parser.parse_text(text, "t.rcl").errors]


STRAY_PAREN = "unexpected `)`: one statement per line"
NO_VALUE = "expected a value before the end of the line"


def test_errors_on_different_lines_are_all_reported_in_file_order():
    text = "let x = 1 +\nprint x\nprint 2)\nlet d = 10 inch\n"
    assert errors(text) == [(1, 12, NO_VALUE), (3, 8, STRAY_PAREN), (4, 12, "unknown unit `inch`")]


def test_errors_inside_procedures_and_nested_blocks_keep_their_places():
    text = (
        "proc p(a)\n"  # 1
        "  for k in 1 .. a\n"
        "    if k > 1\n"
        "      print k)\n"  # 4: inside three blocks
        "    end\n"
        "  end\n"
        '  print "a\\qb"\n'  # 7: a bad escape, in the procedure's body
        "end\n"
        "while true\n"
        "  let y = 2 *\n"  # 10
        "  break\n"
        "end\n"
    )
    assert errors(text) == [
        (4, 14, STRAY_PAREN),
        (7, 11, "unknown escape `\\q` in a string"),
        (10, 14, NO_VALUE),
    ]


def test_two_errors_of_one_line_are_reported_as_its_first():
    # the second is most often an echo of the first
    assert errors('print "a\\q" )\nprint 1\n') == [(1, 9, "unknown escape `\\q` in a string")]


# Each mistake alone: the one error it had before errors were recovered from, word for word, with
# the lines after it (a body, an `end`, a later statement) giving none of their own.
ALONE = {
    "missing_then": (
        "let x = 1\nif x > 0 then\n  print x\nend\nprint 2\n",
        (2, 10, "unknown unit `then`"),
    ),
    "missing_do": (
        "let x = 1\nwhile x < 3 do\n  x = x + 1\nend\nprint x\n",
        (2, 13, "unknown unit `do`"),
    ),
    "missing_end": (
        "proc p(a)\n  if a > 1\n    print a\n  end\nprint 1\n",
        (1, 1, "missing `end`: the `proc` block opened at line 1 is not closed"),
    ),
    "stray_end": (
        "let x = 1\nif x > 0\n  print x\nend\nend\nprint x\n",
        (5, 1, "`end` without an open block"),
    ),
    "stray_paren": ("let x = 1\nprint x)\nprint x\n", (2, 8, STRAY_PAREN)),
    "dangling_plus": ("let x = 10 mm +\nprint 1\n", (1, 16, NO_VALUE)),
    "unterminated_string": ('print "hello\nprint 2\n', (1, 7, "unterminated string")),
    "bad_unit": ("let d = 10 inch\nprint d\n", (1, 12, "unknown unit `inch`")),
    "broken_for_header": (
        "for k = 1 to 3\n  print k\nend\nprint 1\n",
        (1, 7, "a `for` loop reads `for NAME in FIRST .. LAST` or `for NAME in ITEMS`"),
    ),
    "broken_proc_header": (
        "proc go(a, b\n  print a\nend\ngo(1, 2)\n",
        (1, 8, "`(` is not closed on this line"),
    ),
    "broken_if_header": ("if\n  print 1\nend\n", (1, 3, NO_VALUE)),
    "broken_else": (
        "if true\n  print 1\nelse 3\n  print 2\nend\n",
        (3, 6, "unexpected `3`: one statement per line"),
    ),
    "try_without_except": (
        "try\n  print 1\nend\nprint 2\n",
        (3, 1, "the `try` at line 1 has no `except` before its `end`"),
    ),
    "repeated_parameter": (
        "proc p(a, a)\n  print a\nend\np(1, 2)\n",
        (1, 6, "`p` names its parameter `a` twice"),
    ),
    "statement_continued_on_the_next_line": (
        "print max(1,\n  2)\nprint 3\n",
        (1, 10, "`(` is not closed on this line"),
    ),
}


@pytest.mark.parametrize("text, error", ALONE.values(), ids=ALONE.keys())
def test_a_common_mistake_alone_gives_one_error_and_no_cascade(text, error):
    assert errors(text) == [error]


@pytest.mark.parametrize(
    "text, error",
    [ALONE["missing_then"], ALONE["stray_paren"], ALONE["unterminated_string"]],
    ids=["then", "paren", "string"],
)
def test_a_mistake_is_still_told_in_its_own_words(text, error):
    with pytest.raises(RclSyntaxError) as raised:
        parser.parse(text, "t.rcl")
    alone = raised.value
    assert (alone.span.line, alone.span.col, alone.message) == error
    assert alone.others == ()
    assert "^" in alone.format()


def _broken(text: str, index: int, how: str) -> str:
    lines = text.splitlines()
    lines[index] += how
    return "\n".join(lines) + "\n"


@settings(
    max_examples=60, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(programs(max_chunks=6), st.data())
def test_one_broken_line_of_a_valid_program_gives_one_error_on_that_line(program, data):
    text = program.text
    assert parser.parse_text(text).ok
    index = data.draw(st.integers(0, len(text.splitlines()) - 1), label="line")
    how = data.draw(st.sampled_from((" )", " +", " $", ' "x')), label="appended")
    found = errors(_broken(text, index, how))
    assert len(found) == 1, found
    assert found[0][0] == index + 1, found


def test_a_long_list_of_errors_ends_by_counting_those_not_described():
    text = "".join(f"print {i})\n" for i in range(parser.MOST_SYNTAX_ERRORS + 5))
    reported = parser.parse_text(text, "t.rcl").errors
    assert len(reported) == parser.MOST_SYNTAX_ERRORS
    assert [e.span.line for e in reported] == list(range(1, parser.MOST_SYNTAX_ERRORS + 1))
    assert reported[-1].notes == ("... and 5 more syntax errors",)
    assert reported[-1].format().endswith("note: ... and 5 more syntax errors")
    assert all(not e.notes for e in reported[:-1])


def test_the_errors_past_the_described_ones_are_counted_by_the_parse_and_its_diagnostics():
    text = "".join(f"print {i})\n" for i in range(parser.MOST_SYNTAX_ERRORS + 5))
    parsed = parser.parse_text(text, "t.rcl")
    assert parsed.error_count == parser.MOST_SYNTAX_ERRORS + 5
    assert parsed.error.count == parser.MOST_SYNTAX_ERRORS + 5
    diagnostics = parsed.error.diagnostics
    assert [d.unlisted for d in diagnostics] == [0] * (parser.MOST_SYNTAX_ERRORS - 1) + [5]
    assert error_count(diagnostics) == parser.MOST_SYNTAX_ERRORS + 5
    assert error_count(rclang.check(text).diagnostics) == parser.MOST_SYNTAX_ERRORS + 5
    with pytest.raises(rclang.CheckFailed) as refused:
        rclang.Session().run_program(text)
    assert str(refused.value).endswith(f"(and {parser.MOST_SYNTAX_ERRORS + 4} more)")


def test_a_parse_within_the_cap_counts_what_it_lists():
    parsed = parser.parse_text("print 1)\nprint 2)\n", "t.rcl")
    assert parsed.error_count == len(parsed.errors) == 2
    assert parser.parse_text("print 1\n").error_count == 0


def test_check_and_run_count_every_syntax_error_past_the_described_ones(tmp_path):
    path = tmp_path / "many.rcl"
    path.write_text("".join(f"print {i})\n" for i in range(parser.MOST_SYNTAX_ERRORS + 5)))
    total = parser.MOST_SYNTAX_ERRORS + 5
    code, out, err = cli("check", str(path))
    assert code == 2
    assert err.count(": error: ") == parser.MOST_SYNTAX_ERRORS
    assert out.strip() == f"{path}: {total} errors, 0 warnings"
    code, out, err = cli("run", str(path))
    assert code == 2 and out == ""
    assert err.count(": error: ") == parser.MOST_SYNTAX_ERRORS
    assert err.strip().endswith(f"{path}: not run: {total} errors")


def test_an_open_block_after_an_error_does_not_make_the_input_incomplete():
    # the REPL waits for more lines only when nothing but the missing `end` is wrong
    assert parser.parse_text("if x\n  print 1\n").incomplete
    broken = parser.parse_text("if x\n  print 1)\n")
    assert not broken.incomplete
    assert [e.span.line for e in broken.errors] == [2, 1]  # the `)`, then the missing `end`


def test_the_raised_error_carries_the_others():
    with pytest.raises(RclSyntaxError) as raised:
        parser.parse("print 1)\nlet x =\nprint 3)\n", "t.rcl")
    first = raised.value
    assert first.span.line == 1
    assert [e.span.line for e in first.others] == [2, 3]
    assert [d.span.line for d in first.diagnostics] == [1, 2, 3]


def test_hosts_get_every_syntax_error_as_a_diagnostic():
    text = "print 1)\nmove\nprint 3)\n"
    assert [d.span.line for d in rclang.check(text).diagnostics] == [1, 2, 3]
    assert [d.span.line for d in rclang.Session().check(text).diagnostics] == [1, 2, 3]
    with pytest.raises(rclang.CheckFailed) as refused:
        rclang.Session().run_program(text)
    assert [d.span.line for d in refused.value.diagnostics] == [1, 2, 3]
    assert "(and 2 more)" in str(refused.value)


def test_check_and_run_list_every_syntax_error_then_count_them(tmp_path):
    path = tmp_path / "typos.rcl"
    path.write_text("let x = 1 +\nif x then\n  print x\nend\nprint x)\n")
    code, out, err = cli("check", str(path))
    assert code == 2
    located = [line for line in err.splitlines() if ": error: " in line]
    assert [line.split(":")[1] for line in located] == ["1", "2", "5"]
    assert out.strip() == f"{path}: 3 errors, 0 warnings"
    code, out, err = cli("run", str(path))
    assert code == 2
    assert [line.split(":")[1] for line in err.splitlines() if ": error: " in line] == [
        "1",
        "2",
        "5",
    ]
    assert err.strip().endswith(f"{path}: not run: 3 errors")
