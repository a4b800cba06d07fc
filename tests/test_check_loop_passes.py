"""What the check knows of a loop's passes before the run: a `while true` without a `break` never
ends, so no run reaches what follows it."""

import rclang

FAR = "move trsl(2000 mm, 0, 300 mm) * rotx(180 deg)"
NEAR = "move PLATE * mark(3, 3) * trsl(0, 0, -100 mm)"


def _found(text):
    return [(d.severity, d.span.line) for d in rclang.check(text, filename="t.rcl").diagnostics]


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
