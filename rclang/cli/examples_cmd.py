"""`rclang examples`: the example programs, listed, printed or copied out.

The wheel carries `programs/*.rcl` as `rclang/_programs/` (pyproject force-include), so an
installation that has no checkout beside it still has the programs the docs run; a checkout run from
its root has only `programs/`. A copy is whole or nothing. Exit 0; 1 when copying would overwrite a
file or cannot write into the directory (nothing is written then); 2 for an unknown example, NAME
and --copy together, or a destination that is a file.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from importlib import resources
from pathlib import Path

from .robot_args import UsageError, given_name

__all__ = ["add_arguments", "example_programs", "run"]

_PACKAGED = "_programs"
_CHECKOUT = Path(__file__).resolve().parents[2] / "programs"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "name",
        metavar="NAME",
        nargs="?",
        help="print this example (e.g. precision) on stdout; without it, list them all",
    )
    parser.add_argument(
        "--copy",
        type=given_name,
        metavar="DIR",
        help="write every example into DIR (made if missing), to run as `rclang run DIR/NAME.rcl`",
    )


def example_programs() -> dict[str, str]:
    """Each example's name (its file name without `.rcl`) and its text, in name order."""
    packaged = resources.files("rclang").joinpath(_PACKAGED)
    folder = packaged if packaged.is_dir() else _CHECKOUT
    files = sorted((f for f in folder.iterdir() if f.name.endswith(".rcl")), key=lambda f: f.name)
    return {f.name.removesuffix(".rcl"): f.read_text(encoding="utf-8") for f in files}


def _summary(text: str) -> str:
    """The first sentence of the program's opening comment, which says what it shows."""
    words = []
    for line in text.splitlines():
        line = line.strip()
        if not line.startswith("#") or line == "#":
            break
        words.append(line.removeprefix("#").strip())
    sentence = " ".join(words)
    for end in (". ", "; "):
        sentence = sentence.split(end, 1)[0]
    return sentence.removesuffix(".")


def run(args: argparse.Namespace) -> int:
    from .common import fail_usage

    programs = example_programs()
    try:
        if args.name is not None and args.copy is not None:
            raise UsageError("give NAME or --copy DIR, not both")
        if args.copy is not None:
            return _copy(programs, Path(args.copy))
        if args.name is not None:
            print(_lookup(programs, args.name), end="")
            return 0
    except UsageError as e:
        return fail_usage("examples", e)
    width = max(map(len, programs))
    for name, text in programs.items():
        print(f"{name:<{width}}  {_summary(text)}")
    print(
        "\n`rclang examples NAME` prints one; `rclang examples --copy DIR` writes them all into "
        "DIR, to run as `rclang run DIR/NAME.rcl`."
    )
    return 0


def _lookup(programs: dict[str, str], name: str) -> str:
    key = name.removesuffix(".rcl")
    if key not in programs:
        raise UsageError(f"no example named {name!r}; the examples are {', '.join(programs)}")
    return programs[key]


def _copy(programs: dict[str, str], folder: Path) -> int:
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"--copy: {folder} is a file, not a directory")
    targets = {folder / f"{name}.rcl": text for name, text in programs.items()}
    taken = [str(t) for t in targets if t.exists()]
    if taken:
        print(
            f"rclang examples: not copied, these files exist: {', '.join(taken)}; "
            "give --copy another directory, or move them away first",
            file=sys.stderr,
        )
        return 1
    made = [d for d in (folder, *folder.parents) if not d.exists()]  # deepest first
    written = False
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _write_all(targets)
        written = True
    except OSError as e:
        print(f"rclang examples: cannot write into {folder}: {e.strerror or e}", file=sys.stderr)
        return 1
    finally:
        if not written:
            for d in made:
                with contextlib.suppress(OSError):
                    d.rmdir()
    print(f"{len(targets)} examples written into {folder}")
    return 0


def _write_all(targets: dict[Path, str]) -> None:
    """Write every file or none: each is a temporary beside its target until all are written, and
    those already in place when one fails to take its own are removed (none was there before)."""
    from ..calibration.files import replacing

    try:
        with contextlib.ExitStack() as stack:
            for target, text in targets.items():
                f, _ = stack.enter_context(replacing(str(target)))
                f.write(text)
    except BaseException:
        for target in targets:
            with contextlib.suppress(FileNotFoundError):
                target.unlink()
        raise
