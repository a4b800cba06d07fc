"""`rclang run` and `rclang check` start-up, and what a motion costs through the embedding API.

Targets (issue 3): `rclang run` of a short program starts and finishes in <= 0.5 s wall (lazy
imports, no scipy on this path, Lark's parser tables cached on disk). Run from the repository root:
`python bench/bench_run.py`.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHORT = (
    'move PLATE * mark(4, 2) * trsl(0, 0, -30 mm)\nwaitfor completed\nprint "tip", (T6 * PEG).p\n'
)
RUNS = 9


def _wall(argv: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, check=True, capture_output=True)
    return time.perf_counter() - t0


def bench_startup() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        program = Path(tmp) / "short.rcl"
        program.write_text(SHORT)
        store = str(Path(tmp) / "store")
        py = [sys.executable, "-m", "rclang"]
        rows = {
            "python -c pass (the interpreter alone)": [sys.executable, "-c", "pass"],
            "rclang run (short program, one motion)": [*py, "run", str(program), "--store", store],
            "rclang check (the same program)": [*py, "check", str(program), "--store", store],
        }
        _wall(rows["rclang run (short program, one motion)"])  # the parser tables reach the cache
        print(f"| command | median wall ({RUNS} runs) | best |")
        print("|---|---|---|")
        for name, argv in rows.items():
            times = [_wall(argv) for _ in range(RUNS)]
            print(f"| {name} | {statistics.median(times):.3f} s | {min(times):.3f} s |")


def bench_motions() -> None:
    sys.path.insert(0, str(ROOT))
    import rclang

    lines = [
        f"move PLATE * mark({3 + k % 4}, {k % 7}) * trsl(0, 0, -40 mm) mode cartesian"
        for k in range(40)
    ]
    source = "\n".join(["move PLATE * mark(3, 0) * trsl(0, 0, -40 mm)", *lines])
    rclang.run(source)  # imports and parser tables: start-up is measured above
    for label, options in (
        ("40 Cartesian moves, exact stops", {}),
        ("the same with a per-sample callback", {"on_sample": lambda t, q, pose: None}),
    ):
        t0 = time.perf_counter()
        result = rclang.run(source, **options)
        wall = time.perf_counter() - t0
        samples = round(result.state.time_s * 250)
        print(
            f"| {label} | {wall:.3f} s wall | {result.state.time_s:.1f} s of motion | "
            f"{samples} samples | {result.state.time_s / wall:.0f}x real time |"
        )


if __name__ == "__main__":
    bench_startup()
    print()
    bench_motions()
