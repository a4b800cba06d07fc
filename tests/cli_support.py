"""Running the command line in-process, as the tests of its commands do."""

from __future__ import annotations

import contextlib
import io

from rclang.cli.main import main


def rclang(*argv) -> tuple[int, str, str]:
    """Run the command in-process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as stopped:  # the command line refused as it is read
            code = stopped.code
    return code, out.getvalue(), err.getvalue()
