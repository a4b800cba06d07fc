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


def _wrist_notes(first: float, *repeated: float) -> list[str]:
    repeats = WarningRepeats(lambda d: None)
    for q5 in (first, *repeated):
        repeats(_warning(figure_of(pl.PlanWarning("near_singular", "", "wrist", value=q5))))
    return repeats.notes()


def test_repeats_no_worse_than_the_first_warning_give_no_figure_worse_than_it_showed():
    came = "loop.rcl:1:1: note: the warning above came 2 more times"
    assert _wrist_notes(0.066, 0.066, 0.066) == [f"{came} (|sin q5| each at 0.066)"]
    assert _wrist_notes(0.0661, 0.0659, 0.066) == [f"{came} (|sin q5| each at 0.066)"]
    assert _wrist_notes(0.05, 0.07, 0.07) == [f"{came} (|sin q5| each at 0.07)"]
    assert _wrist_notes(0.05, 0.07, 0.08) == [came]
    assert _wrist_notes(0.05, 0.08, 0.04) == [f"{came} (|sin q5| down to 0.04)"]
