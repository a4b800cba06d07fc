"""REPL start-up: wall time from spawning `python -m rclang repl` under a pseudo-terminal to the
first prompt drawn, then Ctrl-D. The store and the history go to a temporary directory.

    python bench/bench_repl.py [--runs N]

Prints each run and the median; the target is <= 1 s (docs/repl.md).
"""

from __future__ import annotations

import argparse
import os
import pty
import select
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROMPT = b"rcl>"  # the trailing space is drawn as a cursor movement
TIMEOUT_S = 30.0


def time_to_prompt(data_dir: str) -> float:
    """Seconds from spawn to the prompt on the terminal."""
    main_fd, child_fd = pty.openpty()
    env = {**os.environ, "XDG_DATA_HOME": data_dir, "PYTHONPATH": str(ROOT), "TERM": "xterm"}
    start = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "rclang", "repl", "--store", os.path.join(data_dir, "store")],
        stdin=child_fd,
        stdout=child_fd,
        stderr=child_fd,
        env=env,
        cwd=ROOT,
        close_fds=True,
    )
    os.close(child_fd)
    seen = b""
    try:
        while PROMPT not in seen:
            if time.perf_counter() - start > TIMEOUT_S:
                raise RuntimeError(f"no prompt after {TIMEOUT_S} s; saw {seen[-400:]!r}")
            ready, _, _ = select.select([main_fd], [], [], 0.05)
            if ready:
                seen += os.read(main_fd, 65536)
                if b"\x1b[6n" in seen:  # answer the cursor-position request as a terminal would
                    os.write(main_fd, b"\x1b[1;1R")
                    seen = seen.replace(b"\x1b[6n", b"")
        elapsed = time.perf_counter() - start
        os.write(main_fd, b"\x04")
        proc.wait(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(main_fd)
    return elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data_dir:
        time_to_prompt(data_dir)  # warm the parser table cache and the OS file cache
        times = [time_to_prompt(data_dir) for _ in range(args.runs)]
    for i, t in enumerate(times, 1):
        print(f"run {i}: {t:.3f} s to the first prompt")
    print(f"median {statistics.median(times):.3f} s, max {max(times):.3f} s (target <= 1 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
