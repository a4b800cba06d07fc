"""The static pass's motions: settings, guards and targets typed, and goals known before running
handed to the host's `MotionCheck`.

Values knowable before running (constants, the host's predeclared names, builders over them) are
evaluated by an interpreter without an arm, so a motion to a known goal is checked with the goal
itself; whether its findings are errors depends on where the motion stands (`Context`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from . import ast
from .check_types import RESULT, ExprTypes, lookup
from .host import Finding, GoalCheck, MotionCheck, Settings, motion_named
from .interpreter import Interpreter
from .library import Ty, slot
from .motions import (
    calibrate_refusal,
    config_problems,
    guard_slot,
    joint_goal_problem,
    value_hint,
    value_problem,
)
from .runtime import UNKNOWN
from .scope import Scope
from .source import Span
from .values import ANGULAR_SPEED, SPEED, is_whole, show

__all__ = ["Context", "KnownMotions", "settings_key"]

#: What a static evaluation may raise when a value is not known or not valid before running:
#: anything, as a host's function among the predeclared names may raise anything; the run meets
#: it again where it happens and reports it there.
_NOT_KNOWN = Exception


def _linear_only(tys: list[Ty]) -> bool:
    """Whether a `speed` whose arguments are of the types `tys` gives mm/s and no deg/s (a bare
    number first is mm/s, as it runs)."""
    dims = []
    for i, ty in enumerate(tys):
        if ty.kind == "number":
            dims.append(SPEED if i == 0 else ANGULAR_SPEED)
        elif ty.kind == "quantity":
            dims.append(ty.dim)
        else:
            return False
    return SPEED in dims and ANGULAR_SPEED not in dims


def _is_fraction(v) -> bool:
    """A number that is not whole (2.5, infinity, NaN): a count or an index cannot be one."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and not is_whole(v)


@dataclass
class Context:
    """Where a statement stands: `certain` to run once reached, inside `try`s that catch the kinds
    `caught`, in a procedure or not; `returns` collects the types of the procedure's `return`s;
    `calibrated`: a `calibrate` earlier in this block or one around it surely ran before it;
    `exits` collects what the names' types are at each `break` and `continue` of the innermost
    loop (None outside a loop of this procedure, or of the program); `followed`: in a procedure
    followed for a call whose arguments are known."""

    certain: bool = True
    caught: frozenset[str] = frozenset()
    in_proc: bool = False
    returns: list = field(default_factory=list)
    calibrated: bool = False
    exits: list | None = None
    followed: bool = False

    @property
    def values_known(self) -> bool:
        """Whether the static pass knows the values of the names here: not in a procedure checked
        for any arguments."""
        return not self.in_proc or self.followed

    def inner(self, caught: frozenset[str] | None = None) -> Context:
        """The context of a block that may or may not run (a branch, a loop body, a handler)."""
        return replace(self, certain=False, caught=self.caught if caught is None else caught)

    def loop_body(self) -> Context:
        """The context of a loop's body, whose `break`s and `continue`s are its own."""
        return replace(self.inner(), exits=[])


class KnownMotions:
    """Checks motion statements and keeps what is known before running: the static scope, the
    settings in force, the last known goal (`previous`) and whether `calibrate` has run.
    `joint_count`: the arm's number of joints (None: not known before running)."""

    def __init__(self, types: ExprTypes, predeclared: dict, motion_check: MotionCheck | None,
                 settings: Settings | None, joint_count: int | None = None) -> None:  # fmt: skip
        self.types = types
        self.joint_count = joint_count
        self.report = types.report
        self.predeclared = predeclared
        self.motion_check = motion_check
        self.static = Interpreter(predeclared=predeclared, settings=settings)
        # The names' values where statements are being checked: the globals, or the scope of a
        # procedure call being followed.
        self.scope = self.static.globals
        self.settings = self.static.settings
        self.previous: GoalCheck | None = None
        # A sticky `speed` of mm/s alone that no straight line has used yet: a joint motion under
        # it runs at its joints' speed, which a `speed 10` written to slow the arm did not mean.
        self.unused_linear_speed: ast.Option | None = None
        self.calibrate_seen = False
        self.moved = False  # a motion (or `calibrate`) was met: the arm may be elsewhere
        # Settings fields that differ by whether a block ran (a branch, a loop's body), each with
        # that block's keyword and place: what the check finds of a motion then only may happen.
        self.varying: dict[str, tuple[str, Span]] = {}
        # Each goal the hook has checked and what it found, by `_goal_key`.
        self._checked: dict[tuple, tuple[GoalCheck, tuple[Finding, ...]]] = {}
        self.goals_followed = 0  # the goals handed to the hook on followed passes and calls
        # Motions whose outcome the hook could not foresee (a goal or a start not known, a guard):
        # a `try` around them may meet any of their failures.
        self.unforeseen = 0
        self.unreached = 0  # handlers being checked that no run reaches: their goals go unchecked

    def settle(self, before: Settings, outcomes: list[Settings], keyword: str, span: Span) -> None:
        """The settings after a block that may or may not run, `outcomes` those of each way out
        of it: a field every way agrees on takes that value; one they disagree on takes the value
        a way out of the block gave it, so the check sees what that way leads to, and is noted as
        varying from here (what the check finds with it then only may happen)."""
        changed = {}
        for name, names in _OPTION_FIELDS.items():
            values = [tuple(_field(s, f) for f in names) for s in outcomes]
            if any(v != values[0] for v in values[1:]):
                self.varying.setdefault(name, (keyword, span))
            unlike = [s for s, v in zip(outcomes, values, strict=True)
                      if v != tuple(_field(before, f) for f in names)]  # fmt: skip
            source = unlike[0] if unlike else outcomes[0]
            changed.update({f: getattr(source, f) for f in (*names, *_CARRIED.get(name, ()))})
        self.settings = replace(before, **changed)

    def saved(self) -> tuple:
        """What checking statements changes here, for `restore`: the names of the scope being
        checked and of the globals around it too."""
        scopes = []
        scope = self.scope
        while scope is not None and scope is not self.static.globals.parent:
            names = dict(scope.names)
            scopes.append((scope, names, {name: b.value for name, b in names.items()}))
            scope = scope.parent
        flags = self.settings, self.previous, self.calibrate_seen, self.moved
        return scopes, flags, self.unused_linear_speed, dict(self.varying)

    def restore(self, saved: tuple) -> None:
        scopes, flags, self.unused_linear_speed, varying = saved
        for scope, names, values in scopes:
            scope.names.clear()
            scope.names.update(names)
            for name, binding in names.items():
                binding.value = values[name]
        self.settings, self.previous, self.calibrate_seen, self.moved = flags
        self.varying = varying

    def enter(self, params, values, span: Span) -> Scope:
        """Follow a procedure call: its parameters bound to the arguments' `values`, in a scope
        of its own inside the globals, as the run binds them; returns the scope it left, for
        `leave`."""
        outer = self.scope
        self.scope = Scope(self.static.globals)
        for p, v in zip(params, values, strict=True):
            self.scope.declare(p, "param", v, span)
        return outer

    def leave(self, outer: Scope) -> None:
        self.scope = outer

    def forget(self, body, kind: str | None = None) -> None:
        """Make the names `body` assigns (those of `kind`, if given) unknown; and, for all of
        them, the arm's place too: as on a pass after passes not followed."""
        for node in ast.walk(body):
            if isinstance(node, (ast.Assign, ast.Update)):
                name = node.name if isinstance(node, ast.Assign) else node.term
                binding = self.scope.lookup(name)
                if binding is not None and kind in (None, binding.kind):
                    binding.value = UNKNOWN
        if kind is None:
            self.previous = None

    # ---- values known before running -------------------------------------------------------------

    def known(self, expr):
        """The value of `expr` if it can be known before running (else UNKNOWN)."""
        try:
            return self.evaluate(expr)
        except _NOT_KNOWN:
            return UNKNOWN

    def evaluate(self, expr):
        """The value of `expr` in the static scope. Not `Interpreter.evaluate`: `check()` has
        measured the whole program's nesting and gives the frames it needs, once for all of its
        expressions."""
        return self.static.expressions.eval(expr, self.scope)

    def value(self, kind: str, expr, certain: bool):
        """The value of a declaration's expression if it can be known before running."""
        if kind not in ("const", "tool", "var", "hold", "let") or not certain:
            return UNKNOWN
        return self.known(expr)

    def bind(self, name, kind, value, span) -> None:
        self.scope.declare(name, kind, value, span)

    def rebind(self, name, value=UNKNOWN) -> None:
        """A global's new value (by default: no longer known)."""
        binding = self.scope.lookup(name)
        if binding is not None:
            binding.value = value

    # ---- statements ------------------------------------------------------------------------------

    def known_value(self, what: str, slot_name: str, expr) -> bool:
        """A number of a motion statement known before running, checked against the range `what`
        allows (as the statement will check it); False when it is out of the range."""
        value = self.types.known_here(expr)
        if value is UNKNOWN:
            return True
        try:
            value = slot(slot_name).coerce(value)
        except _NOT_KNOWN:
            return True
        problem = value_problem(what, slot_name, value)
        if problem is not None:
            self.types.refused(problem, expr.span, "RuntimeError", value_hint(what))
        return problem is None

    def known_points(self, e: ast.Calibrate, bound: bool) -> bool:
        """A `calibrate` statement's point count, known before running, is 1 or more, and enough
        for the host's calibration (its hook `calibrate_points_problem(points) -> str | None`
        says why not): the refusal a statement whose report is dropped gives, or (`bound`) a
        warning that its report says so. Whether it may run its motions."""
        points = self.types.known_here(e.points)
        if points is UNKNOWN:
            return True
        if is_whole(points) and points < 1:
            self.types.refused(f"`calibrate` needs 1 point or more, got {points}", e.points.span,
                               "RuntimeError", "the default is 50")  # fmt: skip
            return False
        if _is_fraction(points):
            message = f"expected a whole number, got {points!r}"
            self.types.refused(message, e.points.span, "TypeError")
            return False
        hook = getattr(self.motion_check, "calibrate_points_problem", None)
        problem = None if hook is None else hook(int(points))
        if problem is None:
            return True
        message, hint = calibrate_refusal(problem)
        if bound:
            self.report("warning", f"`calibrate` will be refused: {problem}", e.span,
                        "its report's `ok` is false and nothing is saved: give more `points`")  # fmt: skip
        else:
            self.types.refused(message, e.span, "RuntimeError", hint)
        return False

    def known_count(self, expr) -> None:
        """A `for` loop's end known before running is a whole number, as the loop checks it."""
        value = self.types.known_here(expr)
        if value is not UNKNOWN and _is_fraction(value):
            message = f"`for` counts whole numbers, got {show(value)}"
            self.types.refused(message, expr.span, "TypeError")

    def sticky(self, option: ast.Option, env) -> None:
        """A setting on its own line: it changes the settings every later motion starts from."""
        errors_before = self.types.reporter.errors_seen
        self.settings, linear = self.option(option, env, self.settings)
        if self.types.certain:
            self.varying.pop(option.name, None)
        if option.name == "speed":
            refused = self.types.reporter.errors_seen > errors_before  # its own error says enough
            self.unused_linear_speed = option if linear and not refused else None

    def linear_speed_on_joint_motion(self, m: ast.Motion, settings: Settings,
                                     linear: list[ast.Option]) -> None:  # fmt: skip
        """A joint motion's speed is its joints' (deg/s): a speed of mm/s alone, on the statement
        (`linear`: its `speed` options that give mm/s alone) or set before it and not used by a
        straight line since, would be silently ignored."""
        joint = m.verb == "movej" or (m.verb in ("move", "pmove") and settings.mode == "joint")
        speeds = [option for option in m.options if option.name == "speed"]
        if not joint:
            self.unused_linear_speed = None
            return
        hint = "give deg/s, or `mode cartesian` for a straight line at that speed"
        for option in linear:
            self.report("warning", f"`{m.verb}` here is a joint motion: its speed is in deg/s "
                        "and a speed in mm/s is ignored", option.span, hint)  # fmt: skip
        sticky = self.unused_linear_speed
        if sticky is not None and not speeds:
            known = settings.speed_mm_s
            value = f" {known:g} mm/s" if known is not None else ""
            where, said = f"at line {sticky.span.shown_line}", value
            # Where the statement that set it is quoted, it says the speed itself.
            if sticky.span.file != m.span.file:  # by a program run before in the session
                where, said = f"by `{sticky.span.text()}` at {sticky.span}", ""
            elif sticky.span.source is not m.span.source:
                where, said = f"by the earlier input `{sticky.span.text()}`", ""
            self.report("warning", f"`{m.verb}` here is a joint motion: the speed{said} set "
                        f"{where} is for straight lines, and this motion runs at its joints' "
                        "speed", m.span,
                        f"give deg/s as well (`speed{value}, 30 deg/s`), or `mode cartesian` "
                        "before it for a straight line")  # fmt: skip
            self.unused_linear_speed = None

    def option(self, option: ast.Option, env, settings: Settings) -> tuple[Settings, bool]:
        """`settings` with the option applied where its value is known before running, and whether
        it is a `speed` that gives mm/s and no deg/s. Each argument is typed once."""
        name = option.name
        tys = [self.types.expr(arg, env) for arg in option.args] if name == "speed" else []
        if name == "transition":
            self.known_value("transition", "time", option.args[0])
        elif name == "speed":
            for arg, ty in zip(option.args, tys, strict=True):
                dim = ty.dim if ty.kind == "quantity" else None
                which = "angular_speed" if dim == ANGULAR_SPEED else "speed"
                if dim in (None, SPEED, ANGULAR_SPEED):
                    self.known_value("speed", which, arg)
        linear = name == "speed" and _linear_only(tys)
        try:
            return self.static.motions.apply_option(settings, option, self.scope), linear
        except _NOT_KNOWN:
            pass
        if name == "tool":
            sym = lookup(env, option.words[0])
            if sym is None:
                self.types.unknown(option.words[0], env, option.span)
            elif sym.ty.kind not in ("pose", "any"):
                self.report("error", f"`{option.words[0]}` is {sym.ty.text()}, not a tool",
                            option.span, code="TypeError")  # fmt: skip
        elif name == "transition":
            self.types.slot_arg("time", option.args[0], env)
        elif name == "speed":
            for arg, ty in zip(option.args, tys, strict=True):
                if ty.kind == "quantity" and ty.dim not in (SPEED, ANGULAR_SPEED):
                    self.report("error", f"a speed is mm/s or deg/s, got {ty.text()}", arg.span,
                                code="UnitError")  # fmt: skip
                elif ty.kind not in ("quantity", "number", "any"):
                    self.report("error", f"a speed is mm/s or deg/s, got {ty.text()}", arg.span,
                                code="TypeError")  # fmt: skip
        elif name == "config":
            for problem in config_problems(option.words):
                self.report("error", problem, option.span)
        return settings, linear

    def calibrate(self, e: ast.Calibrate, env, ctx: Context, bound: bool = True) -> Ty:
        """A `calibrate`, its report `bound` to a name or dropped."""
        for name in (e.tool, e.plate):
            sym = lookup(env, name)
            if sym is None:
                self.types.unknown(name, env, e.span)
            elif sym.ty.kind not in ("pose", "any"):
                self.report("error", f"`{name}` is {sym.ty.text()}, not a pose", e.span,
                            code="TypeError")  # fmt: skip
        runs = True
        if e.points is not None:
            self.types.slot_arg("int", e.points, env)
            runs = self.known_points(e, bound)
        if e.noise is not None:
            self.types.slot_arg("length", e.noise, env)
            self.known_value("noise", "length", e.noise)
        if runs and not e.dry:
            self.calibrate_seen = ctx.calibrated = self.moved = True
            self.previous = None
        # The host may say what its report holds, so a misspelt field is found before the run.
        return Ty("record", shape=getattr(self.motion_check, "calibrate_report", None))

    def motion(self, m: ast.Motion, env, ctx: Context) -> Ty:
        settings = self.settings
        approach, joints = None, UNKNOWN
        valid = True
        linear = []
        for option in m.options:
            if option.name in ("approach", "tol"):
                self.types.slot_arg("length", option.args[0], env)
                valid &= self.known_value(option.name, "length", option.args[0])
                if option.name == "tol" and m.verb != "pmove":
                    self.report("warning", "`tol` applies to `pmove` only", option.span)
                if option.name == "approach" and m.verb not in ("move", "pmove"):
                    self.report("warning", f"`approach` applies to `move` and `pmove` only; "
                                f"`{m.verb}` ignores it", option.span)  # fmt: skip
                if option.name == "approach":
                    approach = option.args[0]
            else:
                settings, linear_only = self.option(option, env, settings)
                if linear_only:
                    linear.append(option)
        self.linear_speed_on_joint_motion(m, settings, linear)
        for c in m.guard:
            self.types.slot_arg(guard_slot(c), c.value, env)
        if m.verb in ("move", "pmove"):
            self.types.expect_pose(m.target, env)
        elif m.verb == "movej":
            ty = self.types.expr(m.target, env)
            if ty.kind not in ("joints", "tuple", "list", "any"):
                self.report("error", f"`movej` takes joint values, got {ty.text()}",
                            m.target.span, code="TypeError")  # fmt: skip
            else:
                joints = self.types.known_slot_value(slot("joints"), m.target)
        else:
            self.types.slot_arg("length", m.target, env)
            valid &= self.known_value("depart", "length", m.target)
        if m.verb == "pmove" and settings.tool_name not in ("PEG",) and "PEG" in self.predeclared:
            self.report("warning", f"`pmove` with tool `{settings.tool_name}`: the calibration "
                        "covers the arm and the probe tool, not this tool's own errors",
                        m.span, code="NotCalibrated")  # fmt: skip
        if valid:
            self._goal_check(m, settings, approach, joints, ctx)
        else:
            self.previous, self.unforeseen = None, self.unforeseen + 1
        self.moved = True
        return RESULT

    # ---- goals known before running --------------------------------------------------------------

    def _goal_check(
        self, m: ast.Motion, settings: Settings, approach, joints, ctx: Context
    ) -> None:
        """Hand the motion's goal to the host's hook when it is known: `joints` a `movej`'s
        target as the joints slot took it, else UNKNOWN."""
        goal = None
        try:
            if m.verb in ("move", "pmove") and ctx.values_known:
                approach_mm = 0.0
                if approach is not None:
                    approach_mm = slot("length").coerce(self.evaluate(approach))
                goal = self.static.motions.goal(m.target, self.scope, settings, approach_mm, m.span)
            elif joints is not UNKNOWN:
                goal = ("joints", joints)
        except _NOT_KNOWN:
            goal = None
        if isinstance(goal, tuple):
            problem = joint_goal_problem(goal[1], self.joint_count)
            if problem is not None:
                # The host's hook plans only goals the arm can take; this one fails as it runs.
                self.types.refused(problem, m.span, "TypeError")
                goal = None
        # where a joint motion's goal lies in a configuration asked does not depend on its start
        needs_start = settings.mode != "joint" or "auto" in settings.config
        started = self.previous is not None or not self.moved or not needs_start
        if goal is None or (not isinstance(goal, tuple) and goal.moving) or self.unreached:
            self.previous, self.unforeseen = None, self.unforeseen + 1
            return
        self.unforeseen += bool(m.guard) or m.verb == "pmove" or not started
        if isinstance(goal, tuple):
            t6, joints = None, goal[1]
        else:
            t6, joints = goal.t6(0.0), None
        goal_text = m.target.span.text() if m.verb in ("move", "pmove") else None
        named = motion_named(m.verb, goal_text, m.span.text())
        known = GoalCheck(m.verb, settings, t6, joints, self.previous, ctx.certain, ctx.caught,
                          self.calibrate_seen, m.span, bool(m.guard), not self.moved, named)  # fmt: skip
        self.previous = known
        if self.motion_check is None:
            self.unforeseen += 1
            return
        key = _goal_key(known)
        if key in self._checked:  # the same goal from the same one, as on a loop's earlier pass
            known, findings = self._checked[key]
            self.previous = known  # whose end the hook has planned
        else:
            findings = tuple(self.motion_check(known))
            self._checked[key] = known, findings
            self.goals_followed += self.types.reporter.followed > 0
        for f in findings:
            self._finding(f, known, ctx, {option.name for option in m.options})

    def _finding(self, f: Finding, g: GoalCheck, ctx: Context, own: set[str]) -> None:
        """A finding of the host's hook: an error by the rule of a value the run refuses. The
        store's want of a calibration is none where a `calibrate` surely runs before the motion,
        and a warning where one may."""
        if f.kind == "NotCalibrated" and ctx.calibrated:
            return
        if f.kind == "NotCalibrated" and g.calibrated_before:
            hint = (
                "the `calibrate` before it may not run (it is in a branch, a loop, a handler "
                "or a procedure): put one where it surely runs first"
            )
            if f.hint:  # the host's own way, out of the program too
                hint = f"{hint}; {f.hint}"
            self.report("warning", f.message, g.span, hint, f.kind)
        elif f.severity == "error" and (geometric := (self.varying.keys() - own) & _WHERE_IT_GOES):
            keyword, span = self.varying[min(geometric)]
            note = f"the settings here depend on whether the `{keyword}` at {span} ran its body"
            self.report("warning", f.message, g.span, f.hint, f.kind, (*f.notes, note))
        elif f.severity == "error":
            self.types.refused(f.message, g.span, f.kind, f.hint, f.notes)
        else:
            self.report("warning", f.message, g.span, f.hint, f.kind, f.notes, f.figure)


#: The sticky options that decide where and how the arm goes, and so whether it can (the speed
#: and the transition change how fast, not whether).
_WHERE_IT_GOES = frozenset({"mode", "config", "tool"})

#: The settings fields each sticky option sets.
_OPTION_FIELDS = {
    "mode": ("mode",),
    "speed": ("speed_mm_s", "speed_rad_s"),
    "transition": ("transition_s",),
    "config": ("config",),
    "tool": ("tool_name", "tool"),
}
#: The settings fields that go with a sticky option's own and are not compared: where the
#: `config` in force was asked and what it asked come from the way out that gave the `config`.
_CARRIED = {"config": ("config_span", "config_asked")}


def _goal_key(g: GoalCheck) -> tuple:
    """What the hook's findings for a goal depend on. The motion before it is told by its own
    goal, not by the motions before that: a pass of a loop that repeats the last one's goals
    from the same goals is not checked again."""
    return (*_own_goal(g), g.certain, g.caught, g.calibrated_before, g.first,
            None if g.previous is None else _own_goal(g.previous))  # fmt: skip


def _own_goal(g: GoalCheck) -> tuple:
    arrays = tuple(None if a is None else np.asarray(a).tobytes() for a in (g.t6, g.joints_rad))
    return (g.verb, g.span, g.guarded, settings_key(g.settings), *arrays)


def settings_key(settings: Settings) -> tuple:
    """The settings as a value that compares and hashes."""
    return tuple(_field(settings, f.name) for f in fields(Settings))


def _field(settings: Settings, name: str):
    value = getattr(settings, name)
    return tuple(np.ravel(value)) if isinstance(value, np.ndarray) else value
