"""A front end's warnings: a statement's warning of one kind printed once, its repeats counted."""

from __future__ import annotations

import math

from rclang.api.repeats import WarningRepeats, figure_of
from rclang.controller import planner as pl
from rclang.lang.source import Diagnostic, Figure, Source, Span

SPAN = Span("loop.rcl", 1, 1, 1, 7, Source("loop.rcl", "move A\n"))


def _warning(figure: Figure | None, message: str = "near") -> Diagnostic:
    return Diagnostic("warning", message, SPAN, code="Singular", figure=figure)


def test_margins_of_two_singularities_at_one_statement_are_two_kinds_each_with_its_worst():
    shown = []
    repeats = WarningRepeats(shown.append)
    for q5, elbow_deg in [(0.08, 4.0), (0.05, 3.0), (0.07, 2.0)]:
        repeats(_warning(figure_of(pl.PlanWarning("near_singular", "", "wrist", value=q5))))
        elbow = pl.PlanWarning("near_singular", "", "elbow", value=math.radians(elbow_deg))
        repeats(_warning(figure_of(elbow)))
    assert [d.figure.text for d in shown] == ["0.08", "4 deg"]
    assert repeats.notes() == [
        "loop.rcl:1:1: note: the warning above came 2 more times (|sin q5| down to 0.05)",
        "loop.rcl:1:1: note: the warning above came 2 more times "
        "(the elbow from stretched or folded down to 2 deg)",
    ]
    assert repeats.notes() == []  # the next input starts afresh


def test_an_excess_is_worst_at_its_largest_and_a_warning_without_a_figure_by_its_words():
    shown = []
    repeats = WarningRepeats(shown.append)
    for ratio in (1.1, 1.3, 1.2):
        repeats(_warning(figure_of(pl.PlanWarning("limit_exceeded", "", value=ratio))))
    repeats(_warning(None, "one"))
    repeats(_warning(None, "one"))
    repeats(_warning(None, "two"))
    assert [d.message for d in shown] == ["near", "one", "two"]
    assert repeats.notes() == [
        "loop.rcl:1:1: note: the warning above came 2 more times "
        "(the excess over a joint's limit up to 30%)",
        "loop.rcl:1:1: note: the warning above came 1 more time",
    ]
