"""README.md: the quick start names what exists, the taste of the language runs as shown, the error
shown is the one rclang gives, and every link into the docs leads to a file."""

from __future__ import annotations

import re
import tomllib

import rclang
from tests.docs_support import DOCS, fenced_blocks, output_matches

ROOT = DOCS.parent
README = ROOT / "README.md"
BLOCKS = fenced_blocks(README)
TEXT = README.read_text(encoding="utf-8")


def _quick_start() -> list[str]:
    section = TEXT.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [line.strip() for line in section.splitlines() if line.startswith("    ")]


def test_the_quick_start_installs_and_runs_an_example_program_then_the_tests():
    demo, tests = _quick_start()
    assert "pip install -e . && rclang run programs/" in demo
    program = re.search(r"rclang run (programs/\S+\.rcl)", demo)[1]
    assert (ROOT / program).is_file()
    assert "pip install -e '.[test]' && python -m pytest" in tests
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert {"pytest", "hypothesis"} <= {re.split(r"[<>=\[]", d)[0] for d in extras["test"]}


def test_the_quick_start_demo_keeps_its_calibration_out_of_the_default_store():
    # The tutorial's outputs are those of an arm with no calibration in the default store.
    demo, _ = _quick_start()
    assert re.search(r"rclang run programs/\S+\.rcl --store \S+", demo)


def test_the_taste_of_the_language_prints_what_the_readme_shows():
    (program,) = [b for b in BLOCKS if b.kind == "rcl"]
    shown = BLOCKS[BLOCKS.index(program) + 1]
    assert shown.kind == "output"
    printed = "\n".join(rclang.run(program.text, seed=0).output)
    assert output_matches(shown.text, printed), printed


def test_the_error_shown_is_the_one_rclang_check_reports_for_its_line():
    (shown,) = [b for b in BLOCKS if b.kind == "text"]
    filename = shown.text.split(":", 1)[0]
    source = shown.text.splitlines()[1].strip() + "\n"
    result = rclang.check(source, filename=filename)
    assert "\n".join(d.format() for d in result.diagnostics) == shown.text.rstrip("\n")


def test_every_link_in_the_readme_and_the_tutorial_leads_to_a_file():
    for page in (README, DOCS / "tutorial.md"):
        for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            assert (page.parent / target).is_file(), f"{page.name} links to a missing {target}"
