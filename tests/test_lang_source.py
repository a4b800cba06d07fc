"""How a diagnostic shows its source line."""

from rclang.lang.source import Source, format_diagnostic


def test_a_long_line_is_shown_as_a_window_around_the_span_with_the_caret_under_it():
    text = "print " + " + ".join(["1"] * 100) + " + nope + 1"
    source = Source("gen.rcl", text)
    col = text.index("nope") + 1
    _, shown, caret = format_diagnostic(
        "error", "unknown name `nope`", source.span(1, col, 1, col + 4)
    ).splitlines()
    assert len(shown) <= 4 + 120 and shown.startswith("    …")
    assert shown[caret.index("^") : caret.rindex("^") + 1] == "nope"


def test_a_line_of_ordinary_length_is_shown_whole():
    source = Source("p.rcl", "let y = 1 mm + 2 deg")
    _, shown, caret = format_diagnostic("error", "m", source.span(1, 9, 1, 21)).splitlines()
    assert shown == "    let y = 1 mm + 2 deg" and caret == "            ^^^^^^^^^^^^"


def test_the_caret_counts_wide_characters_as_two_columns_and_combining_marks_as_none():
    text = 'print "日本 e\u0301", 日本'
    source = Source("p.rcl", text)
    col = text.rindex("日") + 1
    *_, caret = format_diagnostic("error", "m", source.span(1, col, 1, col + 2)).splitlines()
    # the 4 leading spaces, `print "`, two wide characters, ` e` and its accent, `", `
    assert caret == " " * (4 + 7 + 4 + 2 + 3) + "^" * 4


def test_the_caret_under_a_span_of_wide_characters_is_as_wide_as_they_are():
    source = Source("p.rcl", 'print "日本語" + 1 mm')
    _, _, caret = format_diagnostic("error", "m", source.span(1, 7, 1, 19)).splitlines()
    assert caret == " " * 10 + "^" * 15
