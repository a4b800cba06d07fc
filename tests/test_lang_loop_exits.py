"""`break` leaves the innermost loop and `continue` goes on with its next iteration; outside a loop
(or across a procedure's call) each is refused by the check and the run alike; inside a `try` they
leave it without a handler; and the checker's flow facts follow the ways out."""

import pytest
from lang_support import RecordingHost, check, predeclared, run

from rclang.lang import ast
from rclang.lang import check as check_mod
from rclang.lang.errors import RclRuntimeError, UnitError
from rclang.lang.host import Finding
from rclang.lang.parser import parse, parse_text

# ---- the statements -----------------------------------------------------------------------------


def test_break_and_continue_parse_as_statements_of_their_own_located_at_their_word():
    loop = parse("while true\n  continue\n    break\nend").body[0]
    assert [type(s) for s in loop.body] == [ast.Continue, ast.Break]
    spans = [(s.span.line, s.span.col, s.span.end_col) for s in loop.body]
    assert spans == [(2, 3, 11), (3, 5, 10)]


def test_break_leaves_only_the_innermost_loop():
    out, _ = run(
        "for i in 1 .. 3\n  for j in 1 .. 3\n    if j > i\n      break\n    end\n"
        '    print i, j\n  end\nend\nprint "after"'
    )
    assert out == ["1 1", "2 1", "2 2", "3 1", "3 2", "3 3", "after"]
    out, _ = run(
        "let n = 0\nwhile n < 3\n  n = n + 1\n  while true\n    break\n  end\nend\nprint n"
    )
    assert out == ["3"]


@pytest.mark.parametrize(
    "head",
    ["for i in 1 .. 5", "for i in [1, 2, 3, 4, 5]", "let i = 0\nwhile i < 5\n  i = i + 1"],
    ids=["count", "walk", "while"],
)
def test_continue_skips_the_rest_of_one_iteration_and_the_loop_goes_on(head):
    out, _ = run(f"{head}\n  if mod(i, 2) == 0\n    continue\n  end\n  print i\nend\nprint i")
    assert out == ["1", "3", "5", "5"]


@pytest.mark.parametrize(
    ("head", "limit", "kept"),
    [("for h in [10 mm, 20 mm, 30 mm]", "20 mm", "20 mm"), ("for h in 10 .. 30", "20", "20")],
)
def test_a_for_name_after_a_break_keeps_the_item_it_broke_at(head, limit, kept):
    out, _ = run(f"{head}\n  if h >= {limit}\n    break\n  end\nend\nprint h")
    assert out == [kept]


def test_a_break_in_a_procedure_leaves_the_procedure_s_own_loop_and_the_caller_s_goes_on():
    out, _ = run(
        "proc first_over(L, limit)\n  for x in L\n    if x > limit\n      break\n    end\n  end\n"
        "  return x\nend\nfor k in 1 .. 3\n  print first_over([1, 2, 3, 4], k)\nend"
    )
    assert out == ["2", "3", "4"]


# ---- outside a loop -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "line", "in_proc"),
    [
        ('print "first"\nbreak', 2, False),
        ('print "first"\nif 1 > 0\n  continue\nend', 3, False),
        ('print "first"\ntry\n  break\nexcept\n  print "caught"\nend', 3, False),
        ('print "first"\nproc p()\n  break\nend\nwhile true\n  p()\nend', 3, True),
        ('print "first"\nfor i in 1 .. 2\n  proc p()\n    continue\n  end\n  p()\nend', 4, True),
    ],
    ids=["top", "branch", "try", "proc-called-in-a-loop", "proc-declared-in-a-loop"],
)
def test_a_break_or_continue_outside_a_loop_is_refused_by_the_check_and_the_run_alike(
    text, line, in_proc
):
    (found,) = check(text).errors
    with pytest.raises(RclRuntimeError) as raised:
        run(text)
    err = raised.value
    assert (found.message, found.span, found.hint) == (err.message, err.span, err.hint)
    assert found.span.line == line
    word = "break" if "break" in text else "continue"
    assert found.message == f"`{word}` outside a loop"
    assert "`return` leaves" in found.hint
    assert ("never one around its call" in found.hint) == in_proc


def test_a_break_outside_a_loop_is_refused_before_any_statement_runs():
    host = RecordingHost()
    with pytest.raises(RclRuntimeError, match="outside a loop"):
        run("move PLATE\nprint 1\nbreak", host)
    assert host.requests == []


# ---- inside `try` -------------------------------------------------------------------------------


def test_break_and_continue_leave_a_try_and_no_handler_runs():
    out, _ = run(
        "for i in 1 .. 3\n  try\n    if i == 1\n      continue\n    end\n    if i == 2\n"
        '      break\n    end\n  except\n    print "handled"\n  end\nend\nprint i'
    )
    assert out == ["2"]


def test_a_break_out_of_a_try_neither_waits_for_nor_cancels_the_motion_queued():
    host = RecordingHost()
    out, _ = run(
        'while true\n  try\n    move PLATE\n    break\n  except\n    print "handled"\n  end\nend\n'
        "print 1",
        host,
    )
    assert out == ["1"] and len(host.requests) == 1 and host.waits == []


# ---- the checker's flow facts -------------------------------------------------------------------


def test_statements_after_a_break_are_checked_but_give_the_names_no_type():
    text = "let x = 1 mm\nfor i in 1 .. 3\n  x = 2 deg\n  break\n  x = 3 mm\nend\nprint x + 1 deg"
    assert check(text).ok
    out, _ = run(text)
    assert out == ["3 deg"]
    dead = "for i in 1 .. 3\n  break\n  print 1 mm + 1 deg\nend"
    assert [d.code for d in check(dead).errors] == ["UnitError"]
    assert not [d for d in check(dead).warnings if "unreachable" in d.message]


def test_after_a_loop_a_name_has_the_type_it_had_at_a_break_as_well():
    text = (
        "let x = 1 mm\nwhile true\n  x = 2 deg\n  if x > 1 deg\n    break\n  end\n  x = 1 mm\n"
        "end\nprint x + 1 mm"
    )
    assert check(text).ok  # a length or an angle: left to the run
    with pytest.raises(UnitError):
        run(text)


def test_a_branch_that_leaves_the_loop_takes_no_part_in_the_types_after_its_if():
    text = (
        "let x = 1 mm\nfor i in 1 .. 3\n  if i == 2\n    x = 2 deg\n    break\n  end\n"
        "  print x + 1 deg\nend"
    )
    (found,) = check(text).errors
    assert (found.code, found.span.line) == ("UnitError", 7)
    with pytest.raises(UnitError) as raised:
        run(text)
    assert raised.value.span == found.span


def _no_calibration(g):
    if g.verb == "pmove":
        yield Finding("error", "no calibration", "NotCalibrated")


def _calibration_findings(text):
    found = check(text, motion_check=_no_calibration).diagnostics
    return [(d.severity, d.span.line) for d in found if d.code == "NotCalibrated"]


def test_a_calibrate_after_a_break_in_its_loop_does_not_count_as_surely_run():
    searched = "while true\n  if T6.z > 0 mm\n    break\n  end\n  calibrate using PEG on PLATE\n"
    assert _calibration_findings(f"{searched}end\npmove PLATE") == [("warning", 7)]
    # in the body, after the `calibrate`: reached only once it ran
    assert _calibration_findings(f"{searched}  pmove PLATE\nend") == []
    never = "for i in 1 .. 2\n  break\n  calibrate using PEG on PLATE\nend\npmove PLATE"
    assert _calibration_findings(never) == [("error", 5)]


def _unwaited(text):
    return [d for d in check(text).diagnostics if "queues and returns at once" in d.message]


@pytest.mark.parametrize(
    ("body", "warned"),
    [
        ("    move PLATE\n    if T6.z > 0 mm\n      break\n    end\n    waitfor completed", True),
        ("    move PLATE\n    if T6.z > 0 mm\n      continue\n    end\n    waitfor completed",
         True),
        ("    move PLATE\n    waitfor completed\n    break", False),
        ("    for k in 1 .. 2\n      move PLATE\n      break\n    end\n    waitfor completed",
         False),
        ("    for k in 1 .. 2\n      move PLATE\n      if k == 1\n        continue\n      end\n"
         "      waitfor completed\n    end", True),
        ("    while not last.ok\n      move PLATE\n      if T6.z > 0 mm\n"
         "        break\n      end\n    end", True),
        ("    while not last.ok\n      move PLATE\n      if T6.z > 0 mm\n"
         "        continue\n      end\n    end", False),
    ],
)  # fmt: skip
def test_a_try_left_by_a_break_or_continue_with_its_motion_queued_warns_as_at_its_end(body, warned):
    found = _unwaited(f"for i in 1 .. 3\n  try\n{body}\n  except Collision\n  end\nend")
    assert bool(found) == warned
    if warned:
        assert found[0].severity == "warning" and "`waitfor completed`" in found[0].hint


def test_the_warning_for_a_try_left_by_a_break_names_it_and_a_return_is_a_way_out_too():
    (found,) = _unwaited(
        "while true\n  try\n    move PLATE\n    if T6.z > 0 mm\n      break\n    end\n"
        "    waitfor completed\n  except Collision\n  end\nend"
    )
    assert found.span.line == 3
    assert "after the `break` at line 5 leaves this `try`" in found.message
    assert found.hint == "wait for it before the `break`: `waitfor completed`"
    (returned,) = _unwaited(
        "proc p()\n  try\n    move PLATE\n    if T6.z > 0 mm\n      return 1\n    end\n"
        "    waitfor completed\n  except Collision\n  end\nend\np()"
    )
    assert "after the `return` at line 5 leaves this `try`" in returned.message


def test_the_warning_names_the_break_by_its_line_in_a_piped_stream():
    text = (
        "while true\n  try\n    move PLATE\n    if T6.z > 0 mm\n      break\n    end\n"
        "    waitfor completed\n  except Collision\n  end\nend"
    )
    program = parse_text(text, "<repl>", first_line=10).program
    (found,) = [
        d
        for d in check_mod.check(program, predeclared=predeclared()).diagnostics
        if "queues and returns at once" in d.message
    ]
    assert "after the `break` at line 14 leaves this `try`" in found.message
