"""Which arm configurations reach a goal: for errors that a configuration causes, the host's and
the checker's messages name it and their hints name one that reaches the goal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..controller import ConfigUnavailable, JointLimit, MotionError, Singular, Unreachable
from ..controller import planner as pl
from ..kinematics import Config, fk, ik_solutions, wrist_reach

__all__ = [
    "ConfigAdvice",
    "advised",
    "advised_text",
    "asked_configuration",
    "config_advice",
    "is_about_configuration",
    "line_config_hint",
    "reach_note",
    "reaching_configurations",
    "spoken",
]


def spoken(config: Config) -> str:
    """A configuration as the language writes it: `righty, above, flip`."""
    return ", ".join(_words(config))


def _words(config: Config) -> tuple[str, str, str]:
    return config.shoulder, config.elbow, config.wrist


def reaching_configurations(model, target) -> tuple[Config, ...]:
    """The configurations whose nominal solution of `target` (the tool point's world pose, by
    `model`) is within the joint limits and clear of the refused singularities, in
    `ik_solutions`' order."""
    reaching = []
    for r in ik_solutions(model, target):
        if str(r.reason) != "ok":
            continue
        try:
            pl.singularity_check(model, np.asarray(r.q)[None])
        except Singular:
            continue
        reaching.append(r.config)
    return tuple(reaching)


@dataclass(frozen=True)
class ConfigAdvice:
    """Whether the configuration `asked` reaches the goal, and the reaching one nearest it
    (fewest differing words; None when no configuration reaches the goal)."""

    asked: Config
    reaches: bool
    other: Config | None

    def message(self, message: str) -> str:
        return message if self.reaches else f"{message} in configuration {spoken(self.asked)}"

    def hint(self, hint: str | None, *, line: bool) -> str | None:
        """The hint to give (`line`: the motion is a straight line, which keeps the arm's
        configuration)."""
        if self.reaches or self.other is None:
            return hint
        setting = f"`config {spoken(self.other)}`"
        if line:
            return (
                f"another configuration reaches it: set {setting} and get into it with a joint "
                "motion first (a straight line keeps the arm's configuration)"
            )
        return f"another configuration reaches it: {setting}"


def config_advice(model, target, asked: Config) -> ConfigAdvice:
    """Advice for a goal `target` (tool point, world) asked in configuration `asked`."""
    reaching = reaching_configurations(model, target)
    if asked in reaching:
        return ConfigAdvice(asked, True, None)
    differs = lambda c: sum(a != b for a, b in zip(_words(c), _words(asked), strict=True))  # noqa: E731
    other = min(reaching, key=differs) if reaching else None  # min keeps the order among equals
    return ConfigAdvice(asked, False, other)


def is_about_configuration(error: MotionError) -> bool:
    """Errors another configuration may avoid: a joint beyond its limit, a refused singularity."""
    return isinstance(error, JointLimit | Singular)


def asked_configuration(model, settings, q_start) -> Config | None:
    """The configuration a motion with these settings asks for: the one named, or for a line
    under `config auto` the arm's at the start `q_start` (None: unknown); None when the motion
    may choose (a joint motion under `config auto`)."""
    if settings.config != ("auto",):
        return Config.parse(settings.config_text)
    if settings.mode == "cartesian" and q_start is not None:
        return Config.of(model, q_start)
    return None


def line_config_hint(settings, span, present: Config, previous=None) -> str:
    """The hint for a straight line (`settings`, at `span`) refused for asking a configuration
    the arm, in `present`, is not in: what asked it (the line's own `config`, a sticky `config`,
    or the default) and what to write instead. `previous` (a `GoalCheck` or `MotionRequest`, when
    known) is the motion that left the arm there: when its own `config` put the arm in `present`,
    the hint says that it held for that motion only."""
    wanted = spoken(Config.parse(settings.config_text))
    here = spoken(present)
    asked = settings.config_span
    stay = f"write `config auto` on this line to stay in {here}"
    if asked is not None and _on_line(asked, span):
        return (
            f"this line's `{asked.text()}` asks {wanted}, and a straight line keeps the arm's "
            f"configuration: make the motion a joint one (`mode joint`) to change it, or write "
            f"`config auto` in its place to stay in {here}"
        )
    if asked is not None:
        cause = f"the `{asked.text()}` at line {asked.line} asks {wanted}"
    else:
        cause = f"this line asks the default configuration, {wanted}"
    if previous is not None:
        left = previous.settings.config_span
        own = left is not None and _on_line(left, previous.span)
        # `config auto` asks no configuration of its own: it took the arm to the nearest one,
        # which is where the arm is.
        chosen = previous.settings.config
        if own and (chosen == ("auto",) or Config.parse(previous.settings.config_text) == present):
            cause += (
                f" (the `{left.text()}` on the `{previous.verb}` at line {left.line} held for "
                "that motion only)"
            )
    return f"{cause}: {stay}, or get into {wanted} with a joint motion first"


def _on_line(option, motion) -> bool:
    """Whether the span `option` is inside the motion statement at `motion` (its own option)."""
    return (
        motion is not None
        and option.source is motion.source
        and option.file == motion.file
        and option.line == motion.line
        and motion.col < option.col
        and option.end_col <= motion.end_col
    )


def advised_text(
    model, e: MotionError, message: str, settings, span, q_start, previous, t6=None, tool=None
) -> tuple[str, str | None]:
    """The message (from `message`, `e`'s as the caller words it) and the hint for the motion
    error `e` of a motion with `settings` at `span` from joints `q_start` (None: unknown): a
    straight line refused for asking another configuration than the arm's says what asked it
    (`previous`: the motion before, when known); a joint-limit or singularity error of a goal
    `t6` (flange, world; None: not known) carrying `tool` that its configuration cannot reach
    names the configuration, and the hint names one that reaches it."""
    hint = e.details.get("hint")
    if isinstance(e, ConfigUnavailable) and "present" in e.details:
        present = Config.parse(e.details["present"])
        return message, line_config_hint(settings, span, present, previous)
    if t6 is None or not is_about_configuration(e):
        return message, hint
    asked = asked_configuration(model, settings, q_start)
    if asked is None:
        return message, hint
    tooled = model.with_base_tool(tool=tool)
    advice = config_advice(tooled, t6 @ tool, asked)
    if _singular_start_everywhere(tooled, e, q_start):
        return message, _off_the_wrist_singularity_hint(model, q_start, advice)
    return advice.message(message), advice.hint(hint, line=settings.mode == "cartesian")


def _singular_start_everywhere(model, e: MotionError, q_start) -> bool:
    """Whether `e` refuses a line for starting at the wrist singularity from joints `q_start`
    where no configuration is clear of it (joint 5 at 0 is singular flipped or not), so that
    another `config` cannot help. `model` carries the motion's tool."""
    at_start = isinstance(e, Singular) and e.details.get("fraction") == 0.0
    if not at_start or e.details.get("which") != "wrist" or q_start is None:
        return False
    return not reaching_configurations(model, fk(model, np.asarray(q_start, dtype=float)))


#: Where the hint for a line starting at the wrist singularity turns joint 5 to (rad): well clear
#: of the refusal threshold, small enough to stay near the start.
_OFF_SINGULAR_Q5_RAD = np.radians(10.0)


def _off_the_wrist_singularity_hint(model, q_start, advice: ConfigAdvice) -> str:
    """The hint for a line refused as its start `q_start` (rad) is at the wrist singularity in
    every configuration that reaches it: turn joint 5 off 0 first, writing the joint motion that
    does it. The side of 0 it turns to sets the wrist's flip, so it is the side of the
    configuration that reaches the goal (`advice`)."""
    wanted = advice.asked if advice.reaches else advice.other
    sides = []
    for q5 in (_OFF_SINGULAR_Q5_RAD, -_OFF_SINGULAR_Q5_RAD):
        q = np.array(q_start, dtype=float)
        q[4] = q5
        sides.append(q)
    q = next((q for q in sides if Config.of(model, q) == wanted), sides[0])
    written = ", ".join(f"{round(float(d), 1):g}" for d in np.degrees(q))
    return (
        "no configuration reaches the start clear of the wrist singularity (joint 5 at 0), so "
        f"no `config` helps: move joint 5 off 0 first (`movej ({written})`), or reach the goal "
        "with a joint motion (`mode joint`)"
    )


def reach_note(model, e: MotionError, t6, tool) -> str | None:
    """For a goal out of reach (`e` an `Unreachable` at the goal, too far or too close) whose
    flange pose `t6` (world; None: not known) carrying `tool` is known: where the goal is, and
    the distance the reach rule measures beside the arm's span. A goal computed in a loop shows
    only its expression in the message; this says what it came to."""
    reason = e.details.get("reason")
    at_goal = e.details.get("fraction") == 1.0
    if t6 is None or not isinstance(e, Unreachable) or not at_goal:
        return None
    if reason not in ("too_far", "too_close"):
        return None
    target = t6 @ tool
    x, y, z = target[:3, 3]
    where = f"the goal's tool point is at ({x:.1f}, {y:.1f}, {z:.1f}) mm in the world"
    r = wrist_reach(model.with_base_tool(tool=tool), target)
    if reason == "too_far":
        return (
            f"{where}; its wrist centre is {r.distance_mm:.1f} mm from the shoulder, beyond the "
            f"{r.most_mm:.1f} mm the arm reaches"
        )
    if r.from_axis_mm < r.offset_mm:
        return (
            f"{where}; its wrist centre is {r.from_axis_mm:.1f} mm from joint 1's axis, inside "
            f"the {r.offset_mm:.1f} mm the shoulder offset keeps clear"
        )
    return (
        f"{where}; its wrist centre is {r.distance_mm:.1f} mm from the shoulder, nearer than "
        f"the folded arm's {r.least_mm:.1f} mm"
    )


def advised(model, e: MotionError, request, start, previous) -> MotionError:
    """`e` of the `MotionRequest` `request` planned from `start` with the message and hint of
    `advised_text` (`previous`: the request queued before, when there is one) and, for a goal
    out of reach, the `reach_note` in its details' `notes`."""
    goal = request.goal
    about_goal = is_about_configuration(e) or isinstance(e, Unreachable)
    known = goal is not None and not goal.moving and about_goal
    t6, tool = (goal.t6(start.t_s), goal.tool) if known else (None, None)
    words = advised_text(
        model, e, e.message, request.settings, request.span, start.q, previous, t6, tool
    )
    note = reach_note(model, e, t6, tool)
    if words == (e.message, e.details.get("hint")) and note is None:
        return e
    message, hint = words
    notes = (*e.details.get("notes", ()), note) if note is not None else e.details.get("notes", ())
    return type(e)(message, **dict(e.details, hint=hint, notes=tuple(notes)))
