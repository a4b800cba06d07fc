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
