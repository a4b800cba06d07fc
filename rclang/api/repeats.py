"""A warning a loop repeats, said once: the figure a planner warning reports, and `WarningRepeats`,
which a front end (`rclang run`, the REPL) passes its warnings through so that a statement's
warning of one kind is printed the first time and its repeats are counted, with the worst figure
they reached when it is worse than the one printed, in one note when the run ends.

A host hears every occurrence through `on_warning`; this is a way of showing them, not of
keeping them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from ..controller import planner as pl
from ..lang.source import Diagnostic, Figure

__all__ = ["WarningRepeats", "figure_of"]


def figure_of(w: pl.PlanWarning) -> Figure | None:
    """The measure planner warning `w` reports (None: it has none, or does not say its value)."""
    v = w.value
    if math.isnan(v):
        return None
    if w.kind == "near_singular":
        if w.which == "wrist":
            return Figure("|sin q5|", v, f"{v:.2g}")
        if w.which == "elbow":
            return Figure("the elbow from stretched or folded", v, f"{math.degrees(v):.2g} deg")
        return Figure("the wrist centre from joint 1's axis", v, f"{v:.3g} mm")
    if w.kind == "slowed":  # `value`: how much longer the line takes
        return Figure("the speed", 1.0 / v, f"{100 / v:.0f}% of the requested")
    if w.kind == "transition_shortened":
        return Figure("the transition", v, f"{v * 1000:.0f} ms")
    if w.kind == "limit_exceeded":  # `value`: the worst ratio to a joint's limit
        return Figure("the excess over a joint's limit", v, f"{100 * (v - 1):.0f}%", False)
    return None


@dataclass
class _Repeats:
    """The repeats of one kind of warning at one statement: how many, the worst figure among
    them and the figures' texts."""

    diagnostic: Diagnostic
    count: int = 0
    worst: Figure | None = None
    texts: set[str] = field(default_factory=set)

    def add(self, figure: Figure | None) -> None:
        self.count += 1
        if figure is None:
            return
        self.texts.add(figure.text)
        if self.worst is None or figure.worse(self.worst):
            self.worst = figure

    def note(self) -> str:
        times = f"{self.count} more time{'s' * (self.count != 1)}"
        text = f"{self.diagnostic.span}: note: the warning above came {times}"
        first, worst = self.diagnostic.figure, self.worst
        if first is None or worst is None:
            return text
        # A figure the first warning showed already is no news of the repeats getting worse.
        if worst.worse(first) and worst.text != first.text:
            way = "down" if worst.low_is_worse else "up"
            text += f" ({worst.name} {way} to {worst.text})"
        elif len(self.texts) == 1:
            text += f" ({worst.name} each at {worst.text})"
        return text


def _kind(d: Diagnostic) -> tuple:
    """What makes two warnings repeats of one: their statement, their class and the measure they
    report (without one, their words)."""
    what = d.message if d.figure is None else d.figure.name
    return d.span.file, d.span.line, d.span.col, d.severity, d.code, what


class WarningRepeats:
    """Passes each warning to `show` the first time its kind comes at its statement, and counts
    the repeats; `notes()` says, once the run has ended, how many more came of each and the worst
    figure they reached where it is worse than the one shown (the figure where each repeat was
    at one), and starts afresh (the REPL's next input)."""

    def __init__(self, show: Callable[[Diagnostic], None]) -> None:
        self._show = show
        self._seen: dict[tuple, _Repeats] = {}

    def __call__(self, d: Diagnostic) -> None:
        if d.span is None:
            self._show(d)
            return
        key = _kind(d)
        seen = self._seen.get(key)
        if seen is None:
            self._seen[key] = _Repeats(d)
            self._show(d)
            return
        seen.add(d.figure)

    def notes(self) -> list[str]:
        """One line for each warning that came again, in source order."""
        again = [(k[:3], r) for k, r in self._seen.items() if r.count]
        notes = [r.note() for _, r in sorted(again, key=lambda kr: kr[0])]
        self._seen.clear()
        return notes
