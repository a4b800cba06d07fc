"""The interpreter: runs a checked program against a `MotionHost`.

Dispatch is a `match` over the AST. Every statement (and every loop iteration) costs a step; a step
limit and a cancel hook end runaway programs with a located error. Output goes through a callback;
a program has no files, network, clock or randomness of its own: time is the host's virtual clock.

The interpreter runs the statements and procedure calls; expressions are an `Evaluator`'s and the
motion statements (which queue requests to the host and return) a `Motions`'.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from . import ast
from .errors import (
    AssertFailed,
    Cancelled,
    Frame,
    LoopPass,
    MotionFailed,
    RclError,
    RclRuntimeError,
    RclTypeError,
    StepLimit,
    UserError,
    walk_problem,
)
from .evaluate import Evaluator
from .host import MotionHost, Settings
from .library import BUILTINS, ty_of
from .motions import LOOP_NAME_HINT, Motions, change_problem
from .nesting import headroom, loop_exits_outside_loops, too_deep
from .runtime import (
    RESULT_FIELDS,
    UNKNOWN,
    Closure,
    ErrorValue,
    PosValue,
    ResultRef,
    Unknowable,
    host_call,
)
from .scope import ASSIGNABLE, RESERVED, Scope
from .source import Span
from .values import Pose, is_whole, plural, show, type_name

__all__ = [
    "DEFAULT_STEP_LIMIT",
    "MAX_CALL_DEPTH",
    "RESULT_FIELDS",
    "UNKNOWN",
    "Closure",
    "ErrorValue",
    "Interpreter",
    "PosValue",
    "ResultRef",
    "count_pass",
    "walk_pass",
]

DEFAULT_STEP_LIMIT = 1_000_000
MAX_CALL_DEPTH = 100


class _Return(Exception):
    def __init__(self, value) -> None:
        self.value = value


class _Break(Exception):
    """`break`: leaves the blocks up to its loop, past any `try` (no handler runs)."""


class _Continue(Exception):
    """`continue`: leaves the blocks up to its loop's body, which goes on with its next pass."""


def _noop(_: str) -> None:
    return None


class Interpreter:
    """Runs programs; the global scope persists across `execute` calls (for a REPL).

    host: the arm (None: motion statements are errors). predeclared: the host's names (PLATE,
    mark, PEG, HOME, BASE, ...), as language values or `Builtin`s. output: receives each printed
    line. step_limit: statements (and loop iterations) one `execute` or `evaluate` may run before
    `StepLimit` (a long-lived session runs any number of them). cancel: a callable
    returning True, or an object with `is_set()`, checked at every step.
    """

    def __init__(
        self,
        host: MotionHost | None = None,
        *,
        predeclared: Mapping[str, object] | None = None,
        output: Callable[[str], None] = _noop,
        step_limit: int = DEFAULT_STEP_LIMIT,
        cancel=None,
        settings: Settings | None = None,
    ) -> None:
        self.host = host
        self.output = output
        self.step_limit = step_limit
        self.steps = 0
        self._cancelled = (
            cancel.is_set if hasattr(cancel, "is_set") else cancel if cancel else (lambda: False)
        )
        self.predeclared = dict(predeclared or {})
        root = Scope()
        for name, fn in BUILTINS.items():
            root.declare(name, "builtin", fn, None)
        for name, value in self.predeclared.items():
            root.declare(name, "predeclared", value, None)
        self.globals = Scope(root)
        peg = self.predeclared.get("PEG")
        tool = peg.m if isinstance(peg, Pose) else np.eye(4)
        self.expressions = Evaluator(
            host,
            self.predeclared,
            run_proc=self._call_proc,
            last=lambda: self.motions.last,
            settle=lambda span: self.motions.settle(span),
        )
        self.motions = Motions(host, self.expressions, settings or Settings(tool=tool))
        self.depth = 0
        self._current: Span | None = None

    @property
    def settings(self) -> Settings:
        """The sticky motion settings in force now."""
        return self.motions.settings

    @property
    def current(self) -> Span | None:
        """The statement running now, or the last one run (None before the first): where an
        error raised outside a statement, such as a cancel while the arm moves, is located."""
        return self._current

    # ---- entry points ----------------------------------------------------------------------------

    def execute(self, program: ast.Program) -> None:
        """Run a program's statements in the global scope. Raises RclError (located)."""
        self.steps = 0
        nested = too_deep(program)
        if nested is not None:
            raise nested
        stray = loop_exits_outside_loops(program)
        if stray:
            raise stray[0]
        with self._contained(lambda: self._current):
            self._block(program.body, self.globals)

    def evaluate(self, expr: ast.Expr, scope: Scope | None = None):
        """The value of one expression in the global scope (or `scope`). Raises RclError
        (located)."""
        self.steps = 0
        nested = too_deep(expr)
        if nested is not None:
            raise nested
        with self._contained(lambda: expr.span):
            return self.expressions.eval(expr, scope or self.globals)

    @contextmanager
    def _contained(self, where: Callable[[], Span | None]):
        """Python's own exceptions as RclErrors located at `where()`: a user's program must never
        show a traceback. `Unknowable` passes: the static pass's evaluation stops on it. NumPy's
        floating-point warnings are silenced: an infinite or undefined value is refused, located,
        where it would be used."""
        try:
            with np.errstate(all="ignore"), headroom():
                yield
        except (RclError, Unknowable):
            raise
        except _Return:
            raise RclRuntimeError("`return` outside a procedure", where()) from None
        except RecursionError:
            raise RclRuntimeError("expressions or calls nested too deeply", where()) from None
        except Exception as e:
            raise RclRuntimeError(f"internal error: {type(e).__name__}: {e}", where()) from e

    # ---- statements ------------------------------------------------------------------------------

    def _step(self, span: Span) -> None:
        self._current = span
        self.steps += 1
        if self.steps > self.step_limit:
            raise StepLimit(
                f"the program ran {plural(self.step_limit, 'step')} without finishing",
                span,
                hint="a loop that never ends? the limit is the host's: `rclang run --max-steps N`, "
                "or `Limits(steps=N)` when embedding",
            )
        if self._cancelled():
            if self.steps == 1:
                raise Cancelled(
                    "the program was cancelled before its first statement ran: the cancel is "
                    "still set",
                    span,
                    hint="a cancel event stays set until the host clears it (`event.clear()`) "
                    "once the run it stopped has ended",
                )
            raise Cancelled("the program was cancelled", span)

    def _block(self, body, scope: Scope) -> None:
        for stmt in body:
            try:
                self._stmt(stmt, scope)
            except MotionFailed as e:
                _note_where_met(e, stmt.span)
                raise

    def _stmt(self, stmt: ast.Stmt, scope: Scope) -> None:
        self._step(stmt.span)
        ev = self.expressions
        match stmt:
            case ast.Assign(name=name, value=value):
                self._assign(name, self.motions.rvalue(value, scope), scope, stmt)
            case ast.ExprStmt(expr=expr):
                ev.eval(expr, scope)
            case ast.Print(args=args):
                self.output(" ".join(show(ev.eval(a, scope)) for a in args))
            case ast.If(branches=branches, orelse=orelse):
                for branch in branches:
                    if ev.condition(branch.cond, scope, "`if`'s condition"):
                        self._block(branch.body, scope)
                        break
                else:
                    self._block(orelse, scope)
            case ast.While(cond=cond, body=body):
                passes = 0
                while ev.condition(cond, scope, "`while`'s condition"):
                    passes += 1
                    try:
                        if not self._iteration(body, scope):
                            break
                    except RclError as err:
                        _in_pass(err, "while", stmt.span, f"on its pass {passes}")
                        raise
                    self._step(stmt.span)
            case ast.For():
                self._for(stmt, scope)
            case ast.Let(name=name, value=value):
                self._declare(scope, name, "let", self.motions.rvalue(value, scope), stmt.name_span)
            case ast.Decl(kind=kind, name=name, value=value):
                v = ev.eval(value, scope)
                if kind == "tool" and not isinstance(v, Pose):
                    raise RclTypeError(f"a tool is a pose, got {type_name(v)}", value.span)
                self._declare(scope, name, kind, v, stmt.name_span)
            case ast.FuncDecl(name=name):
                self._declare(scope, name, "func", Closure(stmt, scope), stmt.name_span)
            case ast.PosDecl(name=name):
                self._declare(scope, name, "pos", PosValue(stmt), stmt.name_span)
            case ast.Proc(name=name):
                self._declare(scope, name, "proc", Closure(stmt, scope), stmt.name_span)
            case ast.Return(value=value):
                raise _Return(None if value is None else ev.returned(value, scope))
            case ast.Break():
                raise _Break
            case ast.Continue():
                raise _Continue
            case ast.Assert(cond=cond, message=message):
                if not ev.condition(cond, scope, "an assertion"):
                    text = "assertion failed"
                    if message is not None:
                        text += ": " + show(ev.eval(message, scope))
                    raise AssertFailed(text, stmt.span)
            case ast.Raise(message=message):
                raise UserError(show(ev.eval(message, scope)), stmt.span)
            case ast.Try():
                self._try(stmt, scope)
            case _:
                self.motions.statement(stmt, scope)

    def _for(self, stmt: ast.For, scope: Scope) -> None:
        if stmt.stop is None:
            self._walk(stmt, scope)
            return
        first = self.expressions.eval(stmt.start, scope)
        last = self.expressions.eval(stmt.stop, scope)
        for end, v in ((stmt.start, first), (stmt.stop, last)):
            if not is_whole(v):
                raise RclTypeError(f"`for` counts whole numbers, got {show(v)}", end.span)
        binding = self._declare(scope, stmt.var, "loop", int(first), stmt.name_span)
        i = int(first)
        while i <= int(last):
            binding.value = i
            try:
                if not self._iteration(stmt.body, scope):
                    return
            except RclError as err:
                _in_pass(err, "for", stmt.span, count_pass(stmt.var, i))
                raise
            i += 1
            if i <= int(last):
                self._step(stmt.span)

    def _walk(self, stmt: ast.For, scope: Scope) -> None:
        """`for VAR in ITEMS`: the items of the value ITEMS had when the loop started, so a body
        that assigns a new list to the name walked changes no iteration. After an empty walk the
        name is `nothing`."""
        items = self.expressions.eval(stmt.start, scope)
        if not isinstance(items, (list, tuple)):
            kind = ty_of(items).kind
            message, hint = walk_problem(stmt.var, kind, type_name(items), stmt.start)
            raise RclTypeError(message, stmt.start.span, hint=hint)
        items = tuple(items)
        first = items[0] if items else None
        binding = self._declare(scope, stmt.var, "loop", first, stmt.name_span)
        for k, item in enumerate(items):
            if k:
                self._step(stmt.span)
            binding.value = item
            try:
                if not self._iteration(stmt.body, scope):
                    return
            except RclError as err:
                _in_pass(err, "for", stmt.span, walk_pass(stmt.var, k, items))
                raise

    def _iteration(self, body, scope: Scope) -> bool:
        """One pass of a loop's body; False when a `break` left the loop."""
        try:
            self._block(body, scope)
        except _Continue:
            pass
        except _Break:
            return False
        return True

    def _try(self, stmt: ast.Try, scope: Scope) -> None:
        try:
            self._block(stmt.body, scope)
        except RclError as e:
            if not e.catchable:
                raise
            kinds = set(e.kinds)
            for handler in stmt.handlers:
                if not handler.kinds or kinds & set(handler.kinds):
                    self._step(handler.span)
                    if handler.name is not None:
                        scope.declare(handler.name, "let", ErrorValue(e), handler.span)
                    self._block(handler.body, scope)
                    return
            raise

    def _call_proc(self, proc: Closure, args: list, span: Span):
        local = proc.frame(args, span)
        if self.depth >= MAX_CALL_DEPTH:
            raise RclRuntimeError(f"procedure calls nested deeper than {MAX_CALL_DEPTH}", span)
        self.depth += 1
        try:
            self._block(proc.decl.body, local)
        except _Return as r:
            return r.value
        except RclError as err:
            err.frames.append(Frame(proc.decl.name, span))
            raise
        finally:
            self.depth -= 1
            self._current = span
        return None

    # ---- names -----------------------------------------------------------------------------------

    def redeclare(self, name: str, value) -> None:
        """A host's predeclared name takes a new value (the calibrated `PEG` once a calibration
        is current): later reads see it, and so does the sticky `tool` when it names it."""
        self.predeclared[name] = value
        self.globals.parent.declare(name, "predeclared", value, None)
        s = self.motions.settings
        if s.tool_name == name and isinstance(value, Pose):
            self.motions.settings = replace(s, tool=value.m)

    def _declare(self, scope: Scope, name: str, kind: str, value, span: Span):
        existing = scope.lookup(name)
        if name in RESERVED:
            raise RclRuntimeError(f"`{name}` is reserved: {RESERVED[name]}", span)
        if existing is not None and existing.kind in ("predeclared", "builtin"):
            raise RclRuntimeError(change_problem(name, existing.kind, "redeclared"), span)
        here = scope.names.get(name)
        if kind == "loop" and here is not None and here.kind not in ASSIGNABLE:
            problem = change_problem(name, here.kind, "a `for` loop's name")
            raise RclRuntimeError(problem, span, hint=LOOP_NAME_HINT)
        return scope.declare(name, kind, value, span)

    def _assign(self, name: str, value, scope: Scope, stmt) -> None:
        binding = scope.lookup(name)
        if binding is None:
            self._declare(scope, name, "let", value, stmt.name_span)
            return
        if binding.kind not in ASSIGNABLE:
            raise RclRuntimeError(change_problem(name, binding.kind, "assigned"), stmt.name_span)
        binding.value = value
        if binding.kind == "var" and self.host is not None:
            host_call(self.host, lambda h: h.var_changed(name), stmt.span)


#: The longest item a walk's note shows beside its index (a pose's 85 characters are left out).
_SHOWN_IN_A_NOTE = 40


def count_pass(var: str, i: int) -> str:
    """Which pass of `for VAR in FIRST .. LAST` a note names: the one with `var` = `i`."""
    return f"with {var} = {i}"


def walk_pass(var: str, k: int, items: tuple) -> str:
    """Which pass of `for VAR in ITEMS` a note names: the one at item `k` (from 0), shown when it
    is short."""
    shown = show(items[k])
    value = f": {var} = {shown}" if len(shown) <= _SHOWN_IN_A_NOTE else ""
    return f"at item {k + 1} of {len(items)}{value}"


def _in_pass(err: RclError, keyword: str, loop_span: Span, which: str) -> None:
    """Note which pass of a loop an error left, unless it may belong to another pass: the failure
    of a motion queued before the statement that met it may be of one an earlier pass queued."""
    if not isinstance(err, MotionFailed) or err.of_its_statement:
        err.frames.append(LoopPass(keyword, loop_span, which))


def _note_where_met(e: MotionFailed, statement: Span) -> None:
    """A motion's failure as the arm ran it, located at the motion, raised by a later statement
    that waited for it (reading its result): which one, said by the innermost statement it
    leaves, unless the error says already where it was met or is its own statement's motion
    refused as it was planned (`r = move ...`, located at the motion within the statement)."""
    if e.met_at is not None:
        return
    e.met_at = statement
    if e.notes or e.of_its_statement or e.span is None:
        return
    if (e.span.line, e.span.col) == (statement.line, statement.col):
        return
    e.notes += (
        f"it failed as the arm ran it, when the statement at {statement} waited for the motion",
    )
