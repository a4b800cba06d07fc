"""One nesting rule for the check and the run: the same error at the same place for a program
nested too deeply, before any statement runs, and every program within the rule checked and run
whatever Python stack it is called from."""

import sys
import threading

import pytest

import rclang
from rclang.lang.nesting import MAX_NESTING
from tests.cli_support import rclang as rclang_cli


def _blocks(opening: str, closing: tuple[str, ...], levels: int) -> str:
    """`levels` blocks inside one another around a `print`: `opening` each block's first line,
    `closing` its last lines."""
    heads = "".join("  " * i + opening + "\n" for i in range(levels))
    tails = "".join("  " * i + line + "\n" for i in reversed(range(levels)) for line in closing)
    return heads + "  " * levels + "print 1\n" + tails


#: A program nested `levels` deep by one construct, as the rule counts: `print` and the number it
#: prints are two levels, the construct `levels - 2` around them or between them.
NESTED = {
    "sum": lambda n: "print " + " + ".join(["1"] * (n - 1)),
    "not": lambda n: "print " + "not " * (n - 2) + "true",
    "negation": lambda n: "print " + "-" * (n - 2) + "1",
    "builtin call": lambda n: "print " + "abs(" * (n - 2) + "1" + ")" * (n - 2),
    "proc call": lambda n: (
        "proc f(x)\n  return x\nend\nprint " + "f(" * (n - 2) + "1" + ")" * (n - 2)
    ),
    "list": lambda n: "print " + "[" * (n - 2) + "1" + "]" * (n - 2),
    "tuple": lambda n: "print " + "(" * (n - 2) + "1" + ",)" * (n - 2),
    "let list": lambda n: "let L = " + "[" * (n - 2) + "1" + "]" * (n - 2) + "\nprint len(L)",
    "const list": lambda n: "const L = " + "[" * (n - 2) + "1" + "]" * (n - 2) + "\nprint len(L)",
    "if": lambda n: _blocks("if true", ("end",), n - 2),
    "try": lambda n: _blocks("try", ("except", "end"), n - 2),
    "for": lambda n: _blocks("for i in 1 .. 1", ("end",), n - 2),
    "for walk": lambda n: _blocks("for x in [1]", ("end",), n - 2),
}


def _run_unchecked(text: str) -> list[str]:
    out: list[str] = []
    rclang.Session(output=out.append).execute(text, filename="deep.rcl", check=False)
    return out


@pytest.mark.parametrize("construct", NESTED)
def test_a_program_nested_as_deeply_as_the_rule_allows_is_checked_and_runs(construct):
    text = NESTED[construct](MAX_NESTING)
    assert rclang.check(text, filename="deep.rcl").ok
    assert _run_unchecked(text)


@pytest.mark.parametrize("construct", NESTED)
def test_one_level_deeper_is_the_same_error_at_the_same_place_from_check_and_run(construct):
    text = 'print "first"\n' + NESTED[construct](MAX_NESTING + 1)
    found = rclang.check(text, filename="deep.rcl").errors
    out: list[str] = []
    with pytest.raises(rclang.RclError) as stopped:
        rclang.Session(output=out.append).execute(text, filename="deep.rcl", check=False)
    assert out == []  # refused before its first statement ran
    assert [d.format() for d in found] == [stopped.value.format()]
    assert stopped.value.kind == "RuntimeError"
    assert f"nested more than {MAX_NESTING} levels deep" in stopped.value.message


def _from_deep_stack(frames: int, work):
    if frames:
        return _from_deep_stack(frames - 1, work)
    return work()


@pytest.mark.parametrize("construct", ["try", "proc call", "list"])
def test_a_program_within_the_rule_runs_from_deep_inside_the_caller_s_stack(construct):
    text = NESTED[construct](MAX_NESTING)
    limit = sys.getrecursionlimit()
    session = rclang.Session(output=lambda line: None)
    result = _from_deep_stack(200, lambda: session.run_program(text, filename="deep.rcl"))
    assert result.ok
    assert sys.getrecursionlimit() == limit  # the caller's limit, restored


def test_a_recursion_limit_the_host_sets_during_a_run_stands_after_it():
    before = sys.getrecursionlimit()
    chosen = []

    def output(line: str) -> None:
        chosen.append(sys.getrecursionlimit() + 5000)
        sys.setrecursionlimit(chosen[-1])

    try:
        session = rclang.Session(output=output)
        text = NESTED["try"](MAX_NESTING) + '\nprint "done"'
        assert _from_deep_stack(200, lambda: session.run_program(text)).ok
        assert sys.getrecursionlimit() == chosen[-1]
    finally:
        sys.setrecursionlimit(before)


def test_a_program_within_the_rule_is_checked_and_runs_in_a_thread():
    text = NESTED["try"](MAX_NESTING)
    results = []

    def work():
        results.append(_from_deep_stack(200, lambda: rclang.run(text).ok))

    thread = threading.Thread(target=work)
    thread.start()
    thread.join()
    assert results == [True]


def test_the_command_line_checks_and_runs_to_the_rule_and_refuses_past_it_in_one_message(tmp_path):
    within, past = tmp_path / "within.rcl", tmp_path / "past.rcl"
    within.write_text(NESTED["proc call"](MAX_NESTING))
    past.write_text(NESTED["proc call"](MAX_NESTING + 1))
    assert rclang_cli("run", str(within))[:2] == (0, "1\n")
    checked, ran = rclang_cli("check", str(past)), rclang_cli("run", str(past))
    assert checked[0] == ran[0] == 2 and ran[1] == ""  # refused as a check error is: nothing ran
    message = f"nested more than {MAX_NESTING} levels deep"
    assert [line for line in checked[2].splitlines() if message in line] == [
        line for line in ran[2].splitlines() if message in line
    ]
