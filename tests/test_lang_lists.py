"""Lists a program builds and walks: `+` joins two lists (or two tuples) into a new one, and
`for NAME in LIST` visits the items in order; the check finds the same mistakes as the run."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lang_support import check, run

from rclang.lang import ast
from rclang.lang.errors import Cancelled, RclError, RclSyntaxError, RclTypeError, StepLimit
from rclang.lang.parser import parse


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


_CALLED = "only named functions and procedures can be called"


@pytest.mark.parametrize(
    ("text", "hint"),
    [
        ("let L = [1, 2]\nL.append(3)", "a list has no methods; `+` joins a list to a list: to "
         "add one item, put it in brackets: `L = L + [3]`"),
        ("let L = [1]\nL.push(PLATE * PEG)", "a list has no methods; `+` joins a list to a "
         "list: to add one item, put it in brackets: `L = L + [PLATE * PEG]`"),
        ("let L = [1]\nlet M = [2]\nL.extend(M)",
         "a list has no methods; `+` joins a list to a list: `L = L + M`"),
        ("let t = (1, 2)\nt.add(3)", "a tuple has no methods; `+` joins a tuple to a tuple: "
         "to add one item, put it in a tuple of its own: `t = t + (3,)`"),
        ("let L = [[1]]\nL[0].append(2)", "a list has no methods; `+` joins a list to a list: "
         "to add one item, put it in brackets: `L[0] + [2]`"),
    ],
)  # fmt: skip
def test_a_method_that_adds_to_a_list_is_refused_with_the_join_that_does(text, hint):
    found = _found_as_the_run_raises(text)
    assert (found.code, found.message, found.hint) == ("TypeError", _CALLED, hint)


def test_a_method_that_adds_on_a_value_the_check_cannot_type_is_told_the_list_s_join():
    (found,) = check("proc keep(L)\n  L.append(1)\nend").errors
    assert found.message == _CALLED and found.hint.endswith("`L = L + [1]`")


@pytest.mark.parametrize("text", ["let x = 2\nx.append(3)", "let L = [1]\nL.sort(1)"])
def test_a_method_call_that_no_join_does_is_refused_without_a_join_hint(text):
    found = _found_as_the_run_raises(text)
    assert (found.message, found.hint) == (_CALLED, None)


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


# ---- `for NAME in ITEMS` walks -------------------------------------------------------------------


def test_a_walk_visits_a_list_s_items_in_order_and_a_tuple_s_alike():
    out, _ = run('for x in [3, 1, 2]\n  print x\nend\nfor y in (1 mm, "a", true)\n  print y\nend')
    assert out == ["3", "1", "2", "1 mm", "a", "true"]


def test_teach_and_replay_walks_the_poses_taught():
    text = (
        "let taught = []\nfor k in 1 .. 3\n  taught = taught + [PLATE * mark(k, 0)]\nend\n"
        "for P in taught\n  print P.x\nend"
    )
    assert run(text)[0] == ["575 mm", "650 mm", "725 mm"]


def test_the_walk_s_name_stays_defined_after_the_loop_with_the_last_item():
    assert run("for x in [1, 2, 3]\nend\nprint x")[0] == ["3"]


def test_after_a_walk_over_nothing_the_name_is_nothing():
    assert run("for x in []\n  print 1\nend\nprint x")[0] == ["nothing"]


def test_a_list_changed_in_the_loop_does_not_change_the_walk():
    text = "let L = [1, 2]\nfor x in L\n  L = L + [x * 10]\n  print x\nend\nprint L"
    assert run(text)[0] == ["1", "2", "[1, 2, 10, 20]"]


@pytest.mark.parametrize(
    ("text", "got", "hint"),
    [
        ("for x in 5\nend", "a number", "to count, give both ends: `for x in 1 .. 5`"),
        ("for x in 2.5\nend", "a number", None),  # `1 .. 2.5` would be refused in its turn
        ("for q in HOME\nend", "a joint vector",
         "count its joints: `for q in 0 .. HOME.n - 1`, then `HOME[q]`"),
        ("for c in PLATE.p\nend", "a vector",
         "count its components: `for c in 0 .. 2`, then `PLATE.p[c]`"),
        ("for c in 2 * PLATE.p\nend", "a vector",
         "count its components: `for c in 0 .. 2`, then `(2 * PLATE.p)[c]`"),
        ('for s in "abc"\nend', "a string", None),
        ("for p in PLATE\nend", "a pose", None),
    ],
)  # fmt: skip
def test_a_walk_over_anything_but_a_list_or_a_tuple_is_a_type_error_at_the_expression(
    text, got, hint
):
    found = _found_as_the_run_raises(text)
    assert found.message == f"`for` walks the items of a list or a tuple, got {got}"
    assert found.hint == hint
    assert (found.span.line, found.span.col) == (1, 10)


def test_the_check_types_the_walk_s_name_from_the_items():
    (found,) = check("for x in [1 mm, 2 mm]\n  print x + 1 s\nend").errors
    assert (found.code, found.span.line) == ("UnitError", 2)
    assert check("for x in [1 mm, 2 s]\n  print x + 1 s\nend").ok  # the items differ: the run's


def test_the_walk_s_name_keeps_the_items_type_when_the_body_changes_the_list():
    text = "let L = [1 mm]\nfor x in L\n  L = L + [2 deg]\n  print x + 1 s\nend"
    assert [d.code for d in check(text).errors] == ["UnitError"]


def test_a_walk_over_a_name_of_unknown_type_is_left_to_the_run():
    text = "proc f(v)\n  for x in v\n    print x\n  end\nend\nf([1])"
    assert check(text).ok
    assert run(text)[0] == ["1"]


@pytest.mark.parametrize("name", ["T6", "PLATE", "round"])
@pytest.mark.parametrize("over", ["[1, 2]", "1 .. 2"])
def test_a_for_name_the_language_or_the_cell_provides_is_refused_by_the_check_at_the_name(
    name, over
):
    text = f"for {name} in {over}\n  print 1\nend"
    (found,) = check(text).errors
    (as_let,) = check(f"let {name} = 1").errors
    assert (found.message, found.hint, found.code) == (as_let.message, as_let.hint, as_let.code)
    assert (found.span.line, found.span.col, found.span.end_col) == (1, 5, 5 + len(name))
    with pytest.raises(RclError) as raised:
        run(text)
    assert raised.value.span == found.span


@pytest.mark.parametrize(
    ("declared", "kind"),
    [("const A = 1", "a `const`"), ("proc A()\nend", "a procedure"), ("func A(x) = x", "a `func`")],
)
@pytest.mark.parametrize("over", ["[1, 2]", "1 .. 2"])
def test_a_for_over_a_name_of_its_scope_it_cannot_assign_is_refused_at_the_name(
    declared, kind, over
):
    text = f"{declared}\nfor A in {over}\n  print A\nend"
    (found,) = check(text).errors
    assert found.message == f"`A` is {kind} and cannot be a `for` loop's name"
    assert "give the loop a name of its own" in found.hint
    with pytest.raises(RclError) as raised:
        run(text)
    ran = raised.value
    assert (ran.message, ran.hint, ran.span) == (found.message, found.hint, found.span)
    assert (found.span.line, found.span.col) == (declared.count("\n") + 2, 5)


def test_a_for_may_reuse_a_variable_or_shadow_a_global_const_inside_a_procedure():
    assert run("let i = 5\nfor i in 1 .. 2\nend\nprint i")[0] == ["2"]
    src = "const A = 1\nproc g()\n  for A in [7]\n    print A\n  end\nend\ng()\nprint A"
    assert not check(src).errors
    assert run(src)[0] == ["7", "1"]


def test_a_counting_loop_still_counts_and_refuses_a_list_as_an_end():
    assert run("for i in 1 .. 2\n  print i\nend")[0] == ["1", "2"]
    (found,) = check("for i in 1 .. [3]\nend").errors
    assert found.message == "`for` counts whole numbers, got a list"


@settings(max_examples=60, derandomize=True, deadline=None)
@given(st.lists(st.integers(-99, 99), max_size=6))
def test_a_walk_visits_each_index_from_0_to_len_minus_1(items):
    walked = run(f"let L = {items}\nfor x in L\n  print x\nend")[0]
    indexed = run(f"let L = {items}\nfor i in 0 .. len(L) - 1\n  print L[i]\nend")[0]
    assert walked == indexed == [str(x) for x in items]


def test_each_item_of_a_walk_costs_a_step_so_the_step_limit_stops_a_long_walk():
    build = "let L = [0]\nfor k in 1 .. 8\n  L = L + L\nend\n"  # 256 items
    built = run(build)[1].steps
    walked = run(build + "for x in L\nend")[1].steps
    assert walked - built == 256
    with pytest.raises(StepLimit) as stopped:
        run(build + "for x in L\nend", step_limit=walked - 1)
    assert stopped.value.span.line == 5


def test_a_cancel_stops_a_walk_between_items():
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 4

    with pytest.raises(Cancelled) as stopped:
        run("for x in [1, 2, 3, 4, 5]\n  print x\nend", cancel=cancel)
    assert stopped.value.span.line in (1, 2)


def test_a_walk_parses_as_a_for_loop_without_a_last_end():
    (loop,) = parse("for P in taught\n  move P\nend").body
    assert isinstance(loop, ast.For) and loop.stop is None
    assert (loop.var, loop.start.id, loop.span.text()) == ("P", "taught", "for P in taught")


@pytest.mark.parametrize("text", ["for x in L y\nend", "for i in 1 3\nend", "for x in\nend"])
def test_a_malformed_for_says_both_forms(text):
    with pytest.raises(RclSyntaxError) as refused:
        parse(text)
    assert refused.value.message == (
        "a `for` loop reads `for NAME in FIRST .. LAST` or `for NAME in ITEMS`"
    )
