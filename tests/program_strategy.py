"""A hypothesis strategy for well-formed rclang programs, built from the language's parts.

`programs()` draws a `Program`: its top-level chunks (a statement, or a whole block, as a REPL user
would enter them one at a time) over names it declared, of the kinds it declared them. Operands
are mostly of the right kind and sometimes of another (a length where an angle goes, a pose in
arithmetic, a builtin with too many arguments); goals are mostly around the plate and HOME and
sometimes wild (huge, negative or zero lengths, 1e300, angles of 1e6 deg, inside the base, NaN
from 0/0). Loops are bounded, but a runaway recursion or a loop longer than the host's step limit
is among what can be drawn: both must end in a located error. Loop bodies may leave early, by a
`break` or `continue` on its own or under an `if`, and by mistake one may stand outside a loop.
"""

from __future__ import annotations

from dataclasses import dataclass

from hypothesis import strategies as st

UNITS = {
    "length": ("mm", "cm", "m"),
    "angle": ("deg", "rad"),
    "time": ("s", "ms"),
    "speed": ("mm/s", "m/s"),
    "aspeed": ("deg/s", "rad/s"),
    "force": ("N",),
    "torque": ("Nm",),
}
QUANTITIES = tuple(UNITS)
KINDS = ("num", *QUANTITIES, "pose", "vec", "joints", "str", "bool", "list")
PLAIN_NUMBERS = ("0", "1", "2", "3", "5", "10", "20", "30", "50", "100", "2.5", "0.5", "45", "90")
WILD_NUMBERS = ("0", "1e300", "1e-300", "1e6", "1e308", "123456789", "1e-9", "0.000001", "1e20")
ERROR_KINDS = (
    "Unreachable", "JointLimit", "Singular", "ConfigUnavailable", "Collision",
    "GuardNotTriggered", "NotConverged", "MotionError", "NotCalibrated", "UnitError",
    "TypeError", "NameError", "RuntimeError", "AssertionError", "UserError", "Error",
)  # fmt: skip
ERROR_FIELDS = ("kind", "message", "line", "hint", "reason", "joint", "margin_rad", "side", "goal")
RESULT_FIELDS = {
    "ok": "bool", "reason": "str", "triggered": "str", "t6": "pose", "q": "joints",
    "t6_nominal": "pose", "config": "str", "changed": "bool", "duration": "time",
    "force": "vec", "torque": "vec", "verb": "str", "precise": "bool", "residual": "length",
    "residual_angle": "angle", "iterations": "num", "calibration_version": "num",
    "dq_nominal": "joints",
}  # fmt: skip
POSE_FIELDS = {
    "p": "vec", "x": "length", "y": "length", "z": "length", "rpy": "list", "roll": "angle",
    "pitch": "angle", "yaw": "angle", "eul": "list", "xaxis": "vec", "yaxis": "vec",
    "zaxis": "vec",
}  # fmt: skip
CONFIG_WORDS = ("righty", "lefty", "above", "below", "flip", "noflip", "auto")


@dataclass(frozen=True)
class Program:
    """A drawn program: `chunks` are its top-level statements and blocks, in order."""

    chunks: tuple[str, ...]

    @property
    def text(self) -> str:
        return "".join(c + "\n" for c in self.chunks)


class _Writer:
    """Draws the parts of one program, keeping the names it has declared by kind."""

    def __init__(self, draw, wild: bool, mistakes: float, straight: bool = False) -> None:
        self.draw = draw
        self.straight = straight
        self.wild = wild
        self.mistakes = mistakes
        self.names: dict[str, list[str]] = {k: [] for k in (*KINDS, "result", "error")}
        self.procs: list[tuple[str, int]] = []
        self.funcs: list[str] = []
        self.positions: list[tuple[str, str | None]] = []  # (position, a var term in it)
        self.tools: list[str] = []
        self.assignable: list[tuple[str, str]] = []  # (name, kind) of let/var/hold names
        self.lists: dict[str, list[str]] = {k: [] for k in QUANTITIES}  # lists of one quantity
        self.count = 0
        self.in_proc = False
        self.loops = 0  # the loops around the statement being drawn

    # ---- drawing helpers ------------------------------------------------------------------------

    def pick(self, options):
        return self.draw(st.sampled_from(tuple(options)))

    def chance(self, p: float) -> bool:
        return self.draw(st.integers(0, 999)) < p * 1000

    def fresh(self, prefix: str) -> str:
        self.count += 1
        return f"{prefix}{self.count}"

    def number(self) -> str:
        if self.wild and self.chance(0.25):
            return self.pick(WILD_NUMBERS)
        return self.pick(PLAIN_NUMBERS)

    def quantity(self, kind: str) -> str:
        return f"{self.number()} {self.pick(UNITS[kind])}"

    # ---- expressions ----------------------------------------------------------------------------

    def expr(self, kind: str, depth: int = 0) -> str:
        if self.chance(self.mistakes):
            kind = self.pick(KINDS)  # a mistyped operand
        if depth >= 3 or self.chance(0.45):
            return self.leaf(kind)
        return getattr(self, f"_{kind}")(depth + 1)

    def leaf(self, kind: str) -> str:
        named = self.names.get(kind, [])
        if named and self.chance(0.4):
            return self.pick(named)
        if kind == "num":
            return self.number()
        if kind in UNITS:
            return self.quantity(kind)
        if kind == "pose":
            return self.pick(("PLATE", "PEG", "BASE", "T6", "WORLD", "I", self.plate_goal()))
        if kind == "vec":
            return f"vec({self.number()}, {self.number()}, {self.number()})"
        if kind == "joints":
            return self.pick(("HOME", self.joint_literal()))
        if kind == "str":
            return self.pick(('"text"', '""', '"a\\tb"', '"quote \\" in"', '"back\\\\slash"'))
        if kind == "bool":
            return self.pick(("true", "false"))
        return self.pick(("[1, 2, 3]", "[]", "(1 mm, 2 mm)", '["a", 2 s, true]', "[HOME]"))

    def length(self, depth: int = 2) -> str:
        return self.expr("length", depth)

    def angle(self, depth: int = 2) -> str:
        return self.expr("angle", depth)

    def args(self, kinds, depth: int) -> str:
        """Arguments of `kinds`, sometimes one too few or too many."""
        parts = [self.expr(k, depth) for k in kinds]
        if self.chance(self.mistakes):
            parts = parts[:-1] if parts and self.chance(0.5) else [*parts, self.expr("num", depth)]
        return ", ".join(parts)

    def plate_goal(self) -> str:
        i, j = self.draw(st.integers(1, 6)), self.draw(st.integers(0, 6))
        if self.wild and self.chance(0.1):
            i = self.pick((-1, 7, 9, 1000000))
        off = self.draw(st.sampled_from((10, 30, 60, 100, 200, 0)))
        lateral = self.draw(st.sampled_from((0, 5, -20)))
        return f"PLATE * mark({i}, {j}) * trsl({lateral} mm, 0, -{off} mm)"

    def joint_literal(self) -> str:
        base = [0, -90, 180, 0, 0, 0]
        angles = [str(a + self.draw(st.sampled_from((0, 0, 10, -15, 30)))) for a in base]
        if self.wild and self.chance(0.2):
            angles[self.draw(st.integers(0, 5))] = self.pick(("1e6", "1e300", "720", "0 / 0"))
        if self.chance(self.mistakes):
            angles = angles[: self.draw(st.integers(0, 7))]
        if self.chance(0.1):
            angles = [a + " deg" if a[-1].isdigit() else a for a in angles]
        return f"joints({', '.join(angles)})"

    def _num(self, d: int) -> str:
        return self.pick(
            (
                lambda: f"{self.expr('num', d)} {self.pick('+-*/')} {self.expr('num', d)}",
                lambda: f"-{self.expr('num', d)}",
                lambda: f"{self.length(d)} / {self.length(d)}",
                lambda: (
                    f"{self.pick(('floor', 'ceil', 'round', 'sqrt', 'abs'))}({self.expr('num', d)})"
                ),
                lambda: f"mod({self.args(('num', 'num'), d)})",
                lambda: f"len({self.expr('list', d)})",
                lambda: f"{self.pick(('sin', 'cos', 'tan'))}({self.angle(d)})",
                lambda: "0 / 0",
                lambda: f"{self.expr('joints', d)}.n",
                lambda: f"{self.expr('list', d)}[{self.index()}]",
                lambda: f"{self.expr('angle', d)} / 1 deg",
                lambda: f"{self.funcs_or('num')}",
            )
        )()

    def index(self) -> str:
        return self.pick(("0", "1", "2", "5", "-1", "1.5", "1e300", "0 / 0"))

    def _quantity_of(self, kind: str, d: int) -> str:
        other = self.pick(QUANTITIES)
        return self.pick(
            (
                lambda: f"{self.expr(kind, d)} {self.pick('+-')} {self.expr(kind, d)}",
                lambda: f"{self.expr('num', d)} * {self.expr(kind, d)}",
                lambda: f"{self.expr(kind, d)} / {self.expr('num', d)}",
                lambda: f"{self.expr(kind, d)} * {self.expr(other, d)} / {self.expr(other, d)}",
                lambda: f"{self.pick(('abs', 'min', 'max'))}({self.args((kind, kind), d)})",
                lambda: f"sqrt({self.expr(kind, d)} * {self.expr(kind, d)})",
                lambda: f"-{self.expr(kind, d)}",
                lambda: f"({self.expr(kind, d)})",
                lambda: f"{self.sequence_of(kind, d)}[{self.index()}]",
            )
        )()

    def sequence_of(self, kind: str, d: int) -> str:
        """A list or tuple whose items are all of one quantity `kind`, written out or named."""
        if self.lists[kind] and self.chance(0.5):
            return self.pick(self.lists[kind])
        items = ", ".join(self.expr(kind, d) for _ in range(self.draw(st.integers(1, 3))))
        return f"[{items}]" if self.chance(0.7) else f"({items}, {self.expr(kind, d)})"

    def _length(self, d: int) -> str:
        if self.chance(0.4):
            return self._quantity_of("length", d)
        return self.pick(
            (
                lambda: f"{self.expr('pose', d)}.{self.pick('xyz')}",
                lambda: f"{self.expr('vec', d)}.{self.pick('xyz')}",
                lambda: f"{self.expr('vec', d)}[{self.index()}]",
                lambda: f"distance({self.args(('pose', 'pose'), d)})",
                lambda: f"distance({self.args(('vec', 'vec'), d)})",
                lambda: f"norm({self.expr('vec', d)})",
                lambda: f"{self.expr('speed', d)} * {self.expr('time', d)}",
            )
        )()

    def _angle(self, d: int) -> str:
        if self.chance(0.4):
            return self._quantity_of("angle", d)
        return self.pick(
            (
                lambda: f"atan2({self.args(('length', 'length'), d)})",
                lambda: f"angle({self.args(('pose', 'pose'), d)})",
                lambda: f"{self.expr('pose', d)}.{self.pick(('roll', 'pitch', 'yaw'))}",
                lambda: f"{self.expr('joints', d)}[{self.index()}]",
                lambda: f"{self.expr('pose', d)}.rpy[{self.index()}]",
                lambda: f"{self.expr('aspeed', d)} * {self.expr('time', d)}",
            )
        )()

    def _time(self, d: int) -> str:
        if self.chance(0.6):
            return self._quantity_of("time", d)
        return self.pick(
            (
                lambda: f"{self.length(d)} / {self.expr('speed', d)}",
                lambda: "now()",
                lambda: f"{self.result_name()}.duration",
            )
        )()

    def _speed(self, d: int) -> str:
        return self.pick(
            (
                lambda: self._quantity_of("speed", d),
                lambda: f"{self.length(d)} / {self.expr('time', d)}",
            )
        )()

    def _aspeed(self, d: int) -> str:
        return self.pick(
            (
                lambda: self._quantity_of("aspeed", d),
                lambda: f"{self.angle(d)} / {self.expr('time', d)}",
            )
        )()

    def _force(self, d: int) -> str:
        return self.pick(
            (
                lambda: self._quantity_of("force", d),
                lambda: f"{self.result_name()}.force.{self.pick('xyz')}",
                lambda: f"{self.expr('torque', d)} / {self.length(d)}",
            )
        )()

    def _torque(self, d: int) -> str:
        return self.pick(
            (
                lambda: self._quantity_of("torque", d),
                lambda: f"{self.expr('force', d)} * {self.length(d)}",
            )
        )()

    def _pose(self, d: int) -> str:
        return self.pick(
            (
                lambda: f"trsl({self.args(('length', 'length', 'length'), d)})",
                lambda: f"trsl({self.expr('vec', d)})",
                lambda: f"{self.pick(('rotx', 'roty', 'rotz'))}({self.args(('angle',), d)})",
                lambda: f"rot({self.args(('vec', 'angle'), d)})",
                lambda: f"{self.pick(('rpy', 'eul'))}({self.args(('angle', 'angle', 'angle'), d)})",
                lambda: f"inv({self.expr('pose', d)})",
                lambda: f"{self.expr('pose', d)} * {self.expr('pose', d)}",
                lambda: f"{self.expr('pose', d)} * {self.expr('pose', d)} * {self.expr('pose', d)}",
                lambda: self.plate_goal(),
                lambda: f"{self.result_name()}.{self.pick(('t6', 't6_nominal'))}",
                lambda: self.funcs_or("pose", call=True),
                lambda: f"mark({self.args(('num', 'num'), d)})",
            )
        )()

    def _vec(self, d: int) -> str:
        return self.pick(
            (
                lambda: f"vec({self.args(('length', 'length', 'length'), d)})",
                lambda: f"{self.expr('pose', d)}.{self.pick(('p', 'xaxis', 'yaxis', 'zaxis'))}",
                lambda: f"{self.expr('pose', d)} * {self.expr('vec', d)}",
                lambda: f"{self.expr('vec', d)} {self.pick('+-')} {self.expr('vec', d)}",
                lambda: f"{self.expr('num', d)} * {self.expr('vec', d)}",
                lambda: f"{self.expr('vec', d)} / {self.expr('num', d)}",
                lambda: f"{self.expr('vec', d)} * {self.length(d)}",
            )
        )()

    def _joints(self, d: int) -> str:
        return self.pick(
            (
                lambda: self.joint_literal(),
                lambda: f"{self.result_name()}.q",
                lambda: f"joints({self.args(('angle',) * 6, d)})",
            )
        )()

    def _str(self, d: int) -> str:
        return self.pick(
            (
                lambda: f"{self.expr('str', d)} + {self.expr('str', d)}",
                lambda: f"fmt({self.args((self.pick(('num', *QUANTITIES)), 'num'), d)})",
                lambda: f"fmt({self.expr('length', d)}, {self.index()}, {self.number()})",
                lambda: (
                    f"{self.result_name()}.{self.pick(('reason', 'triggered', 'config', 'verb'))}"
                ),
                lambda: f"{self.error_name()}.{self.pick(('kind', 'message', 'hint'))}",
            )
        )()

    def _bool(self, d: int) -> str:
        kind = self.pick(KINDS)
        # A comparison and a `not` bind looser than arithmetic and do not chain: in brackets they
        # can stand anywhere an operand does (`x * (not b)`, `(a < b) == c`).
        return self.pick(
            (
                lambda: (
                    f"({self.expr(kind, d)} {self.pick(('==', '!=', '<', '<=', '>', '>='))} "
                    f"{self.expr(kind, d)})"
                ),
                lambda: f"{self.expr('bool', d)} {self.pick(('and', 'or'))} {self.expr('bool', d)}",
                lambda: f"(not {self.expr('bool', d)})",
                lambda: f"near({self.args(('pose', 'pose', 'length'), d)})",
                lambda: f"near({self.args(('vec', 'vec', 'length'), d)})",
                lambda: f"{self.result_name()}.{self.pick(('ok', 'changed', 'precise'))}",
            )
        )()

    def _list(self, d: int) -> str:
        items = [self.expr(self.pick(KINDS), d) for _ in range(self.draw(st.integers(0, 3)))]
        return self.pick(
            (
                lambda: f"[{', '.join(items)}]",
                lambda: self.sequence_of(self.pick(QUANTITIES), d),
                lambda: f"({self.expr('num', d)}, {', '.join(items) or '2'})",
                lambda: f"{self.expr('pose', d)}.{self.pick(('rpy', 'eul'))}",
                lambda: f"{self.expr('list', d)} + {self.expr('list', d)}",
            )
        )()

    def result_name(self) -> str:
        return self.pick((*self.names["result"], "last"))

    def error_name(self) -> str:
        return self.pick(self.names["error"]) if self.names["error"] else self.leaf("str")

    def funcs_or(self, kind: str, call: bool = False) -> str:
        """A call of a declared procedure, or a func term (bare or called), else a leaf."""
        options = []
        if self.procs:
            name, arity = self.pick(self.procs)
            n = arity + self.chance(self.mistakes)
            options.append(f"{name}({', '.join(self.expr(self.pick(KINDS), 3) for _ in range(n))})")
        if kind == "pose" and self.funcs:
            f = self.pick(self.funcs)
            options.append(f"{f}({self.expr('time', 3)})" if call else f)
        return self.pick(options) if options else self.leaf(kind)

    # ---- statements -----------------------------------------------------------------------------

    def declare(self, kind: str, name: str, assignable: bool = True) -> None:
        self.names[kind].append(name)
        if assignable:
            self.assignable.append((name, kind))

    def statement(self, depth: int) -> str:
        if self.straight:
            makers = [self.s_let, self.s_let, self.s_print, self.s_assign, self.s_assert]
            if depth == 0:
                makers.append(self.s_once)
                if not self.in_proc:
                    makers.append(self.s_called)
            if depth < 2:
                makers.append(self.s_count)
            return self.pick(makers)(depth)
        makers = [
            self.s_let, self.s_let, self.s_print, *(self.s_motion,) * (6 if self.wild else 3),
            self.s_setting, self.s_wait, self.s_assign, self.s_measure, self.s_assert,
            self.s_transform_decl,
        ]  # fmt: skip
        if depth < 2:
            makers += [self.s_if, self.s_for, self.s_while, self.s_try]
        if depth == 0 and not self.in_proc:
            makers += [self.s_proc, self.s_recursion, self.s_func, self.s_pos, self.s_update]
        if self.in_proc:
            makers.append(lambda d: f"return {self.expr(self.pick(KINDS))}")
        if self.chance(0.02):
            makers.append(self.s_calibrate)
        if self.loops or self.chance(self.mistakes):
            makers += [self.s_loop_exit] * (4 if self.loops else 1)
        return self.pick(makers)(depth)

    def loop_body(self, depth: int) -> str:
        self.loops += 1
        try:
            return self.block(depth)
        finally:
            self.loops -= 1

    def s_loop_exit(self, depth: int) -> str:
        word = self.pick(("break", "continue"))
        if self.chance(0.6):
            return f"if {self.expr('bool')}\n  {word}\nend"
        return word

    def s_once(self, depth: int) -> str:
        """A loop whose body runs once, each of its statements, to a `break` or a `continue` that
        ends its only pass: a straight program stays straight."""
        if self.chance(0.5):
            head, word = "while true", "break"
        else:
            name = self.fresh("i")
            self.declare("num", name, assignable=False)
            head, word = f"for {name} in 1 .. 1", self.pick(("break", "continue"))
        return f"{head}\n{self.loop_body(depth)}\n  {word}\nend"

    def s_count(self, depth: int) -> str:
        """A `for` whose bounds are known and whose body has no way out: each pass runs each of
        its statements, until one fails, and a straight program stays straight."""
        name = self.fresh("i")
        lo, hi = self.pick(("0", "-2")), self.pick(("0", "2", "3", "7"))  # a pass at least
        self.declare("num", name, assignable=False)
        body = self.loop_body(depth)
        if self.chance(0.5):  # a mark off the plate's grid on some passes (-2 or 7)
            body += f"\n  print mark({name}, 3)"
        return f"for {name} in {lo} .. {hi}\n{body}\nend"

    def s_called(self, depth: int) -> str:
        """A procedure of straight statements over its parameters, then called once or twice with
        drawn arguments: each call runs each of its statements, until one fails, and a straight
        program stays straight."""
        name = self.fresh("proc")
        kinds = [self.pick(KINDS) for _ in range(self.draw(st.integers(0, 2)))]
        params = [self.fresh("a") for _ in kinds]
        saved = [{k: list(v) for k, v in names.items()} for names in (self.names, self.lists)]
        assignable = list(self.assignable)
        self.in_proc = True
        for p, kind in zip(params, kinds, strict=True):
            self.declare(kind, p)
        body = self.block(0)
        if params and self.chance(0.5):  # a mark off the plate's grid for some arguments
            body += f"\n  print mark({params[0]}, 3)"
        self.in_proc = False
        (self.names, self.lists), self.assignable = saved, assignable
        calls = [
            f"{name}({', '.join(self.expr(kind) for kind in kinds)})"
            for _ in range(self.draw(st.integers(1, 2)))
        ]
        return "\n".join([f"proc {name}({', '.join(params)})\n{body}\nend", *calls])

    def block(self, depth: int) -> str:
        n = self.draw(st.integers(1, 3))
        return "\n".join(
            "  " + s.replace("\n", "\n  ") for s in (self.statement(depth + 1) for _ in range(n))
        )

    def s_let(self, depth: int) -> str:
        name = self.fresh("v")
        if self.chance(0.15):
            kind = self.pick(QUANTITIES)
            text = f"let {name} = {self.sequence_of(kind, 1)}"
            self.names["list"].append(name)
            self.lists[kind].append(name)
            return text
        kind = self.pick(KINDS)
        text = f"{self.pick(('let ', '', 'var ', 'hold ', 'const '))}{name} = {self.expr(kind)}"
        self.declare(kind, name, assignable=not text.startswith("const"))
        return text

    def s_transform_decl(self, depth: int) -> str:
        value = self.pick(("trsl(0, 0, 140 mm)", self.expr("pose")))
        if self.chance(0.5):
            name = self.fresh("TOOL")
            self.tools.append(name)
            self.declare("pose", name, assignable=False)
            return f"tool {name} = {value}"
        name = self.fresh("F")
        keyword = self.pick(("var", "hold", "const"))
        self.declare("pose", name, assignable=keyword != "const")
        return f"{keyword} {name} = {value}"

    def s_assign(self, depth: int) -> str:
        if not self.assignable:
            return self.s_let(depth)
        name, kind = self.pick(self.assignable)
        if self.chance(self.mistakes):
            kind = self.pick(KINDS)
        return f"{name} = {self.expr(kind)}"

    def s_print(self, depth: int) -> str:
        n = self.draw(st.integers(0, 3))
        return ("print " + ", ".join(self.expr(self.pick(KINDS)) for _ in range(n))).rstrip()

    def s_assert(self, depth: int) -> str:
        if self.chance(0.3):
            return f"error {self.expr('str')}"
        # An assertion that holds never evaluates its message: no part of a straight program.
        message = f", {self.expr('str')}" if not self.straight and self.chance(0.5) else ""
        return f"assert {self.expr('bool')}{message}"

    def s_moved_goal(self) -> str:
        """A position's `var` term changed while a motion to the position runs."""
        moving = [(p, t) for p, t in self.positions if t is not None]
        if not moving:
            return "waitfor completed"
        p, t = self.pick(moving)
        verb = self.pick(("move", "pmove", "move"))
        mode = self.pick(("", " mode cartesian"))
        percent = self.pick(("10", "50", "90"))
        return f"{verb} {p}{mode}\nwaitfor motion {percent}%\n{t} = {self.expr('pose')}"

    def s_measure(self, depth: int) -> str:
        if self.chance(0.3):
            return "measure tip"
        name = self.fresh("m")
        self.declare("vec", name)
        return f"let {name} = measure tip"

    def s_wait(self, depth: int) -> str:
        return self.pick(
            (
                lambda: self.s_moved_goal(),
                lambda: "waitfor completed",
                lambda: f"waitfor motion {self.pick(('0', '50', '100', '150', '33.3'))}%",
                lambda: f"waitfor {self.expr('time')}",
                lambda: f"stop {self.expr('time')}",
            )
        )()

    def s_setting(self, depth: int) -> str:
        return self.pick(
            (self.o_mode, self.o_speed, self.o_transition, self.o_config, self.o_tool)
        )()

    def o_mode(self) -> str:
        return f"mode {self.pick(('cartesian', 'joint'))}"

    def o_speed(self) -> str:
        first = self.expr(self.pick(("speed", "aspeed", "num", "speed")))
        if self.chance(0.4):
            return f"speed {first}, {self.expr(self.pick(('aspeed', 'num', 'speed')))}"
        return f"speed {first}"

    def o_transition(self) -> str:
        return f"transition {self.expr('time')}"

    def o_config(self) -> str:
        if not self.wild and self.chance(0.7):
            return f"config {self.pick(('auto', 'righty, above, noflip', 'noflip', 'above'))}"
        n = self.draw(st.integers(1, 3))
        return "config " + ", ".join(self.pick(CONFIG_WORDS) for _ in range(n))

    def o_tool(self) -> str:
        return f"tool {self.pick(('PEG', *self.tools))}"

    def o_approach(self) -> str:
        return f"approach {self.length()}"

    def o_tol(self) -> str:
        return f"tol {self.length()}"

    def guard(self) -> str:
        conds = []
        for _ in range(self.draw(st.integers(1, 3))):
            quantity = self.pick(("force", "force", "torque", "travel", "time"))
            axis = f" {self.pick('xyz')}" if quantity == "force" and self.chance(0.6) else ""
            kind = {"force": "force", "torque": "torque", "travel": "length", "time": "time"}
            conds.append(f"{quantity}{axis} {self.pick('<>')} {self.expr(kind[quantity])}")
        return " until " + ", ".join(conds)

    def target(self, verb: str) -> str:
        if verb == "depart":
            return self.length()
        if verb == "movej":
            if self.chance(0.3):
                angles = ", ".join(self.pick(("0", "-90", "180", "10", "45 deg")) for _ in range(6))
                return f"({angles})"
            return self.expr("joints")
        options = [self.plate_goal(), self.plate_goal(), self.expr("pose")]
        options += [p for p, _ in self.positions] + self.funcs
        if self.wild:
            options += [
                "trsl(3 m, 0, 0) * rotx(180 deg)", "trsl(0, 0, 700 mm)", "trsl(1e300, 0, 0)",
                "rotx(1e6 deg) * PLATE", "trsl(0 / 0, 0, 0)", "PLATE * trsl(0, 0, 5 mm)",
            ]  # fmt: skip
        return self.pick(options)

    def s_motion(self, depth: int) -> str:
        verb = self.pick(("move", "move", "pmove", "movej", "depart"))
        text = f"{verb} {self.target(verb)}"
        makers = [self.o_mode, self.o_speed, self.o_transition, self.o_config, self.o_tool,
                  self.o_approach, self.o_tol]  # fmt: skip
        for _ in range(self.draw(st.integers(0, 3))):
            text += " " + self.pick(makers)()
        if self.chance(0.25):
            text += self.guard()
        if self.chance(0.4):
            name = self.fresh("r")
            self.declare("result", name, assignable=False)
            text = f"{self.pick(('', 'let '))}{name} = {text}"
        if self.wild and self.chance(0.5):
            # The checker cannot know this condition, so the motion reaches the run whatever it is.
            return f"if T6.z > -1 m\n  {text}\nend"
        return text

    def s_calibrate(self, depth: int) -> str:
        points = self.pick(("1", "3", "0", "-2", "2.5"))
        noise = f" noise {self.pick(('0.05', '0', '1e-9 mm', '1 deg'))}" if self.chance(0.3) else ""
        tool = self.pick(("PEG", *self.tools))
        plate = self.pick(("PLATE", *self.names["pose"]))
        dry = " dry" if points not in ("1", "3") or self.chance(0.5) else ""
        text = f"calibrate using {tool} on {plate} points {points}{noise}{dry}"
        if self.chance(0.5):
            return f"let {self.fresh('cal')} = {text}"
        return text

    def s_if(self, depth: int) -> str:
        text = f"if {self.expr('bool')}\n{self.block(depth)}"
        for _ in range(self.draw(st.integers(0, 2))):
            text += f"\nelif {self.expr('bool')}\n{self.block(depth)}"
        if self.chance(0.5):
            text += f"\nelse\n{self.block(depth)}"
        return text + "\nend"

    def s_for(self, depth: int) -> str:
        if self.chance(0.4):
            return self.s_walk(depth)
        name = self.fresh("i")
        lo = self.pick(("0", "1", "3", "-2"))
        hi = self.pick(("0", "2", "3", "1e6" if self.wild else "4", "2.5", "1"))
        self.declare("num", name, assignable=False)
        return f"for {name} in {lo} .. {hi}\n{self.loop_body(depth)}\nend"

    def s_walk(self, depth: int) -> str:
        """`for NAME in ITEMS`: over items of one quantity, whose kind the name then has, or over
        any list (a number or a pose sometimes, by mistake)."""
        name = self.fresh("x")
        if self.chance(0.5):
            kind = self.pick(QUANTITIES)
            items = self.sequence_of(kind, 1)
            self.declare(kind, name, assignable=False)
        else:
            items = self.expr("list")
        return f"for {name} in {items}\n{self.loop_body(depth)}\nend"

    def s_while(self, depth: int) -> str:
        name = self.fresh("c")
        self.declare("num", name, assignable=False)
        bound = self.pick(("0", "2", "3"))
        body = self.loop_body(depth)  # counted first: a `continue` in it skips the rest
        return f"let {name} = 0\nwhile {name} < {bound}\n  {name} = {name} + 1\n{body}\nend"

    def s_try(self, depth: int) -> str:
        text = f"try\n{self.block(depth)}"
        for _ in range(self.draw(st.integers(1, 2))):
            kinds = ""
            if self.chance(0.8):
                kinds = " " + ", ".join(
                    self.pick(ERROR_KINDS) for _ in range(self.draw(st.integers(1, 2)))
                )
            bound = ""
            if self.chance(0.7):
                e = self.fresh("e")
                self.names["error"].append(e)
                bound = f" as {e}"
            body = self.block(depth)
            if bound and self.chance(0.6):
                body += f"\n  print {e}.{self.pick(ERROR_FIELDS)}"
            text += f"\nexcept{kinds}{bound}\n{body}"
        return text + "\nend"

    def s_proc(self, depth: int) -> str:
        name = self.fresh("proc")
        params = [self.fresh("a") for _ in range(self.draw(st.integers(0, 2)))]
        saved = [{k: list(v) for k, v in names.items()} for names in (self.names, self.lists)]
        assignable = list(self.assignable)
        self.in_proc = True
        for p in params:
            self.declare(self.pick(KINDS), p)
        body = self.block(0)
        self.in_proc = False
        (self.names, self.lists), self.assignable = saved, assignable
        self.procs.append((name, len(params)))
        ret = f"\n  return {self.expr(self.pick(KINDS))}" if self.chance(0.6) else ""
        call = f"\n{name}({', '.join(self.expr(self.pick(KINDS)) for _ in params)})"
        return f"proc {name}({', '.join(params)})\n{body}{ret}\nend" + (
            call if self.chance(0.5) else ""
        )

    def s_recursion(self, depth: int) -> str:
        name = self.fresh("rec")
        self.procs.append((name, 1))
        depth_arg = self.pick(("3", "10", "1e6" if self.wild else "5"))
        if self.chance(0.3):  # runaway: no base case
            return f"proc {name}(k)\n  return {name}(k + 1) + 1\nend\nprint {name}({depth_arg})"
        return (
            f"proc {name}(k)\n  if k <= 0\n    return 0\n  end\n  move {self.plate_goal()}\n"
            f"  return {name}(k - 1) + 1\nend\nprint {name}({depth_arg})"
        )

    def s_func(self, depth: int) -> str:
        name = self.fresh("BELT")
        self.funcs.append(name)
        rate = self.expr(self.pick(("speed", "speed", "length", "aspeed")))
        return f"func {name}(t) = trsl(0, {rate} * t, 0) * {self.expr('pose')}"

    def s_pos(self, depth: int) -> str:
        name = self.fresh("P")
        term = None
        rhs = self.target("move")
        if self.chance(0.5):
            term = self.fresh("PART")
            prefix = f"var {term} = {self.pick(('I', 'trsl(0, 0, -20 mm)', self.expr('pose')))}\n"
            rhs = f"{rhs} * {term}"
            self.declare("pose", term)  # a `var` that moves the goal of a motion under way
        else:
            prefix = ""
        left = self.pick(("", "", "inv(BASE) * ", "WORLD * "))
        tool = self.pick(("PEG", *self.tools))
        self.positions.append((name, term))
        self.declare("pose", name, assignable=False)
        return f"{prefix}pos {name} : {left}T6 * {tool} = {rhs}"

    def s_update(self, depth: int) -> str:
        with_terms = [(p, t) for p, t in self.positions if t is not None]
        if not with_terms:
            return self.s_pos(depth)
        p, t = self.pick(with_terms)
        return f"update {t} from {p}"


@st.composite
def programs(
    draw, max_chunks: int = 8, wild: bool | None = None, straight: bool = False
) -> Program:
    """A well-formed program of up to `max_chunks` top-level statements or blocks; `wild` (drawn
    when None) adds goals and numbers far outside the cell. The share of mistyped operands and
    wrong arities is drawn too, from none (a program the checker should pass but for its goals)
    to one operand in twelve. `straight`: only declarations, assignments, prints and asserts, so
    every statement runs until one fails (a procedure's, at each of its calls)."""
    if wild is None:
        wild = draw(st.booleans())
    mistakes = draw(st.sampled_from((0.0, 0.0, 0.02, 0.08)))
    w = _Writer(draw, wild, mistakes, straight)
    n = draw(st.integers(1, max_chunks))
    return Program(tuple(w.statement(0) for _ in range(n)))


#: Motions refused when they are planned, at their own statement whatever the queue holds.
PLANNED_FAILURES = (
    "move trsl(2000 mm, 0, 300 mm) * rotx(180 deg)",
    "movej (180, -120, 0, 0, -45, 1e6)",
)


class _QueueWriter(_Writer):
    """Draws motion programs of the kinds a finite queue touches: runs of motions to goals over
    the plate, settings, blends, guarded descents into marks (a stop that re-plans the queue),
    loops that queue many motions, `try` around motions that fail, results read and readings
    that wait for the queue to empty.

    It leaves out what docs/language.md ("A full queue waits", "Readings wait for the arm") says
    a limit changes: `T6` read in an expression while motions are queued, `waitfor motion N%`,
    a `var` assigned while motions are queued (it is assigned only after `waitfor completed`),
    `waitfor DURATION` while motions are queued, and readings taken after a partial wait."""

    def __init__(self, draw, height: str | None) -> None:
        super().__init__(draw, wild=False, mistakes=0.0)
        self.height = height  # a `var` length some goals read, assigned only with none queued

    def statement(self, depth: int) -> str:
        makers = [
            *(self.q_motion,) * 6, self.q_probe, self.q_probe, self.q_setting, self.q_wait,
            self.q_measure,
        ]  # fmt: skip
        if self.names["result"]:
            makers.append(self.q_read)
        if depth < 2:
            makers += [self.q_for, self.q_try]
        if depth == 0:
            makers.append(self.q_proc)
        return self.pick(makers)(depth)

    def mark(self) -> str:
        """A mark the arm reaches from above in its default configuration, clear of the wrist
        singularity and joint 4's limits (those nearer the base are not)."""
        return f"mark({self.draw(st.integers(3, 6))}, {self.draw(st.integers(0, 6))})"

    def over_plate(self) -> str:
        """A goal over a mark high enough that a joint motion between two clears the plate."""
        height = f"{self.pick((60, 100, 150))} mm"
        if self.height and self.chance(0.3):
            height = self.height
        lateral = self.pick((0, 5, -20))
        turn = self.pick(("", "", " * rotz(30 deg)", " * rotz(-45 deg)"))
        return f"PLATE * {self.mark()} * trsl({lateral} mm, 0, -{height}){turn}"

    def q_options(self, verb: str) -> str:
        makers = [self.o_mode, self.q_speed, self.q_transition]
        if verb in ("move", "pmove"):
            makers.append(lambda: f"approach {self.pick(('0 mm', '10 mm', '30 mm'))}")
        return "".join(" " + self.pick(makers)() for _ in range(self.draw(st.integers(0, 2))))

    def q_speed(self) -> str:
        return "speed " + self.pick(("50 mm/s", "200 mm/s", "100 mm/s, 60 deg/s", "45 deg/s"))

    def q_transition(self) -> str:
        return "transition " + self.pick(("0 s", "50 ms", "150 ms"))

    def q_bound(self, text: str) -> str:
        """`text`, its result sometimes bound to a fresh name the program may read later."""
        if not self.chance(0.4):
            return text
        name = self.fresh("r")
        self.declare("result", name, assignable=False)
        return f"{name} = {text}"

    def q_motion(self, depth: int) -> str:
        verb = self.pick(("move", "move", "pmove", "movej", "depart"))
        if verb == "depart":
            target = self.pick(("10 mm", "30 mm", "0 mm"))
        elif verb == "movej":
            target = self.pick(
                ("HOME", "(180, -120, 0, 0, -45, 0)", "(170, -110, -10, 0, -60, 15)")
            )
        else:
            target = self.over_plate()
        return self.q_bound(f"{verb} {target}{self.q_options(verb)}")

    def q_probe(self, depth: int) -> str:
        """A guarded descent into a mark from above it: the guard stops it early (or, too short,
        lets it reach its goal untriggered), then a straight way back up: a motion that left the
        plate otherwise could drag the peg along it, a collision as it runs."""
        above = f"PLATE * {self.mark()}"
        hover = f"{above} * trsl(0, 0, -30 mm)"
        verb = self.pick(("move", "pmove"))
        newtons = self.pick(("3", "5", "8"))
        depth_mm = self.pick(("40", "40", "20"))  # 20 mm: stops 10 mm above the plate
        speed = self.pick(("20 mm/s", "50 mm/s"))
        down = self.q_bound(
            f"{verb} {hover} * trsl(0, 0, {depth_mm} mm) mode cartesian speed {speed} "
            f"until force z < -{newtons} N"
        )
        up = self.pick(("depart 30 mm", f"move {hover} mode cartesian"))
        lines = [f"{verb} {above} * trsl(0, 0, -100 mm)", f"{verb} {hover} mode cartesian"]
        if depth_mm == "40":
            return "\n".join((*lines, down, up))
        e = self.fresh("e")
        caught = f"except GuardNotTriggered as {e}\n  print {e}.kind\n  {self.clear_up()}"
        # The wait right after the descent: with a full queue the way up would wait for room,
        # meet the failure, and not be queued, so `last` would differ (docs/language.md, "A full
        # queue waits").
        untriggered = f"{self.ran_out(down)}\n{up}".replace("\n", "\n  ")
        return "\n".join((*lines, f"try\n  {untriggered}\n{caught}\nend"))

    def q_failing(self, depth: int) -> str:
        """A motion that fails: when it is planned (out of reach, a joint beyond its limit) or
        as it runs (into the plate, a guard that never triggers)."""
        if self.chance(0.5):
            return self.q_bound(self.pick(PLANNED_FAILURES))
        motion = self.pick(
            (
                f"move PLATE * {self.mark()} * trsl(0, 0, 5 mm) mode cartesian",
                f"move {self.over_plate()} until force z < -5 N",
            )
        )
        return self.ran_out(self.q_bound(motion))

    def ran_out(self, text: str) -> str:
        """`text`, a motion that may fail as it runs, then a wait for it: the statement such a
        failure is raised at is the next that waits, and with a full queue that is the next
        motion statement (docs/language.md, "A full queue waits"), so a `try` or the statements
        run before the failure would tell the limit."""
        return f"{text}\nwaitfor completed"

    def clear_up(self) -> str:
        """A straight line up from where a failed motion left the arm (touching the plate, or
        just above it), that a joint motion from there does not run into it as it runs."""
        return self.ran_out("depart 30 mm").replace("\n", "\n  ")

    def q_setting(self, depth: int) -> str:
        return self.pick((self.o_mode, self.q_speed, self.q_transition))()

    def q_wait(self, depth: int) -> str:
        if self.height and self.chance(0.3):
            return f"waitfor completed\n{self.height} = {self.pick((60, 100, 150))} mm"
        return self.pick(
            (
                "waitfor completed",
                f"stop {self.pick(('0 s', '100 ms'))}",
                "waitfor completed\nprint now()",
                "waitfor completed\nprint (T6 * PEG).p",
                # Only with nothing queued: it waits from the present virtual time, which a full
                # queue has moved on (docs/language.md, "A full queue waits").
                f"waitfor completed\nwaitfor {self.pick(('0 s', '300 ms'))}",
            )
        )

    def q_read(self, depth: int) -> str:
        """A print of results: each read waits for its motion to end."""
        r = self.result_name()
        field = self.pick(("reason", "duration", "t6.p", "q", "ok", "triggered", "verb"))
        return f"print {r}.{field}, {r}.reason"

    def q_measure(self, depth: int) -> str:
        if self.chance(0.5):
            return "measure tip"
        name = self.fresh("m")
        return f"let {name} = measure tip\nprint {name}"

    def q_for(self, depth: int) -> str:
        if self.chance(0.4):
            goal = self.fresh("G")
            goals = ", ".join(self.over_plate() for _ in range(self.draw(st.integers(1, 3))))
            move = self.q_bound(f"move {goal}{self.q_options('move')}")
            return f"for {goal} in [{goals}]\n  {move}\n{self.block(depth)}\nend"
        name = self.fresh("i")
        hi = self.pick(("1", "2", "3", "5"))
        return f"for {name} in 1 .. {hi}\n{self.block(depth)}\nend"

    def q_proc(self, depth: int) -> str:
        """A procedure that visits a goal, called on a few."""
        name = self.fresh("visit")
        body = (
            f"  move P approach {self.pick(('10 mm', '30 mm'))}\n  r = move P\n  return r.duration"
        )
        calls = "\n".join(
            f"{self.pick(('print ', ''))}{name}({self.over_plate()})"
            for _ in range(self.draw(st.integers(1, 3)))
        )
        return f"proc {name}(P)\n{body}\nend\n{calls}"

    def q_try(self, depth: int) -> str:
        body = self.block(depth)
        if self.chance(0.5):
            body += "\n  " + self.q_failing(depth + 1).replace("\n", "\n  ")
        # Catching every motion error the failing motion can raise: one the check foresees
        # outside a `try` that catches it refuses the program.
        kinds = self.pick(("", " MotionError", " Error"))
        e = self.fresh("e")
        # Not `e.line`: a motion that fails while the arm runs to make room is reported at its
        # own statement, one met by a wait at the wait (docs/language.md, "A full queue waits").
        field = self.pick(("kind", "message"))
        caught = f"except{kinds} as {e}\n  print {e}.kind, {e}.{field}\n  {self.clear_up()}"
        return f"try\n{body}\n{caught}\nend"


@st.composite
def queue_programs(draw, max_chunks: int = 8) -> Program:
    """A well-formed motion program of up to `max_chunks` top-level statements or blocks, of the
    kinds whose outcome a finite motion queue must not change (see `_QueueWriter`)."""
    height = "H" if draw(st.booleans()) else None
    w = _QueueWriter(draw, height)
    n = draw(st.integers(1, max_chunks))
    first = (f"var {height} = 100 mm",) if height else ()
    return Program(first + tuple(w.statement(0) for _ in range(n)))
