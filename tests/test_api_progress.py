"""Calibration progress for a log: the start, every tenth and the end of each count."""

from hypothesis import given, settings
from hypothesis import strategies as st

from rclang.api.progress import SparseProgress


def passed_on(calls):
    shown = []
    progress = SparseProgress(lambda i, n, status: shown.append((i, n, status)))
    for call in calls:
        progress(*call)
    return shown


def test_fifty_touches_and_29_visits_are_logged_at_their_starts_tenths_and_ends():
    calls = [(i, 50, f"touch {i}") for i in range(51)] + [(i, 29, "visit") for i in range(30)]
    shown = passed_on(calls)
    assert [i for i, n, _ in shown if n == 50] == list(range(0, 51, 5))
    assert [i for i, n, _ in shown if n == 29] == [0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 29]
    assert shown[1] == (5, 50, "touch 5")


@settings(max_examples=60, derandomize=True, deadline=None)
@given(st.integers(1, 400), st.integers(1, 3))
def test_every_count_shows_its_start_and_end_and_at_most_a_line_per_tenth(n, repeats):
    calls = [(i, n, "") for i in range(n + 1) for _ in range(repeats)]
    shown = [i for i, _, _ in passed_on(calls + calls)]  # the second count starts again
    first = shown[: len(shown) // 2]
    assert first == shown[len(shown) // 2 :]
    assert first[0] == 0 and first[-1] == n
    assert len(first) == len(set(first)) <= 11
    tenths = [10 * i // n for i in first]
    assert tenths == sorted(set(tenths))  # one line per tenth reached, in order


def test_a_count_that_grows_while_counting_still_shows_its_end():
    calls = [(i, 10, "") for i in range(8)] + [(i, 11, "") for i in range(8, 12)]
    assert [(i, n) for i, n, _ in passed_on(calls)][-1] == (11, 11)
