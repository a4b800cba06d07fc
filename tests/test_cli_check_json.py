"""`rclang check --json`: one JSON document on stdout, every diagnostic in it as the text says it,
the errors past the described syntax errors counted, usage errors as `calibrate --json` says them,
and the document and CI step docs/running.md shows are what the command gives."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys

import pytest

from rclang import check
from rclang.lang import parser
from rclang.lang.source import Diagnostic, Figure, Source, Span
from tests.cli_support import rclang
from tests.docs_support import DOCS, fenced_blocks

ROOT = DOCS.parent

WARNINGS_AND_ERRORS = (
    "move PLATE * mark(2, 4) * trsl(0, 0, -60 mm)\n"
    "move PLATE * mark(2, 4) * trsl(0, 0, -20 mm) mode cartesian\n"
    "move PLATE * mark(4, 2) * trsl(0, 0, -30 mm) * trsl(0, 0, 2 m)\n"
    "movej (0, 0, 0, 0, 0, 0)\n"
)
SYNTAX_ERRORS = "let x = 1 +\nif x then\n  print x\nend\nlet = 3\nprint x)\n"


def check_json(tmp_path, text: str, *extra: str) -> tuple[int, dict, str, str]:
    """(exit code, the parsed document, stdout as printed, stderr) of `check --json` on `text`."""
    path = tmp_path / "prog.rcl"
    path.write_text(text)
    code, out, err = rclang(
        "check", str(path), "--store", str(tmp_path / "store"), "--json", *extra
    )
    return code, json.loads(out), out, err


def diagnostic_from(doc: dict) -> Diagnostic:
    """The Diagnostic a JSON diagnostic describes (a program read from a file: lines as shown)."""
    span = doc["span"] and Span(**doc["span"])
    figure = doc["figure"] and Figure(**doc["figure"])
    return Diagnostic(
        doc["severity"],
        doc["message"],
        span,
        doc["hint"],
        doc["code"],
        tuple(doc["notes"]),
        figure,
        doc["unlisted"],
    )


def located_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if re.match(r"\S+:\d+:\d+: (error|warning): ", line)]


@pytest.mark.parametrize("text", [WARNINGS_AND_ERRORS, SYNTAX_ERRORS], ids=["check", "syntax"])
def test_the_document_round_trips_every_diagnostic_in_the_order_the_text_prints_them(
    tmp_path, text
):
    code, doc, out, err = check_json(tmp_path, text)
    path = str(tmp_path / "prog.rcl")
    plain_code, plain_out, plain_err = rclang("check", path, "--store", str(tmp_path / "store"))
    assert code == plain_code == 2
    assert out.count("\n") == 1 and out.endswith("}\n")  # one document, nothing else
    assert err == plain_err  # the text diagnostics still go to stderr
    expected = check(text, filename=path).diagnostics
    assert [diagnostic_from(d) for d in doc["diagnostics"]] == list(expected)
    assert [f"{d.span}: {d.severity}: {d.message}" for d in expected] == located_lines(err)
    errors = sum(d.is_error for d in expected)
    assert doc["counts"] == {
        "errors": errors,
        "warnings": len(expected) - errors,
        "unlisted": 0,
    }
    assert plain_out.strip() == f"{path}: {errors} errors, {len(expected) - errors} warnings"
    assert doc["ok"] is False and doc["file"] == path and doc["robot"] == "sim-hayati1988"


def test_a_program_with_warnings_errors_hints_and_notes_has_every_field_filled(tmp_path):
    _, doc, _, _ = check_json(tmp_path, WARNINGS_AND_ERRORS)
    found = doc["diagnostics"]
    assert [d["severity"] for d in found] == ["warning", "warning", "error", "error"]
    assert [d["code"] for d in found] == ["Singular", "Singular", "Unreachable", "JointLimit"]
    assert found[0]["figure"]["name"] == "|sin q5|" and found[0]["figure"]["low_is_worse"]
    assert found[2]["notes"][0].startswith("the goal's tool point is at")
    assert found[3]["hint"] == "joint 1 ranges from 20 deg to 340 deg"
    assert found[3]["span"] == {
        "file": str(tmp_path / "prog.rcl"),
        "line": 4,
        "col": 1,
        "end_line": 4,
        "end_col": len("movej (0, 0, 0, 0, 0, 0)") + 1,
    }


def test_several_syntax_errors_each_come_with_their_place_and_hint(tmp_path):
    _, doc, _, _ = check_json(tmp_path, SYNTAX_ERRORS)
    found = doc["diagnostics"]
    assert {d["code"] for d in found} == {"SyntaxError"}
    assert [d["span"]["line"] for d in found] == [1, 2, 5, 6]
    assert found[2]["hint"] == "for example `const TABLE = trsl(650 mm, 0, 300 mm)`"


def test_the_errors_past_the_described_syntax_errors_are_counted_in_the_document(tmp_path):
    more = parser.MOST_SYNTAX_ERRORS + 7
    code, doc, _, _ = check_json(tmp_path, "".join(f"print {i})\n" for i in range(more)))
    assert code == 2
    assert doc["counts"] == {"errors": more, "warnings": 0, "unlisted": 7}
    assert len(doc["diagnostics"]) == parser.MOST_SYNTAX_ERRORS
    last = doc["diagnostics"][-1]
    assert last["unlisted"] == 7 and last["notes"] == ["... and 7 more syntax errors"]
    assert all(d["unlisted"] == 0 for d in doc["diagnostics"][:-1])


def test_a_program_with_only_warnings_exits_0_and_is_ok(tmp_path):
    text = (ROOT / "tests/golden/cases/check_warnings.rcl").read_text()
    code, doc, _, _ = check_json(tmp_path, text)
    assert code == 0 and doc["ok"] is True
    assert doc["counts"] == {"errors": 0, "warnings": 1, "unlisted": 0}


def test_a_clean_program_is_an_empty_list_of_diagnostics(tmp_path):
    code, doc, _, err = check_json(tmp_path, "print 1 mm + 2 mm\n")
    assert (code, err) == (0, "")
    assert doc["ok"] is True and doc["diagnostics"] == []


@pytest.mark.parametrize(
    "argv, message",
    [
        (["missing.rcl"], "cannot read missing.rcl: No such file or directory"),
        (["prog.rcl", "--seed", "-1"], "--seed must be a whole number >= 0"),
        (["prog.rcl", "--robot", "x", "--truth", "nominal"], "--robot"),
    ],
)
def test_a_usage_error_is_the_one_document_calibrate_json_prints(tmp_path, argv, message):
    (tmp_path / "prog.rcl").write_text("print 1\n")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        code, out, err = rclang("check", *argv, "--store", str(tmp_path / "s"), "--json")
    finally:
        os.chdir(cwd)
    assert code == 2
    doc = json.loads(out)
    assert doc["ok"] is False and doc["usage"] is True and message in doc["error"]
    assert set(doc) == {"ok", "error", "usage", "robot"}
    assert err.startswith("rclang check: error: ")


def test_a_span_in_a_text_numbered_from_a_later_line_is_given_as_the_reader_sees_it():
    span = Source("<stdin>", "a\nbc\n", first_line=10).span(1, 1, end_line=2, end_col=3)
    assert span.to_json() == {"file": "<stdin>", "line": 10, "col": 1, "end_line": 11, "end_col": 3}


# ----- docs/running.md's example and CI step --------------------------------------------------


def _docs_blocks() -> dict[str, str]:
    blocks = fenced_blocks(DOCS / "running.md")
    (program,) = [b.text for b in blocks if b.attrs.get("file") == "prog.rcl"]
    (document,) = [b.text for b in blocks if b.kind == "json"]
    (step,) = [b.text for b in blocks if b.kind == "sh" and "--json" in b.text]
    return {"program": program, "document": document, "step": step}


def test_the_document_docs_running_md_shows_is_what_check_prints(tmp_path, monkeypatch):
    shown = _docs_blocks()
    (tmp_path / "prog.rcl").write_text(shown["program"])
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RCLANG_STORE", str(tmp_path / "store"))
    code, out, _ = rclang("check", "prog.rcl", "--json")
    assert code == 2
    got, want = json.loads(out), json.loads(shown["document"])
    got_value = got["diagnostics"][0]["figure"].pop("value")
    assert got_value == pytest.approx(want["diagnostics"][0]["figure"].pop("value"), rel=1e-6)
    assert got == want


@pytest.fixture
def ci_step(tmp_path):
    """A directory holding docs/running.md's program, and an environment whose `rclang` and
    `python` are this checkout's."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "rclang").write_text(f'#!/bin/sh\nexec "{sys.executable}" -m rclang "$@"\n')
    (bin_dir / "rclang").chmod(0o755)
    (bin_dir / "python").symlink_to(sys.executable)
    (tmp_path / "prog.rcl").write_text(_docs_blocks()["program"])
    env = dict(
        os.environ,
        PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
        PYTHONPATH=str(ROOT),
        RCLANG_STORE=str(tmp_path / "store"),
    )
    return tmp_path, env


def _expected_lines(tmp_path) -> list[str]:
    _, _, err = rclang("check", str(tmp_path / "prog.rcl"), "--store", str(tmp_path / "store"))
    return [line.replace(f"{tmp_path}/", "") for line in located_lines(err)]


def test_the_ci_step_docs_running_md_gives_prints_each_finding_and_fails_on_an_error(ci_step):
    where, env = ci_step
    step = _docs_blocks()["step"]
    done = subprocess.run(
        ["sh", "-c", step], cwd=where, env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr
    assert done.stdout.splitlines() == _expected_lines(where)


@pytest.mark.skipif(shutil.which("jq") is None, reason="jq is not installed")
def test_the_jq_line_docs_running_md_gives_prints_the_same_lines(ci_step):
    where, env = ci_step
    (jq,) = re.findall(r"`(jq -r .*? check\.json)`", (DOCS / "running.md").read_text())
    subprocess.run(
        ["sh", "-c", "rclang check prog.rcl --json > check.json"], cwd=where, env=env, timeout=120
    )
    done = subprocess.run(["sh", "-c", jq], cwd=where, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == _expected_lines(where)
