"""The static pass: names, units, arity, kinds, and the motion hook's findings placed by policy."""

import numpy as np
import pytest
from lang_support import RecordingHost, check, predeclared, run

from rclang.lang.check import check as check_program
from rclang.lang.errors import RclError, RclRuntimeError, RclSyntaxError, UnitError, did_you_mean
from rclang.lang.host import Finding
from rclang.lang.library import JOINTS, Builtin
from rclang.lang.parser import parse
from rclang.lang.values import LENGTH, TIME, Joints, Quantity


def _codes(text, **kw):
    return [(d.severity, d.code, d.span.line) for d in check(text, **kw).diagnostics]


def _found_as_the_run_raises(text, raises=RclError, among="errors"):
    """The check's one finding (`among` its errors or all its diagnostics), asserted to carry
    the message, span and kind of the error the run raises (of type `raises`)."""
    (found,) = getattr(check(text), among)
    with pytest.raises(raises) as run_error:
        run(text)
    assert (found.message, found.span, found.code) == (
        run_error.value.message,
        run_error.value.span,
        run_error.value.kind,
    )
    return found


def test_clean_program_has_no_findings():
    assert check("const A = trsl(1, 2, 3)\nmove PLATE * A\nprint A.p").diagnostics == ()


def test_unknown_name_suggests_the_nearest():
    (d,) = check("const TABLE = trsl(1, 2, 3)\nprint TABEL").diagnostics
    assert d.code == "NameError" and "`TABLE`" in d.hint


@pytest.mark.parametrize(
    ("text", "written", "hint"),
    [
        ("move A speed 5 cm/s", "5 cm/s", "speeds are in mm/s, m/s, deg/s or rad/s: `50 mm/s`, or `5 cm / 1 s`"),
        ("speed 2 * 1 rad/ms", "1 rad/ms", "speeds are in mm/s, m/s, deg/s or rad/s: `57295.8 deg/s`, or `1 rad / 1 ms`"),
        ("print 3 N/mm", "3 N/mm", "divide two quantities: `3 N / 1 mm`"),
    ],
)  # fmt: skip
def test_a_unit_after_a_slash_the_language_lacks_is_an_unknown_unit_with_the_quantity(
    text, written, hint
):
    (d,) = check("const A = trsl(500 mm, 0, 300 mm) * rotx(180 deg)\n" + text).diagnostics
    unit = written.split(" ")[1]
    assert (d.severity, d.code, d.message) == ("error", "NameError", f"unknown unit `{unit}`")
    assert (d.span.text(), d.hint) == (written, hint)


def test_a_name_after_a_slash_is_divided_by_when_it_is_declared():
    assert check("let s = 2\nprint 5 cm/s").diagnostics == ()


def test_redeclaring_a_predeclared_name_is_an_error_with_a_hint():
    for name in ("PLATE", "mark", "PEG", "HOME"):
        (d,) = check(f"const {name} = trsl(1, 2, 3)").diagnostics
        assert d.is_error and d.hint, name


def test_reserved_names_cannot_be_declared():
    for name in ("T6", "BASE", "WORLD", "I"):
        assert _codes(f"let {name} = 1") == [("error", "NameError", 1)]


def test_unit_errors_in_constants_and_builder_slots():
    assert _codes("const D = 3 mm\nlet x = D + 2 s\nlet y = rotx(3 mm)") == [
        ("error", "UnitError", 2),
        ("error", "UnitError", 3),
    ]


def test_guard_units_are_checked():
    assert _codes("move PLATE until force z < 3 mm") == [("error", "UnitError", 1)]


def test_proc_body_is_checked_with_the_arguments_types():
    src = "proc p(a)\n  print a + 1 mm\nend\np(2 mm)\np(2 deg)"
    (d,) = check(src).diagnostics
    assert d.code == "UnitError" and d.span.line == 2 and "called at test.rcl:5:1" in d.notes[0]


def test_arity_of_builtins_and_procs():
    assert _codes("print trsl(1, 2)\nproc p(a)\nend\np(1, 2)") == [
        ("error", "TypeError", 1),
        ("error", "TypeError", 4),
    ]


def test_assigning_a_const_is_an_error():
    assert _codes("const A = 1\nA = 2")[0][:1] == ("error",)


def test_unknown_except_kind_and_uncatchable_kinds():
    src = "try\n  print 1\nexcept Unreachabel\n  print 2\nexcept StepLimit\n  print 3\nend"
    assert [d.span.line for d in check(src).errors] == [3, 5]


def test_an_unknown_except_kind_suggests_the_nearest_or_lists_them_all():
    near, far = check("try\n  print 1\nexcept Unreachabel\nend\ntry\nexcept Zzz\nend").errors
    assert near.message == "unknown error kind `Unreachabel`" and "`Unreachable`" in near.hint
    assert far.hint.startswith("kinds: ") and "Unreachable" in far.hint


@pytest.mark.parametrize(
    "words", ["righty, lefty", "auto, righty", "above, below", "righty, righty", "flip, noflip"]
)
def test_conflicting_config_words_are_refused_before_running_as_when_run(words):
    (d,) = check(f"config {words}").errors
    with pytest.raises(RclRuntimeError) as run_error:
        run(f"config {words}")
    assert d.message == run_error.value.message and d.span.line == 1


def test_pos_equation_needs_t6_once():
    assert _codes("pos P : PEG = PLATE")[0][0] == "error"
    assert _codes("pos P : T6 * PEG = PLATE") == []


def test_motion_hook_gets_known_goals_and_findings_follow_policy():
    seen = []

    def hook(g):
        seen.append(g)
        yield Finding("error", "out of reach", "Unreachable", "move it closer")

    src = (
        "const FAR = trsl(3 m, 0, 0)\nmove FAR\n"
        "try\n  move FAR\nexcept Unreachable\n  print 1\nend\n"
        "if true\n  move FAR\nend\n"
        "let i = 2\nwhile i < 3\n  i = i + 1\nend\nmove PLATE * mark(i, 0)\n"
    )
    result = check(src, motion_check=hook)
    assert [(d.severity, d.span.line) for d in result.diagnostics] == [
        ("error", 2),
        ("warning", 4),
        ("warning", 9),
    ]
    np.testing.assert_allclose(seen[0].t6[:3, 3], [3000 + 0, 0, -175])
    assert seen[0].certain and not seen[1].certain and "Unreachable" in seen[1].caught


def test_a_known_movej_target_is_evaluated_once_by_the_static_pass():
    calls = []

    def pose_of_the_arm():
        calls.append(1)
        return Joints(np.radians([0.0, -90.0, 180.0, 0.0, 0.0, 0.0]))

    names = {**predeclared(), "READY": Builtin("READY", ((),), JOINTS, pose_of_the_arm, "")}
    seen = []
    found = check_program(
        parse("movej READY()", "test.rcl"),
        predeclared=names,
        motion_check=lambda g: seen.append(g) or (),
    )
    assert found.diagnostics == () and len(calls) == 1
    np.testing.assert_allclose(seen[0].joints_rad, np.radians([0, -90, 180, 0, 0, 0]))


@pytest.mark.parametrize(
    ("around", "severity"),
    [
        ("{}", "error"),
        ("if PLATE.z > 0 mm\n{}\nend", "warning"),
        ("try\n{}\nexcept\nend", "warning"),
    ],
)
@pytest.mark.parametrize(
    "refused",
    [
        "print [1, 2][1.5]",
        "print mark(1.5, 2)",
        "for k in 1 .. 2.5\nend",
        "movej (1, 2, 3 mm, 4, 5, 6)",
    ],
)
def test_a_known_value_the_run_refuses_is_an_error_or_a_warning_by_one_rule(
    refused, around, severity
):
    """The expressions' refusals (an index, a builtin's argument) and the statements' (a `for`'s
    end, a `movej` target) alike: an error where the statement surely runs, else a warning."""
    (found,) = check(around.format(refused)).diagnostics
    assert found.severity == severity


def _no_calibration(g):
    if g.verb == "pmove":
        yield Finding("error", "no calibration", "NotCalibrated")


@pytest.mark.parametrize(
    ("src", "findings"),
    [
        ("calibrate using PEG on PLATE\npmove PLATE", []),
        ("calibrate using PEG on PLATE\nif 1 > 0\n  pmove PLATE\nend", []),
        (
            "try\n  pmove PLATE\nexcept NotCalibrated\n  calibrate using PEG on PLATE\n"
            "  pmove PLATE\nend",
            [("warning", "NotCalibrated", 2)],  # the first, caught; not the one after calibrate
        ),
        ("proc go()\n  calibrate using PEG on PLATE\n  pmove PLATE\nend\ngo()", []),
    ],
)
def test_no_calibration_in_the_store_is_no_finding_where_a_calibrate_surely_ran_first(
    src, findings
):
    assert _codes(src, motion_check=_no_calibration) == findings


@pytest.mark.parametrize(
    "src",
    [
        "if 1 > 0\n  calibrate using PEG on PLATE\nend\npmove PLATE",
        "for i in 1 .. 2\n  calibrate using PEG on PLATE\nend\npmove PLATE",
        "calibrate using PEG on PLATE dry\npmove PLATE",
    ],
)
def test_no_calibration_is_a_warning_where_a_calibrate_may_run_first_and_an_error_else(src):
    found = check(src, motion_check=_no_calibration).diagnostics
    if " dry" in src:
        assert [(d.severity, d.code) for d in found] == [("error", "NotCalibrated")]
    else:
        assert [(d.severity, d.code, d.span.line) for d in found] == [
            ("warning", "NotCalibrated", 4)
        ]
        assert "may not run" in found[0].hint
    assert _codes("pmove PLATE", motion_check=_no_calibration) == [("error", "NotCalibrated", 1)]


def test_pmove_with_a_user_tool_warns():
    src = "tool G = trsl(0, 0, 100 mm)\ntool G\npmove PLATE"
    assert _codes(src) == [("warning", "NotCalibrated", 3)]


def _messages(text):
    return [(d.span.line, d.message) for d in check(text).diagnostics]


def test_an_assignment_gives_the_name_the_dimension_of_the_product():
    found = _messages("let x = 1 mm\nx = x * x\nprint x + 1 mm * 1 mm\nprint x + 1 mm")
    assert found == [
        (2, "`x` was a length (mm) and now gets a quantity in mm²"),
        (4, "cannot add a quantity in mm² and a length (mm)"),
    ]


def test_quotients_and_scaled_vectors_keep_exact_dimensions():
    found = _messages("let y = 2 mm / 1 s\nprint y + 1 mm\nlet w = vec(1, 2, 3) * 2 mm\nprint w.x")
    assert found == [(2, "cannot add a speed (mm/s) and a length (mm)")]
    assert _messages("let w = vec(1, 2, 3) / 2 s\nprint w.x + 1 mm") == [
        (2, "cannot add a speed (mm/s) and a length (mm)")
    ]


def test_a_dimension_that_differs_between_branches_is_left_to_the_run():
    branch = "let x = 1 mm\nif x > 0 mm\n  x = x * x\nend\nprint x + 1"
    assert [line for line, _ in _messages(branch)] == [3]
    both = "let x = 1 mm\nif x > 0 mm\n  x = 2 mm\nelse\n  x = 3 mm\nend\nprint x + 1"
    assert _messages(both)[-1] == (7, "cannot add a length (mm) and a number")


@pytest.mark.parametrize(
    "text",
    [
        "let L = [1 mm, 2 mm]\nprint L[0] + 1 s",
        "print (1 mm, 2 cm)[1] + 1 s",
        "let L = [[1 mm], [2 mm, 3 mm]]\nlet M = L[1]\nprint M[len(M) - 1] + 1 s",
        "print PLATE.rpy[0] + 1 mm",
        "proc f(L)\n  print L[0] + 1 s\nend\nf([1 mm, 2 mm])",
    ],
)
def test_an_item_of_a_sequence_whose_items_agree_is_typed_and_found_in_the_run_s_words(text):
    found = _found_as_the_run_raises(text, UnitError, among="diagnostics")
    assert found.code == "UnitError"


@pytest.mark.parametrize(
    "text",
    [
        "let L = [1 mm, 2 s]\nprint L[1] + 1 s",
        "let L = [1 s, [2 s]]\nprint L[0] + 1 s",
        "var L = [1 mm]\nif PLATE.z > 0 mm\n  L = [1 s]\nend\nprint L[0] + 1 s",
        "let L = []\nprint len(L)",
    ],
)
def test_a_sequence_whose_items_differ_leaves_its_items_to_the_run(text):
    assert check(text).diagnostics == ()
    run(text)


def test_a_known_list_of_one_dimension_types_its_items_as_a_declared_list_does():
    values = {"L": [Quantity(1.0, LENGTH), Quantity(2.0, LENGTH)], "M": [1.0, Quantity(1.0, TIME)]}
    found = check_program(
        parse("print L[1] + 1 s\nprint M[1] + 1 s", "test.rcl"), predeclared=values
    )
    assert [(d.span.line, d.message) for d in found.diagnostics] == [
        (1, "cannot add a length (mm) and a time (s)")
    ]


def test_a_dimension_changed_in_a_loop_is_unknown_after_it():
    loop = "let x = 1\nfor i in 1 .. 3\n  x = x * 1 mm\nend\nprint x + 1"
    assert _messages(loop) == [(3, "`x` was a number and now gets a length (mm)")]
    with pytest.raises(UnitError, match="cannot add a quantity in mm³ and a number"):
        run(loop)


@pytest.mark.parametrize(
    ("assignments", "message"),
    [
        ("hold G = trsl(0, 0, 5 mm)\nG = 5", "`G` was a pose and now gets a number"),
        ("let n = 5\nn = trsl(0, 0, 5 mm)", "`n` was a number and now gets a pose"),
        ("var P = PLATE\nP = 2 mm", "`P` was a pose and now gets a length (mm)"),
        ('let s = "a"\ns = true', "`s` was a string and now gets a boolean"),
    ],
)
def test_an_assignment_that_changes_the_kind_of_a_name_is_warned_about_as_a_type_error(
    assignments, message
):
    (warning,) = check(assignments).diagnostics
    assert (warning.severity, warning.span.line, warning.message) == ("warning", 2, message)
    assert warning.code == "TypeError"
    first, second = assignments.split("\n")
    assert not check(f"{first}\nlet other ={second.split('=', 1)[1]}").diagnostics


@pytest.mark.parametrize(
    ("handler", "noted"),
    [("except UnitError as e", True), ("except", True), ("except Error", True),
     ("except TypeError", False)],
)  # fmt: skip
def test_a_unit_error_found_before_the_run_stays_an_error_in_a_try_with_a_note_when_it_catches_it(
    handler, noted
):
    src = f'try\n  print 10 mm + 5 deg\n{handler}\n  print "caught"\nend'
    (error,) = check(src).diagnostics
    assert (error.severity, error.code, error.span.line) == ("error", "UnitError", 2)
    note = "a `try` catches only what happens at run time; this is found before the program runs"
    assert (note in error.notes) is noted
    assert note not in check("print 10 mm + 5 deg\ntry\n  print 1\nexcept\n  print 2\nend").format()


_TOUCH = "var SURFACE = PLATE * mark(1, 1)\npos TOUCH : T6 * PEG = SURFACE * rotx(180 deg)\n"


def test_a_position_combined_with_an_offset_warns_and_hints_an_equation_that_parses():
    (d,) = check(_TOUCH + "move TOUCH * trsl(0, 0, 30 mm)").diagnostics
    assert d.severity == "warning" and d.span.line == 3 and "flange pose `T6`" in d.message
    equation = d.hint.split("`")[1]
    assert equation == "pos NEAR_TOUCH : T6 * PEG = SURFACE * rotx(180 deg) * trsl(0, 0, 30 mm)"
    assert check(_TOUCH + equation + "\nmove NEAR_TOUCH").diagnostics == ()


def test_a_position_moved_to_on_its_own_or_with_approach_does_not_warn():
    assert check(_TOUCH + "move TOUCH\nmove TOUCH approach 30 mm\nprint TOUCH.p").diagnostics == ()
    assert [d.span.col for d in check(_TOUCH + "print inv(BASE) * TOUCH").diagnostics] == [19]


def test_a_known_movej_goal_of_the_wrong_length_is_an_error_before_running():
    from rclang.api import check as api_check
    from rclang.lang import check as check_mod
    from rclang.lang import parser

    for goal, n in (("(195, -110)", 2), ("joints(1, 2, 3)", 3), ("(1, 2, 3, 4, 5, 6, 7)", 7)):
        (d,) = api_check(f"movej {goal}\n").diagnostics
        assert d.is_error and d.code == "TypeError" and d.span.col == 1
        assert d.message == f"`movej` needs 6 joint values (this arm has 6 joints), got {n}"
    program = parser.parse("movej (0, 0, 0, 0, 0, 0)\n", "t.rcl")
    (d,) = check_mod.check(program, joint_count=7).diagnostics
    assert "needs 7 joint values" in d.message
    caught = api_check("let q = (195, -110)\ntry\n  movej q\nexcept\nend\n")
    assert [d.severity for d in caught.diagnostics] == ["warning"]


def test_a_known_motion_number_out_of_range_is_an_error_and_a_warning_where_it_may_not_run():
    assert _codes("speed 0 mm/s\nstop -3 s\nmove PLATE approach -1 mm") == [
        ("error", "RuntimeError", 1),
        ("error", "RuntimeError", 2),
        ("error", "RuntimeError", 3),
    ]
    assert _codes("const T = -5 ms\nif true\n  transition T\nend") == [
        ("warning", "RuntimeError", 3)
    ]
    assert _codes("proc p(s)\n  speed s\nend\nconst s = -1 mm/s\np(5 mm/s)") == []


def test_a_second_let_of_a_name_in_one_scope_is_an_error_that_hints_at_assignment():
    (d,) = check("let x = 5 mm\nlet x = 6 mm").diagnostics
    assert (d.code, d.span.line, d.message) == ("NameError", 2, "`x` is already declared at line 1")
    assert d.hint == "assign with `x = 6 mm` instead"
    loops = "for k in 1 .. 2\n  let e = k\nend\nfor k in 1 .. 2\n  let e = k\nend"
    assert _codes(loops) == [("error", "NameError", 5)]
    assert _codes("proc p(a)\n  let y = a\nend\np(1)\np(2)") == []


def test_checking_a_goal_with_an_infinite_value_prints_no_numpy_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = check("const N = 1e308 * 10\nmove trsl(N, 0, 0) * rotx(N)")
    assert result.ok


def test_a_procedure_declared_inside_a_procedure_never_called_is_checked_without_a_crash():
    result = check("proc f()\n  proc g()\n    print nope\n  end\nend")
    (error,) = result.errors
    assert (error.span.line, error.message) == (3, "unknown name `nope`")


@pytest.mark.parametrize("decl", ["proc f(a, b, a)\nend", "func f(a, a) = trsl(0, 0, 0)"])
def test_a_parameter_named_twice_is_an_error_of_the_parse_so_the_repl_sees_it_too(decl):
    with pytest.raises(RclSyntaxError, match="`f` names its parameter `a` twice") as e:
        parse(decl)
    assert (e.value.span.line, e.value.span.col) == (1, 6)


def test_a_func_that_calls_itself_through_another_is_checked_without_a_crash():
    src = "func F(t) = trsl(0, 0, 1 mm)\nfunc G(t) = F(t) * G(t)\nprint G(1 s)"
    result = check(src)
    assert [d.message for d in result.errors] == ["unknown function `G`"]


@pytest.mark.parametrize(
    ("src", "message"),
    [
        ("print max(3)", "`max` takes 2 or more arguments, got 1"),
        ("print round(1, 2)", "`round` takes 1 argument, got 2"),
        ("print mod(7)", "`mod` takes 2 arguments, got 1"),
        ("print trsl(1, 2)", "`trsl` takes 1 or 3 arguments, got 2"),
        ("proc f(a)\nend\nf(1, 2)", "`f` takes 1 argument, got 2"),
        (
            "pos P : T6 = PLATE\nupdate PLATE from P",
            "`PLATE` is provided by the cell and cannot be updated",
        ),
    ],
)
def test_arity_and_kind_messages_say_what_is_accepted_in_plain_words(src, message):
    assert [d.message for d in check(src).errors] == [message]


@pytest.mark.parametrize(
    ("src", "message"),
    [
        ("const C = 1\nC = 2", "`C` is a `const` and cannot be assigned"),
        ("PLATE = trsl(0, 0, 0)", "`PLATE` is provided by the cell and cannot be assigned"),
        ("floor = 3", "`floor` is a built-in function and cannot be assigned"),
        ("proc p()\nend\np = 1", "`p` is a procedure and cannot be assigned"),
        ("let floor = 2", "`floor` is a built-in function and cannot be redeclared"),
        ("var PLATE = 2", "`PLATE` is provided by the cell and cannot be redeclared"),
    ],
)
def test_assigning_or_redeclaring_a_fixed_name_says_what_it_is_before_and_during_the_run(
    src, message
):
    assert [d.message for d in check(src).errors] == [message]
    with pytest.raises(RclRuntimeError) as run_error:
        run(src)
    assert run_error.value.message == message


def test_updating_a_name_the_cell_provides_is_one_error_that_says_to_update_a_var_of_your_own():
    src = "pos P : T6 * PEG = PLATE * mark(1, 1)\nupdate mark from P"
    (error,) = check(src).diagnostics
    assert error.message == "`mark` is provided by the cell and cannot be updated"
    assert error.hint == (
        "declare your own frame, `var MARK = mark(1, 1)`, write `MARK` for it in `P`, and update "
        "that: `update MARK from P`"
    )
    followed = "var MARK = mark(1, 1)\npos P : T6 * PEG = PLATE * MARK\nupdate MARK from P"
    assert check(followed).ok
    # Unchecked, as a REPL line runs, the run refuses it in the same words.
    with pytest.raises(RclError) as caught:
        run(src)
    assert (caught.value.message, caught.value.hint) == (error.message, error.hint)


@pytest.mark.parametrize("motion", ["movej HOME approach 10 mm", "depart 5 mm approach 3 mm"])
def test_approach_on_a_motion_that_ignores_it_is_warned_about(motion):
    (warning,) = check(motion).warnings
    assert warning.message.startswith("`approach` applies to `move` and `pmove` only")
    assert not check("move PLATE * mark(3, 3) * trsl(0, 0, -50 mm) approach 10 mm").warnings


@pytest.mark.parametrize(
    "motion",
    ["movej HOME speed 20 mm/s", "move PLATE * mark(3, 3) * trsl(0, 0, -30 mm) speed 30 mm/s"],
)
def test_a_linear_speed_on_a_joint_motion_is_warned_about_as_ignored(motion):
    result = check(motion)
    (warning,) = result.warnings
    assert "a speed in mm/s is ignored" in warning.message and result.ok


def test_a_bare_speed_number_on_a_joint_motion_is_warned_about_as_ignored_mm_s():
    (warning,) = check("movej HOME speed 20").warnings
    assert "a speed in mm/s is ignored" in warning.message


_ABOVE = "PLATE * mark(3, 3) * trsl(0, 0, -30 mm)"


@pytest.mark.parametrize("setting", ["speed 10", "speed 10 mm/s"])
def test_a_sticky_linear_speed_no_line_uses_is_warned_about_at_the_joint_motion(setting):
    result = check(f"{setting}\nmove {_ABOVE}\nmovej HOME")
    (warning,) = result.warnings
    assert warning.span.line == 2 and "10 mm/s" in warning.message and "line 1" in warning.message
    assert "deg/s" in warning.hint and result.ok


@pytest.mark.parametrize(
    "program",
    [
        f"mode cartesian\nspeed 80 mm/s\nmove {_ABOVE}\nmode joint\nmovej HOME",
        f"speed 80 mm/s\ndepart 10 mm\nmove {_ABOVE}",
        f"speed 80 mm/s, 30 deg/s\nmove {_ABOVE}",
        f"speed 80 mm/s\nmove {_ABOVE} speed 30 deg/s",
    ],
)
def test_a_sticky_linear_speed_a_straight_line_uses_or_with_deg_s_is_not_warned_about(program):
    assert not check(program).warnings


@pytest.mark.parametrize(
    "motion",
    [
        "movej HOME speed 20 deg/s",
        "move PLATE * mark(3, 3) * trsl(0, 0, -30 mm) mode cartesian speed 30 mm/s",
        "move PLATE * mark(3, 3) * trsl(0, 0, -30 mm) speed 30 mm/s, 20 deg/s",
    ],
)
def test_a_speed_the_motion_uses_is_not_warned_about(motion):
    assert not check(motion).warnings


@pytest.mark.parametrize(
    "program",
    [
        "speed 10 mm/s\nmovej HOME",
        "movej HOME speed 20 mm/s, 30 deg/s",
        "let v = 10 mm/s\nfor i in 1 .. 2\n  v = v * 2\nend\nspeed v\nmovej HOME speed v",
        "speed 5 N\nmovej HOME speed 2 s",
    ],
)
def test_each_speed_argument_is_typed_once(program, monkeypatch):
    from rclang.lang.check_types import ExprTypes

    typed = []
    original = ExprTypes.expr

    def spy(self, e, env):
        typed.append(e)
        return original(self, e, env)

    monkeypatch.setattr(ExprTypes, "expr", spy)
    parsed = parse(program, "test.rcl")
    check_program(parsed, predeclared=predeclared())
    speed_args = [a for s in parsed.body for o in _speed_options(s) for a in o.args]
    assert speed_args and all(sum(t is a for t in typed) == 1 for a in speed_args)


def _speed_options(stmt):
    from rclang.lang import ast

    if isinstance(stmt, ast.Setting):
        return [stmt.option] if stmt.option.name == "speed" else []
    if isinstance(stmt, ast.Motion):
        return [o for o in stmt.options if o.name == "speed"]
    return []


def test_a_calibrate_statement_of_no_points_is_refused_by_the_check():
    (error,) = check("let cal = calibrate using PEG on PLATE points 0 dry").errors
    assert error.message == "`calibrate` needs 1 point or more, got 0"
    (warning,) = check(
        "if false\n  let c = calibrate using PEG on PLATE points 0 dry\nend"
    ).warnings
    assert warning.message == "`calibrate` needs 1 point or more, got 0"


@pytest.mark.parametrize(
    ("noise", "message"),
    [
        ("0 mm", "`noise` must be more than 0 mm, got 0 mm"),
        ("-0.05", "`noise` must be more than 0 mm, got -0.05 mm"),
        ("1e308 * 10 mm", "`noise` must be finite, got inf mm"),
    ],
)
def test_a_calibrate_statement_s_noise_known_before_running_is_positive_and_finite(noise, message):
    (error,) = check(f"let cal = calibrate using PEG on PLATE noise {noise} dry").errors
    assert (error.message, error.code, error.span.text()) == (message, "RuntimeError", noise)
    (warning,) = check(
        f"if false\n  let c = calibrate using PEG on PLATE points 30 noise {noise} dry\nend"
    ).warnings
    assert warning.message == message


def test_a_calibrate_statement_s_noise_is_a_length_a_bare_number_in_mm():
    assert not check("let c = calibrate using PEG on PLATE points 30 noise 0.05 dry").diagnostics
    assert not check("let c = calibrate using PEG on PLATE noise 50 mm / 1000 dry").diagnostics
    (error,) = check("let c = calibrate using PEG on PLATE noise 2 deg dry").errors
    assert (error.code, error.message) == (
        "UnitError",
        "expected a length (mm), got an angle (deg)",
    )


@pytest.mark.parametrize("expr", ["trsl(1, 2, 3) == trsl(1, 2, 3)", "vec(1, 2, 3) != T6.p"])
def test_comparing_poses_or_positions_with_equality_is_refused_by_the_check(expr):
    (error,) = check(f"print {expr}").errors
    assert error.message.startswith("cannot compare a") and "`near(A, B, tolerance)`" in error.hint


def test_comparing_joint_vectors_with_equality_hints_at_comparing_joint_by_joint():
    """`near` and `distance` refuse joint vectors, so the hint must not send the user there."""
    (error,) = check("print HOME != HOME").errors
    assert "near" not in error.hint and "abs(a[i] - b[i])" in error.hint


def test_an_expression_nested_beyond_the_rule_is_a_located_error_where_it_passes_the_limit():
    flat_sum = " + ".join(["1"] * 2000)
    (d,) = check(f"print 1\nif true\n  let x = {flat_sum}\nend").diagnostics
    assert (d.severity, d.message, d.span.line, d.span.col) == (
        "error",
        "statements and expressions nested more than 1000 levels deep",
        3,
        11,
    )
    assert "let" in d.hint


def test_record_shape_names_a_dataclass_fields_nesting_those_that_hold_one():
    from dataclasses import dataclass

    from rclang.lang.runtime import record_shape

    @dataclass
    class Inner:
        rms_mm: float

    @dataclass
    class Outer:
        ok: bool
        inner: Inner | None
        many: tuple[Inner, ...]

    assert record_shape(Outer) == {"ok": None, "inner": {"rms_mm": None}, "many": None}


@pytest.mark.parametrize("call", ["floor(3 mm)", "ceil(2 s)", "mod(370 deg, 3)", "mod(7, 2 mm)"])
def test_whole_number_functions_refuse_a_quantity_before_running(call):
    (error,) = check(f"print {call}").errors
    assert error.code == "UnitError"
    assert error.message.startswith(f"`{call[: call.index('(')]}`: expected a number, got ")
    assert not check(
        f"print {call.replace(' mm', '').replace(' s', '').replace(' deg', '')}"
    ).errors


@pytest.mark.parametrize(
    ("call", "hint"),
    [
        ("floor(x)", "floor(x / 1 mm)"),
        ("round(t)", "round(t / 1 s)"),
        ("ceil(a)", "ceil(a / 1 deg)"),
        ("floor(x * x)", "floor(x * x / (1 mm * 1 mm))"),
        ("mod(x + 1 mm, 4)", "mod((x + 1 mm) / 1 mm, 4)"),
        ("mod(x, 2 mm)", "mod(x / 1 mm, 2 mm / 1 mm)"),
    ],
)
def test_a_quantity_given_a_whole_number_function_is_told_to_divide_by_its_unit(call, hint):
    errors = check(f"let x = 3 mm\nlet t = 2 s\nlet a = 30 deg\nprint {call}").errors
    assert errors and all(e.hint == f"divide by a unit first: {hint}" for e in errors)
    assert not check(f"let x = 3 mm\nlet t = 2 s\nlet a = 30 deg\nprint {hint}").diagnostics


def test_now_is_a_time_and_a_unit_mistake_with_it_is_found_before_running():
    assert not check("let t0 = now()\nwaitfor 2 s\nprint now() - t0 > 1 s").diagnostics
    (error,) = check("print now() + 5 mm").errors
    assert error.code == "UnitError" and error.message == "cannot add a time (s) and a length (mm)"


@pytest.mark.parametrize(
    ("src", "where"),
    [
        ("func F(t) = trsl(0, 1 mm/s * now(), 0)", "a func term"),
        ("func F(t) = trsl(0, 1 mm/s * (t - now()), 0)\nprint F(2 s)", "a func term"),
        ("pos P : T6 * PEG = PLATE * trsl(0, 0, now() / 1 s)", "a position equation"),
    ],
)
def test_now_in_what_a_motion_samples_is_refused_before_running(src, where):
    (error,) = check(src).errors
    assert error.message.startswith(f"`now()` cannot be read in {where}: ")
    assert error.span.text() == "now()"


def test_a_name_holding_a_builtin_is_called_as_the_builtin_and_a_number_is_not():
    assert not check("let f = floor\nprint f(2.5)").errors
    assert run("let f = floor\nprint f(2.5)")[0] == ["2"]
    (error,) = check("let g = 3\nprint g(1)").errors
    assert error.message == "`g` is a number, not a function"


def test_a_field_an_error_of_plain_kinds_lacks_is_refused_before_running():
    text = (
        'try\n  error "x"\nexcept UserError, AssertionError as e\n  print e.mesage, e.nosuch\nend'
    )
    first, second = check(text).diagnostics
    assert (first.code, first.span.line, first.span.col) == ("NameError", 4, 9)
    assert first.message == "a UserError or AssertionError has no field `mesage`"
    assert first.hint == "did you mean `message`?"
    assert second.hint == "its fields are `kind`, `message`, `line`, `hint`"
    (d,) = check("try\n  assert false\nexcept AssertionError as e\n  print e.x\nend").diagnostics
    assert d.message == "an AssertionError has no field `x`"


def test_the_known_fields_of_a_plain_error_have_their_types():
    text = 'try\n  error "x"\nexcept RuntimeError as e\n  print e.line + 1 mm\nend'
    (d,) = check(text).diagnostics
    assert d.code == "UnitError" and "a number" in d.message


@pytest.mark.parametrize("kinds", ["Error", "MotionError", "JointLimit", "UserError, Singular"])
def test_an_error_that_may_be_a_motion_s_leaves_its_details_to_the_run(kinds):
    text = f"try\n  movej HOME\nexcept {kinds} as e\n  print e.reason, e.joint\nend"
    assert check(text).diagnostics == ()


@pytest.mark.parametrize(
    ("use", "at"),
    [("move F", "2:6"), ("pos P : T6 * PEG = PLATE * F\nmove P", "2:28"), ("print F.z", "2:7")],
)
def test_a_func_used_as_a_term_is_checked_with_the_time_as_its_argument(use, at):
    (d,) = check(f"func F(x) = trsl(0, 0, x)\n{use}").diagnostics
    assert d.code == "UnitError" and d.message == "`trsl`: expected a length (mm), got a time (s)"
    assert (d.span.line, d.span.col) == (1, 24)
    assert d.notes == (f"in F, called at test.rcl:{at}",)
    assert check(f"func F(t) = trsl(0, 0, 10 mm/s * t)\n{use}").diagnostics == ()


def test_a_func_used_as_a_term_takes_one_argument():
    (d,) = check("func F(a, b) = trsl(0, 0, 0)\nmove F").diagnostics
    assert d.code == "TypeError" and (d.span.line, d.span.col) == (2, 6)
    assert d.message == "`F` is used as a term, which gives it the time, but it takes 2 arguments"
    assert check("func F(a, b) = trsl(0, 0, 0)\nmove F(1 s, 2 s)").diagnostics == ()


def test_a_finding_in_a_func_s_body_names_the_call_it_comes_from():
    text = "func F(t) = trsl(0, 0, 10 mm/s * t)\nprint F(2 s)\nprint F(2 mm)"
    (d,) = check(text).diagnostics
    assert d.span.line == 1 and d.notes == ("in F, called at test.rcl:3:7",)


@pytest.mark.parametrize(
    "use",
    [
        "print inv(p())",
        "print p() + 1",
        "let x = p()\nprint x * 2",
        "move p()",
        "proc q()\n  return\nend\nprint -q()",
    ],
)
def test_the_value_of_a_procedure_without_return_is_nothing_to_the_check_as_to_the_run(use):
    src = f"proc p()\n  print 1\nend\n{use}"
    assert "nothing" in _found_as_the_run_raises(src).message


@pytest.mark.parametrize(
    ("src", "hint"),
    [
        ("proc p()\n  return nothing\nend\nprint p()", "a bare `return` gives `nothing`"),
        ("let x = nothing", "no literal for `nothing`"),
        ("proc p()\n  print 1\nend\nprint p() == nothing", "no literal for `nothing`"),
    ],
)
def test_nothing_written_as_a_value_is_refused_with_how_to_give_it(src, hint):
    found = _found_as_the_run_raises(src)
    with pytest.raises(RclError) as ran:
        run(src)
    assert found.message == "unknown name `nothing`" and found.hint == ran.value.hint
    assert hint in found.hint


def test_a_declared_name_nothing_is_returned_as_any_name_is():
    assert run("let nothing = 2\nproc p()\n  return nothing\nend\nprint p()")[0] == ["2"]


def test_a_procedure_that_may_return_a_value_or_nothing_is_left_to_the_run():
    src = "proc p(n)\n  if n > 0\n    return 1\n  end\n  return\nend\nprint p(1) + 1"
    assert check(src).ok
    assert run(src)[0] == ["2"]


@pytest.mark.parametrize(
    "use",
    [
        "print mark(1.5, 2)",
        "let x = 3\nprint fmt(x, 1.5)",
        "print [1, 2][1.5]",
        "const N = 3 / 2\nprint mark(1, N)",
        "print joints(1, 2, 3, 4, 5, 6)[1e308 * 10]",
        "print rot((1, 0), 90 deg)",
        "movej (1, 2, 3 mm, 4, 5, 6)",
    ],
)
def test_a_value_known_before_the_run_that_a_whole_number_or_axis_slot_refuses_is_found(use):
    _found_as_the_run_raises(use)


@pytest.mark.parametrize(
    "src",
    [
        "if T6.z > 0 mm\n  print mark(1.5, 2)\nend",
        "try\n  print [1, 2][0.5]\nexcept TypeError\n  print 0\nend",
    ],
)
def test_a_known_value_a_slot_refuses_where_it_may_not_run_or_is_caught_is_a_warning(src):
    found = check(src)
    assert found.ok
    assert [w.code for w in found.warnings] == ["TypeError"]


def test_a_known_joint_target_of_the_wrong_unit_in_a_try_catching_it_is_a_warning():
    found = check("try\n  movej (1, 2, 3 mm, 4, 5, 6)\nexcept UnitError\n  print 0\nend")
    assert found.ok
    assert [(w.code, w.message) for w in found.warnings] == [
        ("UnitError", "expected an angle (deg), got a length (mm)")
    ]


@pytest.mark.parametrize(
    "src",
    [
        "var n = 1.5\nif T6.z > 0 mm\n  n = 2\nend\nprint mark(n, 1)",
        "const n = 1.5\nproc p(n)\n  print mark(n, 1)\nend\np(2)",
        "const t = 1.5\nfunc f(t) = mark(t, 1)\nprint f(2)",
    ],
)
def test_a_value_not_known_before_the_run_is_left_to_the_run(src):
    assert not check(src).diagnostics


@pytest.mark.parametrize("unit", ["deg", "mm", "N"])
def test_a_unit_called_as_a_function_says_how_units_are_written_by_check_and_run(unit):
    source = f"let x = 3\nprint {unit}(x)\n"
    (d,) = check(source).errors
    assert d.message == f"unknown function `{unit}`"
    assert f"`x * 1 {unit}` makes a number x a quantity in {unit}" in d.hint
    with pytest.raises(RclError) as e:
        run(source)
    assert (e.value.message, e.value.hint) == (d.message, d.hint)


@pytest.mark.parametrize(
    ("body", "kinds", "warned"),
    [
        ("  move PLATE", "Collision", True),
        ("  r = move PLATE", "Collision, Unreachable", True),
        ("  move PLATE\n  waitfor completed", "Collision", False),
        ("  r = move PLATE\n  print r.reason", "Collision", False),
        ("  move PLATE\n  let m = measure tip", "Collision", False),
        ("  move PLATE\n  print now()", "Collision", False),
        ("  move PLATE\n  waitfor completed\n  move PLATE", "Collision", True),
        ("  move PLATE until force z < -2 N", "GuardNotTriggered", True),
        ("  move PLATE", "GuardNotTriggered", False),  # no guard: it cannot fail so
        ("  move PLATE", "Unreachable", False),  # refused as it is queued, inside the `try`
        ("  if 1 > 0\n    move PLATE\n  end", "Collision", True),
        ("  r = move PLATE\n  print r", "Collision", False),  # showing a result waits for it
        ("  move PLATE\n  print last", "Collision", False),
        ("  move PLATE\n  settle()", "Collision", False),  # a procedure may wait
        ("  move PLATE\n  print mark(1, 1)", "Collision", True),  # a builtin that reads nothing
        ("  move PLATE\n  while not last.ok\n    move PLATE\n  end", "Collision", False),
        ("  while 1 > 2\n    move PLATE\n  end", "Collision", True),
    ],
)
def test_a_try_naming_a_running_failure_warns_when_it_ends_before_its_motion_runs(
    body, kinds, warned
):
    src = f"proc settle()\n  waitfor completed\nend\ntry\n{body}\nexcept {kinds}\nend"
    found = [d for d in check(src).diagnostics if "queues and returns at once" in d.message]
    assert bool(found) == warned
    if warned:
        assert found[0].severity == "warning" and "`waitfor completed`" in found[0].hint


@pytest.mark.parametrize(
    ("name", "known", "hint"),
    [
        ("PLATE", ["last", "T6", "PEG"], None),
        (
            "movee",
            ["move", "pmove", "movej", "print"],
            "did you mean `move` or `pmove` or `movej`?",
        ),
        ("TABEL", ["TABLE", "last"], "did you mean `TABLE`?"),
        ("plate", ["PLATE", "last"], "did you mean `PLATE`?"),
        ("HOEM", ["HOME", "hold"], "did you mean `HOME`?"),
        ("version", ["store_version", "seconds"], "did you mean `store_version`?"),
    ],
)
def test_did_you_mean_suggests_only_names_a_typo_away(name, known, hint):
    assert did_you_mean(name, known) == hint


def test_a_cell_name_the_host_lacks_is_said_to_be_the_cells_not_a_near_miss():
    (d,) = check_program(parse("move PLATE * trsl(0, 0, -30 mm)"), predeclared={}).errors
    assert d.message == "unknown name `PLATE`"
    assert d.hint == "this host provides no `PLATE`: that is the simulated cell's plate frame"
    (d,) = check_program(
        parse("move mark(1, 1)"), predeclared={"PLATE": predeclared()["PLATE"]}
    ).errors
    assert d.hint.startswith(
        "this host provides no `mark`: that is the simulated cell's plate mark"
    )


@pytest.mark.parametrize(
    ("body", "wait"),
    [
        ("  move PLATE\n  waitfor motion 50%", "waitfor motion 50%"),
        ("  move PLATE\n  waitfor motion 100%", "waitfor motion 100%"),
        ("  move PLATE\n  waitfor 0.5 s", "waitfor 0.5 s"),
        ("  move PLATE\n  waitfor 2 s\n  waitfor motion 10%", "waitfor 2 s"),
    ],
)
def test_a_try_whose_only_wait_after_its_motion_is_partial_or_timed_still_warns(body, wait):
    src = f"try\n{body}\nexcept Collision\nend"
    (found,) = [d for d in check(src).diagnostics if "queues and returns at once" in d.message]
    assert found.severity == "warning" and found.span.line == 2
    assert f"`{wait}` may end before it does" in found.message
    assert "`waitfor completed`" in found.hint
    waited = src.replace("\nexcept", "\n  waitfor completed\nexcept")
    assert not [d for d in check(waited).diagnostics if "queues and returns" in d.message]


def test_a_pose_field_near_none_lists_the_fields_in_the_check_as_in_the_run():
    found = _found_as_the_run_raises("const P = trsl(1, 2, 3)\nlet q = P\nprint q.postion")
    assert found.hint == (
        "its fields are `p`, `x`, `y`, `z`, `rpy`, `roll`, `pitch`, `yaw`, `eul`, `xaxis`, "
        "`yaxis`, `zaxis`"
    )
    (near,) = check("print trsl(1, 2, 3).yew").diagnostics
    assert near.hint == "did you mean `yaw`?"


@pytest.mark.parametrize(
    ("src", "col"),
    [
        ('movej (0, -90, "0", 0, 0, 0)', 16),
        ("movej [0, -90, 0, 5 mm, 0, 0]", 19),
        ('print rot((0, "a", 1), 90 deg)', 15),
    ],
)
def test_a_tuple_argument_with_a_wrong_item_is_careted_at_that_item_in_the_check_and_the_run(
    src, col
):
    (d,) = check(src).errors
    assert (d.span.line, d.span.col) == (1, col)
    with pytest.raises(RclError) as e:
        run(src, RecordingHost())
    assert e.value.message == d.message
    assert (e.value.span.line, e.value.span.col) == (1, col)


def test_after_a_branch_that_sets_config_a_motion_knows_where_it_was_asked_and_what():
    goals = []
    check(
        "if T6.z > 0 mm\n  config lefty\nend\nmove PLATE * trsl(0, 0, -100 mm)",
        motion_check=lambda g: goals.append(g) or [],
    )
    (g,) = goals
    assert g.settings.config[0] == "lefty"
    assert g.settings.config_asked == ("lefty",)
    assert (g.settings.config_span.line, g.settings.config_span.text()) == (2, "config lefty")
