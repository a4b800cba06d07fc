"""Golden diagnostics: each tests/golden/NAME.rcl gives exactly the text in NAME.out.

To accept a deliberate change of wording, regenerate the .out files and review the diff.
"""

from pathlib import Path

import pytest
from lang_support import diagnostics_text

GOLDEN = Path(__file__).parent / "golden"
CASES = sorted(GOLDEN.glob("*.rcl"))


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_diagnostic_matches_golden_text(path):
    expected = path.with_suffix(".out").read_text()
    assert diagnostics_text(path.read_text(), path.name) + "\n" == expected


def test_golden_set_covers_the_required_messages():
    names = {p.stem for p in CASES}
    assert {"missing_end", "unknown_name", "unit_mismatch", "syntax_extra_token"} <= names
    text = (GOLDEN / "unit_mismatch.out").read_text()
    assert "(mm)" in text and "(deg)" in text
    assert "opened at line 1" in (GOLDEN / "missing_end.out").read_text()
    assert "did you mean `TABLE`" in (GOLDEN / "unknown_name.out").read_text()
