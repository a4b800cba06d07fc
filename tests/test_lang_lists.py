"""Lists a program builds and walks: `+` joins two lists (or two tuples) into a new one, and
`for NAME in LIST` visits the items in order; the check finds the same mistakes as the run."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lang_support import check, run

from rclang.lang.errors import RclTypeError


def _found_as_the_run_raises(text):
    """The check's one error, asserted to be the run's error: message, place, kind and hint."""
    (found,) = check(text).errors
    with pytest.raises(RclTypeError) as raised:
        run(text)
    err = raised.value
    assert (found.message, found.span, found.code, found.hint) == (
        err.message,
        err.span,
        err.kind,
        err.hint,
    )
    return found


# ---- `+` joins ----------------------------------------------------------------------------------


def test_plus_joins_two_lists_in_order_and_two_tuples_into_a_tuple():
    out, _ = run("print [1, 2] + [3], [] + [], (1, 2) + (3,), [1 mm] + [2 mm] + [3 mm]")
    assert out == ["[1, 2, 3] [] (1, 2, 3) [1 mm, 2 mm, 3 mm]"]


def test_a_list_built_at_run_time_keeps_each_item_added():
    text = (
        "let taught = []\nfor k in 1 .. 3\n  taught = taught + [trsl(k * 10 mm, 0, 0)]\nend\n"
        "print len(taught), taught[2].x"
    )
    assert run(text)[0] == ["3 30 mm"]


def test_a_join_makes_a_new_list_and_leaves_both_sides_as_they_were():
    text = "let a = [1, 2]\nlet b = a\nlet c = a + [3]\na = a + [9]\nprint a, b, c"
    assert run(text)[0] == ["[1, 2, 9] [1, 2] [1, 2, 3]"]


@pytest.mark.parametrize(
    ("text", "message", "hint"),
    [
        ("let L = [1]\nlet x = 2\nprint L + x", "cannot apply `+` to a list and a number",
         "`+` joins a list to a list: to add one item, put it in brackets: `L + [x]`"),
        ("let L = [1]\nprint L + PLATE * PEG", "cannot apply `+` to a list and a pose",
         "`+` joins a list to a list: to add one item, put it in brackets: `L + [PLATE * PEG]`"),
        ("let L = [1]\nprint L + (2, 3)", "cannot apply `+` to a list and a tuple",
         "`+` joins a list to a list: to add one item, put it in brackets: `L + [(2, 3)]`"),
        ("let L = [1]\nprint 0 + L", "cannot apply `+` to a number and a list",
         "`+` joins a list to a list: to add one item, put it in brackets: `[0] + L`"),
        ("let t = (1, 2)\nprint t + 3", "cannot apply `+` to a tuple and a number",
         "`+` joins a tuple to a tuple: to add one item, put it in a tuple of its own: "
         "`t + (3,)`"),
    ],
)  # fmt: skip
def test_a_list_plus_an_item_or_a_tuple_is_a_type_error_whose_hint_writes_the_join(
    text, message, hint
):
    found = _found_as_the_run_raises(text)
    assert (found.code, found.message, found.hint) == ("TypeError", message, hint)


def test_the_check_types_a_join_by_its_items_where_both_sides_agree():
    (found,) = check("let L = [1 mm] + [2 mm]\nprint L[0] + 1 s").errors
    assert (found.code, found.message) == ("UnitError", "cannot add a length (mm) and a time (s)")
    assert check("let L = [1 mm] + [2 s]\nprint L[0] + 1 s").ok  # the items differ: the run's


def test_a_join_of_known_lists_is_known_before_the_run():
    (found,) = check("const L = [1, 2] + [3]\nprint [10, 20][L[2] - 1.5]").errors
    assert found.message == "an index must be a whole number, got 1.5"


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    st.lists(st.integers(-99, 99), max_size=4),
    st.lists(st.integers(-99, 99), max_size=4),
)
def test_a_join_has_the_left_items_then_the_right_items(left, right):
    text = f"let a = {left}\nlet b = {right}\nlet c = a + b\nprint len(c) == len(a) + len(b)"
    text += "".join(f"\nprint c[{i}]" for i in range(len(left) + len(right)))
    assert run(text)[0] == ["true", *(str(x) for x in left + right)]
