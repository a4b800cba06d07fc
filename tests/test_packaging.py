"""The wheel carries the grammar, and the installed loader finds it there."""

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    pytest.importorskip("hatchling")
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    (path,) = out.glob("rclang-*.whl")
    return path


def test_the_wheel_ships_the_grammar_beside_the_package(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        assert "rclang/_grammar/rclang.lark" in names
        shipped = zf.read("rclang/_grammar/rclang.lark").decode()
    assert shipped == (ROOT / "grammar" / "rclang.lark").read_text()


def test_the_installed_package_parses_with_the_shipped_grammar(wheel, tmp_path):
    """Unpacked alone (no checkout beside it), the package still finds its grammar."""
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(tmp_path)
    code = (
        "import rclang.lang.grammar as g, rclang.lang.parser as p;"
        "print(g.__file__); p.parse('move HOME\\n', 'x.rcl'); print('ok')"
    )
    env = {"PYTHONPATH": str(tmp_path), "XDG_CACHE_HOME": str(tmp_path / "cache"), "PATH": ""}
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert str(tmp_path) in done.stdout and done.stdout.strip().endswith("ok")


def test_the_wheel_ships_every_example_program(wheel):
    with zipfile.ZipFile(wheel) as zf:
        shipped = {
            Path(n).name: zf.read(n).decode()
            for n in zf.namelist()
            if n.startswith("rclang/_programs/")
        }
    programs = {p.name: p.read_text() for p in (ROOT / "programs").glob("*.rcl")}
    assert shipped == programs


def test_the_installed_package_lists_and_copies_its_examples(wheel, tmp_path):
    """Unpacked alone, `rclang examples --copy` gives the programs the docs tell users to run."""
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    env = {"PYTHONPATH": str(site), "XDG_CACHE_HOME": str(tmp_path / "cache"), "PATH": ""}

    def rclang(*argv):
        return subprocess.run(
            [sys.executable, "-m", "rclang", *argv],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
        )

    listed = rclang("examples")
    assert listed.returncode == 0, listed.stderr
    assert "precision " in listed.stdout
    copied = rclang("examples", "--copy", "programs")
    assert copied.returncode == 0, copied.stderr
    names = sorted(p.name for p in (tmp_path / "programs").iterdir())
    assert names == sorted(p.name for p in (ROOT / "programs").glob("*.rcl"))
    checked = rclang("check", "programs/precision.rcl", "--store", str(tmp_path / "store"))
    assert checked.returncode == 0, checked.stderr


def test_help_that_points_into_docs_says_the_docs_come_with_the_source():
    # an installed wheel has no docs/: a bare path would send its user to a file that is not there
    from rclang.repl.helpers import HELP_TOPICS

    for topic, text in HELP_TOPICS.items():
        for mention in re.finditer(r"docs/\S+\.md", text()):
            assert text()[mention.end() :].startswith(" in the source"), (topic, mention[0])


def test_the_wheel_s_metadata_names_the_licence_and_carries_its_text(wheel):
    with zipfile.ZipFile(wheel) as zf:
        (metadata,) = [n for n in zf.namelist() if n.endswith(".dist-info/METADATA")]
        fields = zf.read(metadata).decode().split("\n\n", 1)[0].splitlines()
        (licence,) = [n for n in zf.namelist() if n.endswith(".dist-info/licenses/LICENSE")]
        assert zf.read(licence).decode() == (ROOT / "LICENSE").read_text()
    assert "License-Expression: MIT" in fields
    assert "Requires-Python: >=3.11" in fields
    assert "Classifier: Programming Language :: Python :: 3.11" in fields
    assert "Description-Content-Type: text/markdown" in fields


def test_the_wheel_marks_the_package_as_typed(wheel):
    with zipfile.ZipFile(wheel) as zf:
        assert "rclang/py.typed" in zf.namelist()


def test_type_checkers_see_every_lazy_export_from_the_module_that_defines_it():
    """`rclang.run` is loaded on first use; a type checker reads it from the TYPE_CHECKING
    imports instead, which must name each lazy export and its module."""
    import ast

    import rclang

    tree = ast.parse((ROOT / "rclang" / "__init__.py").read_text())
    (block,) = [
        n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING"
    ]
    seen = {a.name: "." + i.module for i in block.body for a in i.names}
    assert seen == rclang._LAZY
    out = subprocess.run(
        [sys.executable, "-c", "import sys, rclang; print('typing' in sys.modules)"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == "False"
