"""The language's errors: each carries its location, a kind (the name `except KIND` matches), an
optional hint and, at run time, the procedure calls it passed through.

Kinds form a small hierarchy that `except` follows: `Error` catches every catchable error,
`MotionError` every motion error (the controller's `Unreachable`, `JointLimit`, ...). `StepLimit`
and `Cancelled` end a program and cannot be caught; syntax and name errors are found before a
program runs.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
from collections.abc import Iterable
from dataclasses import dataclass

from ..controller import errors as motion_errors
from . import ast
from .source import Diagnostic, Span, error_count, format_diagnostic

__all__ = [
    "CATCHABLE_KINDS",
    "ERROR_FIELDS",
    "PLAIN_KINDS",
    "SEQUENCES",
    "AssertFailed",
    "Cancelled",
    "Frame",
    "LoopPass",
    "MotionFailed",
    "NotCalibrated",
    "RclError",
    "RclRuntimeError",
    "RclSyntaxError",
    "RclTypeError",
    "StepLimit",
    "UnitError",
    "UnknownName",
    "UserError",
    "did_you_mean",
    "error_has_no_field",
    "join_hint",
    "joints_hint",
    "method_hint",
    "nearest_names",
    "reading_in_samples",
    "slash_units",
    "walk_problem",
]


@dataclass(frozen=True, slots=True)
class Frame:
    """One procedure call an error passed through: the procedure and where it was called."""

    proc: str
    call_span: Span | None

    def __str__(self) -> str:
        return f"in {self.proc}, called at {self.call_span}"


@dataclass(frozen=True, slots=True)
class LoopPass:
    """One pass of a loop an error passed through: the loop's keyword and place, and which pass
    (`with k = 3`, `at item 2 of 3: P = ...`, `on its pass 4`)."""

    keyword: str
    loop_span: Span
    which: str

    def __str__(self) -> str:
        return f"in the `{self.keyword}` at {self.loop_span}, {self.which}"


class RclError(Exception):
    """Base of every error a program can cause; `str()` is the bare message."""

    kind = "Error"
    catchable = True

    def __init__(
        self,
        message: str,
        span: Span | None = None,
        *,
        hint: str | None = None,
        notes: Iterable[str] = (),
    ) -> None:
        super().__init__(message)
        self.message = message
        self.span = span
        self.hint = hint
        self.notes = tuple(notes)
        self.frames: list[Frame | LoopPass] = []
        #: Which item of a tuple or list argument a slot refused (its index), so the caret can
        #: point at that item where the argument is written out item by item.
        self.item: int | None = None

    def located(self, span: Span | None) -> RclError:
        """Give the error a location if it has none yet (values raise unlocated errors)."""
        if self.span is None:
            self.span = span
        return self

    @property
    def kinds(self) -> tuple[str, ...]:
        """The names `except` matches this error by, most specific first."""
        return tuple(
            cls.kind for cls in type(self).__mro__ if isinstance(cls, type) and "kind" in vars(cls)
        )

    def diagnostic(self) -> Diagnostic:
        notes = self.notes + tuple(str(f) for f in self.frames)
        return Diagnostic("error", self.message, self.span, self.hint, self.kind, notes)

    def format(self) -> str:
        """The full located text: FILE:LINE:COL: error: ..., the line, a caret, hint, call frames."""
        d = self.diagnostic()
        return format_diagnostic("error", d.message, d.span, d.hint, d.notes)


class RclSyntaxError(RclError):
    """A syntax error. A parse reports every independent one in its text: the first is raised,
    and carries the `others` after it, in order."""

    kind = "SyntaxError"
    catchable = False
    others: tuple[RclSyntaxError, ...] = ()
    #: How many errors after this one the parse counted but did not describe (on the last
    #: described, when the parse met more than it describes).
    unlisted = 0

    def diagnostic(self) -> Diagnostic:
        return dataclasses.replace(super().diagnostic(), unlisted=self.unlisted)

    @property
    def count(self) -> int:
        """How many syntax errors the parse met: this one, the others, and the unlisted."""
        return error_count(self.diagnostics)

    @property
    def diagnostics(self) -> tuple[Diagnostic, ...]:
        """This error's diagnostic, then those of the others after it."""
        return (self.diagnostic(), *(e.diagnostic() for e in self.others))


class UnknownName(RclError):
    """A name that is not defined; the hint lists the nearest known names."""

    kind = "NameError"

    def __init__(
        self,
        name: str,
        known: Iterable[str],
        span: Span | None = None,
        what="name",
        owner=None,
        *,
        returned: bool = False,
    ):
        """`returned`: the name is the whole value of a `return`."""
        known = list(known)
        hint = near = did_you_mean(name, set(known) - {name})
        message = f"{owner} has no field `{name}`" if owner else f"unknown {what} `{name}`"
        if owner and hint is None and len(known) <= _FIELDS_LISTED:
            hint = _fields_hint(known)
        if not owner and name in CELL_NAMES:
            # a program written for the simulated cell, on a host that names its own things
            hint = (
                f"this host provides no `{name}`: that is the simulated cell's {CELL_NAMES[name]}"
            )
            if near:
                hint = f"{hint}; {near}"
        if what == "function":
            hint = _unit_as_function(name) or hint
        elif what == "name" and owner is None:
            hint = _unit_as_name(name) or _nothing_as_name(name, returned) or hint
        super().__init__(message, span, hint=hint)
        self.name = name


#: The simulated cell's predeclared names, which a host over another controller need not provide,
#: and what each is there.
CELL_NAMES = {
    "PLATE": "plate frame",
    "mark": "plate mark, `mark(i, j)` relative to `PLATE`",
    "PEG": "probe tool",
    "HOME": "home joints",
    "BASE": "robot base frame",
}


def _fields_hint(known: list[str]) -> str:
    return "its fields are " + ", ".join(f"`{f}`" for f in known)


#: A value with no field near a misspelt one lists its fields when it has at most this many (a
#: pose's twelve), not a report's or a motion result's dozens.
_FIELDS_LISTED = 12


def _unit_as_name(name: str) -> str | None:
    """The hint for a unit read as a name, most often after a `/` (`5 cm/s` lexes as `5 cm`, `/`,
    `s`): the units with a `/` in them are the speeds'."""
    from .values import UNITS

    if name not in UNITS:
        return None
    return (
        f"`{name}` is a unit, written after a number (`2 {name}`); the units with a `/` are "
        f"{slash_units('and')}, and `x / 1 {name}` divides by it"
    )


def _nothing_as_name(name: str, returned: bool) -> str | None:
    """The hint for `nothing` written as a value: it is how the value of a procedure without
    `return VALUE` prints, and the language has no literal for it."""
    if name != "nothing":
        return None
    if returned:
        return "a bare `return` gives `nothing`: write `return` alone"
    return (
        "there is no literal for `nothing`: it is how a missing value prints, the value of a "
        "procedure without `return VALUE` or of a figure that was not found"
    )


def slash_units(conjunction: str) -> str:
    """The units written with a `/` (the speeds'), listed: `mm/s, m/s, deg/s and rad/s`."""
    from .values import UNITS

    units = [u for u in UNITS if "/" in u]
    return f"{', '.join(units[:-1])} {conjunction} {units[-1]}"


def _unit_as_function(name: str) -> str | None:
    """The hint for a unit called as a function (`deg(x)`, `mm(3)`): units follow numbers, and
    dividing by one gives a plain number in it."""
    from .values import UNITS

    if name not in UNITS:
        return None
    return (
        f"`{name}` is a unit, written after a number (`3 {name}`); `x * 1 {name}` makes a number "
        f"x a quantity in {name}, `x / 1 {name}` a quantity x a number of {name}"
    )


class UnitError(RclError):
    """Quantities of different dimensions combined, or a quantity where another is needed."""

    kind = "UnitError"


class RclTypeError(RclError):
    kind = "TypeError"


class RclRuntimeError(RclError):
    kind = "RuntimeError"


class AssertFailed(RclRuntimeError):
    kind = "AssertionError"


class UserError(RclRuntimeError):
    """Raised by the `error "message"` statement."""

    kind = "UserError"


class NotCalibrated(RclError):
    """`pmove`, or a `depart` that leaves one, with no calibration for this robot (the host raises
    it, with how to get one)."""

    kind = "NotCalibrated"


class StepLimit(RclError):
    """The program ran more steps (statements and loop iterations) than the host allows."""

    kind = "StepLimit"
    catchable = False


class Cancelled(RclError):
    """The host's cancel stopped the program. `motion_span` is the statement of the motion the
    arm was running when it stopped (None when it stood still): where a cancel met after the last
    statement, while the session lets the queue run, is located."""

    kind = "Cancelled"
    catchable = False
    motion_span: Span | None = None


class MotionFailed(RclError):
    """A controller or planner `MotionError` at the statement that met it.

    `motion` is the original error with its details (goal, joint, margin); `except Unreachable`
    matches it through its kind and `except MotionError` through the base. In Python it is also
    an instance of the motion error's class (one raised for an `Unreachable` is an `Unreachable`,
    its details read as attributes), so a host catches it by either.
    """

    def __new__(cls, error: motion_errors.MotionError, *args, **kw):
        if cls is MotionFailed:
            cls = _failed_as(type(_original(error)))
        return super().__new__(cls, error)

    def __init__(self, error: motion_errors.MotionError, span: Span | None = None, **kw) -> None:
        error = _original(error)
        super().__init__(error.message, span, **kw)
        self.motion = error
        self.details = error.details
        # The innermost statement the error left, when one of the interpreter's: where it was met.
        self.met_at: Span | None = None
        # Whether it is the failure of the motion the statement raising it queues (refused as it
        # was planned), not of one queued before, which an earlier loop pass may have queued.
        self.of_its_statement = False

    @property
    def kind(self) -> str:  # type: ignore[override]
        return self.motion.kind

    @property
    def kinds(self) -> tuple[str, ...]:
        names = [
            cls.kind
            for cls in type(self.motion).__mro__
            if isinstance(cls, type) and issubclass(cls, motion_errors.MotionError)
        ]
        return (*dict.fromkeys(names), "Error")


def _original(error: motion_errors.MotionError) -> motion_errors.MotionError:
    return error.motion if isinstance(error, MotionFailed) else error


@functools.cache
def _failed_as(motion_class: type) -> type:
    """The `MotionFailed` that is also a `motion_class`."""
    return type(motion_class.__name__, (MotionFailed, motion_class), {"__module__": __name__})


def _motion_kinds() -> frozenset[str]:
    return frozenset(
        obj.kind
        for obj in vars(motion_errors).values()
        if isinstance(obj, type) and issubclass(obj, motion_errors.MotionError)
    )


#: Every kind a program may name in `except KIND`.
CATCHABLE_KINDS = _motion_kinds() | frozenset(
    {
        cls.kind
        for cls in (
            RclError,
            UnknownName,
            UnitError,
            RclTypeError,
            RclRuntimeError,
            AssertFailed,
            UserError,
            NotCalibrated,
        )
    }
)


#: The kinds whose errors carry no motion details: the fields of theirs are ERROR_FIELDS only.
PLAIN_KINDS = CATCHABLE_KINDS - _motion_kinds() - {RclError.kind}

#: The fields every caught error has (`except KIND as e`); a motion error adds its details.
ERROR_FIELDS = ("kind", "message", "line", "hint")


def error_has_no_field(name: str, kinds: Iterable[str], known: Iterable[str], span=None):
    """The `NameError` for `e.name` of an error of one of `kinds` whose fields are `known`: the
    fields differ by kind, so the hint lists them when none is near `name`."""
    kinds = list(kinds)
    article = "an" if kinds[0][0] in "AEIO" else "a"  # a UnitError, an AssertionError
    # A kind named as an error (`UserError`) takes no second "error"; `a JointLimit error` does.
    noun = "" if all(k.endswith("Error") for k in kinds) else " error"
    known = list(known)
    err = UnknownName(name, known, span, owner=f"{article} {' or '.join(kinds)}{noun}")
    if err.hint is None:
        err.hint = _fields_hint(known)
    return err


def nearest_names(name: str, known: Iterable[str], n: int = 3) -> list[str]:
    """Up to `n` known names close to `name`, most alike first (difflib's ratio, with a
    case-insensitive fallback), each a typo of it (no more `_typos` than one for every three of
    its letters, rounded, one at least) or a longer name holding its words (`store_version` for
    `version`). The ratio alone counts letters in common, so a short name
    matches a longer one it shares a few letters with (`last` for `PLATE`)."""
    known = sorted(set(known))
    most = max(1, (len(name) + 1) // 3)

    def typo(k: str) -> bool:
        a, b = name.lower(), k.lower()
        return _typos(a, b) <= most or f"_{a}_" in f"_{b}_"  # or its words in a longer name

    near = [k for k in difflib.get_close_matches(name, known, n=n, cutoff=0.6) if typo(k)]
    if not near:
        lower = {k.lower(): k for k in known}
        alike = difflib.get_close_matches(name.lower(), lower, n=n, cutoff=0.6)
        near = [lower[k] for k in alike if typo(lower[k])]
    return near


def _typos(a: str, b: str) -> int:
    """The edits from `a` to `b`: letters inserted, deleted, replaced, or two side by side swapped
    (the optimal string alignment distance)."""
    before, row = None, list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        current = [i]
        for j, cb in enumerate(b, 1):
            cost = min(row[j] + 1, current[j - 1] + 1, row[j - 1] + (ca != cb))
            if before is not None and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                cost = min(cost, before[j - 2] + 1)
            current.append(cost)
        before, row = row, current
    return row[-1]


def did_you_mean(name: str, known: Iterable[str]) -> str | None:
    """ "did you mean `a` or `b`?" for the known names close to `name`, or None."""
    near = nearest_names(name, known)
    return f"did you mean {' or '.join(f'`{n}`' for n in near)}?" if near else None


def joints_hint(text: str) -> str:
    """The hint for a joint vector `text` where a pose is expected."""
    return f"`{text}` is a joint position: `movej {text}` moves to it"


#: The kinds `+` joins when both sides are of one: a list to a list, a tuple to a tuple.
SEQUENCES = ("list", "tuple")


def join_hint(e: ast.Binary, left: str, right: str) -> str | None:
    """The hint for `+` between a list or a tuple and something else, the kinds `left` and
    `right` (`list`, `tuple`, or any other word) of `e`'s sides: the join written right, the
    other side put in a sequence of the list's (or else the tuple's) kind as one item: `L + [x]`.
    None when `+` is not asked to join a sequence to another kind."""
    if e.op != "+" or left == right or not {left, right} & set(SEQUENCES):
        return None
    left_text, right_text = e.left.span.text(), e.right.span.text()
    kind = "list" if "list" in (left, right) else "tuple"
    if left == kind:
        joined = f"{left_text} + {_one_item(kind, right_text)}"
    else:
        joined = f"{_one_item(kind, left_text)} + {right_text}"
    return _joins(kind, joined, one=True)


def _one_item(kind: str, text: str) -> str:
    """A list (or a tuple, `kind`) of the one item written `text`."""
    return f"[{text}]" if kind == "list" else f"({text},)"


def _joins(kind: str, joined: str, one: bool) -> str:
    """What `+` joins, and the join `joined` that adds one item (`one`) or a sequence's items."""
    if not one:
        return f"`+` joins a {kind} to a {kind}: `{joined}`"
    wrap = "in brackets" if kind == "list" else "in a tuple of its own"
    return f"`+` joins a {kind} to a {kind}: to add one item, put it {wrap}: `{joined}`"


#: The methods other languages add to a list with: the items each adds (one, or a sequence's).
_ADDING_METHODS = {"append": True, "push": True, "add": True, "extend": False}


def method_hint(e: ast.Call, kind: str) -> str | None:
    """The hint for `L.append(x)` (`.push`, `.add`, `.extend(M)`) on a value of `kind` (`list`,
    `tuple`, `any` where the check does not know it, or any other word): a sequence has no
    methods, and the join that adds to it, assigned back to a name (`L = L + [x]`). None for
    another call or a value that is no sequence."""
    func = e.func
    if not isinstance(func, ast.Field) or func.name not in _ADDING_METHODS or len(e.args) != 1:
        return None
    if kind not in (*SEQUENCES, "any"):
        return None
    kind = "list" if kind == "any" else kind  # what a program most often adds to
    one = _ADDING_METHODS[func.name]
    arg, target = e.args[0].span.text(), func.obj.span.text()
    joined = f"{target} + {_one_item(kind, arg) if one else arg}"
    if isinstance(func.obj, ast.Name):
        joined = f"{target} = {joined}"
    return f"a {kind} has no methods; {_joins(kind, joined, one)}"


def walk_problem(var: str, kind: str, got: str, items: ast.Expr) -> tuple[str, str | None]:
    """Why `for VAR in ITEMS` cannot walk a value of `kind` (a static type's kind: `number`,
    `joints`, `vector`, ...), described as `got` (a vector as the run names it, whatever its
    dimension), and the hint: the loop that does what a number or a vector seems to ask for."""
    got = "a vector" if kind == "vector" else got
    message = f"`for` walks the items of a list or a tuple, got {got}"
    text = items.span.text()
    operand = text if isinstance(items, ast.POSTFIX) else f"({text})"
    # a literal that is not whole would be refused again as the count's end
    counts = not isinstance(items, ast.Number) or float(items.value).is_integer()
    hints = {
        "number": f"to count, give both ends: `for {var} in 1 .. {text}`" if counts else None,
        "joints": f"count its joints: `for {var} in 0 .. {operand}.n - 1`, then `{operand}[{var}]`",
        "vector": f"count its components: `for {var} in 0 .. 2`, then `{operand}[{var}]`",
    }
    return message, hints.get(kind)


def reading_in_samples(name: str, where: str) -> tuple[str, str]:
    """Why a reading such as `now()` is refused in a func term or a position equation, and the
    hint: both are evaluated at every sample of a motion, each at the sample's own time."""
    return (
        f"`{name}()` cannot be read in {where}: it is evaluated at every sample of a motion, "
        "at the sample's time",
        "read the clock in a statement before, `let t0 = now()`, and use `t - t0` in a func "
        "term, whose parameter `t` is the sample's time",
    )
