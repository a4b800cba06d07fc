"""The Python API docs/kinematics.md and docs/planner.md describe is the code's: every public
name they list is importable where they say, with the parameters and defaults shown, and the
fields they list are the results' fields. docs/language.md's signature of the static pass is the
code's too."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re

import pytest

import rclang.controller.planner as planner
import rclang.kinematics as kinematics
from tests.docs_support import DOCS, resolve_dotted

KINEMATICS = DOCS / "kinematics.md"
PLANNER = DOCS / "planner.md"
_CALL = re.compile(r"^([A-Za-z_][\w.]*)\((.*)\)$")
_ANY = "..."  # a default the doc does not spell out


@dataclasses.dataclass(frozen=True)
class Named:
    """A default written as a name of the documented module (`limits=DEFAULT_LIMITS`)."""

    name: str


def _section(page, heading: str) -> list[tuple[int, str]]:
    """(line number, line) of the lines under `## heading`, up to the next `## ` heading."""
    out, inside = [], False
    for n, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
        if line.startswith("## "):
            inside = line == f"## {heading}"
        elif inside:
            out.append((n, line))
    return out


def _split(params: str) -> list[str]:
    """Top-level comma-separated parts of a parameter list."""
    parts, depth, current = [], 0, ""
    for ch in params:
        depth += ch in "([{"
        depth -= ch in ")]}"
        if ch == "," and depth == 0:
            parts.append(current.strip())
            current = ""
        else:
            current += ch
    return [p for p in [*parts, current.strip()] if p]


def _documented(params: str) -> list[tuple[str, bool, object]]:
    """(name, keyword-only, default) for `a, b=1, *, c=...`; the default is `inspect.Parameter.empty`
    where none is written and `_ANY` for `...`."""
    out, keyword_only = [], False
    for part in _split(params):
        if part == "*":
            keyword_only = True
            continue
        name, eq, default = (s.strip() for s in part.partition("="))
        value = inspect.Parameter.empty if not eq else _ANY if default == _ANY else default
        if value not in (inspect.Parameter.empty, _ANY):
            try:
                value = ast.literal_eval(value)
            except ValueError:
                value = Named(value)
        out.append((name, keyword_only, value))
    return out


def _code(fn, *, method: bool = False) -> list[tuple[str, bool, object]]:
    params = list(inspect.signature(fn).parameters.values())[int(method) :]
    return [(p.name, p.kind is p.KEYWORD_ONLY, p.default) for p in params]


def _assert_signature(where: str, shown: str, fn, module, **kw) -> None:
    doc, code = _documented(shown), _code(fn, **kw)
    assert [(n, k) for n, k, _ in doc] == [(n, k) for n, k, _ in code], (
        f"{where}: the doc shows ({shown}); the code's parameters are {inspect.signature(fn)}"
    )
    for (name, _, want), (_, _, got) in zip(doc, code, strict=True):
        if want is _ANY:
            assert got is not inspect.Parameter.empty, f"{where}: `{name}` has no default"
        elif isinstance(want, Named):
            assert got is getattr(module, want.name), f"{where}: `{name}` is not {want.name}"
        else:
            assert want == got, f"{where}: `{name}` defaults to {got!r}, the doc says {want!r}"


# ----- docs/kinematics.md ------------------------------------------------------------------------


def _kinematics_rows() -> list[tuple[str, str, str]]:
    """(where, the first cell, the second cell) of the "Public names" table."""
    rows = []
    for n, line in _section(KINEMATICS, "Public names"):
        if line.startswith("| `"):
            first, second = line.strip("|").split(" | ", 1)
            rows.append((f"docs/kinematics.md:{n}", first, second))
    return rows


def test_the_kinematics_page_lists_every_public_name_of_the_package():
    rows = _kinematics_rows()
    listed = {
        re.match(r"\w+", s)[0] for _, first, _ in rows for s in re.findall(r"`([^`]+)`", first)
    }
    missing = set(kinematics.__all__) - listed
    assert not missing, f"docs/kinematics.md's Public names table lacks {sorted(missing)}"


@pytest.mark.parametrize("row", _kinematics_rows(), ids=lambda r: r[0].rsplit(":", 1)[1])
def test_each_public_kinematics_name_is_importable_with_the_signature_shown(row):
    where, first, second = row
    spans = re.findall(r"`([^`]+)`", first)
    for span in spans:
        call = _CALL.match(span.split(" -> ")[0])
        name = call[1] if call else span
        assert hasattr(kinematics, name), f"{where}: rclang.kinematics has no `{name}`"
        if call:
            _assert_signature(where, call[2], getattr(kinematics, name), kinematics)
    # A row of one dataclass, or of a function and its dataclass result (`f(...)` -> `Result`):
    # the code spans before the second cell's first `;` are its fields, those after it members.
    owner = getattr(kinematics, spans[-1].split("(")[0])
    if not dataclasses.is_dataclass(owner) or len(spans) > 1 + ("` -> `" in first):
        return
    head, _, tail = second.partition(";")
    fields = re.findall(r"`(\w+)`", head)
    if fields:
        assert fields == [f.name for f in dataclasses.fields(owner)], (
            f"{where}: the doc lists {fields} as {owner.__name__}'s fields"
        )
    for member in re.findall(r"`(\w+)(?:\([^`]*\))?`", tail):
        assert hasattr(owner, member), f"{where}: {owner.__name__} has no `{member}`"


def test_the_transforms_and_puma_constants_the_kinematics_page_names_exist():
    text = KINEMATICS.read_text(encoding="utf-8")
    para = text.split("`rclang.kinematics.transforms` holds the pose helpers:", 1)[1]
    helpers = re.findall(r"`(\w+)`", para.split(".\n", 1)[0])
    assert len(helpers) > 10
    transforms = importlib.import_module("rclang.kinematics.transforms")
    missing = [h for h in helpers if not hasattr(transforms, h)]
    assert not missing, f"docs/kinematics.md names transforms that do not exist: {missing}"
    puma = importlib.import_module("rclang.kinematics.puma")
    for constant in set(re.findall(r"`((?:PUMA560|RTB)_\w+)`", text)):
        assert hasattr(puma, constant), f"docs/kinematics.md names a missing puma.{constant}"


# ----- docs/planner.md ---------------------------------------------------------------------------


def _entry_points() -> list[tuple[str, str, str]]:
    """(where, name, parameters) of the indented signatures under "## Entry points"."""
    out = []
    for n, line in _section(PLANNER, "Entry points"):
        if line.startswith("    "):
            call = re.match(r"\s+(\w+)\((.*?)\)(?:\s*->|\s*$|\s+\()", line)
            assert call, f"docs/planner.md:{n}: not a signature: {line.strip()}"
            out.append((f"docs/planner.md:{n}", call[1], call[2]))
    return out


def test_the_planner_page_gives_every_entry_point_with_the_code_s_parameters():
    points = _entry_points()
    assert len(points) >= 9
    for where, name, params in points:
        assert name in planner.__all__, f"{where}: `{name}` is not in the planner's __all__"
        _assert_signature(where, params, getattr(planner, name), planner)


def test_the_planner_s_modules_hold_the_public_names_the_layout_table_says():
    placed = set()
    for n, line in _section(PLANNER, "Layout"):
        row = re.match(r"\| `(\w+)` \| (.*) \|$", line)
        if not row:
            continue
        module = importlib.import_module(f"rclang.controller.planner.{row[1]}")
        for span in re.findall(r"`(\w+(?:_\*)?)`", row[2]):
            names = [a for a in planner.__all__ if re.fullmatch(span.replace("*", r"\w+"), a)]
            for name in names:
                assert getattr(module, name, None) is getattr(planner, name), (
                    f"docs/planner.md:{n}: planner.{row[1]} does not hold `{name}`"
                )
            placed.update(names)
    missing = set(planner.__all__) - placed
    assert not missing, f"docs/planner.md's Layout table places none of {sorted(missing)}"


@pytest.mark.parametrize("cls", [planner.PlannedMotion, planner.PlanWarning])
def test_the_planner_page_lists_the_result_s_fields(cls):
    text = PLANNER.read_text(encoding="utf-8")
    para = text.split(f"`{cls.__name__}` (frozen):", 1)[1].split("\n\n", 1)[0]
    while re.search(r"\([^()]*\)", para):  # values and remarks, not members
        para = re.sub(r"\([^()]*\)", "", para)
    listed = re.findall(r"`(\w+)`", para)
    fields = [f.name for f in dataclasses.fields(cls)]
    assert [m for m in listed if m in fields] == fields, (
        f"docs/planner.md lists {listed} for {cls.__name__}; its fields are {fields}"
    )
    assert all(hasattr(cls, m) or m in fields for m in listed), listed


def test_the_planner_page_s_parameter_types_are_the_code_s():
    text = " ".join(PLANNER.read_text(encoding="utf-8").split())
    state = re.search(r"`MotionState\(([^)]*)\)`", text)[1]
    assert [s.strip() for s in state.split(",")] == [
        f.name for f in dataclasses.fields(planner.MotionState)
    ]
    precision = re.search(r"`Precision\(([^)]*)\)`", text)[1]
    shown = planner.Precision(**{k: v for k, _, v in _documented(precision)})
    assert shown == planner.DEFAULT_PRECISION, f"docs/planner.md: {shown}"
    limits = re.search(r"`MotionLimits\(([^`]*)\)`", text)[1]
    assert [re.split(r"[=\s]", p)[0] for p in _split(limits)] == [
        f.name for f in dataclasses.fields(planner.MotionLimits)
    ]
    with_speed = re.search(r"`limits\.with_speed\(([^)]*)\)`", text)[1]
    assert [p.rstrip("=") for p in _split(with_speed)] == [
        n for n, _, _ in _code(planner.MotionLimits.with_speed, method=True)
    ]


def test_the_planner_page_s_dotted_names_exist():
    text = PLANNER.read_text(encoding="utf-8")
    for dotted in set(re.findall(r"`((?:controller|rclang)\.[\w.]+)`", text)):
        full = "rclang." + dotted.removeprefix("rclang.")
        assert resolve_dotted(full) is not None, f"docs/planner.md names a missing `{dotted}`"


# ----- docs/language.md --------------------------------------------------------------------------


def test_the_language_page_gives_the_static_pass_s_signature_as_the_code_has_it():
    check = importlib.import_module("rclang.lang.check")
    text = " ".join((DOCS / "language.md").read_text(encoding="utf-8").split())
    shown = re.search(r"`check\((program, \*,[^)]*)\)`", text)
    assert shown, "docs/language.md gives no `check(program, *, ...)` of rclang.lang.check"
    _assert_signature("docs/language.md", shown[1], check.check, check)
