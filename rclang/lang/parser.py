"""Source text to the AST: a lazily built LALR parser whose tables are cached on disk, one explicit
transformer, and Lark's exceptions turned into located `RclSyntaxError`s.

The transformer runs inside the LALR parser (no parse tree is built), and every node's span is
made from its tokens and children. Nothing of Lark leaves this module.
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import sys
import threading
from dataclasses import dataclass, replace
from pathlib import Path

from . import ast
from .errors import RclSyntaxError, did_you_mean
from .grammar import grammar_hash, grammar_text, keyword_terminals, keywords
from .source import Source, Span

__all__ = [
    "Parsed",
    "cache_dir",
    "is_incomplete",
    "only_expression",
    "open_blocks",
    "outermost_open_block",
    "parse",
    "parse_expression",
    "parse_text",
    "statement_keywords",
]

_lock = threading.RLock()  # statement_keywords() is also asked while a parse fails
_parser = None
_transformer = None


def cache_dir() -> Path:
    """Where the parser tables are cached: `$XDG_CACHE_HOME/rclang`, default `~/.cache/rclang`.
    A relative `$XDG_CACHE_HOME` is ignored, as the XDG base directory spec says it must be."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):
        base = os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "rclang"


def _cache_file() -> str | bool:
    import lark

    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False  # an unwritable cache costs start-up time, never correctness
    return str(directory / f"grammar-{grammar_hash()}-lark{lark.__version__}.lalr")


def _lark():
    """The parser, built on first use (from the disk cache when the grammar is unchanged)."""
    global _parser, _transformer
    if _parser is None:
        import lark

        _transformer = _make_transformer()

        def build(cache: str | bool):
            return lark.Lark(
                grammar_text(),
                parser="lalr",
                lexer="contextual",
                propagate_positions=True,
                maybe_placeholders=True,
                transformer=_transformer,
                cache=cache,
            )

        _parser = _cached(build, _cache_file())
    return _parser


def _cached(build, path: str | bool):
    """`build(cache)` reading the tables from `path`, or, when there are none yet, writing them
    beside it and moving them into place whole: processes starting together on a fresh machine
    read no half-written tables (Lark would take those for damaged and build again)."""
    if not path or os.path.exists(path):
        return build(path)
    partial = f"{path}.{os.getpid()}-{threading.get_ident()}.tmp"
    try:
        parser = build(partial)
        with contextlib.suppress(OSError):  # an unwritable cache costs start-up time only
            os.replace(partial, path)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(partial)  # left only when the move failed
    return parser


def _prepared(text: str) -> str:
    # The grammar ends every statement with a newline; a file's last line may lack one.
    return text if text.endswith("\n") else text + "\n"


@dataclass(frozen=True, eq=False)
class Parsed:
    """One parse of a text: its `program` when it parsed (`ok`), else its first located syntax
    `error`, which carries the others (`errors` lists them all); `incomplete` when the text is a
    valid beginning that only needs more lines (an open block)."""

    program: ast.Program | None
    error: RclSyntaxError | None = None
    incomplete: bool = False

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def errors(self) -> tuple[RclSyntaxError, ...]:
        """Every syntax error the parse reported, in file order."""
        return () if self.error is None else (self.error, *self.error.others)

    @property
    def error_count(self) -> int:
        """How many syntax errors the parse met, those past the ones described included."""
        return 0 if self.error is None else self.error.count


def parse_text(text: str, name: str = "<string>", first_line: int = 1) -> Parsed:
    """Parse a text once, for a caller that asks whether it is complete and then runs it;
    `first_line` the number its first line is reported as (`Source.first_line`).

    A syntax error does not end the parse: it goes on from the next line to report every
    independent error (see `_recover`), up to `MOST_SYNTAX_ERRORS`."""
    source = Source(name, text, first_line)
    import lark

    with _lock:
        parser = _lark()
        _transformer.source = source
        _transformer.findings = findings = _Findings(source)
        try:
            try:
                program = ast.Program(parser.parse(_prepared(text)), source)
            except lark.exceptions.UnexpectedInput as e:
                _recover_all(e, findings)
                program = None
            error = findings.first()
            if error is None:
                return Parsed(program)
            # With LALR, input that stops early meets the end-of-input token where a statement
            # or `end` is still expected; an error within a line (an unterminated string) no
            # further line can fix.
            return Parsed(None, error, findings.only_at_end)
        finally:
            _transformer.source = None
            _transformer.findings = None


def parse(text: str, name: str = "<string>") -> ast.Program:
    """Parse a program. Raises `RclSyntaxError` (located, labelled) on any syntax error."""
    parsed = parse_text(text, name)
    if not parsed.ok:
        raise parsed.error
    return parsed.program


def parse_expression(text: str, name: str = "<string>") -> ast.Expr:
    """Parse one expression (for a REPL's inspection helpers)."""
    return only_expression(parse(text, name))


def only_expression(program: ast.Program) -> ast.Expr:
    """The one expression a parsed program is; a syntax error when it is anything else."""
    body = program.body
    if len(body) == 1 and isinstance(body[0], ast.ExprStmt):
        return body[0].expr
    if not body:
        raise RclSyntaxError(
            "expected one expression, got nothing",
            program.source.span(1, 1),
            hint="give a value to read, such as `T6.p` or `r.reason`",
        )
    raise RclSyntaxError(
        "expected one expression, got a statement" if len(body) == 1 else
        f"expected one expression, got {len(body)} statements",
        body[0].span,
        hint="an expression gives a value, such as `T6.p` or `r.reason`; statements (`let`, "
        "`move`, `print`, ...) are run, not evaluated",
    )  # fmt: skip


@functools.cache
def statement_keywords() -> frozenset[str]:
    """The keywords a statement can begin with (`move`, `let`, `print`, ...): the one-word
    terminals the parser accepts where a statement starts, less those that begin a value."""
    with _lock:
        parser = _lark()

        def accepted(prefix: str) -> set[str]:
            state = parser.parse_interactive(prefix)
            state.exhaust_lexer()
            return state.accepts()

        words = keyword_terminals()
        return frozenset(words[t] for t in accepted("") - accepted("print (") if t in words)


def is_incomplete(text: str) -> bool:
    """True when `text` is a valid beginning that only needs more lines: an open block.

    Anything else (complete input or an error within a line, such as an unterminated string,
    which no further line can close) is not incomplete.
    """
    return parse_text(text, "<input>").incomplete


# ---- recovery: every independent syntax error in one pass ---------------------------------------

#: The most syntax errors one parse describes; those after them are counted in a note.
MOST_SYNTAX_ERRORS = 20

_END_OF_INPUT = float("inf")  # the line a missing `end` is found at


class _Findings:
    """The syntax errors of one text, by line: one a line (a second on the line of a first is
    most often its echo), the first `MOST_SYNTAX_ERRORS` the parse meets described and the rest
    counted."""

    def __init__(self, source: Source) -> None:
        self.source = source
        self.found: list[tuple[float, RclSyntaxError]] = []
        self.lines: set[float] = set()
        self.more = 0

    def add(self, line: float, error) -> None:
        """An error found at `line`; `error()` describes it, asked only when it is listed."""
        if line in self.lines:
            return
        self.lines.add(line)
        if len(self.found) < MOST_SYNTAX_ERRORS:
            self.found.append((line, error()))
        else:
            self.more += 1

    @property
    def only_at_end(self) -> bool:
        """Whether the one error is the input ending inside a block."""
        return self.lines == {_END_OF_INPUT}

    def first(self) -> RclSyntaxError | None:
        """The first error in the text, carrying the others in file order (a procedure's
        repeated parameter is found at its `end`), the last saying how many more there are."""
        from .values import plural

        if not self.found:
            return None
        first, *others = (error for _, error in sorted(self.found, key=lambda f: f[0]))
        if self.more:
            last = others[-1] if others else first
            last.notes = (*last.notes, f"... and {plural(self.more, 'more syntax error')}")
            last.unlisted = self.more
        first.others = tuple(others)
        return first


def _recover_all(e, findings: _Findings) -> None:
    """Record the parse error `e`, and each one after it the parse meets when it goes on from
    the next line, until the input ends."""
    import lark

    conf = e.interactive_parser.parser_state.parse_conf
    starts = _line_start_states(conf.parse_table, conf.start_state)
    while True:
        findings.add(_found_at(e), lambda e=e: _syntax_error(e, findings.source))
        if not _recover(e, findings.source, starts):
            return
        try:
            e.interactive_parser.resume_parse()
            return
        except lark.exceptions.UnexpectedInput as again:
            e = again


def _found_at(e) -> float:
    token = getattr(e, "token", None)
    if token is None:
        return e.line
    return _END_OF_INPUT if token.type == "$END" else token.line


def _recover(e, source: Source, starts: frozenset) -> bool:
    """Set the parser of error `e` to go on after the broken line, as if it were not there; a
    block's header (`if`, `for`, `proc`, ...) is put back whole, so that its body and `end` still
    pair up; `starts` are the states a line can begin in. False at the end of the input, where
    there is nothing to go on with."""
    import lark

    line = _found_at(e)
    if line == _END_OF_INPUT:
        return False
    interactive = e.interactive_parser
    state = interactive.parser_state
    # No statement spans lines, so the state the line began in is the nearest below the top
    # that expects a statement or a block's closing word.
    while state.state_stack[-1] not in starts:
        state.state_stack.pop()
        state.value_stack.pop()
    lexer = interactive.lexer_thread.state
    if getattr(e, "token", None) is None or e.token.type != "_NL":
        _skip_line(lexer)
    _skip_continuation(lexer, source, len(_brackets(source.line(line))[0]))
    m = re.match(r"[\t ]*([A-Za-z_]\w*)", source.line(line))
    for header in _HEADERS.get(m.group(1), ()) if m else ():
        trial = state.copy(deepcopy_values=False)
        try:
            for kind in header:
                trial.feed_token(_token(kind, line, m.start(1) + 1))
        except lark.exceptions.UnexpectedToken:  # it does not fit here: the line is left out
            continue
        state.state_stack[:], state.value_stack[:] = trial.state_stack, trial.value_stack
        break
    return True


#: The words a line can begin with that no expression can: a statement's, or a block's closing.
_LINE_START_WORDS = frozenset({"PRINT", "END", "ELIF", "ELSE", "EXCEPT"})


@functools.cache
def _line_start_states(table, start_state) -> frozenset:
    """The states of the parse `table` a line can begin in: a property of the grammar, found
    once, when a parse first fails."""
    lines = {s for s, actions in table.states.items() if _LINE_START_WORDS & actions.keys()}
    return frozenset({start_state, *lines})


_NEWLINES = re.compile(r"(\r?\n[\t ]*(#[^\n]*)?)+")


def _skip_line(lexer) -> None:
    """Move the lexer past the rest of its line, and the blank and comment lines after it."""
    text, counter = lexer.text.text, lexer.line_ctr
    end = text.find("\n", counter.char_pos)
    end = len(text) if end < 0 else _NEWLINES.match(text, end).end()
    counter.feed(text[counter.char_pos : end])


def _skip_continuation(lexer, source: Source, depth: int) -> None:
    """After a line that leaves `depth` brackets open, move the lexer past the lines that go on
    with it (its user took it to continue there) up to the one closing them; a line starting
    a statement of its own is not one of them."""
    while depth > 0 and lexer.line_ctr.char_pos < len(lexer.text.text):
        text = source.line(lexer.line_ctr.line)
        m = re.match(r"[\t ]*([A-Za-z_]\w*)\s*(=(?!=))?", text)
        if m and (m.group(2) or m.group(1) in _BLOCK_WORDS or m.group(1) in statement_keywords()):
            return
        still_open, closed = _brackets(text)
        depth += len(still_open) - closed
        _skip_line(lexer)


# A block's header put in place of a broken one, by its keyword, in the order to try them: the
# header of that kind taking the least (`if true`), the values unused as the program is refused.
_HEADERS: dict[str, tuple[tuple[str, ...], ...]] = {
    "if": (("IF", "TRUE", "_NL"),),
    "elif": (("ELIF", "TRUE", "_NL"),),
    "else": (("ELSE", "_NL"),),
    "while": (("WHILE", "TRUE", "_NL"),),
    "for": (("FOR", "NAME", "IN", "NUMBER", "_NL"),),
    "proc": (("PROC", "NAME", "LPAR", "RPAR", "_NL"),),
    "try": (("TRY", "_NL"),),
    "except": (("EXCEPT", "_NL"),),
    # a `try` whose `end` comes before any `except` is closed all the same
    "end": (("END", "_NL"), ("EXCEPT", "_NL", "END", "_NL")),
}
_TOKEN_TEXT = {"TRUE": "true", "NAME": "_", "IN": "in", "NUMBER": "0", "LPAR": "(", "RPAR": ")"}


def _token(kind: str, line: int, col: int):
    from lark import Token

    value = _TOKEN_TEXT.get(kind, "\n" if kind == "_NL" else kind.lower())
    return Token(kind, value, 0, line, col, line, col + len(value), 0)


# ---- error messages ------------------------------------------------------------------------------

UNITS_HINT = "units are mm cm m, deg rad, s ms, mm/s m/s deg/s rad/s, N Nm"

# Labels for syntax errors, matched by parser state through Lark's `match_examples`: each label
# maps to (message, hint) and a few malformed inputs that end in the state it describes.
_LABELS: dict[str, tuple[str, str | None, tuple[str, ...]]] = {
    "unclosed": (
        "`{open}` is not closed on this line",
        "close it with `{close}`; a statement cannot continue on the next line",
        ("print (1, 2\n", "print trsl(1, 2\n", "print [1, 2\n", "print f(1\n", "print (1\n"),
    ),
    "expression": (
        "expected a value before {found}",
        None,
        (
            "let x =\n",
            "print 1 +\n",
            "x = 1 +\n",
            "let x = 1 +\n",
            "x = 2 *\n",
            "print -\n",
            "print (\n",
            "print f(\n",
            "move\n",
            "print 1, \n",
            "if\n",
            "while\n",
            "print [\n",
            "stop\n",
            "x = (1,\n",
            "print not\n",
            "print 1 < \n",
            "print 1 and\n",
        ),
    ),
    "statement_end": (
        "unexpected {found}: one statement per line",
        "start the next statement on a new line",
        (
            "let x = 1 2\n",
            "print x y\n",
            "move P Q\n",
            "print 1 2\n",
            "x = 1 y\n",
            "print f(1) 2\n",
            "print 2 mm 3\n",
            "return 1 2\n",
        ),
    ),
    "assign_in_condition": (
        "`=` assigns a value; compare with `==`",
        None,
        ("if x = 1\n", "while x = 1\n", "print x = 1\n", "assert x = 1\n"),
    ),
    "declaration": (
        "a declaration needs `= VALUE` here, found {found}",
        "for example `const TABLE = trsl(650 mm, 0, 300 mm)`",
        (
            "const X\n",
            "var X 3\n",
            "hold H\n",
            "let x\n",
            "let x 3\n",
            "const\n",
            "let\n",
            "var\n",
            "let 3 = 4\n",
            "func F\n",
            "func F(t)\n",
            "func F(t) 3\n",
        ),
    ),
    "pos": (
        "a position equation reads `pos NAME : T6 * TOOL = EXPRESSION`",
        None,
        (
            "pos P = X\n",
            "pos P T6 = X\n",
            "pos P :\n",
            "pos P : T6\n",
            "pos\n",
            "pos P : T6 *\n",
            "pos P : = X\n",
        ),
    ),
    "guard": (
        "a guard condition reads `force [x|y|z] < VALUE`, `torque > VALUE`, "
        "`travel > VALUE` or `time > VALUE`",
        "for example `move P until force z < -5 N, travel > 25 mm`",
        (
            "move P until\n",
            "move P until speed > 1\n",
            "move P until force\n",
            "move P until force w < 1\n",
            "move P until time\n",
            "move P until travel 2\n",
            "move P until force z < 1, \n",
        ),
    ),
    "waitfor": (
        "`waitfor` takes `completed`, a duration (`waitfor 500 ms`) or `motion N%`",
        None,
        ("waitfor\n", "waitfor motion\n", "waitfor motion 50\n"),
    ),
    "for": (
        "a `for` loop reads `for NAME in FIRST .. LAST` or `for NAME in ITEMS`",
        None,
        (
            "for i 1 .. 3\n",
            "for i in 1 3\n",
            "for x in L y\n",
            "for 1 in 1 .. 3\n",
            "for\n",
            "for i\n",
            "for i in\n",
            "for i in 1 ..\n",
        ),
    ),
    "mode": ("`mode` is `cartesian` or `joint`", None, ("mode fast\n", "mode\n", "move P mode\n")),
    "config": (
        "an arm configuration is made of the words righty lefty above below flip noflip auto",
        "for example `config righty, above, noflip`",
        ("config up\n", "config\n", "config righty,\n", "move P config\n"),
    ),
    "proc": (
        "a procedure reads `proc NAME(PARAMETERS)`, its body, then `end`",
        None,
        ("proc p\n", "proc p(1)\n", "proc (x)\n", "proc\n", "proc p(x\n", "proc p(x,)\n"),
    ),
    "calibrate": (
        "`calibrate` reads `calibrate using TOOL on PLATE [points N] [noise SIGMA] [robust] [accept] [dry]`",
        None,
        (
            "calibrate\n",
            "calibrate using\n",
            "calibrate using PEG\n",
            "calibrate using PEG on\n",
            "calibrate PEG\n",
            "calibrate using PEG on PLATE points\n",
            "calibrate using PEG on PLATE noise\n",
            "calibrate using PEG on PLATE points 30 noise\n",
            "calibrate using PEG on PLATE noise 1 mm points 30\n",
            "calibrate using PEG on PLATE dry points 30\n",
        ),
    ),
    "update": (
        "`update` reads `update TERM from POSITION`",
        None,
        ("update\n", "update X\n", "update X from\n", "update X Y\n"),
    ),
    "measure": ("`measure` reads `measure tip`", None, ("measure\n", "measure x\n")),
    "except": (
        "a handler reads `except KIND as NAME` (or `except KIND`, or `except`)",
        None,
        (
            "try\nexcept Unreachable e\n",
            "try\nexcept Unreachable as\n",
            "try\nexcept as\n",
            "try\nexcept 3\n",
        ),
    ),
    "block_header": (
        "unexpected {found}: a block's body starts on the next line",
        None,
        ("try 1\n",),
    ),
    "field": ("expected a field name after `.`", None, ("print x.\n", "print x.1\n")),
}

_PUNCT = {"LPAR": ("(", ")"), "LSQB": ("[", "]")}
_OPENERS = ("if", "while", "for", "proc", "try")
_BLOCK_WORDS = {
    "end": "`end` without an open block",
    "else": "`else` without an open `if`",
    "elif": "`elif` without an open `if`",
    "except": "`except` without an open `try`",
}
_CLOSERS_OUTSIDE_BLOCK = {word.upper(): message for word, message in _BLOCK_WORDS.items()}


def _describe(token) -> str:
    if token.type == "_NL":
        return "the end of the line"
    if token.type == "$END":
        return "the end of the input"
    return f"`{token.value}`"


def _token_span(token, source: Source) -> Span:
    if token.type == "_NL":
        # Point just after the line's last character rather than at the newline itself.
        return source.span(token.line, token.column, token.line, token.column + 1)
    end_col = token.end_column if token.end_line == token.line else token.column + 1
    return source.span(token.line, token.column, token.line, max(end_col, token.column + 1))


def _open_blocks(source: Source, before_line: int | None = None) -> list[tuple[str, int, int]]:
    """The blocks left open at the end (or before line `before_line`), as (keyword, line,
    column), innermost last."""
    stack = []
    lines = source.lines if before_line is None else source.lines[: before_line - 1]
    for number, line in enumerate(lines, 1):
        m = re.match(r"[\t ]*([A-Za-z_]\w*)", line)
        if m is None:
            continue
        word = m.group(1)
        if word in _OPENERS:
            stack.append((word, number, m.start(1) + 1))
        elif word == "end" and stack:
            stack.pop()
    return stack


def outermost_open_block(text: str) -> str | None:
    """The keyword of the outermost block `text` leaves open (`for`, `proc`, ...), or None."""
    blocks = open_blocks(text)
    return blocks[0] if blocks else None


def open_blocks(text: str) -> list[str]:
    """The keywords of the blocks `text` leaves open, outermost first."""
    return [word for word, _line, _col in _open_blocks(Source("<input>", text))]


def _by_state(error) -> None:
    # Lark reports the state as a ParserState for some errors and compares (and logs) it as an
    # int; the LALR state number is what identifies the situation.
    position = getattr(error.state, "position", None)
    if position is not None:
        error.state = position


def _parse_example(text: str) -> None:
    import lark

    findings, _transformer.findings = _transformer.findings, _Findings(_transformer.source)
    try:
        _lark().parse(text)
    except lark.exceptions.UnexpectedInput as e:
        _by_state(e)
        raise
    finally:
        _transformer.findings = findings


def _label(error) -> str | None:
    examples = {label: entry[2] for label, entry in _LABELS.items()}
    _by_state(error)
    return error.match_examples(_parse_example, examples, use_accepts=True)


def _unclosed_bracket(source: Source, line: int) -> tuple[str, str, int] | None:
    """The innermost bracket left open on a line, outside strings: (open, close, column)."""
    stack, _ = _brackets(source.line(line))
    return stack[-1] if stack else None


def _brackets(text: str) -> tuple[list[tuple[str, str, int]], int]:
    """The brackets a line leaves open, outside strings and its comment, as (open, close,
    column), innermost last; and how many it closes that it did not open."""
    stack = []
    closed = 0
    in_string = False
    for col, ch in enumerate(text, 1):
        if in_string:
            if ch == '"':
                in_string = False
            continue
        if ch == "#":
            break
        if ch == '"':
            in_string = True
        elif ch in "([":
            stack.append((ch, ")" if ch == "(" else "]", col))
        elif ch in ")]":
            if stack:
                stack.pop()
            else:
                closed += 1
    return stack, closed


_INVISIBLE = {"\ufeff": "byte order mark", "\r": "carriage return", "\u00a0": "no-break space"}


def _syntax_error(e, source: Source) -> RclSyntaxError:
    import lark

    if isinstance(e, lark.exceptions.UnexpectedCharacters):
        line_text = source.line(e.line)
        char = line_text[e.column - 1] if 0 < e.column <= len(line_text) else e.char
        if char == '"':
            span = source.span(e.line, e.column, e.line, len(line_text) + 1)
            return RclSyntaxError(
                "unterminated string", span, hint='a string ends with `"` on the same line'
            )
        span = source.span(e.line, e.column)
        if not char.isprintable() or char.isspace():
            # an invisible character would show as nothing between the backquotes
            name = _INVISIBLE.get(char, "invisible character")
            hint = "end each line with `\\n` (or `\\r\\n`)" if char == "\r" else None
            return RclSyntaxError(f"unexpected {name} U+{ord(char):04X}", span, hint=hint)
        if char.isalpha():
            hint = "names are ASCII: letters A-Z and a-z, digits and `_`"
        elif char == "%" and _is_percentage(line_text, e.column):
            hint = _percent_hint(line_text)
        else:
            hint = _NO_SUCH_OPERATOR.get(char)
        return RclSyntaxError(f"unexpected character `{char}`", span, hint=hint)

    token = e.token
    if token.type == "$END":
        open_blocks = _open_blocks(source)
        if open_blocks:
            word, line, col = open_blocks[-1]
            last = source.shown_line(len(source.lines))
            span = source.span(line, col, line, col + len(word))
            if len(open_blocks) == 1:
                return RclSyntaxError(
                    f"missing `end`: the `{word}` block opened at line {span.shown_line} is not "
                    "closed",
                    span,
                    hint=f"add `end` after the block's last statement (the input ends at line {last})",
                )
            # Every block still open, innermost first, so the count of `end`s to add is plain.
            named = [
                f"the `{w}` at {source.shown_line(n)}:{c}" for w, n, c in reversed(open_blocks)
            ]
            listed = ", ".join(named[:-1]) + " and " + named[-1]
            return RclSyntaxError(
                f"missing `end`: {listed} are not closed",
                span,
                hint=f"add {len(open_blocks)} `end`s, one after each block's last statement, "
                f"innermost first (the input ends at line {last})",
            )
        return RclSyntaxError("unexpected end of the input", _token_span(token, source))

    span = _token_span(token, source)
    if token.type in _CLOSERS_OUTSIDE_BLOCK and "END" not in e.expected:
        open_blocks = _open_blocks(source, before_line=token.line)
        if token.type == "END" and open_blocks and open_blocks[-1][0] == "try":
            _, line, _ = open_blocks[-1]
            return RclSyntaxError(
                f"the `try` at line {source.shown_line(line)} has no `except` before its `end`",
                span,
                hint="add `except` (every error), or `except Unreachable as e`, and what to do then",
            )
        return RclSyntaxError(_CLOSERS_OUTSIDE_BLOCK[token.type], span)
    if token.type == "NAME":
        unit = _for_range_to(source, token) or _unknown_unit(source, token)
        if unit is not None:
            return unit
    misplaced = _misplaced(source, token, span)
    if misplaced is not None:
        return misplaced
    label = _label(e)
    found = _describe(token)
    if label == "unclosed" or (token.type == "_NL" and _unclosed_bracket(source, token.line)):
        bracket = _unclosed_bracket(source, token.line)
        if bracket is not None:
            open_, close, col = bracket
            message, hint, _ = _LABELS["unclosed"]
            return RclSyntaxError(
                message.format(open=open_),
                source.span(token.line, col),
                hint=hint.format(close=close),
            )
    if label is not None and label != "unclosed":
        message, hint, _ = _LABELS[label]
        hint = hint or _motion_alone(source, token)
        return RclSyntaxError(message.format(found=found), span, hint=hint)
    if token.type == "_NL":
        if _EXPRESSION_START & set(e.expected):
            return RclSyntaxError(
                f"expected a value before {found}", span, hint=_motion_alone(source, token)
            )
        return RclSyntaxError(
            "the statement is not complete at the end of the line",
            span,
            hint=_expected_hint(e.expected),
        )
    if "_NL" in e.expected:
        message, hint, _ = _LABELS["statement_end"]
        return RclSyntaxError(message.format(found=found), span, hint=hint)
    return RclSyntaxError(f"unexpected {found}", span, hint=_expected_hint(e.expected))


# A motion word alone on its line: what it takes.
_MOTION_EXAMPLES = {
    "move": "`move` takes a goal pose: `move PLATE * mark(3, 3) * trsl(0, 0, -50 mm)`",
    "pmove": "`pmove` takes a goal pose: `pmove PLATE * mark(3, 3)`",
    "movej": "`movej` takes joint angles: one per joint, in degrees: `movej (195, -110, -10, 0, -60, 15)`, or `movej HOME`",
    "depart": "`depart` takes a distance back along the tool's z: `depart 50 mm`",
}


def _motion_alone(source: Source, token) -> str | None:
    """What a motion word alone on its line takes."""
    return _MOTION_EXAMPLES.get(_without_comment(source.line(token.line)).strip())


_STATEMENT_WORDS = ("measure", "move", "pmove", "movej", "depart", "calibrate")
_NO_SUCH_OPERATOR = {
    "%": "rclang has no remainder operator: `mod(a, b)` is the remainder of a / b",
    "&": "`and` joins conditions",
    "|": "`or` joins conditions",
    "!": "`not` negates a condition (`!=` compares)",
}


def _is_percentage(line: str, col: int) -> bool:
    """Whether the `%` at `col` follows a number and no operand follows it (`50 %`, not `7 % 2`)."""
    operand = re.match(r"[\w(.]\w*", line[col:].lstrip())
    follows = operand is not None and operand.group() not in keywords()
    return bool(_NUMBER_AT_END.search(line[: col - 1])) and not follows


def _percent_hint(line: str) -> str:
    """A number followed by `%`: VAL's and RCCL's percent speeds, or a percentage elsewhere."""
    if re.match(r"\s*speed\b", line) or re.search(r"\bspeed\s+[\d.]+\s*%", line):
        return "a speed is in mm/s or deg/s, not a percentage: `speed 50 mm/s, 30 deg/s`"
    return "`%` follows a number only in `waitfor motion 50%`; a fraction is a plain number (0.5)"


_COMPARISON = re.compile(r"==|!=|<=|>=|<|>")
_STRING = re.compile(r'"(?:\\.|[^"\\])*"')
_NUMBER_AT_END = re.compile(r"(?:^|[^\w.])\d+(?:\.\d*)?(?:[eE][-+]?\d+)?\s*$")


def _slip(line: str, before: str, token, span: Span) -> RclSyntaxError | None:
    """Habits from other languages that the grammar cannot name: chained comparisons, a number
    without its leading zero, `in` as a unit."""
    code_before = _STRING.sub('""', before)
    if token.type == "COMP_OP" and _COMPARISON.search(code_before):
        return RclSyntaxError(
            "comparisons do not chain", span, hint="write `a < b and b < c` for `a < b < c`"
        )
    after = line[token.column :]
    if token.value == "." and after[:1].isdigit() and not re.search(r"[\w)\]]\s*$", before):
        digits = re.match(r"\d+", after).group()
        return RclSyntaxError(
            "a number starts with a digit", span, hint=f"write `0.{digits}` for `.{digits}`"
        )
    if token.value == "*" and code_before.endswith("*"):
        return RclSyntaxError(
            "there is no `**`", span, hint="a power is a product: `x * x`, or `sqrt` for a root"
        )
    if token.value == "if" and re.fullmatch(r"\s*else\s*", before):
        else_if = replace(span, col=before.index("else") + 1)
        condition = _without_comment(line[token.end_column - 1 :]).strip()
        return RclSyntaxError("`else if` is written `elif`", else_if, hint=f"`elif {condition}`")
    if token.value == "in" and _NUMBER_AT_END.search(code_before):
        return RclSyntaxError(
            "`in` is not a unit", span, hint="lengths are in mm, cm or m: 25.4 mm to the inch"
        )
    return None


def _misplaced(source: Source, token, span: Span) -> RclSyntaxError | None:
    """A token that is wrong because of what comes before it on its line: a second `until`, a
    statement word inside an expression, or a statement that starts with an unknown word."""
    if token.type in ("_NL", "$END"):
        return None
    line = source.line(token.line)
    before = line[: token.column - 1]
    if token.value in _CALIBRATE_OPTIONS and _CALIBRATE_STATEMENT.match(before):
        message, _, _ = _LABELS["calibrate"]
        order = ", ".join(f"`{option}`" for option in _CALIBRATE_OPTIONS.values())
        return RclSyntaxError(message, span, hint=f"its options come in this order: {order}")
    if token.value == "until" and re.search(r"\buntil\b", before):
        joined = before.rstrip() + ", " + line[token.column - 1 + len("until") :].strip()
        return RclSyntaxError(
            "one `until` per motion; join the conditions with commas",
            span,
            hint=f"`{joined.strip()}`",
        )
    inner = re.search(r"(\S.*?)\s*\b([a-z]+)\s*$", before)
    if inner and inner.group(2) in _STATEMENT_WORDS:
        head = inner.group(1)
        if not re.fullmatch(r"(let\s+)?[A-Za-z_]\w*\s*=", head):
            word = inner.group(2)
            what, name, example = (
                ("measure tip", "m", "measure tip")
                if word == "measure"
                else (word, "r", f"{word} ...")
            )
            return RclSyntaxError(
                f"`{what}` is a statement, not part of an expression",
                source.span(token.line, inner.start(2) + 1, token.line, inner.end(2) + 1),
                hint=f"write `let {name} = {example}` on a line of its own first, then use `{name}`",
            )
    slip = _slip(line, before, token, span)
    if slip is not None:
        return slip
    option = _option_alone(source, token)
    if option is not None:
        return option
    first = re.fullmatch(r"\s*([A-Za-z_]\w*)\s*", before)
    if first and first.group(1) not in keywords():
        word = first.group(1)
        hint = (
            did_you_mean(word, statement_keywords())
            or "a statement starts with a keyword such as `let`, `move` or `print`, "
            "or assigns a name: `NAME = value`"
        )
        return RclSyntaxError(
            f"unknown statement `{word}`",
            source.span(token.line, first.start(1) + 1, token.line, first.end(1) + 1),
            hint=hint,
        )
    return None


# The `calibrate` statement's option words, in the one order it takes them, and how each reads.
_CALIBRATE_OPTIONS = {
    "points": "points N",
    "noise": "noise SIGMA",
    "robust": "robust",
    "accept": "accept",
    "dry": "dry",
}
_CALIBRATE_STATEMENT = re.compile(r"\s*(?:(?:let\s+)?[A-Za-z_]\w*\s*=\s*)?calibrate\b")


# A motion's option words that are no statement of their own: what each is, the motion that takes
# it, and what its value stands for in a hint that has no value to show.
_MOTION_OPTIONS = {
    "tol": ("an option of `pmove`", "pmove", "DISTANCE"),
    "approach": ("an option of `move` and `pmove`", "move", "DISTANCE"),
    "until": ("a motion's guard", "move", "CONDITIONS"),
}


def _option_alone(source: Source, token) -> RclSyntaxError | None:
    """A motion's option written as a statement of its own (`tol 0.01 mm` under a `pmove`): the
    word alone is a name, so what follows it looks like a second statement."""
    line = source.line(token.line)
    first = re.fullmatch(r"\s*([a-z]+)\s*", line[: token.column - 1])
    if first is None:
        return None
    rest = _without_comment(line[first.end(1) :]).strip()
    span = source.span(token.line, first.start(1) + 1, token.line, first.end(1) + 1)
    return option_statement(first.group(1), span, rest)


def _without_comment(text: str) -> str:
    """`text` up to its comment, if it has one (a `#` outside a string)."""
    comment = _STRING.sub(lambda m: " " * len(m.group()), text).find("#")
    return text if comment < 0 else text[:comment]


def option_statement(word: str, span: Span, value: str = "") -> RclSyntaxError | None:
    """The error for a statement that is a motion's option `word` followed by `value` (none: the
    word alone, which parses as a name), or None when `word` is no motion's option."""
    if word not in _MOTION_OPTIONS:
        return None
    what, verb, placeholder = _MOTION_OPTIONS[word]
    return RclSyntaxError(
        f"`{word}` is {what}, not a statement",
        span,
        hint=f"write it on the motion's line, after the goal: `{verb} GOAL {word} "
        f"{value or placeholder}`",
    )


_FOR_HEAD = re.compile(r"\s*for\s+([A-Za-z_]\w*)\s+in\s+(\S.*?)\s*")


def _for_range_to(source: Source, token) -> RclSyntaxError | None:
    """`for i in 1 to 3`, as Pascal and BASIC write a range: after a number, `to` would otherwise
    be taken for a unit."""
    line = source.line(token.line)
    head = _FOR_HEAD.fullmatch(line[: token.column - 1])
    if token.value != "to" or head is None:
        return None
    rest = _without_comment(line[token.end_column - 1 :]).strip()
    return RclSyntaxError(
        "a `for` range is written with `..`, not `to`",
        _token_span(token, source),
        hint=f"`for {head.group(1)} in {head.group(2)} .. {rest}`",
    )


def _unknown_unit(source: Source, token) -> RclSyntaxError | None:
    before = source.line(token.line)[: token.column - 1]
    if re.search(r"\d(\.\d+)?([eE][-+]?\d+)?[ \t]*$", before):
        span = _token_span(token, source)
        return RclSyntaxError(f"unknown unit `{token.value}`", span, hint=UNITS_HINT)
    return None


_EXPRESSION_START = {"NAME", "NUMBER", "QUANTITY", "LPAR"}

_EXPECTED_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "QUANTITY": "a quantity",
    "STRING": "a string",
    "_NL": "the end of the line",
    "RPAR": "`)`",
    "RSQB": "`]`",
    "LPAR": "`(`",
    "LSQB": "`[`",
    "COMP_OP": "a comparison",
    "ADD_OP": "`+` or `-`",
    "MUL_OP": "`*` or `/`",
    "PERCENT": "a percentage",
}


def _expected_hint(expected) -> str | None:
    words = sorted({_EXPECTED_WORDS.get(t, f"`{t.lower()}`") for t in expected if t != "$END"})
    if not words or len(words) > 8:
        return None
    return "expected " + ", ".join(words)


# ---- the transformer -----------------------------------------------------------------------------


_ESCAPES = {"n": "\n", "t": "\t", '"': '"', "\\": "\\"}


def _unescape(body: str) -> str:
    return re.sub(r"\\(.)", lambda m: _ESCAPES[m.group(1)], body)


def _unknown_escape(body: str) -> int | None:
    """Where (0-based, in the string's body) the first backslash that starts no escape is."""
    for m in re.finditer(r"\\(.)", body):
        if m.group(1) not in _ESCAPES:
            return m.start()
    return None


_QUANTITY = re.compile(r"([0-9.eE+-]+)[ \t]*(.+)")


def _make_transformer():
    """The Lark transformer, built here so that Lark is imported only when parsing starts."""
    from lark import Transformer, v_args

    @v_args(inline=True)
    class ToAst(Transformer):
        source: Source | None = None
        #: Where a refused construct is told: the parse goes on past it to find the next error.
        findings: _Findings | None = None

        def _refuse(self, error: RclSyntaxError) -> None:
            self.findings.add(error.span.line, lambda: error)

        def _sp(self, tok) -> Span:
            return Span(
                self.source.name, tok.line, tok.column, tok.end_line, tok.end_column, self.source
            )

        # program structure
        def start(self, *stmts):
            return stmts

        def block(self, *stmts):
            return stmts

        def params(self, *names):
            return tuple(str(n) for n in names)

        def args(self, *exprs):
            return exprs

        # declarations
        def _decl(self, kind, kw, name, value):
            return ast.Decl(kind, str(name), value, self._sp(kw).join(value.span), self._sp(name))

        def const_decl(self, kw, name, value):
            return self._decl("const", kw, name, value)

        def var_decl(self, kw, name, value):
            return self._decl("var", kw, name, value)

        def hold_decl(self, kw, name, value):
            return self._decl("hold", kw, name, value)

        def tool_decl(self, kw, name, value):
            return self._decl("tool", kw, name, value)

        def _distinct(self, name, params) -> None:
            seen: set[str] = set()
            for p in params or ():
                if p in seen:
                    self._refuse(
                        RclSyntaxError(
                            f"`{name}` names its parameter `{p}` twice",
                            self._sp(name),
                            hint="give each parameter its own name",
                        )
                    )
                    return
                seen.add(p)

        def func_decl(self, kw, name, params, body):
            self._distinct(name, params)
            return ast.FuncDecl(
                str(name), params or (), body, self._sp(kw).join(body.span), self._sp(name)
            )

        def pos_decl(self, kw, name, lhs, rhs):
            return ast.PosDecl(str(name), lhs, rhs, self._sp(kw).join(rhs.span), self._sp(name))

        def pos_lhs(self, *items):
            for op in items[1::2]:
                if op != "*":
                    self._refuse(
                        RclSyntaxError(
                            "the left side of a position equation is a product: use `*`",
                            self._sp(op),
                        )
                    )
                    break
            return tuple(items[0::2])

        def update_stmt(self, kw, term, pos):
            return ast.Update(str(term), str(pos), self._sp(kw).join(self._sp(pos)))

        # settings
        def setting(self, option):
            return ast.Setting(option, option.span)

        def mode_opt(self, kw, word):
            return ast.Option("mode", (str(word),), (), self._sp(kw).join(self._sp(word)))

        def speed_opt(self, kw, first, second):
            args = (first,) if second is None else (first, second)
            return ast.Option("speed", (), args, self._sp(kw).join(args[-1].span))

        def transition_opt(self, kw, value):
            return ast.Option("transition", (), (value,), self._sp(kw).join(value.span))

        def config_opt(self, kw, *words):
            span = self._sp(kw).join(self._sp(words[-1]))
            return ast.Option("config", tuple(str(w) for w in words), (), span)

        def tool_opt(self, kw, name):
            return ast.Option("tool", (str(name),), (), self._sp(kw).join(self._sp(name)))

        def approach_opt(self, kw, value):
            return ast.Option("approach", (), (value,), self._sp(kw).join(value.span))

        def tol_opt(self, kw, value):
            return ast.Option("tol", (), (value,), self._sp(kw).join(value.span))

        # motions
        def motion(self, verb, target, *rest):
            *options, guard = rest
            guard = guard or ()
            last = guard[-1].span if guard else options[-1].span if options else target.span
            return ast.Motion(str(verb), target, tuple(options), guard, self._sp(verb).join(last))

        def guard(self, kw, *conds):
            return conds

        def guard_cond(self, quantity, axis, op, value):
            span = self._sp(quantity).join(value.span)
            if axis is not None and quantity != "force":
                self._refuse(
                    RclSyntaxError(
                        f"only `force` takes an axis; `{quantity}` is a single value",
                        self._sp(axis),
                        hint=f"write `{quantity} {op} ...`",
                    )
                )
            elif op not in ("<", ">"):
                self._refuse(
                    RclSyntaxError(f"a guard compares with `<` or `>`, not `{op}`", self._sp(op))
                )
            return ast.GuardCond(
                str(quantity), None if axis is None else str(axis), str(op), value, span
            )

        def stop_stmt(self, kw, value):
            return ast.Stop(value, self._sp(kw).join(value.span))

        def waitfor_completed(self, kw, word):
            return ast.WaitCompleted(self._sp(kw).join(self._sp(word)))

        def waitfor_motion(self, kw, percent):
            value = float(str(percent).rstrip("%").strip())
            return ast.WaitMotion(value, self._sp(kw).join(self._sp(percent)))

        def waitfor_time(self, kw, value):
            return ast.WaitTime(value, self._sp(kw).join(value.span))

        def measure(self, kw):
            return ast.Measure(self._sp(kw))

        def calibrate(self, kw, tool, plate, points, noise, robust, accept, dry):
            last = next((e.span for e in (noise, points) if e is not None), self._sp(plate))
            end = next((self._sp(w) for w in (dry, accept, robust) if w is not None), last)
            return ast.Calibrate(
                str(tool), str(plate), points, noise, dry is not None, self._sp(kw).join(end),
                robust=robust is not None, accept=accept is not None,
            )  # fmt: skip

        # plain statements
        def let_stmt(self, kw, name, value):
            return ast.Let(str(name), value, self._sp(kw).join(value.span), self._sp(name))

        def assign_stmt(self, name, value):
            span = self._sp(name)
            return ast.Assign(str(name), value, span.join(value.span), span)

        def if_stmt(self, kw, cond, body, *rest):
            *elifs, orelse, _end = rest
            first = ast.Branch(cond, body, self._sp(kw).join(cond.span))
            return ast.If((first, *elifs), orelse or (), first.span)

        def elif_clause(self, kw, cond, body):
            return ast.Branch(cond, body, self._sp(kw).join(cond.span))

        def else_clause(self, kw, body):
            return body

        def while_stmt(self, kw, cond, body, _end):
            return ast.While(cond, body, self._sp(kw).join(cond.span))

        def for_stmt(self, kw, var, start, stop, body, _end):
            last = start if stop is None else stop
            span = self._sp(kw).join(last.span)
            return ast.For(str(var), start, stop, body, span, self._sp(var))

        def proc_stmt(self, kw, name, params, body, _end):
            self._distinct(name, params)
            return ast.Proc(
                str(name), params or (), body, self._sp(kw).join(self._sp(name)), self._sp(name)
            )

        def return_stmt(self, kw, value):
            span = self._sp(kw) if value is None else self._sp(kw).join(value.span)
            return ast.Return(value, span)

        def break_stmt(self, kw):
            return ast.Break(self._sp(kw))

        def continue_stmt(self, kw):
            return ast.Continue(self._sp(kw))

        def print_stmt(self, kw, args):
            args = args or ()
            span = self._sp(kw).join(args[-1].span) if args else self._sp(kw)
            return ast.Print(args, span)

        def assert_stmt(self, kw, cond, message):
            end = message.span if message is not None else cond.span
            return ast.Assert(cond, message, self._sp(kw).join(end))

        def error_stmt(self, kw, message):
            return ast.Raise(message, self._sp(kw).join(message.span))

        def try_stmt(self, kw, body, *rest):
            *handlers, _end = rest
            return ast.Try(body, tuple(handlers), self._sp(kw))

        def except_clause(self, kw, kinds, name, body):
            end = self._sp(name) if name is not None else kinds[-1][1] if kinds else self._sp(kw)
            return ast.Handler(
                tuple(k for k, _ in kinds or ()),
                None if name is None else str(name),
                body,
                self._sp(kw).join(end),
            )

        def except_kinds(self, *names):
            return tuple((str(n), self._sp(n)) for n in names)

        def expr_stmt(self, expr):
            return ast.ExprStmt(expr, expr.span)

        # expressions
        def logic(self, left, op, right):
            return ast.Logic(str(op), left, right, left.span.join(right.span))

        def not_(self, kw, operand):
            return ast.Not(operand, self._sp(kw).join(operand.span))

        def compare(self, left, op, right):
            return ast.Compare(str(op), left, right, left.span.join(right.span))

        def binary(self, left, op, right):
            return ast.Binary(str(op), left, right, left.span.join(right.span))

        def unary(self, op, operand):
            return ast.Unary(str(op), operand, self._sp(op).join(operand.span))

        def field(self, obj, name):
            return ast.Field(obj, str(name), obj.span.join(self._sp(name)))

        def call(self, func, args, rpar):
            return ast.Call(func, args or (), func.span.join(self._sp(rpar)))

        def index(self, obj, index, rsqb):
            return ast.Index(obj, index, obj.span.join(self._sp(rsqb)))

        def number(self, tok):
            text = str(tok)
            value = int(text) if text.isdigit() else float(text)
            self._finite(text, value, tok)
            return ast.Number(value, self._sp(tok))

        def quantity(self, tok):
            number, unit = _QUANTITY.match(str(tok)).groups()
            self._finite(number, float(number), tok)
            return ast.QuantityLit(float(number), unit, self._sp(tok))

        def _finite(self, text: str, value, tok) -> None:
            if abs(value) <= sys.float_info.max:  # an int compares exactly, however long
                return
            shown = text if len(text) <= 20 else f"{text[:12]}… ({len(text)} characters)"
            self._refuse(
                RclSyntaxError(
                    f"`{shown}` is beyond the largest number (about 1.8e308)", self._sp(tok)
                )
            )

        def string(self, tok):
            body = str(tok)[1:-1]
            bad = _unknown_escape(body)
            if bad is not None:
                col = tok.column + 1 + bad
                self._refuse(
                    RclSyntaxError(
                        f"unknown escape `\\{body[bad + 1]}` in a string",
                        Span(self.source.name, tok.line, col, tok.line, col + 2, self.source),
                        hint='the escapes are `\\n`, `\\t`, `\\"` and `\\\\` (a backslash)',
                    )
                )
                return ast.String(body, self._sp(tok))
            return ast.String(_unescape(body), self._sp(tok))

        def true(self, tok):
            return ast.Bool(True, self._sp(tok))

        def false(self, tok):
            return ast.Bool(False, self._sp(tok))

        def name(self, tok):
            if tok in _BLOCK_WORDS:
                # Outside a block these words are not keywords to the contextual lexer.
                self._refuse(RclSyntaxError(_BLOCK_WORDS[tok], self._sp(tok)))
            return ast.Name(str(tok), self._sp(tok))

        def paren(self, lpar, expr, rpar):
            return expr

        def tuple(self, lpar, first, rest, rpar):
            items = (first, *(rest or ()))
            return ast.TupleExpr(items, self._sp(lpar).join(self._sp(rpar)))

        def list(self, lsqb, items, rsqb):
            return ast.ListExpr(items or (), self._sp(lsqb).join(self._sp(rsqb)))

    return ToAst()
