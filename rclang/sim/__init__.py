"""The simulated cell: a PUMA 560 with hidden true geometry behind the `Controller` protocol.

`SimulatedCell` is what hosts use; `plate_frame` and `mark_frame` give the calibration plate's
`PLATE` and `mark(i, j)`. `true_model` hands out the hidden truth and is for tests only.
"""

from .cell import SampleLog, SimulatedCell
from .plate import mark_frame, mark_index_problem, mark_world, plate_frame
from .truth import TRUTHS, true_model

__all__ = [
    "TRUTHS",
    "SampleLog",
    "SimulatedCell",
    "mark_frame",
    "mark_index_problem",
    "mark_world",
    "plate_frame",
    "true_model",
]
