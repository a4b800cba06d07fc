"""The language's figures (issue 3), each printed beside its target:
parse + AST throughput on a generated 10,000-line program, interpreter statements per second,
`rclang run` start-up for a short program (from bench_run.py) and the planning of a 500 mm
Cartesian `pmove` line at the servo rate (from bench_planner.py).

    python bench/bench_language.py

The program's statement mix follows the example programs: declarations with builders and units,
position equations, settings, motions with overrides and guards, waits, control flow and prints,
about 15 tokens a line.
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from timing import best_of

from rclang.lang import parser
from rclang.lang.grammar import terminal_pattern
from rclang.lang.interpreter import Interpreter

TARGET_TOKENS_PER_S = 60_000
LINES = 10_000

_TEMPLATES = [
    "const T{i} = trsl({a} mm, -{b} mm, {c} mm) * rotz({d} deg) * roty(180 deg)",
    "var PART{i} = trsl({a}, {b}, 12) * rotx({d} deg) * rpy(0, {c}, {d} deg)",
    "pos P{i} : T6 * PEG = T{i} * PART{i} * trsl(0, 0, -{c} mm)",
    "move P{i} speed {a} mm/s, 30 deg/s approach 30 mm config righty, above",
    "r{i} = move P{i} until force z < -5 N, travel > {b} mm, time > 2 s",
    'print "point", {i}, r{i}.reason, T{i}.p, distance(T{i}, T6)',
    "let d{i} = ({a} mm + {b} cm) * 2 - {c} mm / 4 + {d} mm + abs(-{a} mm) * max(1, {b})",
    "if d{i} > {a} mm and d{i} < {b} mm or not false",
    "  pmove P{i} tol 0.01 mm transition 100 ms mode cartesian",
    "end",
    "for k in 1 .. {a}",
    "  print k, k * {a} mm, T{i}.x + {b} mm, PART{i}.rpy",
    "end",
    "movej (0, -90, {d}, 0, {a}, 0) speed 20 mm/s, {b} deg/s",
    "waitfor motion {d}%",
]


def generated_program(lines: int = LINES) -> str:
    out = []
    i = 0
    while len(out) < lines:
        for t in _TEMPLATES:
            out.append(t.format(i=i, a=10 + i % 90, b=5 + i % 40, c=20 + i % 50, d=i % 360))
        i += 1
    return "\n".join(out[:lines]) + "\n"


def count_tokens(text: str) -> int:
    pattern = "|".join(
        [
            terminal_pattern("QUANTITY"),
            terminal_pattern("PERCENT"),
            terminal_pattern("NUMBER"),
            terminal_pattern("STRING"),
            r"[A-Za-z_]\w*",
            r"==|!=|<=|>=|\.\.|[-+*/<>=(),.:\[\]]",
            r"\n",
        ]
    )
    return sum(1 for _ in re.finditer(pattern, text))


def bench_parse() -> None:
    text = generated_program()
    tokens = count_tokens(text)
    parser.parse("let warm = 1\n")  # build or load the tables first: start-up is not throughput
    best = best_of(lambda: parser.parse(text, "bench.rcl"), 3)
    rate = tokens / best
    print(f"parse + AST, positions on: {LINES} lines, {tokens} tokens ({tokens / LINES:.1f}/line)")
    verdict = "ok" if rate >= TARGET_TOKENS_PER_S else "BELOW TARGET"
    print(
        f"  {rate:,.0f} tokens/s in {best * 1000:.0f} ms   target >= {TARGET_TOKENS_PER_S:,} [{verdict}]"
    )


def bench_interpreter() -> None:
    src = (
        "let total = 0 mm\nlet n = 0\n"
        "proc step(d)\n  return d * 2\nend\n"
        "for i in 1 .. 20000\n"
        "  let d = i * 1 mm + 2 cm\n"
        "  if d > 100 mm\n    total = total + step(d)\n  else\n    n = n + 1\n  end\n"
        "end\nprint total, n\n"
    )
    program = parser.parse(src, "bench.rcl")
    best = float("inf")
    steps = 0
    for _ in range(3):
        interp = Interpreter(output=lambda s: None)
        t0 = time.perf_counter()
        interp.execute(program)
        best = min(best, time.perf_counter() - t0)
        steps = interp.steps
    print(f"interpreter: {steps:,} statements in {best * 1000:.0f} ms")
    print(f"  {steps / best:,.0f} statements/s   (reported; no target)")


if __name__ == "__main__":
    bench_parse()
    bench_interpreter()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_planner
    import bench_run

    print("\nrclang run start-up (target <= 0.5 s wall for the short program):")
    bench_run.bench_startup()
    print(
        "\nplanning at the servo rate (target: the 500 mm pmove line >= 100x faster than its motion):"
    )
    bench_planner.main()
