"""Programs whose run succeeds that the check, following loop passes, must not refuse: its model
of what the run knows there (a name's value, the settings in force) is the run's."""

import rclang
from rclang.lang.check import CheckResult

REACH = "const A = PLATE * mark(3, 3) * trsl(0, 0, -100 mm)\n"


def _checked(text) -> CheckResult:
    return rclang.check(text, filename="t.rcl")


def _runs(text) -> bool:
    session = rclang.Session(seed=0)
    session.execute(text, filename="t.rcl", check=False)
    session.wait()
    return True


def test_a_count_with_no_pass_leaves_its_name_at_its_first_number_as_the_run_does():
    # The run gives `i` the count's first number, 1, before finding there is no pass: the goal
    # is 100 mm over, in reach; 500 mm, the value before the loop, is not.
    text = REACH + "let i = 5\nfor i in 1 .. 0\n  print i\nend\nmove A * trsl(i * 100 mm, 0, 0)"
    assert _runs(text)
    assert _checked(text).diagnostics == ()
    # and 4, out of reach, is refused where the run fails
    far = REACH + "let i = 0\nfor i in 4 .. 3\n  print i\nend\nmove A * trsl(i * 100 mm, 0, 0)"
    (found,) = _checked(far).errors
    assert (found.code, found.span.line) == ("Unreachable", 6)


def test_a_setting_a_procedure_sets_stays_in_force_after_its_call_as_in_the_run():
    # lefty cannot reach this goal (joint 4 past its limit), the righty the call sets can
    text = (
        REACH + "proc righty_again()\n  config righty\nend\n"
        "config lefty\nrighty_again()\nmove A * trsl(0, 100 mm, 0)"
    )
    assert _runs(text)
    assert _checked(text).diagnostics == ()
    # and a tool the call makes current is the one the goal is reached with
    tool = (
        REACH + "tool GRIP = trsl(150 mm, 0, 175 mm)\nproc use_grip()\n  tool GRIP\nend\n"
        "use_grip()\nmove A * trsl(400 mm, 0, 0)"
    )
    assert _runs(tool)
    assert _checked(tool).diagnostics == ()
    assert _checked(tool.replace("use_grip()\nmove", "move")).errors  # with the peg, too far


def test_a_setting_a_procedure_may_return_before_leaves_its_goals_warnings():
    # `maybe(1)` returns before its `config lefty`: the run reaches the goal righty
    text = (
        REACH + "proc maybe(k)\n  if k > 0\n    return\n  end\n  config lefty\nend\n"
        "maybe(1)\nmove A * trsl(0, 100 mm, 0)"
    )
    assert _runs(text)
    (found,) = _checked(text).diagnostics
    assert (found.severity, found.code) == ("warning", "JointLimit")
    assert found.notes[-1].endswith("whether the `proc` at t.rcl:2:1 ran its body")


def test_a_setting_in_force_at_a_procedure_s_return_may_stay_in_force_after_its_call():
    # `grip(1)` returns with GRIP current, which reaches the goal the peg cannot
    text = (
        REACH + "tool GRIP = trsl(150 mm, 0, 175 mm)\n"
        "proc grip(k)\n  tool GRIP\n  if k > 0\n    return\n  end\n  tool PEG\nend\n"
        "grip(1)\nmove A * trsl(400 mm, 0, 0)"
    )
    assert _runs(text)
    assert _checked(text).errors == ()
    # with the arguments not known, the call is checked for any of them: the same
    unknown = text.replace("grip(1)", "grip(T6.z / 1 mm)")
    assert _runs(unknown)
    assert _checked(unknown).errors == ()


def test_a_setting_an_except_makes_is_in_force_after_the_try_only_if_it_ran():
    # the goal in the `try` is reached: its handler's lefty, which cannot reach the last goal,
    # is never set
    text = (
        REACH + "try\n  move A\n  waitfor completed\nexcept Unreachable\n  config lefty\nend\n"
        "move A * trsl(0, 100 mm, 0)"
    )
    assert _runs(text)
    (found,) = _checked(text).diagnostics
    assert (found.severity, found.code) == ("warning", "JointLimit")
    assert found.notes[-1].endswith("whether the `except` at t.rcl:5:1 ran its body")
