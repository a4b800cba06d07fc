"""Name bindings: what a name is (its kind), its value and where it was declared.

Scopes chain: the host's predeclared names and the builtins, then the program's globals, then one
scope per procedure call. Blocks (`if`, `while`, `for`, `try`) do not open scopes.
"""

from __future__ import annotations

from dataclasses import dataclass

from .source import Span

__all__ = ["ASSIGNABLE", "RESERVED", "Binding", "Scope"]

#: Names the language itself defines; a program cannot declare them.
RESERVED = {
    "T6": "the flange (frame 6) in the world",
    "BASE": "the robot's base in the world (read-only)",
    "WORLD": "the identity transform",
    "I": "the identity transform",
    "last": "the result of the last motion",
}

#: Kinds of binding that `NAME = value` may change.
ASSIGNABLE = frozenset({"let", "var", "hold", "param", "loop"})


@dataclass(slots=True)
class Binding:
    """kind: const, var, hold, tool, func, pos, proc, let, param, loop, predeclared, builtin or
    reserved."""

    kind: str
    value: object
    span: Span | None


class Scope:
    __slots__ = ("names", "parent")

    def __init__(self, parent: Scope | None = None) -> None:
        self.names: dict[str, Binding] = {}
        self.parent = parent

    def lookup(self, name: str) -> Binding | None:
        scope = self
        while scope is not None:
            binding = scope.names.get(name)
            if binding is not None:
                return binding
            scope = scope.parent
        return None

    def declare(self, name: str, kind: str, value, span: Span | None) -> Binding:
        binding = Binding(kind, value, span)
        self.names[name] = binding
        return binding

    def visible(self) -> set[str]:
        names = set()
        scope = self
        while scope is not None:
            names.update(scope.names)
            scope = scope.parent
        return names
