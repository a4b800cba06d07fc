"""The commands the docs give: every `rclang COMMAND --flag` they name exists, docs/running.md's
diagnostic is the one `rclang check` reports, and the `rclang calibrate --json` fields
docs/calibration.md lists are the report's, as the measurement-file mistakes it shows are what
`rclang calibrate` says."""

from __future__ import annotations

import argparse
import dataclasses
import re
import typing
from pathlib import Path

import rclang
from rclang.cli.main import build_parser
from tests.cli_support import rclang as run_rclang
from tests.docs_support import DOCS, fenced_blocks

ROOT = DOCS.parent
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices
    return {}


def _options(parser: argparse.ArgumentParser) -> set[str]:
    return {o for action in parser._actions for o in action.option_strings}


# `rclang WORD` and what follows it up to the end of its code span or line, or the next command
_COMMAND = re.compile(r"\brclang ([a-z][a-z_-]*)((?:(?!&&|\brclang\b)[^`\n])*)")
_FLAG = re.compile(r"(?<![\w-])(--?[a-z][\w-]*)")
# a usage block's continuation line: `                 [--noise-mm SIGMA] ...`
_CONTINUATION = re.compile(r"^\s+\[")


def _code(page: Path) -> list[tuple[int, str]]:
    """(line number, code) for each code span, and each line of a fenced or indented block."""
    out, fenced = [], False
    for n, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
        if line.startswith("```"):
            fenced = not fenced
        elif fenced or line.startswith("    "):
            out.append((n, line))
        else:
            out.extend((n, span) for span in re.findall(r"`([^`]+)`", line))
    return out


def _commands_named() -> list[tuple[str, list[str], list[str]]]:
    """(where, command words, flags) for every `rclang COMMAND ...` in the docs' code."""
    found, commands = [], _subcommands(build_parser())
    for page in PAGES:
        last = None
        for n, code in _code(page):
            where = f"{page.relative_to(ROOT)}:{n}"
            matches = list(_COMMAND.finditer(code))
            for m in matches:
                words, rest = [m[1]], m[2]
                if m[1] not in commands:
                    found.append((where, words, []))
                    continue
                action = re.match(r"\s+([a-z]+)\b", rest)
                if action and action[1] in _subcommands(commands[m[1]]):
                    words.append(action[1])
                    rest = rest[action.end() :]
                found.append((where, words, _FLAG.findall(rest)))
                last = (words, where)
            if not matches and last and _CONTINUATION.match(code):
                found.append((where, last[0], _FLAG.findall(code)))
            elif not matches:
                last = None
    return found


def test_the_docs_name_commands_in_many_places():
    named = _commands_named()
    assert len(named) > 80
    assert {w[0] for _, w, _ in named} >= {"run", "check", "calibrate", "params", "repl"}


def test_every_command_and_flag_the_docs_give_is_one_rclang_takes():
    commands = _subcommands(build_parser())
    for where, words, flags in _commands_named():
        assert words[0] in commands or words[0] in {"COMMAND"}, (
            f"{where}: `rclang {words[0]}` is not a command (`rclang --help` lists them)"
        )
        if words[0] not in commands:
            continue
        parser = commands[words[0]]
        if len(words) > 1:
            parser = _subcommands(parser)[words[1]]
        elif _subcommands(parser):
            continue  # `rclang params` alone, or an action written as a placeholder
        for flag in flags:
            assert flag in _options(parser), (
                f"{where}: `rclang {' '.join(words)}` has no option {flag}"
            )


def test_the_diagnostic_docs_running_md_shows_is_the_one_rclang_check_reports():
    (shown,) = [b for b in fenced_blocks(DOCS / "running.md") if b.kind == "text"]
    head, source = shown.text.splitlines()[:2]
    filename, line = head.split(":")[:2]
    program = "\n" * (int(line) - 1) + source.strip() + "\n"
    result = rclang.check(program, filename=filename)
    printed = "\n".join(d.format() for d in result.diagnostics)
    assert printed == shown.text.rstrip("\n"), (
        f"docs/running.md, the block at {shown.where}, shows what rclang check no longer "
        f"prints:\n{printed}"
    )


def _documented_report_fields() -> str:
    text = (DOCS / "calibration.md").read_text(encoding="utf-8")
    start = text.index("The report's fields are the JSON's")
    return text[start : text.index("NaN is null in the JSON", start)]


def _fields(cls) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def _element_type(cls, name: str):
    """The dataclass a tuple field holds (`tuple[Skipped, ...]` -> Skipped), or the field's own
    dataclass type (`ValidationReport | None` -> ValidationReport)."""
    hint = typing.get_type_hints(cls)[name]
    for arg in (hint, *typing.get_args(hint)):
        inner = typing.get_args(arg) or (arg,)
        if dataclasses.is_dataclass(inner[0]):
            return inner[0]
    raise AssertionError(f"{cls.__name__}.{name} holds no dataclass")


def test_the_calibrate_json_fields_docs_calibration_md_lists_are_the_reports():
    from rclang.api.calibrate import CalibrationReport

    text = _documented_report_fields()
    while re.search(r"\([^()]*\)", text):  # remarks, not fields
        text = re.sub(r"\([^()]*\)", "", text)
    # the top level: `name`s outside the {...} and [{...}] of nested fields
    nested = re.compile(r"\[\{[^\]]*\}\]|\{[^}]*\}")
    top = list(dict.fromkeys(re.findall(r"`([a-z_0-9]+)`", nested.sub("", text))))
    assert top == _fields(CalibrationReport), (
        "docs/calibration.md's report fields (the paragraph 'The report's fields are the "
        f"JSON's') are {top}; the report's are {_fields(CalibrationReport)}"
    )
    for name in ("skipped", "rejected", "unidentifiable", "parameters"):
        shown = re.search(rf"`{name}`\s*\[\{{([^}}]*)\}}\]", text)
        assert shown, f"docs/calibration.md gives no [{{...}}] for `{name}`"
        listed = [w.strip() for w in shown[1].split(",")]
        fields = _fields(_element_type(CalibrationReport, name))
        assert listed == fields, f"docs/calibration.md: `{name}` lists {listed}, the JSON {fields}"
    validation = _element_type(CalibrationReport, "validation")
    shown = re.search(r"`validation` \{(.*?\}\])\}", text, re.S)[1]
    listed = re.findall(r"`([a-z_0-9]+)`", re.sub(r"\[\{[^\]]*\}\]", "", shown))
    assert listed == _fields(validation), (
        f"docs/calibration.md: `validation` lists {listed}, the JSON {_fields(validation)}"
    )
    visits = re.search(r"`visits`\s*\[\{([^}]*)\}\]", text, re.S)[1]
    listed = [" ".join(w.split()) for w in visits.split(",")]
    fields = _fields(_element_type(validation, "visits"))
    assert listed == fields, f"docs/calibration.md: `visits` lists {listed}, the JSON {fields}"


# What precedes the line each mistake docs/calibration.md shows is on, in the file it is read from.
_MEASUREMENT_FILES = {
    3: "# robot: sim-hayati1988\nq1_deg;q2_deg;q3_deg;q4_deg;q5_deg;q6_deg;x_mm;y_mm;z_mm;mark\n",
    1: "",
}


def test_the_measurement_file_mistakes_docs_calibration_md_shows_are_what_rclang_calibrate_says(
    tmp_path, monkeypatch
):
    (shown,) = [b for b in fenced_blocks(DOCS / "calibration.md") if b.text.startswith("meas.csv:")]
    mistakes = re.split(r"\n(?=meas\.csv:)", shown.text.rstrip("\n"))
    assert len(mistakes) == len(_MEASUREMENT_FILES)
    monkeypatch.chdir(tmp_path)
    for mistake in mistakes:
        line = int(mistake.split(":")[1])
        (tmp_path / "meas.csv").write_text(
            _MEASUREMENT_FILES[line] + mistake.splitlines()[1][4:] + "\n", encoding="utf-8"
        )
        status, out, err = run_rclang(
            "calibrate",
            "--measurements",
            "meas.csv",
            "--robot",
            "sim-hayati1988",
            "--store",
            str(tmp_path / "store"),
        )
        assert (status, out) == (1, "")
        assert err.rstrip("\n") == mistake, (
            f"docs/calibration.md, the block at {shown.where}, shows\n{mistake}\nrclang says\n{err}"
        )
