"""Calibration progress for a log: of the `on_progress(i, n, status)` calls a calibration makes
(one before each touch of the plate, then one before each validation visit), the few a reader of a
log wants, so a run's stderr or a piped REPL's output stays a page rather than a line per touch.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["SparseProgress"]


class SparseProgress:
    """An `on_progress(i, n, status)` that passes on to `report` the start of a count, its first
    step past each `1 / parts` of it (every 10% by default) and its end (`i == n`).

    A count that starts again (the validation after the touches, or the next calibration) is
    passed on from its start. `n` may grow while counting (a failed touch replaced by a spare):
    the tenths are of the count as it is at each step.
    """

    def __init__(self, report: Callable[[int, int, str], None], parts: int = 10) -> None:
        self._report = report
        self._parts = parts
        self._seen: int | None = None  # the last step heard of
        self._shown: int | None = None  # the last step passed on

    def _part(self, i: int, n: int) -> int:
        return self._parts if n <= 0 else self._parts * min(max(i, 0), n) // n

    def __call__(self, i: int, n: int, status: str) -> None:
        restarted = self._seen is None or i < self._seen
        self._seen = i
        if not restarted and i == self._shown:
            return
        if restarted or i >= n or self._part(i, n) > self._part(self._shown, n):
            self._shown = i
            self._report(i, n, status)
