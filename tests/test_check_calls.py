"""What the check knows of a procedure's calls before the run: a call whose arguments it knows is
followed, its body checked with its parameters bound to them, at the call's place in the run's
order, a finding there noted with the call as the run notes it."""

import pytest
from lang_support import check, found_where_the_run_stops

import rclang

APPROACH = "proc approach_at(P, depth)\n  move P * trsl(0, 0, -depth)\nend\n"
NEAR = "PLATE * mark(3, 3)"
FAR = "PLATE * mark(3, 3) * trsl(2000 mm, 0, -100 mm)"


def _recorded(text) -> list:
    goals = []
    check(text, motion_check=lambda g: goals.append(g) or [])
    return goals


def test_a_call_whose_goal_is_out_of_reach_is_refused_noting_the_call():
    text = f"{APPROACH}approach_at({NEAR}, 30 mm)\napproach_at({FAR}, 30 mm)"
    found = found_where_the_run_stops(text)
    assert found.code == "Unreachable" and found.span.line == 2
    assert found.notes[-1] == "in approach_at, called at t.rcl:5:1"


def test_a_mark_off_the_grid_made_of_a_call_s_arguments_is_refused_noting_the_call():
    text = "proc at(i, j)\n  move PLATE * mark(i, j) * trsl(0, 0, -30 mm)\nend\nat(3, 3)\nat(7, 0)"
    found = found_where_the_run_stops(text)
    assert found.message == "mark index i=7 is outside 0..6"
    assert found.notes == ("in at, called at t.rcl:5:1",)


def test_a_call_on_a_pass_of_a_followed_loop_notes_the_call_then_the_pass():
    text = (
        "proc down(P)\n  approach_at(P, 100 mm)\nend\n"
        f"{APPROACH}for i in 0 .. 4\n  down({NEAR} * trsl(i * 100 mm, 0, 0))\nend"
    )
    found = found_where_the_run_stops(text)
    assert found.notes[-3:] == (
        "in approach_at, called at t.rcl:2:3",
        "in down, called at t.rcl:8:3",
        "in the `for` at t.rcl:7:1, with i = 4",
    )


def test_a_call_with_an_argument_not_known_is_not_followed_so_no_error_from_the_others():
    # `dx` undoes the far offset; the check cannot know it, and does not guess.
    visit = "proc visit(P, dx)\n  move P * trsl(-dx, 0, 0)\nend\n"
    text = f"{visit}let dx = 2000 mm + T6.z * 0\nvisit({FAR}, dx)"
    assert rclang.check(text, filename="t.rcl").diagnostics == ()
    assert rclang.run(text, filename="t.rcl").ok
    # with both known, the call's goal is checked
    (goal,) = _recorded(f"{visit}visit({NEAR} * trsl(0, 0, -100 mm), 0 mm)")
    assert goal.span.line == 2 and goal.t6 is not None


def test_a_recursive_procedure_is_followed_a_few_calls_deep_then_for_any_argument():
    text = (
        "proc down(n)\n  if n > 0\n    move PLATE * mark(3, 3) * trsl(n * 300 mm, 0, -100 mm)\n"
        "    down(n - 1)\n  end\nend\ndown(5)"
    )
    # Its first call's goal is out of reach; the run stops there, and a branch may not run.
    found = found_where_the_run_stops(text, severity="warning")
    assert found.notes[-1] == "in down, called at t.rcl:7:1"
    goals = _recorded(text.replace("down(5)", "down(1000)"))
    assert 1 <= len(goals) <= rclang.lang.check.RECURSION_FOLLOWED


@pytest.mark.parametrize(
    ("setting", "seen"),
    [
        ("config lefty", lambda s: s.config[0] == "lefty" and s.config_span.line == 3),
        ("tool TIP", lambda s: s.tool_name == "TIP" and s.tool[2, 3] == 200),
        ("speed 50 mm/s", lambda s: s.speed_mm_s == 50),
    ],
    ids=["config", "tool", "speed"],
)
def test_a_setting_a_followed_call_changes_is_in_force_after_it(setting, seen):
    text = (
        f"tool TIP = trsl(0, 0, 200 mm)\nproc setup(P)\n  {setting}\n  move P\nend\n"
        f"setup({NEAR} * trsl(0, 0, -300 mm))\nmove {NEAR} * trsl(0, 0, -250 mm)"
    )
    goals = _recorded(text)
    after = goals[-1]
    assert after.span.line == 7 and seen(after.settings)
    # and from where the call's motion left the arm
    assert after.previous is goals[0]


def test_a_try_around_a_followed_call_that_catches_its_kind_makes_its_finding_a_warning():
    text = (
        f"{APPROACH}try\n  approach_at({FAR}, 30 mm)\n  waitfor completed\nexcept Unreachable\nend"
    )
    (found,) = rclang.check(text, filename="t.rcl").diagnostics
    assert found.severity == "warning" and found.code == "Unreachable"
    assert found.notes[-1] == "in approach_at, called at t.rcl:5:3"


def test_a_call_nested_in_its_own_arguments_is_valued_once_per_level(monkeypatch):
    # asking each call's value evaluated every call inside it first: quadratic in the nesting
    from rclang.lang.evaluate import Evaluator

    depth = 60
    text = "proc f(x)\n  return x\nend\nprint " + "f(" * depth + "1" + ")" * depth + "\n"
    evaluated = []
    evaluate = Evaluator.eval
    monkeypatch.setattr(
        Evaluator, "eval", lambda self, *a, **k: evaluated.append(1) or evaluate(self, *a, **k)
    )
    assert rclang.check(text, filename="t.rcl").ok
    assert len(evaluated) <= 4 * depth


# ---- handlers no run reaches -------------------------------------------------------------------

#: A goal joint 4 reaches only with the wrist flipped (as programs/fallback.rcl finds), and one
#: the default configuration reaches.
NEEDS_FLIP = "PLATE * mark(0, 1) * trsl(0, 0, -80 mm)"
EITHER = "PLATE * mark(3, 3) * trsl(0, 0, -80 mm)"
FALLBACK = (
    "proc visit(goal)\n"
    "  try\n"
    "    move goal\n"
    "    waitfor completed\n"
    "  except JointLimit\n"
    "    move goal config flip\n"
    "    waitfor completed\n"
    "  end\n"
    "end\n"
)


def _checked(text):
    return rclang.check(text, filename="t.rcl").diagnostics


def test_a_handler_no_run_reaches_on_a_call_has_its_goals_unchecked():
    # for the first call the move succeeds: its flipped retry, which would fail, never runs
    flipped_fails = FALLBACK + f"visit({EITHER})\n"
    assert [d.span.line for d in _checked(flipped_fails) if d.span.line == 6] == []


def test_a_handler_the_body_s_foreseen_failure_reaches_is_checked():
    text = FALLBACK.replace("move goal config flip", "move goal * trsl(3 m, 0, 0)")
    found = _checked(text + f"visit({NEEDS_FLIP})\n")
    assert ("warning", "JointLimit", 3) in [(d.severity, d.code, d.span.line) for d in found]
    assert ("Unreachable", 6) in [(d.code, d.span.line) for d in found]


def test_a_handler_after_a_motion_the_check_cannot_foresee_is_checked():
    # a guarded move ends wherever its guard stops it: the handler may run
    text = (
        f"try\n  move {EITHER} until force z < -5 N\n  move {EITHER} * trsl(3 m, 0, 0)\n"
        f"except Unreachable\n  move {EITHER} * trsl(0, 3 m, 0)\nend\n"
    )
    assert 5 in [d.span.line for d in _checked(text)]


def test_a_handler_no_run_reaches_still_has_its_names_and_units_checked():
    text = FALLBACK.replace("move goal config flip", "print 1 mm + 1 s") + f"visit({EITHER})\n"
    assert [(d.code, d.span.line) for d in _checked(text)] == [("UnitError", 6)]
