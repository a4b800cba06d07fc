"""What the check knows of a loop's passes before the run: a `for` whose passes it knows is checked
pass by pass, a finding there naming the pass as the run does; a `while true` without a `break`
never ends, so no run reaches what follows it."""

import numpy as np
import pytest
from lang_support import check, found_where_the_run_stops, run_stop

import rclang
from rclang.lang import check as check_module
from rclang.lang.check import PASSES_FOLLOWED
from rclang.lang.host import Finding

FAR = "move trsl(2000 mm, 0, 300 mm) * rotx(180 deg)"
NEAR = "move PLATE * mark(3, 3) * trsl(0, 0, -100 mm)"


def _found(text):
    return [(d.severity, d.span.line) for d in rclang.check(text, filename="t.rcl").diagnostics]


def _reach(offset: str) -> str:
    return f"move PLATE * mark(3, 3) * trsl({offset}, 0, -100 mm)"


# ---- the passes of a `for` -----------------------------------------------------------------------


def test_a_mark_off_the_grid_on_a_count_s_last_pass_is_refused_naming_the_pass():
    text = "for i in 0 .. 7\n  move PLATE * mark(3, i) * trsl(0, 0, -100 mm)\nend"
    found = found_where_the_run_stops(text)
    assert found.message == run_stop(text).message == "mark index j=7 is outside 0..6"
    assert found.notes == ("in the `for` at t.rcl:1:1, with i = 7",)


def test_a_goal_out_of_reach_on_a_count_s_last_pass_is_refused_naming_the_pass():
    found = found_where_the_run_stops(f"for i in 0 .. 4\n  {_reach('i * 100 mm')}\nend")
    assert found.code == "Unreachable" and found.notes[-1].endswith("with i = 4")


@pytest.mark.parametrize(
    ("items", "note"),
    [
        (
            "[PLATE * mark(3, 3) * trsl(0, 0, -100 mm), trsl(2000 mm, 0, 300 mm), HOME_T6]",
            "at item 2 of 3",
        ),
        ("[0 mm, 100 mm, 400 mm, 0 mm]", "at item 3 of 4: p = 400 mm"),
    ],
    ids=["poses", "offsets"],
)
def test_a_walk_over_a_list_it_knows_refuses_its_one_bad_item_naming_it(items, note):
    body = "move p" if "mark" in items else _reach("p")
    text = (
        f"const HOME_T6 = PLATE * mark(3, 4) * trsl(0, 0, -100 mm)\nfor p in {items}\n  {body}\nend"
    )
    found = found_where_the_run_stops(text)
    assert found.notes[-1] == f"in the `for` at t.rcl:2:1, {note}"


def test_a_bad_pass_of_a_loop_inside_a_loop_names_both_passes_innermost_first():
    text = f"for i in 0 .. 3\n  for j in 0 .. 3\n    {_reach('i * 120 mm')}\n  end\nend"
    text = text.replace("trsl(i * 120 mm, 0,", "trsl(i * 120 mm, j * 100 mm,")
    found = found_where_the_run_stops(text)
    assert found.notes[-2:] == (
        "in the `for` at t.rcl:2:3, with j = 0",
        "in the `for` at t.rcl:1:1, with i = 3",
    )


def test_a_name_the_body_changes_by_what_the_check_knows_is_followed_pass_by_pass():
    text = f"let dx = 0 mm\nfor i in 0 .. 4\n  {_reach('dx')}\n  dx = dx + 100 mm\nend"
    assert found_where_the_run_stops(text).notes[-1].endswith("with i = 4")


def test_a_var_the_body_changes_is_not_followed_so_no_error_from_its_first_value():
    # A queued motion reads a `var` as it is when the arm gets there: the check leaves the
    # passes after the first to the run. Here `dx` undoes the offset, and every pass is reached.
    text = (
        f"var dx = 0 mm\nfor i in 0 .. 4\n  {_reach('dx + i * 100 mm')}\n"
        "  dx = -(i + 1) * 100 mm\nend"
    )
    assert rclang.check(text, filename="t.rcl").diagnostics == ()
    assert rclang.run(text, filename="t.rcl").ok


def test_a_pass_after_a_break_the_check_cannot_foresee_may_not_run_so_only_a_warning():
    text = f"for i in 0 .. 4\n  if T6.z < 0 mm\n    break\n  end\n  {_reach('i * 100 mm')}\nend"
    found = found_where_the_run_stops(text, severity="warning")
    assert found.notes[-1].endswith("with i = 4")


def _far_beyond(x_mm: float, goals: list):
    """A motion hook that records the goals it is given and finds those beyond `x_mm` too far."""

    def hook(g):
        goals.append(g)
        return [Finding("error", "too far", "Unreachable")] if g.t6[0, 3] > x_mm else []

    return hook


def test_beyond_the_passes_it_follows_the_check_checks_the_last_one():
    goals = []
    text = "for i in 0 .. 9999\n  move trsl(i * 1 mm, 0, 0)\nend"
    (found,) = check(text, motion_check=_far_beyond(9000, goals)).diagnostics
    assert found.is_error and found.notes == ("in the `for` at test.rcl:1:1, with i = 9999",)
    assert len(goals) <= PASSES_FOLLOWED + 1


def test_beyond_the_passes_it_follows_what_the_body_assigns_is_not_known_on_the_last():
    goals = []
    text = "let x = 0 mm\nfor i in 0 .. 9999\n  move trsl(x, 0, 0)\n  x = x + 1 mm\nend"
    check(text, motion_check=_far_beyond(1e6, goals))
    # the first passes' goals, to x = 98 mm; not the last's, 9999 mm, nor one of 99 mm
    assert max(g.t6[0, 3] for g in goals) == PASSES_FOLLOWED - 2


def test_a_goal_each_pass_repeats_from_the_same_goal_is_checked_once():
    goals = []
    text = "for i in 1 .. 50\n  move trsl(1, 0, 0)\n  move trsl(2, 0, 0)\nend"
    check(text, motion_check=lambda g: goals.append(g) or [])
    assert len(goals) <= 6  # the first passes, and the body's check for any pass


def test_after_a_loop_followed_to_its_end_the_arm_is_where_its_last_pass_left_it():
    goals = []
    check(
        "for i in 0 .. 2\n  move trsl(i, 0, 0)\nend\nmove I",
        motion_check=lambda g: goals.append(g) or [],
    )
    after = goals[-1]
    assert after.previous is not None and np.allclose(after.previous.t6[:2, 3], (2, 0))


# ---- a loop that never ends ----------------------------------------------------------------------


def test_a_goal_after_a_while_true_without_break_is_never_reached_so_only_a_warning():
    assert _found(f"while true\n  {NEAR}\nend\n{FAR}") == [("warning", 4)]


def test_a_goal_after_a_while_true_with_its_own_break_is_reached_and_refused():
    leaves = f"while true\n  {NEAR}\n  if T6.z > 0 mm\n    break\n  end\nend\n{FAR}"
    assert _found(leaves) == [("error", 7)]
    # A `break` of a loop inside it leaves only that loop.
    inner = f"while true\n  for i in 1 .. 2\n    break\n  end\nend\n{FAR}"
    assert _found(inner) == [("warning", 6)]


def test_the_names_after_an_if_are_as_the_branches_that_end_leave_them():
    # The run reaches the `print` only by the `else`, with `x` a time.
    text = "let x = 1 mm\nif T6.z > 0 mm\n  while true\n  end\nelse\n  x = 2 s\nend\nprint x + 1 mm"
    found = rclang.check(text, filename="t.rcl").errors
    assert [(d.code, d.span.line) for d in found] == [("UnitError", 8)]


def test_a_loop_that_makes_no_pass_still_has_its_body_checked():
    result = rclang.check("for i in 1 .. 0\n  print 1 mm + 1 s\nend\n", filename="t.rcl")
    assert [(d.severity, d.code, d.span.line) for d in result.diagnostics] == [
        ("error", "UnitError", 2)
    ]


def test_a_body_checked_pass_by_pass_is_not_checked_again_for_any_pass(monkeypatch):
    # nested loops whose passes are all followed and find nothing: each body is checked once
    # per pass, not once more at each level (which doubled the work at each)
    depth = 40
    heads = "".join("  " * i + "for i in 1 .. 1\n" for i in range(depth))
    tails = "".join("  " * i + "end\n" for i in reversed(range(depth)))
    text = heads + "  " * depth + "print 1\n" + tails
    blocks = []
    block = check_module._Checker.block
    monkeypatch.setattr(
        check_module._Checker, "block", lambda self, *a: blocks.append(1) or block(self, *a)
    )
    assert rclang.check(text, filename="t.rcl").ok
    assert len(blocks) <= depth + 2


def test_a_setting_an_if_makes_on_one_known_pass_is_in_force_on_that_pass_only():
    # `i == 2` is known on each pass: the lefty that cannot reach the goal is in force on pass 2,
    # the one the run stops at, and on no pass before it
    text = (
        "for i in 0 .. 3\n  if i == 2\n    config lefty\n  end\n"
        "  move PLATE * mark(3, 3) * trsl(0, i * 50 mm, -100 mm)\nend"
    )
    found = found_where_the_run_stops(text)
    assert found.notes == ("in the `for` at t.rcl:1:1, with i = 2",)


def test_what_a_known_break_leaves_unreached_on_a_pass_is_found_on_no_pass():
    # pass 4 breaks before its goal, which would be out of reach: no pass reaches it
    text = f"for i in 0 .. 9\n  if i == 4\n    break\n  end\n  {_reach('i * 100 mm')}\nend"
    assert rclang.check(text, filename="t.rcl").diagnostics == ()
    assert rclang.run(text, filename="t.rcl").ok


def test_a_goal_out_of_reach_from_a_start_not_known_is_refused_in_the_run_s_words():
    # After an `if` the check does not know where the arm starts; a joint motion's goal out of
    # reach fails at the goal all the same, and the run says so
    reach = _reach("i * 100 mm")
    text = f"for i in 0 .. 4\n  if T6.z < 0 mm\n    movej HOME\n  end\n  {reach}\nend"
    found = found_where_the_run_stops(text)
    assert found.message == run_stop(text).message
    assert found.message.endswith("`: out of reach (too far) at the goal")


def test_a_block_no_followed_pass_takes_is_still_checked():
    text = "for i in 0 .. 3\n  if i > 10\n    print 1 mm + 1 s\n  end\nend"
    found = rclang.check(text, filename="t.rcl").diagnostics
    assert [(d.severity, d.code, d.span.line) for d in found] == [("error", "UnitError", 3)]


def test_a_unit_error_only_a_pass_has_is_the_run_s_to_catch():
    # `x` becomes a time at the end of pass 0: the sum fails on the passes after it, in the run,
    # whose `try` catches it
    text = (
        "let x = 1 mm\nfor i in 0 .. 2\n  try\n    print x + 1 mm\n  except UnitError\n"
        '    print "caught"\n  end\n  x = 1 s\nend'
    )
    assert rclang.run(text, filename="t.rcl").ok
    found = [d for d in rclang.check(text, filename="t.rcl").diagnostics if d.code == "UnitError"]
    assert [(d.severity, d.span.line) for d in found] == [("warning", 4), ("warning", 8)]
    assert found[0].notes[-1] == "in the `for` at t.rcl:2:1, with i = 1"
    # uncaught, the run stops there, and the check refuses it
    bare = text.replace("  try\n", "").replace(
        '  except UnitError\n    print "caught"\n  end\n', ""
    )
    (error,) = rclang.check(bare, filename="t.rcl").errors
    assert (error.code, error.span.line) == ("UnitError", 3)


def test_what_a_procedure_called_on_a_pass_leaves_unreached_is_still_checked():
    text = "proc p(x)\n  return\n  print 1 mm + 1 s\nend\nfor i in 0 .. 2\n  p(T6.z)\nend"
    found = rclang.check(text, filename="t.rcl").diagnostics
    assert [(d.severity, d.code, d.span.line) for d in found] == [("error", "UnitError", 3)]


def test_an_index_past_a_list_s_end_on_a_pass_is_refused_as_the_run_refuses_it():
    goals = ", ".join(f"PLATE * mark({k}, 4) * trsl(0, 0, -50 mm)" for k in (2, 3, 4))
    text = f"let GOALS = [{goals}]\nfor i in 0 .. 3\n  move GOALS[i]\nend\n"
    (found,) = rclang.check(text, filename="t.rcl").errors
    stopped = run_stop(text)
    assert (found.message, found.span, found.code) == (stopped.message, stopped.span, stopped.kind)
    assert found.message == "index 3 is out of range for 3 items (0-based)"
    assert found.notes[-1] == str(stopped.frames[-1]) == "in the `for` at t.rcl:2:1, with i = 3"


def test_an_index_known_in_range_or_not_known_is_no_finding():
    assert check("let L = [1, 2, 3]\nfor i in 0 .. 2\n  print L[i]\nend\n").diagnostics == ()
    assert check("var k = 0\nlet L = [1]\nk = k + 5\nprint L[k - 5]\n").diagnostics == ()


def test_fmt_s_decimals_out_of_its_range_on_a_pass_are_refused_as_the_run_refuses_them():
    text = "for i in 10 .. 16\n  print fmt(1.5, i)\nend\n"
    (found,) = rclang.check(text, filename="t.rcl").errors
    stopped = run_stop(text)
    assert (found.message, found.span, found.code) == (stopped.message, stopped.span, stopped.kind)
    assert found.message == "`fmt` takes 0 to 15 decimals, got 16"
    assert found.notes[-1] == str(stopped.frames[-1])
