"""The abstract syntax tree: plain frozen, slotted dataclasses, each with its `span`.

The parser builds these and nothing of Lark leaves it. Statement spans cover the statement's first
line (a block statement's header); expression spans cover the expression.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields
from functools import cache

from .source import Source, Span

__all__ = [
    "POSTFIX",
    "Assert",
    "Assign",
    "Binary",
    "Bool",
    "Branch",
    "Break",
    "Calibrate",
    "Call",
    "Compare",
    "Continue",
    "Decl",
    "Expr",
    "ExprStmt",
    "Field",
    "For",
    "FuncDecl",
    "GuardCond",
    "Handler",
    "If",
    "Index",
    "Let",
    "ListExpr",
    "Logic",
    "Measure",
    "Motion",
    "Name",
    "Node",
    "Not",
    "Number",
    "Option",
    "PosDecl",
    "Print",
    "Proc",
    "Program",
    "QuantityLit",
    "Raise",
    "Return",
    "Setting",
    "Stmt",
    "Stop",
    "String",
    "Try",
    "TupleExpr",
    "Unary",
    "Update",
    "WaitCompleted",
    "WaitMotion",
    "WaitTime",
    "While",
    "children",
    "factors",
    "walk",
]

_node = dataclass(frozen=True, slots=True)


class Node:
    __slots__ = ()
    span: Span


class Expr(Node):
    __slots__ = ()


class Stmt(Node):
    __slots__ = ()


# ---- expressions ---------------------------------------------------------------------------------


@_node
class Number(Expr):
    """A bare number: an int when written without a point or exponent."""

    value: int | float
    span: Span


@_node
class QuantityLit(Expr):
    """A number with its unit as written (`25 mm`, `80 mm/s`)."""

    value: float
    unit: str
    span: Span


@_node
class String(Expr):
    value: str
    span: Span


@_node
class Bool(Expr):
    value: bool
    span: Span


@_node
class Name(Expr):
    id: str
    span: Span


@_node
class Unary(Expr):
    op: str
    operand: Expr
    span: Span


@_node
class Binary(Expr):
    """`+ - * /`."""

    op: str
    left: Expr
    right: Expr
    span: Span


@_node
class Compare(Expr):
    op: str
    left: Expr
    right: Expr
    span: Span


@_node
class Logic(Expr):
    """`and` / `or`, short-circuiting."""

    op: str
    left: Expr
    right: Expr
    span: Span


@_node
class Not(Expr):
    operand: Expr
    span: Span


@_node
class Call(Expr):
    func: Expr
    args: tuple[Expr, ...]
    span: Span


@_node
class Field(Expr):
    obj: Expr
    name: str
    span: Span


@_node
class Index(Expr):
    obj: Expr
    index: Expr
    span: Span


@_node
class TupleExpr(Expr):
    items: tuple[Expr, ...]
    span: Span


@_node
class ListExpr(Expr):
    items: tuple[Expr, ...]
    span: Span


# ---- motions and the cell's commands: statements whose result can be bound -----------------------


@_node
class Option(Node):
    """A motion setting: `mode`, `speed`, `transition`, `config`, `tool`, `approach` or `tol`.

    `words` holds the words of `mode`/`config`/`tool`, `args` the expressions of the others.
    """

    name: str
    words: tuple[str, ...]
    args: tuple[Expr, ...]
    span: Span


@_node
class GuardCond(Node):
    """`until QUANTITY [AXIS] OP VALUE`: quantity force/torque/travel/time, axis x/y/z or None."""

    quantity: str
    axis: str | None
    op: str
    value: Expr
    span: Span


@_node
class Motion(Stmt, Expr):
    """`move`, `pmove`, `movej` or `depart` with its target, overrides and guard."""

    verb: str
    target: Expr
    options: tuple[Option, ...]
    guard: tuple[GuardCond, ...]
    span: Span


@_node
class Measure(Stmt, Expr):
    """`measure tip`: the external instrument's reading of the tool tip."""

    span: Span


@_node
class Calibrate(Stmt, Expr):
    """`calibrate using TOOL on PLATE [points N] [noise SIGMA] [robust] [accept] [dry]`."""

    tool: str
    plate: str
    points: Expr | None
    noise: Expr | None
    dry: bool
    span: Span
    robust: bool = False
    accept: bool = False


# ---- statements ----------------------------------------------------------------------------------


@_node
class Decl(Stmt):
    """`const`, `var`, `hold` or `tool` NAME = value."""

    kind: str
    name: str
    value: Expr
    span: Span
    name_span: Span


@_node
class FuncDecl(Stmt):
    """`func NAME(params) = expr`: a term recomputed at every trajectory sample."""

    name: str
    params: tuple[str, ...]
    body: Expr
    span: Span
    name_span: Span


@_node
class PosDecl(Stmt):
    """`pos NAME : L1 * ... * T6 * ... = RHS`; `lhs` is the product's terms (Name or Call)."""

    name: str
    lhs: tuple[Expr, ...]
    rhs: Expr
    span: Span
    name_span: Span

    @property
    def t6_index(self) -> int:
        """Where `T6` stands among the left side's terms (the checker ensures it stands once)."""
        return next(i for i, t in enumerate(self.lhs) if isinstance(t, Name) and t.id == "T6")


@_node
class Update(Stmt):
    """`update TERM from POS`: solve TERM from where the arm is."""

    term: str
    pos: str
    span: Span


@_node
class Setting(Stmt):
    """A sticky setting as a statement of its own."""

    option: Option
    span: Span


@_node
class Stop(Stmt):
    """`stop DURATION`: a dwell (an exact stop)."""

    duration: Expr
    span: Span


@_node
class WaitCompleted(Stmt):
    span: Span


@_node
class WaitTime(Stmt):
    duration: Expr
    span: Span


@_node
class WaitMotion(Stmt):
    """`waitfor motion N%`: until the running motion is that far along (0..100)."""

    percent: float
    span: Span


@_node
class Let(Stmt):
    name: str
    value: Expr
    span: Span
    name_span: Span


@_node
class Assign(Stmt):
    name: str
    value: Expr
    span: Span
    name_span: Span


@_node
class Branch(Node):
    cond: Expr
    body: tuple[Stmt, ...]
    span: Span


@_node
class If(Stmt):
    """`if` and its `elif`s as branches in order; `orelse` is the `else` body (empty if none)."""

    branches: tuple[Branch, ...]
    orelse: tuple[Stmt, ...]
    span: Span


@_node
class While(Stmt):
    cond: Expr
    body: tuple[Stmt, ...]
    span: Span


@_node
class For(Stmt):
    """`for VAR in START .. STOP`, counting with both ends included; or, `stop` None, `for VAR in
    START`, walking the items of the list or tuple START in order."""

    var: str
    start: Expr
    stop: Expr | None
    body: tuple[Stmt, ...]
    span: Span
    name_span: Span


@_node
class Proc(Stmt):
    name: str
    params: tuple[str, ...]
    body: tuple[Stmt, ...]
    span: Span
    name_span: Span


@_node
class Return(Stmt):
    value: Expr | None
    span: Span


@_node
class Break(Stmt):
    """`break`: leave the innermost `while` or `for` of the procedure (or program) it is in."""

    span: Span


@_node
class Continue(Stmt):
    """`continue`: go on with the next iteration of the innermost `while` or `for`."""

    span: Span


@_node
class Print(Stmt):
    args: tuple[Expr, ...]
    span: Span


@_node
class Assert(Stmt):
    cond: Expr
    message: Expr | None
    span: Span


@_node
class Raise(Stmt):
    """`error MESSAGE`."""

    message: Expr
    span: Span


@_node
class Handler(Node):
    """`except [KIND, ...] [as NAME]`; no kinds catches every catchable error."""

    kinds: tuple[str, ...]
    name: str | None
    body: tuple[Stmt, ...]
    span: Span


@_node
class Try(Stmt):
    body: tuple[Stmt, ...]
    handlers: tuple[Handler, ...]
    span: Span


@_node
class ExprStmt(Stmt):
    expr: Expr
    span: Span


#: The expressions an index or a field may follow as they are written, without brackets.
POSTFIX = (Name, Call, Field, Index, TupleExpr, ListExpr)


@cache
def _child_fields(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls) if f.name not in ("span", "name_span", "source"))


def children(node) -> Iterator[Node]:
    """The nodes directly inside `node`, in source order."""
    for name in _child_fields(type(node)):
        value = getattr(node, name)
        if isinstance(value, Node):
            yield value
        elif isinstance(value, tuple):
            yield from (x for x in value if isinstance(x, Node))


def walk(nodes) -> Iterator[Node]:
    """Every node of `nodes` (a node or a sequence of them) and inside them, in source order, without
    recursion."""
    stack = [nodes] if isinstance(nodes, Node) else list(reversed(nodes))
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(tuple(children(node))))


def factors(e: Expr) -> list[Expr]:
    """The terms of a product `A * B * C`, in order."""
    if isinstance(e, Binary) and e.op == "*":
        return factors(e.left) + factors(e.right)
    return [e]


@dataclass(frozen=True, slots=True)
class Program:
    body: tuple[Stmt, ...]
    source: Source
