"""`rclang check FILE`: parse, names, units, and every motion goal known before running.

One located diagnostic per problem on stderr, a summary on stdout. Exit 0 with only warnings (or
none), 2 on any error or a usage error. It takes `rclang run`'s cell options, so a script can give
both commands the same ones; `--seed` is checked and changes nothing (checking draws no noise).

With `--json`, stdout carries one JSON document and nothing else (`document`): the diagnostics
still go to stderr as text, and a usage error is `{"ok": false, "error", "usage": true,
"robot"}`, as `rclang calibrate --json` says one.
"""

from __future__ import annotations

import argparse

from .robot_args import (
    UsageError,
    add_cell_arguments,
    check_cell_arguments,
    given_name,
    resolve_robot,
)

__all__ = ["add_arguments", "document", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file",
        type=given_name,
        metavar="FILE",
        help="the program (.rcl); - reads it from standard input",
    )
    add_cell_arguments(
        parser, robot=True, seed_help="accepted as `rclang run` takes it; checking draws no noise"
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print one JSON document on stdout: the counts and every diagnostic, located",
    )


def run(args: argparse.Namespace) -> int:
    import json

    from ..api import check
    from ..lang.source import error_count
    from ..lang.values import plural
    from ..params import ParameterStore
    from .common import fail_usage, print_diagnostic, read_program

    store = ParameterStore(args.store)
    try:
        check_cell_arguments(args)
        robot = resolve_robot(args, store.identities())
        args.file, text = read_program(args.file)
    except UsageError as e:
        return fail_usage("check", e, json=args.json, robot=args.robot)
    result = check(text, filename=args.file, store=store, robot=robot)
    for d in result.diagnostics:
        print_diagnostic(d)
    if args.json:
        print(json.dumps(document(args.file, robot, result)))
    else:
        errors, warnings = error_count(result.diagnostics), len(result.warnings)
        print(f"{args.file}: {plural(errors, 'error')}, {plural(warnings, 'warning')}")
    return 0 if result.ok else 2


def document(file: str, robot: str, result) -> dict:
    """`--json`'s document of a `CheckResult`: `file`, `robot` (the one `pmove` was checked
    for), `ok`, `counts` (`errors` all of them, `warnings`, and `unlisted`, the errors counted
    but not described) and `diagnostics` in the order the text prints them."""
    from ..lang.source import error_count

    unlisted = sum(d.unlisted for d in result.diagnostics)
    return {
        "file": file,
        "robot": robot,
        "ok": result.ok,
        "counts": {
            "errors": error_count(result.diagnostics),
            "warnings": len(result.warnings),
            "unlisted": unlisted,
        },
        "diagnostics": [d.to_json() for d in result.diagnostics],
    }
