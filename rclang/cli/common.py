"""What the program-running commands share: reading a program and printing diagnostics."""

from __future__ import annotations

import sys

from .robot_args import UsageError

__all__ = ["fail_usage", "print_diagnostic", "read_program"]


def read_program(path: str) -> str:
    """The program's text; a missing or unreadable file is a usage error."""
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except OSError as e:
        raise UsageError(f"cannot read {path}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise UsageError(f"{path} is not UTF-8 text") from None


def print_diagnostic(d) -> None:
    print(d.format(), file=sys.stderr)


def fail_usage(command: str, e: UsageError) -> int:
    print(f"rclang {command}: error: {e}", file=sys.stderr)
    return 2
