"""Motion errors a configuration causes: located at the goal, naming the configuration, with a hint
naming one that reaches the goal; the planner's other wordings as the user reads them."""

import pytest

import rclang
from rclang.api.advice import config_advice, reaching_configurations
from rclang.kinematics import Config, puma560
from rclang.kinematics.transforms import trans
from rclang.lang.errors import RclError
from rclang.sim import mark_world

# From HOME's configuration (righty, above, noflip) joint 4 would pass its upper limit here.
LOW_CORNER = "PLATE * mark(0, 0) * trsl(0, 0, -50)"


def only_error(src: str):
    errors = rclang.check(src).errors
    assert len(errors) == 1, [d.format() for d in rclang.check(src).diagnostics]
    return errors[0]


def runtime_error(src: str) -> RclError:
    session = rclang.Session()
    with pytest.raises(RclError) as info:
        session.execute(src, wait=True)
    return info.value


# After a branch the arm may be anywhere: the next motion is checked alone, at its goal.
SOMEWHERE = "if T6.z > 0 mm\n    movej HOME\nend\n"


def test_a_line_whose_goal_is_out_of_its_configuration_is_an_error_at_the_goal():
    e = only_error(f"{SOMEWHERE}mode cartesian\nmove {LOW_CORNER}")
    assert e.message == (
        f"`move` to `{LOW_CORNER}`: joint 4 would pass its upper limit by 10 deg at the goal "
        "in configuration righty, above, noflip"
    )
    assert "at the start" not in e.message
    assert e.hint.startswith("another configuration reaches it: set `config righty, above, flip`")
    assert "joint motion first" in e.hint


def test_a_joint_motion_in_a_named_configuration_hints_at_one_that_reaches_the_goal():
    e = only_error(f"move {LOW_CORNER} config righty, above, noflip")
    assert e.message.endswith("at the goal in configuration righty, above, noflip")
    assert e.hint == "another configuration reaches it: `config righty, above, flip`"


def test_following_the_hint_reaches_the_goal():
    src = (
        "config righty, above, flip\n"
        "move PLATE * mark(0, 0) * trsl(0, 0, -60)\n"
        f"mode cartesian\nmove {LOW_CORNER}\n"
    )
    assert rclang.check(src).ok
    result = rclang.run(src)
    assert [m.config for m in result.motions] == ["righty,above,flip"] * 2


def test_at_run_time_the_error_names_the_configuration_and_hints_too():
    e = runtime_error(f"move {LOW_CORNER} config righty, above, noflip")
    assert "at the goal in configuration righty, above, noflip" in e.message
    assert e.hint == "another configuration reaches it: `config righty, above, flip`"
    # From HOME the line meets the wrist singularity on the way, before the goal's joint limit.
    e = runtime_error(f"mode cartesian\nmove {LOW_CORNER}")
    assert "wrist singularity (|sin q5| = 0.019) at 84% of the motion" in e.message
    assert "righty, above, noflip" in e.message and "`config righty, above, flip`" in e.hint


def test_the_first_line_is_checked_from_home_as_it_runs():
    e = only_error(f"mode cartesian\nmove {LOW_CORNER}")
    assert "wrist singularity (|sin q5| = 0.019) at 84% of the motion" in e.message
    assert e.message == runtime_error(f"mode cartesian\nmove {LOW_CORNER}").message


def test_an_error_no_configuration_avoids_gets_no_configuration_hint():
    e = only_error(f"{SOMEWHERE}move trsl(2000 mm, 0, 500 mm)")
    assert e.message == "`move` to `trsl(2000 mm, 0, 500 mm)`: out of reach (too far) at the goal"
    assert e.hint is None


def test_advice_prefers_the_reaching_configuration_nearest_the_asked_one():
    model = puma560()
    target = mark_world(0, 0) @ trans(0, 0, -50)
    reaching = reaching_configurations(model, target)
    assert Config.parse("righty,above,noflip") not in reaching
    advice = config_advice(model, target, Config.parse("righty,above,noflip"))
    assert not advice.reaches and advice.other == Config.parse("righty,above,flip")
    far = config_advice(model, trans(2000, 0, 500), Config())
    assert far.other is None and far.hint("as it was", line=False) == "as it was"
    assert far.message("joint 4 ...") == "joint 4 ... in configuration righty, above, noflip"


def test_a_joint_motions_goal_near_a_singularity_is_worded_for_the_goal():
    src = "move PLATE * mark(3, 3) * trsl(0, 0, -50)\nmove PLATE * mark(1, 0) * trsl(0, 0, -10)"
    (w,) = rclang.check(src).warnings
    assert w.message == (
        "`move` to `PLATE * mark(1, 0) * trsl(0, 0, -10)`: the goal is too close to the wrist "
        "singularity (|sin q5| = 0.0057)"
    )


def test_a_line_failing_part_way_says_how_far_along():
    src = (
        "move PLATE * mark(3, 3) * trsl(0, 0, -50)\nmode cartesian\n"
        "move PLATE * mark(1, 0) * trsl(0, 0, -10)"
    )
    e = only_error(src)
    assert "wrist singularity (|sin q5| = 0.02) at 83% of the motion" in e.message


# Both the wrist's configurations reach these goals.
TILTED = "trsl(500 mm, 0, 300 mm) * rotx(120 deg)"
TILTED_NEXT = "trsl(520 mm, 0, 300 mm) * rotx(120 deg)"


def test_a_line_after_a_motion_s_own_config_says_that_config_held_for_that_motion_only():
    src = f"move {TILTED} config flip\nmove {TILTED_NEXT} mode cartesian\n"
    e = only_error(src)
    assert "the arm is righty,above,flip, not righty,above,noflip" in e.message
    assert e.hint == (
        "this line asks the default configuration, righty, above, noflip (the `config flip` on "
        "the `move` at line 1 held for that motion only): write `config auto` on this line to "
        "stay in righty, above, flip, or get into righty, above, noflip with a joint motion first"
    )
    # The run, its goal unknown to the check, gives the same hint.
    unknown = f"let B = {TILTED_NEXT}\nif T6.z > 0 mm\n    B = B * trsl(1 mm, 0, 0)\nend\n"
    ran = runtime_error(f"{unknown}move {TILTED} config flip\nmove B mode cartesian\n")
    assert ran.hint == e.hint.replace("line 1", "line 5")
    followed = src.replace("mode cartesian", "mode cartesian config auto")
    assert rclang.check(followed).ok


def test_a_line_refused_for_its_own_or_a_sticky_config_names_that_config_and_what_to_write():
    own = only_error(f"move {TILTED}\nmove {TILTED_NEXT} mode cartesian config flip\n")
    assert own.hint == (
        "this line's `config flip` asks righty, above, flip, and a straight line keeps the arm's "
        "configuration: make the motion a joint one (`mode joint`) to change it, or write "
        "`config auto` in its place to stay in righty, above, noflip"
    )
    sticky = only_error(f"move {TILTED}\nconfig flip\nmove {TILTED_NEXT} mode cartesian\n")
    assert sticky.hint == (
        "the `config flip` at line 2 asks righty, above, flip: write `config auto` on this line "
        "to stay in righty, above, noflip, or get into righty, above, flip with a joint motion "
        "first"
    )


def test_a_joint_beyond_its_limit_hints_at_its_range_in_the_check_and_the_run():
    src = "movej (0, -90, 0, 0, 0, 0)"
    e = only_error(src)
    assert e.message == (
        "`movej (0, -90, 0, 0, 0, 0)`: joint 1 would pass its lower limit by 20 deg at the goal"
    )
    assert runtime_error(src).message == e.message
    assert e.hint == "joint 1 ranges from 20 deg to 340 deg"
    assert runtime_error(src).hint == e.hint
    assert only_error("movej (180, -90, 0, 0, 120, 0)").hint == (
        "joint 5 ranges from -100 deg to 100 deg"
    )


# HOME with joint 5 at 0: the wrist singularity in both wrist configurations, and every other
# configuration of this pose is beyond a joint limit.
WRIST_AT_ZERO = "movej (195, -110, -10, 0, 0, 15)\nmode cartesian\nconfig auto\n"


def test_a_line_from_a_start_singular_in_every_configuration_hints_at_turning_joint_5_off_0():
    src = f"{WRIST_AT_ZERO}move PLATE * mark(3, 3) * trsl(0, 0, -50)"
    e = only_error(src)
    assert e.message == (
        "`move` to `PLATE * mark(3, 3) * trsl(0, 0, -50)`: at the wrist singularity at the start"
    )
    assert "another configuration reaches it" not in e.hint
    assert "move joint 5 off 0 first (`movej (195, -110, -10, 0, -10, 15)`)" in e.hint
    assert "a joint motion (`mode joint`)" in e.hint
    ran = runtime_error(src)
    assert ran.message.endswith(": at the wrist singularity at the start") and ran.hint == e.hint
    followed = src.replace("0, 0, 15)", "0, -10, 15)")
    assert rclang.check(followed).ok


def test_a_goal_computed_in_a_loop_out_of_reach_is_noted_with_its_position_and_reach():
    loop = "for i in 0 .. 5\n  move PLATE * mark(3, 3) * trsl(i * 300 mm, 0, -50)\nend"
    (found,) = rclang.check(loop).errors  # on the pass with i = 2, as the run meets it
    e = runtime_error(loop)
    assert e.message.endswith("out of reach (too far) at the goal")
    x, y, z = (mark_world(3, 3) @ trans(600, 0, -50))[:3, 3]
    (note,) = e.notes
    where = f"the goal's tool point is at ({x:.1f}, {y:.1f}, {z:.1f}) mm in the world; "
    assert note.startswith(where + "its wrist centre is ")
    assert note.endswith(" mm from the shoulder, beyond the 865.3 mm the arm reaches")
    assert float(note.removeprefix(where + "its wrist centre is ").split(" mm")[0]) > 865.3
    known = only_error("move PLATE * mark(3, 3) * trsl(2 * 300 mm, 0, -50)")
    assert known.notes == (note,)
    assert found.notes == (note, "in the `for` at <string>:1:1, with i = 2")


# A straight line to this goal from above the middle mark passes joint 6's limit; a joint motion
# to it is fine: whether it is refused depends on the mode in force.
_LINE_START = "move PLATE * mark(3, 3) * trsl(0, 0, -60 mm)\n"
_LINE_ONLY_FAILS = "move PLATE * mark(6, 0) * trsl(0, 0, -60 mm) * rotz(-120 deg)"


def _findings(middle: str):
    found = rclang.check(f"movej HOME\n{middle}{_LINE_START}{_LINE_ONLY_FAILS}\n").diagnostics
    return [(d.severity, d.span.line) for d in found if "joint 6" in d.message], found


def test_a_mode_a_branch_may_set_makes_what_it_decides_a_warning_naming_the_branch():
    for block in ("if T6.z > 5000 mm\n  mode cartesian\nend\n",
                  "while T6.z > 5000 mm\n  mode cartesian\nend\n"):  # fmt: skip
        lines, found = _findings(block)
        assert lines == [("warning", 6)], block
        (d,) = [d for d in found if "joint 6" in d.message]
        keyword = block.split()[0]
        assert d.notes[-1] == (
            f"the settings here depend on whether the `{keyword}` at <string>:2:1 ran its body"
        )


@pytest.mark.parametrize(
    "middle",
    [
        "mode cartesian\n",  # no branch at all
        "if T6.z > 5000 mm\n  mode cartesian\nelse\n  mode cartesian\nend\n",  # every way agrees
        "if T6.z > 5000 mm\n  mode joint\nend\nmode cartesian\n",  # set again after the branch
        "mode cartesian\nif T6.z > 5000 mm\n  speed 50 mm/s\nend\n",  # a speed decides nothing
    ],
)
def test_a_mode_every_way_agrees_on_leaves_the_line_refused(middle):
    lines, _ = _findings(middle)
    assert lines == [("error", len(middle.splitlines()) + 3)], middle


def test_a_motion_that_gives_its_own_mode_is_refused_whatever_a_branch_set():
    src = (
        f"movej HOME\nif T6.z > 5000 mm\n  mode cartesian\nend\n{_LINE_START}"
        f"{_LINE_ONLY_FAILS} mode cartesian\n"
    )
    found = [
        (d.severity, d.span.line) for d in rclang.check(src).diagnostics if "joint 6" in d.message
    ]
    assert found == [("error", 6)]


def test_an_else_branch_is_checked_with_the_settings_before_the_if_not_its_sibling_s():
    src = (
        f"movej HOME\n{_LINE_START}if T6.z > 5000 mm\n  mode cartesian\nelse\n"
        f"  {_LINE_START}  {_LINE_ONLY_FAILS}\nend\n"
    )
    assert not [d for d in rclang.check(src).diagnostics if "joint 6" in d.message]


HOVER = "PLATE * mark(4, 2) * trsl(0, 0, -30 mm)"
# HOME with joint 5 turned to +60 deg: the wrist flipped, elsewhere HOME's configuration.
FLIPPED_HOME = "movej (195 deg, -110 deg, -10 deg, 0, 60 deg, 15 deg)"


def config_warnings(src: str) -> list:
    result = rclang.check(src)
    assert result.ok, [d.format() for d in result.diagnostics]
    return [w for w in result.warnings if "changes configuration" in w.message]


@pytest.mark.parametrize(
    "asked",
    [
        f"move {HOVER} config lefty, flip",
        f"config lefty\nmove {HOVER} config flip",
        f"config lefty, flip\nmove {HOVER}",
    ],
)
def test_a_configuration_change_the_program_asked_for_is_no_warning(asked):
    assert config_warnings(f"move {HOVER}\n{asked}\n") == []


def test_a_change_of_a_bit_nobody_asked_for_is_warned_naming_the_bit_and_its_keeping_config():
    (w,) = config_warnings(f"{FLIPPED_HOME}\nmove {HOVER}\n")
    assert (
        w.message == "the arm changes configuration from righty,above,flip to righty,above,noflip"
    )
    assert w.hint == (
        "no `config` asked for noflip (the default configuration's wrist), and the motion "
        "changes the wrist from flip to noflip, which swings the arm through a singularity: "
        "write `config flip` to keep it"
    )
    assert config_warnings(f"{FLIPPED_HOME}\nmove {HOVER} config noflip\n") == []


def test_a_change_asked_on_one_bit_warns_of_the_other_bit_only():
    src = f"move {HOVER} config lefty, flip\nmove {HOVER} config noflip\n"
    (w,) = config_warnings(src)
    assert w.message == "the arm changes configuration from lefty,above,flip to righty,above,noflip"
    assert w.hint.startswith(
        "no `config` asked for righty (the default configuration's shoulder), and the motion "
        "changes the shoulder from lefty to righty,"
    )
    assert w.hint.endswith("write `config lefty` to keep it")


def test_under_config_auto_a_change_is_warned_with_the_whole_configuration_that_keeps_it():
    (w,) = config_warnings(f"{FLIPPED_HOME}\nconfig auto\nmove {HOVER}\n")
    assert w.hint.startswith("under `config auto` the motion changes the wrist from flip to noflip")
    assert w.hint.endswith("write `config righty, above, flip` to keep its configuration")


def test_config_auto_forgets_the_configuration_words_asked_before():
    moves = f"move {HOVER} config lefty, flip\nmove {HOVER} config noflip\n"
    assert config_warnings(f"config righty\n{moves}") == []
    (w,) = config_warnings(f"config righty\nconfig auto\n{moves}")
    assert "no `config` asked for righty" in w.hint


def test_the_run_warns_of_the_configuration_changes_the_check_warns_of():
    asked = f"move {HOVER}\nmove {HOVER} config lefty, flip\n"
    unasked = f"{FLIPPED_HOME}\nmove {HOVER}\n"
    for src in (asked, unasked):
        run = [w for w in rclang.run(src).warnings if "changes configuration" in w.message]
        assert [(w.message, w.hint) for w in run] == [
            (w.message, w.hint) for w in config_warnings(src)
        ]
    assert config_warnings(unasked)
