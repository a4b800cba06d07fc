"""Motion statements and the cell's commands: goals, settings, guards, `update`, waits and
`calibrate`, each turned into a request to the `MotionHost`.

A motion statement evaluates its goal, settings and guard and submits a `MotionRequest`; the motion
queues and the statement returns a `ResultRef`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..controller import GuardCondition
from ..kinematics import transforms as tf
from . import ast
from .errors import RclError, RclRuntimeError, RclTypeError, UnitError
from .evaluate import Evaluator, product
from .host import (
    DEFAULT_CONFIG,
    CalibrateRequest,
    Goal,
    MotionHandle,
    MotionHost,
    MotionRequest,
    Settings,
    Wait,
)
from .library import item_span, slot
from .runtime import UNKNOWN, ResultRef, host_call, to_value
from .scope import ASSIGNABLE, Scope
from .source import Span
from .values import (
    ANGULAR_SPEED,
    FORCE,
    LENGTH,
    SPEED,
    TIME,
    TORQUE,
    Pose,
    Quantity,
    Record,
    Vec,
    in_unit,
    show,
    type_name,
)

__all__ = [
    "GUARD_QUANTITY",
    "LOOP_NAME_HINT",
    "Motions",
    "calibrate_refusal",
    "change_problem",
    "config_problems",
    "guard_slot",
    "joint_goal_problem",
    "update_hint",
    "value_hint",
    "value_problem",
]

_CONFIG_AXES = (("righty", "lefty"), ("above", "below"), ("noflip", "flip"))
#: A guard condition as a program writes it, (word, axis or None), to its quantity and slot.
GUARD_QUANTITY = {
    ("force", "x"): ("force_x", "force"),
    ("force", "y"): ("force_y", "force"),
    ("force", "z"): ("force_z", "force"),
    ("force", None): ("force_norm", "force"),
    ("torque", None): ("torque_norm", "torque"),
    ("travel", None): ("travel_mm", "length"),
    ("time", None): ("time_s", "time"),
}
# What a motion statement's numbers may be, by the word that gives them: (the least value in
# internal units, whether the least itself is allowed, a hint). The planner takes nothing else.
_RANGES = {
    "speed": (0.0, False, "leave `speed` out for the planner's default"),
    "transition": (0.0, True, "`transition 0 s` (the default) stops exactly between motions"),
    "stop": (0.0, True, None),
    "waitfor": (0.0, True, None),
    "tol": (0.0, False, "leave `tol` out for the solver's default"),
    "approach": (0.0, True, "`approach` stops short of the goal, back along the tool's z"),
    "depart": (0.0, True, "`depart` backs away along the tool's z; `move` to go forward"),
    "noise": (
        0.0,
        False,
        "the measurement noise per axis, e.g. `noise 0.1 mm`; leave it out for "
        "the calibration's default",
    ),
}
_GUARD_UNIT = {"force": "N", "torque": "Nm", "length": "mm", "time": "s"}
_GUARD_DIM = {"force": FORCE, "torque": TORQUE, "length": LENGTH, "time": TIME}


class Motions:
    """Runs the motion statements; owns the sticky settings and the last motion's result.

    host: the arm (None: motion statements are errors). expressions: evaluates goals, options and
    guards. settings: the settings in force at the start.
    """

    def __init__(self, host: MotionHost | None, expressions: Evaluator, settings: Settings) -> None:
        self.host = host
        self.ev = expressions
        self.settings = settings
        self.last: ResultRef | None = None
        # True from a `waitfor DURATION` or `waitfor motion N%` until the next motion or
        # `waitfor completed`: the program has asked to be mid-motion, so readings stay there.
        self.mid_motion = False

    def statement(self, stmt: ast.Stmt, scope: Scope) -> None:
        match stmt:
            case ast.Setting(option=option):
                self.settings = self.apply_option(self.settings, option, scope)
            case ast.Calibrate():
                report = self.rvalue(stmt, scope)
                fields = report.fields if isinstance(report, Record) else {}
                if fields.get("ok") is False:
                    # the report is dropped: a refusal nobody reads must not pass in silence
                    message, hint = calibrate_refusal(fields.get("error"))
                    raise RclRuntimeError(message, stmt.span, hint=hint)
            case ast.Motion() | ast.Measure():
                self.rvalue(stmt, scope)
            case ast.Stop(duration=duration):
                dwell = self._ranged("stop", "time", duration, scope)
                self._submit(MotionRequest("stop", self.settings, dwell_s=dwell, span=stmt.span,
                                           text=stmt.span.text()), stmt.span)  # fmt: skip
            case ast.WaitCompleted():
                self._call(lambda h: h.wait(Wait("completed")), stmt.span)
                self.mid_motion = False
            case ast.WaitTime(duration=duration):
                seconds = self._ranged("waitfor", "time", duration, scope)
                self._call(lambda h: h.wait(Wait("time", duration_s=seconds)), stmt.span)
                self.mid_motion = True
            case ast.WaitMotion(percent=percent):
                if not 0 <= percent <= 100:
                    raise RclRuntimeError("`waitfor motion` takes 0% to 100%", stmt.span)
                fraction = percent / 100.0
                self._call(lambda h: h.wait(Wait("motion", fraction=fraction)), stmt.span)
                self.mid_motion = True
            case ast.Update():
                self._update(stmt, scope)
            case _:
                raise RclRuntimeError(f"cannot run {type(stmt).__name__}", stmt.span)

    def rvalue(self, e: ast.Expr, scope: Scope):
        """The value of the right side of `=`: an expression, or a motion's or command's result."""
        match e:
            case ast.Motion():
                return self._motion(e, scope)
            case ast.Measure():
                self.settle(e.span)
                tip = self._call(lambda h: h.measure_tip(), e.span)
                return Vec(np.asarray(tip, dtype=float), LENGTH)
            case ast.Calibrate():
                return self._calibrate(e, scope)
        return self.ev.eval(e, scope)

    def goal(self, target: ast.Expr, scope: Scope, settings: Settings, approach_mm: float,
             span: Span) -> Goal:  # fmt: skip
        """The goal of `move TARGET`: a position equation, or a pose for the current tool."""
        decl = None
        if isinstance(target, ast.Name):
            binding = scope.lookup(target.id)
            if binding is not None and binding.kind == "pos" and binding.value is not UNKNOWN:
                decl = binding.value.decl
        if decl is None:
            tool_ast = ast.Name("__tool__", target.span)
            decl = ast.PosDecl(
                "", (ast.Name("T6", target.span), tool_ast), target, target.span, target.span
            )
            tool = settings.tool
            tool_name = settings.tool_name
        else:
            tool_terms = decl.lhs[decl.t6_index + 1 :]
            tool = product([self.ev.pose(t, scope, None) for t in tool_terms])
            tool_name = " * ".join(_term_text(t) for t in tool_terms) or "flange"
        latched = Scope(scope)
        latched.declare("__tool__", "const", Pose(tool), span)
        reads = set()
        moving = False
        for name in _names_in(decl, scope):
            b = scope.lookup(name)
            if b is None:
                continue
            if b.kind == "hold":
                latched.declare(name, "hold", b.value, b.span)
            elif b.kind == "var":
                reads.add(name)
            elif b.kind == "func":
                moving = True
        start_t = self.ev.time(None, span).value

        def at(t_s: np.ndarray) -> np.ndarray:
            t = np.asarray(t_s, dtype=float)
            m = self.ev.solve(decl, latched, t if moving else None, approach_mm)
            return np.broadcast_to(m, (*t.shape, 4, 4)) if m.ndim == 2 else m

        # Evaluate once now, so a bad goal fails at the statement, not later inside the planner.
        if not np.all(np.isfinite(at(np.array([start_t])))):
            raise RclRuntimeError(
                "the goal is not finite: a value in it is infinite or not a number", target.span
            )
        return Goal(at, tool, tool_name, moving, frozenset(reads), target.span.text(), span)

    def apply_option(self, s: Settings, option: ast.Option, scope: Scope) -> Settings:
        """`s` with one setting (`mode`, `config`, `tool`, `transition`, `speed`) changed."""
        name = option.name
        if name == "mode":
            return replace(s, mode=option.words[0])
        if name == "config":
            merged = _merge_config(s.config, option.words, option.span)
            asked = () if merged == ("auto",) else _merge_axes(s.config_asked, option.words)
            return replace(s, config=merged, config_span=option.span, config_asked=asked)
        if name == "tool":
            tool_name = option.words[0]
            v = self.ev.lookup(tool_name, scope, option.span)
            if not isinstance(v, Pose):
                raise RclTypeError(f"`{tool_name}` is {type_name(v)}, not a tool", option.span)
            return replace(s, tool_name=tool_name, tool=v.m)
        if name == "transition":
            return replace(
                s, transition_s=self._ranged("transition", "time", option.args[0], scope)
            )
        if name == "speed":
            changes = {}
            for i, arg in enumerate(option.args):
                v = self.ev.eval(arg, scope)
                dim = v.dim if isinstance(v, Quantity) else (SPEED if i == 0 else ANGULAR_SPEED)
                if dim == SPEED:
                    changes["speed_mm_s"] = self._ranged("speed", "speed", arg, scope)
                elif dim == ANGULAR_SPEED:
                    changes["speed_rad_s"] = self._ranged("speed", "angular_speed", arg, scope)
                else:
                    raise UnitError(f"a speed is mm/s or deg/s, got {type_name(v)}", arg.span)
            return replace(s, **changes)
        raise RclRuntimeError(f"`{name}` applies to one motion only", option.span)

    # ---- the statements --------------------------------------------------------------------------

    def _motion(self, m: ast.Motion, scope: Scope) -> ResultRef:
        settings = self.settings
        approach_mm = 0.0
        tol_mm = None
        for option in m.options:
            if option.name == "approach":
                approach_mm = self._ranged("approach", "length", option.args[0], scope)
            elif option.name == "tol":
                tol_mm = self._ranged("tol", "length", option.args[0], scope)
            else:
                settings = self.apply_option(settings, option, scope)
        guard = tuple(self._guard(c, scope) for c in m.guard)
        text = m.span.text()
        if m.verb in ("move", "pmove"):
            goal = self.goal(m.target, scope, settings, approach_mm, m.span)
            request = MotionRequest(m.verb, settings, goal=goal, guard=guard, tol_mm=tol_mm,
                                    span=m.span, text=text)  # fmt: skip
        elif m.verb == "movej":
            q = self.ev.eval(m.target, scope)
            try:
                joints = slot("joints").coerce(q)
            except RclError as err:
                raise err.located(item_span(m.target, err)) from None
            n_joints = len(self._call(lambda h: h.joints(), m.span))
            problem = joint_goal_problem(joints, n_joints)
            if problem is not None:
                raise RclTypeError(problem, m.span)
            request = MotionRequest("movej", settings, joints_rad=joints, guard=guard,
                                    span=m.span, text=text)  # fmt: skip
        else:
            distance = self._ranged("depart", "length", m.target, scope)
            request = MotionRequest("depart", settings, distance_mm=distance, guard=guard,
                                    span=m.span, text=text)  # fmt: skip
        handle = self._submit(request, m.span)
        self.last = ResultRef(self.host, handle, m.span)
        return self.last

    def _guard(self, c: ast.GuardCond, scope: Scope) -> GuardCondition:
        quantity, slot_name = GUARD_QUANTITY[(c.quantity, c.axis)]
        internal = self.ev.slot(slot_name, c.value, scope)
        unit = _GUARD_UNIT[slot_name]
        threshold = float(in_unit(Quantity(internal, _GUARD_DIM[slot_name]), unit))
        return GuardCondition(quantity, c.op, threshold)

    def _calibrate(self, c: ast.Calibrate, scope: Scope):
        tool = self.ev.lookup(c.tool, scope, c.span)
        plate = self.ev.lookup(c.plate, scope, c.span)
        if not isinstance(tool, Pose) or not isinstance(plate, Pose):
            raise RclTypeError("`calibrate` needs a tool and a plate, both poses", c.span)
        points = 50 if c.points is None else self.ev.slot("int", c.points, scope)
        if points < 1:
            raise RclRuntimeError(f"`calibrate` needs 1 point or more, got {points}", c.points.span)
        noise_mm = None if c.noise is None else self._ranged("noise", "length", c.noise, scope)
        request = CalibrateRequest(
            c.tool, tool.m, c.plate, plate.m, points, c.dry, c.span, noise_mm=noise_mm,
            robust=c.robust, accept=c.accept,
        )  # fmt: skip
        self.mid_motion = False
        return to_value(self._call(lambda h: h.calibrate(request), c.span))

    def _update(self, stmt: ast.Update, scope: Scope) -> None:
        """`update TERM from POS`: TERM = inv(A) · (L · T6 · TOOL) · inv(B) for RHS = A·TERM·B."""
        binding = scope.lookup(stmt.pos)
        if binding is None or binding.kind != "pos":
            raise RclTypeError(f"`{stmt.pos}` is not a position equation", stmt.span)
        decl = binding.value.decl
        term = scope.lookup(stmt.term)
        kind = None if term is None else term.kind
        problem = change_problem(stmt.term, kind)
        if problem is not None:
            raise RclRuntimeError(problem, stmt.span, hint=update_hint(stmt.term, kind, decl))
        factors = ast.factors(decl.rhs)
        hits = [i for i, f in enumerate(factors) if isinstance(f, ast.Name) and f.id == stmt.term]
        if len(hits) != 1:
            raise RclRuntimeError(
                f"`{stmt.term}` must appear once as a term of `{stmt.pos}`'s right side", stmt.span
            )
        k = decl.t6_index
        self.settle(stmt.span)
        t6 = np.asarray(self._call(lambda h: h.t6(), stmt.span), dtype=float)
        lhs = product(
            [self.ev.pose(t, scope, None) for t in decl.lhs[:k]]
            + [t6]
            + [self.ev.pose(t, scope, None) for t in decl.lhs[k + 1 :]]
        )
        i = hits[0]
        a = product([self.ev.pose(f, scope, None) for f in factors[:i]])
        b = product([self.ev.pose(f, scope, None) for f in factors[i + 1 :]])
        term.value = Pose(tf.inv(a) @ lhs @ tf.inv(b))
        if term.kind == "var":
            self._call(lambda h: h.var_changed(stmt.term), stmt.span)

    def _ranged(self, what: str, slot_name: str, expr: ast.Expr, scope: Scope) -> float:
        """The value of `expr` for the slot, refused when out of the range `what` allows."""
        value = self.ev.slot(slot_name, expr, scope)
        problem = value_problem(what, slot_name, value)
        if problem is not None:
            raise RclRuntimeError(problem, expr.span, hint=value_hint(what))
        return value

    def settle(self, span: Span) -> None:
        """Before a reading of the arm (`update`, `measure tip`, `now()`): let the queued motions
        finish, so the reading is of where the program has sent the arm, unless the program has
        just waited to a point mid-motion."""
        if not self.mid_motion:
            self._call(lambda h: h.wait(Wait("completed")), span)

    def _submit(self, request: MotionRequest, span: Span) -> MotionHandle:
        self.mid_motion = False
        return host_call(self.host, lambda h: h.submit(request), span, submitting=request)

    def _call(self, fn, span: Span | None):
        return host_call(self.host, fn, span)


def calibrate_refusal(error: str) -> tuple[str, str]:
    """What a `calibrate` statement whose report is dropped says when it was refused for
    `error`: the message and the hint."""
    return (
        f"`calibrate` was refused: {error}; nothing was saved",
        "bind the report (`cal = calibrate ...`) and test `cal.ok` to carry on after a refusal",
    )


def guard_slot(c: ast.GuardCond) -> str:
    """The library slot a guard's threshold fills (`force`, `torque`, `length` or `time`)."""
    return GUARD_QUANTITY[(c.quantity, c.axis)][1]


def joint_goal_problem(q: np.ndarray, n_joints: int | None) -> str | None:
    """Why `q` cannot be a `movej` goal for an arm of `n_joints` joints (None: it can; an unknown
    count checks the values only). The host's planner takes only a finite (n,) vector."""
    if n_joints is not None and np.shape(q) != (n_joints,):
        return (
            f"`movej` needs {n_joints} joint values (this arm has {n_joints} joints), "
            f"got {np.size(q)}"
        )
    if not np.all(np.isfinite(q)):
        return "`movej` needs finite joint values"
    return None


def value_problem(what: str, slot_name: str, value) -> str | None:
    """Why `value` (internal units, filling the library slot `slot_name`) cannot be the number
    `what` gives (`speed`, `transition`, `stop`, `waitfor`, `tol`, `approach`, `depart`,
    `calibrate`'s `noise`)."""
    least, closed, _ = _RANGES[what]
    v = np.asarray(value, dtype=float)
    dim = slot(slot_name).dim
    if not np.all(np.isfinite(v)):
        return f"`{what}` must be finite, got {show(Quantity(value, dim))}"
    if np.all(v >= least if closed else v > least):
        return None
    least_text = show(Quantity(least, dim))
    bound = f"{least_text} or more" if closed else f"more than {least_text}"
    return f"`{what}` must be {bound}, got {show(Quantity(value, dim))}"


#: What a name no statement can change is, by its kind, as a message says it.
_UNCHANGEABLE = {
    "predeclared": "provided by the cell",
    "builtin": "a built-in function",
    "const": "a `const`",
    "tool": "a `tool`",
    "func": "a `func`",
    "pos": "a position equation",
    "proc": "a procedure",
}


#: What to do when a `for` is given a name of the same scope it cannot assign (a `const`, a proc).
LOOP_NAME_HINT = "a `for` assigns its name at each pass: give the loop a name of its own"


def change_problem(name: str, kind: str | None, how: str = "updated") -> str | None:
    """Why a statement cannot change `name`, a name of this kind (None: not declared), as the
    statement changes it (`update TERM from POS`: `updated`; `NAME = value`: `assigned`); None
    when it can."""
    if kind in ASSIGNABLE:
        return None
    return f"`{name}` is {_UNCHANGEABLE.get(kind, 'not declared')} and cannot be {how}"


def update_hint(term: str, kind: str | None, decl: ast.PosDecl | None) -> str:
    """What to write instead of an update's `change_problem`: for a name the cell provides, a frame of
    the program's own in its place in the position `decl` (None: unknown)."""
    if kind not in ("predeclared", "builtin"):
        return "declare it `var` (or `hold`) and update that"
    mine = term.upper() if term != term.upper() else f"MY_{term}"
    factors = ast.factors(decl.rhs) if decl is not None else []
    factor = next((f for f in factors if _named(f, term)), None)
    value = factor.span.text() if factor is not None else "..."
    pos = decl.name if decl is not None else "POS"
    return (
        f"declare your own frame, `var {mine} = {value}`, write `{mine}` for it in `{pos}`, and "
        f"update that: `update {mine} from {pos}`"
    )


def _named(e: ast.Expr, name: str) -> bool:
    """Whether the factor `e` is the name, or a call of it."""
    if isinstance(e, ast.Call):
        e = e.func
    return isinstance(e, ast.Name) and e.id == name


def value_hint(what: str) -> str | None:
    """What to write instead of a `value_problem`."""
    return _RANGES[what][2]


def config_problems(words: tuple[str, ...]) -> list[str]:
    """What is wrong with a `config` option's words, in order (none: they are consistent)."""
    problems = []
    if "auto" in words and len(words) > 1:
        problems.append("`auto` stands alone: the configuration nearest the arm")
    for pair in _CONFIG_AXES:
        if len([w for w in words if w in pair]) > 1:
            problems.append(f"choose one of {' and '.join(pair)}, not both")
    return problems


def _merge_config(current: tuple[str, ...], words: tuple[str, ...], span: Span) -> tuple[str, ...]:
    problems = config_problems(words)
    if problems:
        raise RclRuntimeError(problems[0], span)
    if "auto" in words:
        return ("auto",)
    return _merge_axes(DEFAULT_CONFIG if current == ("auto",) else current, words)


def _merge_axes(before: tuple[str, ...], words: tuple[str, ...]) -> tuple[str, ...]:
    """The configuration words after `config WORDS`, `before` those before, one an axis at most,
    in axis order: each axis it names takes its word, the others keep theirs."""
    merged = []
    for pair in _CONFIG_AXES:
        named = [w for w in words if w in pair] or [w for w in before if w in pair]
        merged.extend(named[:1])
    return tuple(merged)


def _term_text(e: ast.Expr) -> str:
    return e.id if isinstance(e, ast.Name) else "term"


def _names_in(node, scope: Scope) -> list[str]:
    """Names a goal reads, through the position equations it refers to."""
    seen = set()
    out = []
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, ast.Name):
            if n.id in seen:
                continue
            seen.add(n.id)
            out.append(n.id)
            b = scope.lookup(n.id)
            if b is not None and b.kind == "pos":
                stack.append(b.value.decl)
        elif isinstance(n, ast.Call):
            stack.extend(n.args)
            stack.append(n.func)
        elif isinstance(n, (ast.Binary, ast.Compare, ast.Logic)):
            stack.extend((n.left, n.right))
        elif isinstance(n, (ast.Unary, ast.Not)):
            stack.append(n.operand)
        elif isinstance(n, ast.Field):
            stack.append(n.obj)
        elif isinstance(n, ast.Index):
            stack.extend((n.obj, n.index))
        elif isinstance(n, (ast.TupleExpr, ast.ListExpr)):
            stack.extend(n.items)
        elif isinstance(n, ast.PosDecl):
            stack.extend(n.lhs)
            stack.append(n.rhs)
    return out
